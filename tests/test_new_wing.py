"""A new wing gets the recommended model choices, and nothing of the reference wing's
silently: the warning appears exactly when a wing other than the reference wing keeps one
of the reference work's choices (or its calibration or damping), never on stdout."""

from __future__ import annotations

import dataclasses
import json

import pytest

from aeroplate.case import (CHOICE_SETS, MATERIALS, Case, FiniteElements, Geometry,
                            ModelChoices, Modes)
from aeroplate.cli import main
from aeroplate.errors import CaseError


def _small(case: Case) -> Case:
    """The same wing on a coarse mesh (the tests' budget; the physics is not tested here)."""
    return dataclasses.replace(case, fe=FiniteElements(mesh_level=1),
                               modes=Modes(n_bending=6, n_inplane=6))


def test_case_new_writes_the_recommended_choices(capsys, tmp_path):
    assert main(["case", "new", "--root-chord", "0.10", "--semi-span", "0.30",
                 "--thickness", "0.0015"]) == 0
    text = capsys.readouterr().out
    c = Case.from_toml_string(text)
    assert c.model.choices == "recommended" and not c.is_reference_wing()
    assert (c.modes.condensation, c.lattice.load_point, c.rom.selection) == \
        tuple(CHOICE_SETS["recommended"].values())
    assert c.material == MATERIALS["aluminium"] and c.damping.zeta_1 == 0.02
    assert c.geometry.leading_edge_sweep_deg == 0.0 and c.geometry.semi_span == 0.30
    assert (c.geometry.clamp_start_c, c.geometry.clamp_end_c) == (0.0, 1.0)
    assert c.warnings() == ()
    assert "semi_span = 0.3" in text and "published" not in text  # a new wing's file
    # a delta with a partial clamp, in steel
    assert main(["case", "new", "--planform", "delta", "--root-chord", "0.3", "--thickness",
                 "0.002", "--clamp", "0.25:0.75", "--material", "steel"]) == 0
    d = Case.from_toml_string(capsys.readouterr().out)
    assert d.geometry.semi_span == pytest.approx(0.3) and d.material == MATERIALS["steel"]
    for bad, word in ((["--material", "wood"], "--material"), (["--clamp", "a:b"], "--clamp"),
                      (["--planform", "delta", "--semi-span", "0.3"], "--semi-span")):
        assert main(["case", "new", "--root-chord", "0.1", "--thickness", "0.001", *bad]) == 2
        assert word in capsys.readouterr().err


def test_the_reference_case_keeps_the_reference_work_and_says_so():
    ref = Case.default()
    assert ref.is_reference_wing() and ref.model.choices == "reference-work"
    assert (ref.modes.condensation, ref.lattice.load_point, ref.rom.selection) == \
        tuple(CHOICE_SETS["reference-work"].values())
    assert ref.warnings() == ()
    assert "start from `aeroplate case new`" in ref.to_toml()
    # another model of the same wing (its material or its choices changed) is still the
    # reference wing, and warns of nothing
    study = dataclasses.replace(ref, model=ModelChoices("recommended"))
    assert study.modes.condensation == "full" and study.warnings() == ()


def test_the_warning_names_exactly_what_a_new_wing_inherited():
    # the template edited to a new wing: the three choices, the calibration, the damping
    template = dataclasses.replace(Case.default(), geometry=Geometry(
        planform="trapezoid", root_chord=0.1, semi_span=0.3, thickness=0.0015,
        clamp_start_c=0.0, clamp_end_c=1.0))
    w = template.warnings()
    assert len(w) == 3, w
    assert all(f"{k} = {v!r}" in w[0] for k, v in CHOICE_SETS["reference-work"].items())
    assert "docs/model-choices.md" in w[0] and "7.47 Hz" in w[1] and "0.023" in w[2]
    # recommended choices, but one reference-work choice set by hand: only that one named
    new = Case.new(root_chord=0.1, semi_span=0.3, thickness=0.0015)
    one = dataclasses.replace(new, modes=Modes(condensation="inplane-modes"))
    (text,) = one.warnings()
    assert "modes.condensation = 'inplane-modes'" in text and "load_point" not in text


def test_the_warning_is_one_line_on_stderr_and_a_json_list(default_model, capsys, tmp_path):
    new = _small(Case.new(root_chord=0.1, semi_span=0.3, thickness=0.0015))
    good = tmp_path / "new.toml"
    good.write_text(new.to_toml())
    argv = ["--quiet", "static", "--speed", "20", "--alpha0-deg", "1", "--json"]
    assert main([*argv, "--case", str(good)]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["warnings"] == [] and "warning" not in out.err
    old = tmp_path / "template.toml"
    old.write_text(good.read_text().replace('choices = "recommended"',
                                            'choices = "reference-work"'))
    assert main([*argv, "--case", str(old)]) == 0
    out = capsys.readouterr()
    data = json.loads(out.out)  # stdout: the JSON object only
    assert len(data["warnings"]) == 1 and "reference work's model choices" in \
        data["warnings"][0] and data["model_choices"] == "reference-work"
    lines = [line for line in out.err.splitlines() if line.startswith("warning: ")]
    assert lines == [f"warning: {data['warnings'][0]}"], out.err
    # the reference case: no warning
    assert main(argv) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["warnings"] == [] and "warning" not in out.err


def test_the_modes_table_shows_the_published_frequencies_for_the_reference_wing_only(
        default_model, capsys, tmp_path):
    assert main(["--quiet", "modes", "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert ref["reference_wing"] and ref["published_fe_frequencies_hz"][0] == 7.47
    new = tmp_path / "new.toml"
    new.write_text(_small(Case.new(root_chord=0.1, semi_span=0.3, thickness=0.0015)).to_toml())
    assert main(["--quiet", "modes", "--json", "--case", str(new)]) == 0
    other = json.loads(capsys.readouterr().out)
    assert not other["reference_wing"] and other["published_fe_frequencies_hz"] is None
    assert other["experiment_frequencies_hz"] is None
    assert main(["--quiet", "modes", "--case", str(new)]) == 0
    table = capsys.readouterr().out
    assert "published FE" not in table and "experiment" not in table


def test_a_trapezoid_takes_a_generic_sweep_and_its_span_errors_are_in_metres():
    # Geometry(planform="trapezoid", ...) had taken the delta's 45 deg and refused a span
    # longer than c / tan(45 deg) without saying the sweep was defaulted
    g = Geometry(planform="trapezoid", root_chord=0.12, semi_span=0.35)
    assert g.leading_edge_sweep_deg == 0.0
    with pytest.raises(CaseError, match=r"semi_span must be within \[0\.006, 2\.4\] m .*got "
                                        r"3\.0 m"):
        Geometry(planform="trapezoid", root_chord=0.12, semi_span=3.0)
    with pytest.raises(CaseError, match=r"at leading_edge_sweep_deg = 45"):
        Geometry(planform="trapezoid", root_chord=0.12, semi_span=0.35,
                 leading_edge_sweep_deg=45.0)
