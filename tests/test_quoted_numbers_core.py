"""The numbers README.md, docs/reference-case.md, docs/limits.md and docs/model-choices.md
quote from runs of the package, each against a fresh run of the command or function the page
names (issue: docs whose numbers cannot drift).  docs/index.md quotes none (its one number,
f1 = 7.47 Hz, is the calibration target, an input).

Every check goes through the ``quotes`` fixture (conftest.py, PageQuotes): the quoted text
must occur once on its page and each number must be the run's to one unit of its last digit.
Numbers inside ``<!-- generated: -->`` blocks are tests/test_generated_pages.py's; the
README's validation summary is tests/test_validation.py's; timings are not tested (they name
their benchmark and are ratios or machine units, docs/limits.md section 8).

The long runs (the full-order lattice, the finer lattices, the model-choice sweeps) are marked
slow.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import aeroplate
from aeroplate.cli import main

ROOT = Path(__file__).resolve().parent.parent
STUDY = str(ROOT / "examples" / "cases" / "study-configuration.toml")
EXCLUDING = "slowest-excluding-wake-relaxation"
N = r"([-+]?\d+(?:\.\d+)?)"  # one quoted number


def _p(text: str) -> str:
    """A pattern whose spaces match any run of white space (the pages wrap their lines)."""
    return text.replace(" ", r"\s+")


def _cli(capsys, *argv, code: int = 0) -> dict:
    """``aeroplate --quiet ARGV --json`` in this process: its JSON object."""
    got = main(["--quiet", *argv, "--json"])
    out = capsys.readouterr()
    assert got == code, (argv, got, out.err)
    return json.loads(out.out)


def _example(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}",
                                                  ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _pct(a: float, b: float) -> float:
    """a against b, per cent."""
    return 100.0 * (a / b - 1.0)


def _modes_1_3(boundaries):
    """The first modes 1-3 onset of a scan's boundaries (Boundary objects or JSON dicts)."""
    for b in boundaries:
        d = b if isinstance(b, dict) else b.to_dict()
        if d["kind"] == "onset" and d["branch"] == "modes 1-3":
            return d
    return None


def _mode_8(boundaries):
    """The first onset of the high-mode branch led by bending mode 8 (docs/limits.md
    section 1), or None."""
    for b in boundaries:
        d = b if isinstance(b, dict) else b.to_dict()
        if d["kind"] == "onset" and d["dominant_modes"][:1] == [8]:
            return d
    return None


@pytest.fixture(scope="module")
def study_model(default_model):
    """The study configuration (examples/cases/study-configuration.toml), built once."""
    return aeroplate.build(aeroplate.Case.from_toml(STUDY))


# ------------------------------------------------------------------ the default model's modes

def test_the_modes_the_pages_quote(default_model, quotes):
    """`aeroplate modes` on the default case: reference-case.md's frequency table (aeroplate
    columns and ratio gaps), its calibrated E, dof counts, modes 6-10 and first in-plane mode;
    the E of the README's case table and of the pmma preset row; limits.md section 7's
    in-plane mode in multiples of f1."""
    d = default_model.modes().to_dict()
    f, ratio, gap = d["frequencies_hz"], d["frequency_ratios"], d["ratio_error_vs_published_fe"]
    E = d["youngs_modulus_pa"] / 1e9
    page = "reference-case.md"
    quotes(page, r"^\| 1 \| 7\.47 \| 7\.5 \| " + N + r" \(calibrated\) \| 1 \| 1 \| - \|$", f[0])
    for n in range(1, 5):
        quotes(page, rf"^\| {n + 1} \| [\d.]+ \| [\d.]+ \| {N} \| [\d.]+ \| {N} \| {N} % \|$",
               f[n], ratio[n], 100 * gap[n])
    m = quotes(page, _p(r"nu = 0.35` is " + N + "-" + N + " % stiffer in the higher modes"),
               100 * min(gap[1:5]), 100 * max(gap[1:5]))
    assert m
    quotes(page, _p(r"7.47 Hz: (\d\.\d+) GPa with the values above"), E)
    quotes(page, r"^\| `pmma` \| (\d\.\d+) \| 0\.35 \| 1180 \|", E)
    quotes("README.md", r"f1 = 7\.47 Hz \((\d\.\d+) GPa\)", E)
    m = quotes(page, _p(r"level 3 has (\d+ \d+) bending dofs and (\d+ \d+) in-plane dofs"),
               None, None)
    assert [int(g.replace(" ", "")) for g in m.groups()] == [d["n_bending_dofs"],
                                                            d["n_inplane_dofs"]]
    quotes(page, _p(rf"Modes 6-10 of the default model are at {N}, {N}, {N}, {N} and {N} Hz,"
                    rf" and the first in-plane mode is at {N} Hz"),
           *f[5:10], d["inplane_frequencies_hz"][0])
    quotes("limits.md", _p(r"the first in-plane mode is (\d+) times `f1`"),
           d["inplane_frequencies_hz"][0] / f[0])


def test_the_time_step_resolution_table(default_model, quotes):
    """limits.md section 5: U / (2 pi dx) per m/s and its table (the lattice's dx and the
    default model's frequencies; a mode counts as resolved when f_k < U / (2 pi dx)), and the
    7 % by which the trapezoidal rule lowers a frequency at omega dt = 1."""
    case = default_model.case
    dx = case.geometry.root_chord / case.lattice.chordwise_elements
    per = 1.0 / (2 * math.pi * dx)
    page = "limits.md"
    quotes(page, _p(r"this limit is (\d+\.\d+) Hz per m/s of airspeed"), per)
    # the trapezoidal rule's arg z = 2 arctan(omega dt / 2) at omega dt = 1
    quotes(page, _p(r"lowers them by (\d+) % at `omega dt = 1`"), 100 * (1 - 2 * math.atan(0.5)))
    speeds = (5.0, 10.0, 20.0, 30.0)
    quotes(page, r"^\| `U / \(2 pi dx\)` \| (\d+) Hz \| (\d+) Hz \| (\d+) Hz \| (\d+) Hz \|$",
           *(per * u for u in speeds))
    f = default_model.structure.frequencies_hz
    m = quotes(page, r"^\| resolved bending modes \| 1-(\d+) \| 1-(\d+) \| 1-(\d+) \| 1-(\d+) \|$",
               None, None, None, None)
    resolved = [int(np.sum(f < per * u)) for u in speeds]
    assert [int(g) for g in m.groups()] == resolved, resolved


def test_the_condensation_comparison(default_model, quotes):
    """limits.md section 2's table, from `python examples/condensation_comparison.py`
    (compare_condensations on the default model), and the README's "about 2900 times"."""
    from aeroplate.structure.statics import compare_condensations
    cmp = compare_condensations(default_model.structure,
                                default_model.case.geometry.sensors["tip"])
    a, b = "inplane-modes", "full"
    ratio = cmp.gamma_1111[a] / cmp.gamma_1111[b]
    page = "limits.md"
    quotes(page, r"`Gamma_1111` \| (\d+) times the converged value \| 1 \|", ratio)
    quotes("README.md", _p(r"cubic stiffness is about (\d+) times the converged one"),
           round(ratio, -2))
    assert list(cmp.linear_tip_over_thickness) == [0.5, 1.0, 2.0, 4.0]
    four = " / ".join([N] * 4)
    quotes(page, r"linear tip deflection is 0\.5 / 1 / 2 / 4 `h` \| " + four + r" `h` \| "
           + four + r" `h` \|", *cmp.static_tip_over_thickness[a],
           *cmp.static_tip_over_thickness[b])
    quotes(page, r"tangent first frequency about those static states \| " + four + r" Hz \| "
           + four + r" Hz \|", *cmp.tangent_first_frequency_hz[a],
           *cmp.tangent_first_frequency_hz[b])
    assert list(cmp.backbone_tip_over_thickness) == [0.5, 1.0, 2.0]
    m = quotes(page, r"backbone at a tip amplitude of 0\.5 / 1 / 2 `h` \| " + " / ".join([N] * 3)
               + r" Hz \| " + N + r" Hz at all three \|", *cmp.backbone_frequency_hz[a], None)
    assert all(quotes.same(m.group(4), v) for v in cmp.backbone_frequency_hz[b])


def test_the_lattice_sensitivity_the_pages_quote(default_model, quotes):
    """limits.md section 3, the paragraph after the default wing's flutter speed: `python
    examples/lattice_sensitivity.py` (no wall image, trimmed leading edge: the lift slope;
    beta and kmm: the largest change of the unsteady lift measures)."""
    table = _example("lattice_sensitivity").main()["table"]
    base = table["base"]

    def change(name, measure):
        return _pct(getattr(table[name], measure), getattr(base, measure))
    small = [abs(change(v, m)) for v in ("beta 0.99", "beta 0.999", "kmm 75", "kmm 100")
             for m in ("harmonic_ratio", "indicial_ratio")]
    quotes("limits.md", _p(r"Removing the wall image lowers the lift slope by (\d+\.\d) %, and "
                           r"trimming the leading-edge elements lowers it by (\d\.\d) %\. The "
                           r"far-wake relaxation `beta` \(0\.99 and 0\.999\) and the wake length "
                           r"\(`kmm` = 75 and 100\) change the unsteady lift measures \(the "
                           r"harmonic lift at k = 0\.3, the indicial lift after 4 semi-chords\) "
                           r"by at most (\d\.\d+) %"),
           -change("no wall image", "lift_slope_per_rad"),
           -change("trimmed LE", "lift_slope_per_rad"), max(small))


def test_the_rom_rule_prose_restates_its_table(quotes):
    """limits.md section 4: the sentences after the generated ROM-error table (`python
    examples/rom_error_table.py`, checked against a run by the slow
    tests/test_generated_pages.py) restate it: the default rule 40 % low at R_a = 9, the
    excluding rule within 2 %, 'participation' missing at the smallest sizes and 25-40 % low
    elsewhere."""
    block = _generated().blocks((ROOT / "docs" / "limits.md").read_text())["rom-error-table"]
    rows = {c[0].strip('`"'): c[1:] for c in (
        [x.strip() for x in line.strip().strip("|").split("|")]
        for line in block.splitlines() if line.startswith('| `"'))}
    sizes = [int(s) for s in re.search(r"^\| `R_a` \| (.*) \|$", block, re.M)[1].split(" | ")]
    at9 = sizes.index(9)

    def pct(cell):
        return None if cell == "missing" else float(cell.rstrip(" %"))
    quotes("limits.md", _p(r"the default case puts the modes 1-3 onset (\d+) % low, at"),
           -pct(rows["slowest"][at9]))
    m = quotes("limits.md", _p(r"which is within (\d) % of the full order at `R_a = 9`"), None)
    assert abs(pct(rows["slowest-excluding-wake-relaxation"][at9])) < float(m.group(1))
    part = [pct(c) for c in rows["participation"]]
    m = quotes("limits.md", _p(r"\(the onset is missing at the smallest sizes, (\d+)-(\d+) % low "
                               r"elsewhere"), min(-p for p in part if p is not None),
               max(-p for p in part if p is not None))
    missing = [p is None for p in part]  # at the smallest sizes only
    k = missing.index(False)
    assert k > 0 and not any(missing[k:]), part


def test_the_static_tip_the_pages_quote(default_model, quotes, capsys):
    """`aeroplate static --speed 20 --alpha0-deg 1` (and with `--linear`): the README's
    quickstart comment and reference-case.md's row on the static tip."""
    nl = _cli(capsys, "static", "--speed", "20", "--alpha0-deg", "1")
    lin = _cli(capsys, "static", "--speed", "20", "--alpha0-deg", "1", "--linear")
    h = default_model.case.geometry.thickness
    assert nl["tip_deflection_m"] / h == pytest.approx(nl["tip_deflection_over_thickness"])
    quotes("README.md", r"alpha0_deg=1\.0\) +# (\d\.\d+) h at the tip",
           nl["tip_deflection_over_thickness"])
    quotes("reference-case.md", _p(r"the tip deflects (\d\.\d+) mm = (\d\.\d+) `h` \((\d\.\d+) "
                                   r"`h` with the von Karman terms off, `--linear`\)"),
           1e3 * nl["tip_deflection_m"], nl["tip_deflection_over_thickness"],
           lin["tip_deflection_over_thickness"])


def test_the_steady_lift_the_pages_quote(default_model, quotes, capsys):
    """`aeroplate aero --alpha0-deg 1` (and the same with trimmed leading-edge elements):
    reference-case.md's lift-slope paragraph and its wing and wake element counts, limits.md
    section 3's "Steady lift"."""
    from aeroplate.aero.report import steady_report
    d = _cli(capsys, "aero", "--alpha0-deg", "1")
    case = default_model.case
    trimmed = steady_report(dataclasses.replace(case, lattice=dataclasses.replace(
        case.lattice, leading_edge="trimmed")), 1.0).to_dict()["lift_slope_per_rad"]
    slope, conv = d["lift_slope_per_rad"], d["converged"]
    limit = conv["lift_slope_per_rad_limit"]
    assert conv["chordwise_elements"] == [15, 30, 60]
    quotes("reference-case.md", _p(
        r"lift slope of the rigid plate is (\d\.\d+) per radian \(`aeroplate aero "
        r"--alpha0-deg 1`\)\. That is (\d\.\d) % above the grid limit of (\d\.\d+) per radian; "
        r"trimmed leading-edge elements give (\d\.\d+) per radian \(\+(\d\.\d) %\)"),
        slope, 100 * conv["grid_error_of_case_lattice"], limit, trimmed, _pct(trimmed, limit))
    assert conv["grid_error_of_case_lattice"] == pytest.approx(slope / limit - 1)
    quotes("reference-case.md", r"^\| wing vortex elements \| (\d+) \(`km = kn = 15`\)",
           d["n_wing_elements"])
    quotes("reference-case.md", r"^\| wake vortex elements \| (\d+) \(`kmm = 50` chordwise",
           d["n_wake_elements"])
    quotes("limits.md", _p(
        r"reference grid is (\d\.\d+) per radian with full leading-edge elements, against a "
        r"grid limit of (\d\.\d+) per radian \(Richardson over `km = kn` = 15, 30, 60; observed "
        r"order (\d\.\d+)\)\. That is (\d\.\d) % high\. Trimmed leading-edge elements "
        r"\(`lattice.leading_edge = \"trimmed\"`\) give (\d\.\d+) per radian, (\d\.\d) % high"),
        slope, limit, conv["observed_order"], _pct(slope, limit), trimmed,
        _pct(trimmed, limit))


# ------------------------------------------------------------------ flutter on km = 15

def test_the_default_flutter_scan_the_pages_quote(default_model, quotes, capsys):
    """`aeroplate flutter --alpha0-deg 0` (5-45 m/s in 0.5, the default case: quarter-chord
    loads, ROM rule "slowest"): the README's 20.2 m/s (quickstart comment, the "default
    wing's flutter speed" paragraph, the onsets the first `lco` example runs past), limits.md
    section 1's 7.5 m/s at 93 Hz and section 4's 20.2 m/s, model-choices.md's 7.5 m/s."""
    d = _cli(capsys, "flutter", "--alpha0-deg", "0")
    (point,) = d["points"]
    assert d["speeds_m_s"][:2] == [5.0, 5.5] and d["speeds_m_s"][-1] == 45.0
    first = point["first_physical_onset"]
    assert _modes_1_3(point["boundaries"])["speed_m_s"] == first["speed_m_s"]
    art = point["boundaries"][0]
    assert art["kind"] == "onset" and art["dominant_modes"] == [8], art
    assert not art["time_step_resolves_dominant_modes"]
    onset = first["speed_m_s"]
    quotes("README.md", r"on its grid: (\d+\.\d) m/s \(not converged\)", onset)
    quotes("README.md", _p(r"puts the modes 1-3 onset at (\d+\.\d) m/s, 40 % low"), onset)
    quotes("README.md", _p(r"\(the mode-8 artifact from (\d+\.\d) m/s, modes 1-3 from "
                           r"(\d+\.\d) m/s: `aeroplate flutter --alpha0-deg 0`\)"),
           art["speed_m_s"], onset)
    quotes("limits.md", _p(r"and (\d+\.\d) m/s \(at (\d+) Hz\) with the default rule "
                           r"`\"slowest\"` \(`aeroplate flutter --alpha0-deg 0`\)"),
           art["speed_m_s"], art["frequency_hz"])
    quotes("limits.md", _p(r"puts the modes 1-3 onset 40 % low, at (\d+\.\d) m/s"), onset)
    quotes("limits.md", _p(r"The (\d+\.\d) m/s that the default case reports"), onset)
    quotes("model-choices.md", _p(r"artifact, unstable from (\d+\.\d) m/s \(`aeroplate flutter "
                                  r"--alpha0-deg 0`\)"), art["speed_m_s"])


def test_the_study_configuration_scans_the_pages_quote(study_model, quotes, capsys):
    """reference-case.md: the study configuration's modes 1-3 onset at 0 deg and none from
    0.5 deg on (`aeroplate flutter --alpha0-deg 0,0.5,1,1.5,2 --speeds 5:45:1 --case
    examples/cases/study-configuration.toml`); limits.md section 1: its mode-7 branch at
    0.5 deg (`aeroplate flutter --alpha0-deg 0.5 --case ...`, 5-45 m/s in 0.5)."""
    d = _cli(capsys, "flutter", "--alpha0-deg", "0,0.5,1,1.5,2", "--speeds", "5:45:1",
             "--case", STUDY)
    first = _modes_1_3(d["points"][0]["boundaries"])
    assert all(_modes_1_3(p["boundaries"]) is None for p in d["points"][1:]), d["points"]
    quotes("reference-case.md", _p(r"With element-centre loads \(the study configuration\) it "
                                   r"is (\d+\.\d) m/s, (\d+\.\d) Hz\. In the study "
                                   r"configuration no modes 1-3 boundary remains in 5-45 m/s "
                                   r"from 0\.5 deg on\."),
           first["speed_m_s"], first["frequency_hz"])
    half = _cli(capsys, "flutter", "--alpha0-deg", "0.5", "--case", STUDY)["points"][0]
    on, off = [b for b in half["boundaries"] if b["dominant_modes"][:1] == [7]]
    assert (on["kind"], off["kind"]) == ("onset", "recovery"), half["boundaries"]
    assert on["time_step_resolves_dominant_modes"]
    (branch,) = [b for b in half["branches"] if on["speed_m_s"] in b["onsets_m_s"]]
    assert not branch["artifact"]  # "the plain scan classifies it physical"
    m = quotes("limits.md", _p(r"a high-frequency branch \(mode 7, about (\d+) Hz, flagged as "
                               r"resolved\) appears at `alpha0 = 0\.5` deg between (\d+\.\d) and "
                               r"(\d+\.\d) m/s \(onset and recovery\)\. The plain scan "
                               r"\(`aeroplate flutter --alpha0-deg 0\.5 --case "
                               r"examples/cases/study-configuration\.toml`\) classifies it "
                               r"physical"), None, on["speed_m_s"], off["speed_m_s"])
    assert abs(float(m.group(1)) - on["frequency_hz"]) <= 5  # "about": to 5 Hz


def test_the_km_15_lattice_scans_the_pages_quote(default_model, quotes):
    """The km = 15 column of limits.md's two tables from `python
    examples/flutter_convergence.py` (ROM excluding the far-wake cluster, 5-45 m/s in 1):
    section 1 (the mode-8 artifact) and section 3 (the modes 1-3 onset), the 12.8 m/s of
    section 1's first paragraph, and the quarter-chord flutter frequency at km = 15."""
    fc = _example("flutter_convergence")
    scans = {(lp, 15): fc.scan(15, lp).boundaries for lp in ("quarter-chord", "centre")}
    _check_lattice_tables(quotes, scans)
    art = _mode_8(scans[("quarter-chord", 15)])
    quotes("limits.md", _p(r"with the full-order lattice \(`aeroplate flutter --alpha0-deg 0 "
                           r"--aero full --speeds 5:45:1`\), (\d+\.\d) m/s with the ROM that "
                           r"excludes the far-wake cluster \(the `km = 15` column"),
           art["speed_m_s"])


def _check_lattice_tables(quotes, scans, kmm=None):
    """limits.md's tables of the lattice sequence km = kn = 10, 15, 20, 30 with the wake rows
    scaled alike (`python examples/flutter_convergence.py`): the entries of the (load point,
    km) in ``scans`` ({(load point, km): boundaries}); ``kmm``: {rows: boundaries} of the
    quarter-chord km = 15 scans with longer wakes."""
    kms = (10, 15, 20, 30)

    def art(lp, km):
        if (lp, km) not in scans:
            return None, None
        b = _mode_8(scans[(lp, km)])
        return (None, None) if b is None else (b["speed_m_s"], b["frequency_hz"])

    def cell(lp, km):  # "none" cells: no mode-8 onset on that lattice
        if (lp, km) in scans and _mode_8(scans[(lp, km)]) is None:
            return "none"
        return None
    qc, ce = "quarter-chord", "centre"
    quotes("limits.md", r"^\| quarter-chord loads \| " + r" \| ".join(
        [N + r" m/s, " + N + r" Hz"] * 3) + r" \| (none in 5-45 m/s) \|$",
        *art(qc, 10), *art(qc, 15), *art(qc, 20), None)
    if (qc, 30) in scans:
        assert cell(qc, 30) == "none", scans[(qc, 30)]
    quotes("limits.md", r"^\| element-centre loads \| " + N + r" m/s, " + N +
           r" Hz \| (none) \| (none) \| (none) \|$", *art(ce, 10), None, None, None)
    for km in (15, 20, 30):
        if (ce, km) in scans:
            assert cell(ce, km) == "none", (km, scans[(ce, km)])

    def onset(lp, km):
        b = _modes_1_3(scans[(lp, km)]) if (lp, km) in scans else None
        return None if b is None else b["speed_m_s"]

    for lp, label in ((qc, "quarter-chord loads"), (ce, "element-centre loads")):
        v = [onset(lp, km) for km in kms]
        extra = None if v[1] is None or v[3] is None else 2 * v[3] - v[1]
        quotes("limits.md", rf"^\| {label} \| " + r" \| ".join([N + " m/s"] * 5) + r" \|$",
               *v, extra)
    f15 = _modes_1_3(scans[(qc, 15)])["frequency_hz"] if (qc, 15) in scans else None
    f30 = _modes_1_3(scans[(qc, 30)])["frequency_hz"] if (qc, 30) in scans else None
    quotes("limits.md", _p(r"The flutter frequency converges faster \(quarter-chord loads: "
                           r"(\d+\.\d) Hz at `km = 15`, (\d+\.\d) Hz at `km = 30`\)"), f15, f30)
    if all((lp, km) in scans for lp in (qc, ce) for km in (15, 30)):
        ext = {lp: 2 * onset(lp, 30) - onset(lp, 15) for lp in (qc, ce)}
        assert abs(_pct(onset(ce, 30), onset(qc, 30))) < 6  # "within 6 % at km = 30"
        quotes("limits.md", _p(r"puts the boundary (\d+) % below its extrapolated value "
                               r"\((\d+\.\d) m/s\), and element-centre loads (\d+) % below "
                               r"theirs \((\d+\.\d) m/s\)"),
               -_pct(onset(qc, 15), ext[qc]), ext[qc], -_pct(onset(ce, 15), ext[ce]), ext[ce])
        quotes("limits.md", _p(r"\(The first-order extrapolations of the table above, "
                               r"(\d+\.\d)-(\d+\.\d) m/s, assumed an order"),
               min(ext.values()), max(ext.values()))
    if kmm is not None:
        quotes("limits.md", _p(r"The wake length moves it too: (\d+\.\d) m/s at `kmm = 75` and "
                               r"(\d+\.\d) m/s at `kmm = 100` \(`km = 15`\)"),
               _mode_8(kmm[75])["speed_m_s"], _mode_8(kmm[100])["speed_m_s"])
        quotes("limits.md", _p(r"moves the onset from (\d+\.\d) to (\d+\.\d) and (\d+\.\d) m/s"),
               onset(qc, 15), _modes_1_3(kmm[75])["speed_m_s"],
               _modes_1_3(kmm[100])["speed_m_s"])


# ------------------------------------------------------------------ the README's marches

def test_the_readme_lco_examples(default_model, study_model, quotes, capsys):
    """The README's two `aeroplate lco` examples (what the paragraph after the exit-status
    table says of them): the first stops at 2.3-2.7 s with the unstable branch modes 2, 1 at
    22.6 Hz; the second settles on a 0.15 h limit cycle at 23 Hz."""
    first = _cli(capsys, "lco", "--speed", "38", "--alpha0-deg", "0", "--duration", "4", code=1)
    second = _cli(capsys, "lco", "--speed", "41", "--alpha0-deg", "0", "--duration", "4",
                  "--case", STUDY)
    assert first["status"] == "stopped" and not first["completed"]
    m = quotes("README.md", _p(r"until Newton's method fails, at (\d\.\d)-(\d\.\d) s \(the step "
                               r"depends on round-off\)"), None, None)
    assert float(m.group(1)) <= first["simulated_s"] <= float(m.group(2)), first["simulated_s"]
    lin = first["linearization"]
    m = quotes("README.md", _p(r"unstable branch \(modes (\d), (\d) at (\d+\.\d) Hz\), with exit "
                               r"status 1"), None, None, lin["frequency_hz"])
    assert [int(m.group(1)), int(m.group(2))] == lin["dominant_modes"]
    assert second["settled"]
    quotes("README.md", _p(r"settles on a (\d\.\d+) h limit cycle at (\d+) Hz"),
           second["lco_rms_over_thickness"], second["frequency_hz"])


def test_the_readme_frequency_response_examples(default_model, study_model, quotes, capsys):
    """The README's `aeroplate frequency-response --speed 20 --alpha0-deg 1 --frequencies
    2:30:0.5 --direction down` on the default case (stops below 6 Hz; the artifact at
    139.8 Hz, not resolved; the settled peak 1.63 h at 12 Hz) and with `--case
    examples/cases/study-configuration.toml` (down to 2 Hz, 1.56 h at 12 Hz)."""
    argv = ("frequency-response", "--speed", "20", "--alpha0-deg", "1", "--frequencies",
            "2:30:0.5", "--direction", "down")
    d = _cli(capsys, *argv, code=1)
    s = _cli(capsys, *argv, "--case", STUDY)
    m = quotes("README.md", _p(r"on the default case likewise stops below (\d+) Hz"), None)
    assert d["stopped_hz"] < float(m.group(1)), d["stopped_hz"]
    lin = d["linearization"]
    assert not lin["resolved"] and lin["dominant_modes"][0] == 8, lin
    quotes("README.md", _p(r"artifact \(unstable at 20 m/s: (\d+\.\d) Hz, not resolved by the "
                           r"time step\)"), lin["frequency_hz"])
    quotes("README.md", _p(r"the peak of the settled runs, (\d\.\d+) h at (\d+) Hz"),
           d["peak_rms_deflection_over_thickness"], d["peak_frequency_hz"])
    assert s["completed"] and s["frequency_hz"][-1] == 2.0
    quotes("README.md", _p(r"it runs down to (\d+) Hz \((\d\.\d+) h at (\d+) Hz\)"),
           s["computed_hz"][-1], s["peak_rms_deflection_over_thickness"], s["peak_frequency_hz"])


# ------------------------------------------------------------------ slow: finer and full lattices

@pytest.mark.slow
def test_the_full_order_scan_the_pages_quote(default_model, quotes, capsys):
    """`aeroplate flutter --alpha0-deg 0 --aero full --speeds 5:45:1` (the full-order lattice
    of the default case): reference-case.md's 33.4 m/s, 24.3 Hz; limits.md section 1's
    11.5 m/s and the mode-8 branch's 110-120 Hz; the "40 % low" of the default case's ROM
    (`aeroplate flutter --alpha0-deg 0`) in the README, reference-case.md and limits.md;
    model-choices.md's "the full order: 33.4 m/s"."""
    full = _cli(capsys, "flutter", "--alpha0-deg", "0", "--aero", "full", "--speeds",
                "5:45:1")["points"][0]["boundaries"]
    rom = _cli(capsys, "flutter", "--alpha0-deg", "0")["points"][0]["first_physical_onset"]
    ref, art = _modes_1_3(full), _mode_8(full)
    quotes("reference-case.md", _p(r"At `alpha0 = 0` the modes 1-3 onset is (\d+\.\d) m/s, "
                                   r"(\d+\.\d) Hz with the full-order lattice"),
           ref["speed_m_s"], ref["frequency_hz"])
    quotes("model-choices.md", r"\(the full order: (\d+\.\d) m/s\)", ref["speed_m_s"])
    quotes("limits.md", _p(r"at `alpha0 = 0`: (\d+\.\d) m/s with the full-order lattice "
                           r"\(`aeroplate flutter --alpha0-deg 0 --aero full --speeds 5:45:1`\)"),
           art["speed_m_s"])
    fc = _example("flutter_convergence")
    excl = _mode_8(fc.scan(15, "quarter-chord").boundaries)
    m = quotes("limits.md", _p(r"dominated by bending mode 8 \(about (\d+)-(\d+) Hz\)"),
               None, None)
    for f in (art["frequency_hz"], excl["frequency_hz"]):
        assert float(m.group(1)) <= f <= float(m.group(2)), f
    low = -_pct(rom["speed_m_s"], ref["speed_m_s"])
    quotes("README.md", _p(r"onset at \d+\.\d m/s, (\d+) % low against the full-order lattice"),
           low)
    quotes("limits.md", _p(r"\(\[section 4\]\(#4-the-rom-selection-rule\): (\d+) % low at "
                           r"`km = 15` against the full order\)"), low)
    quotes("limits.md", _p(r"the default case puts the modes 1-3 onset (\d+) % low, at"), low)
    quotes("reference-case.md", _p(r"the load point as putting the flutter onset up to (\d+) % "
                                   r"low on this wing's grid"), low)


@pytest.mark.slow
def test_the_lattice_sequence_the_pages_quote(default_model, quotes):
    """`python examples/flutter_convergence.py` (km = kn = 10, 15, 20, 30, wake rows 50 km / 15,
    and kmm = 75, 100 at km = 15): every entry of limits.md's tables of sections 1 and 3 and
    the sentences on them (extrapolations, percentages, the wake length)."""
    out = _example("flutter_convergence").main()
    scans = {k: v.boundaries for k, v in out.items() if k[0] != "kmm"}
    kmm = {k[1]: v.boundaries for k, v in out.items() if k[0] == "kmm"}
    assert sorted(kmm) == [75, 100]
    _check_lattice_tables(quotes, scans, kmm)


@pytest.mark.slow
def test_the_converged_flutter_speed_the_pages_quote(default_model, quotes, capsys):
    """`aeroplate flutter --alpha0-deg 0 --speeds 5:60:0.5 --converge`, on the default case
    and with `--case examples/cases/study-configuration.toml`: limits.md's table of the default
    wing's flutter speed and the paragraph after it, model-choices.md's 38.7, 39.4, 40.1 m/s;
    the README's quickstart (the recommended choices, 5-45 m/s in 0.5, converge=True) and
    its 40.9 +- 1.0 m/s, 22.0 Hz."""
    def run(*case):
        d = _cli(capsys, "flutter", "--alpha0-deg", "0", "--speeds", "5:60:0.5", "--converge",
                 *case)
        assert d["converged_km"] == [15, 20, 30]
        (c,) = [c for c in d["points"][0]["converged"] if c["branch"] == "modes 1-3"]
        return c
    ref, rec = run(), run("--case", STUDY)
    row = (r" \| {0} m/s \| {0} m/s \| {0} m/s \| {1}{0} \+- {0} m/s, {0} Hz{1} \| {0} \|$")
    for label, c, bold in ((r"the default case", ref, ""), (r"the same at `alpha0 = 0`\)", rec,
                                                               r"\*\*")):
        quotes("limits.md", r"^\| [^\n]*" + label + row.format(N, bold),
               *[g["speed_m_s"] for g in c["grids"]], c["speed_m_s"], c["uncertainty_m_s"],
               c["frequency_hz"], c["observed_order"])
    moves = {k: _pct(c["grids"][2]["speed_m_s"], c["grids"][0]["speed_m_s"])
             for k, c in (("ref", ref), ("rec", rec))}
    quotes("limits.md", _p(r"\*\*Use (\d+\.\d) \+- (\d\.\d) m/s\.\*\* The recommended choices' "
                           r"sequence moves by (\d\.\d) % over the three lattices and "
                           r"extrapolates with a (\d\.\d) % uncertainty; the reference work's "
                           r"moves by (\d+) %, and its (\d+) % uncertainty still does not reach "
                           r"the recommended limit"),
           rec["speed_m_s"], rec["uncertainty_m_s"], moves["rec"],
           100 * rec["uncertainty_m_s"] / rec["speed_m_s"], moves["ref"],
           100 * ref["uncertainty_m_s"] / ref["speed_m_s"])
    assert ref["speed_m_s"] + ref["uncertainty_m_s"] < rec["speed_m_s"]
    quotes("limits.md", _p(r"the observed order of the centre-load sequence is (\d\.\d+)\.\)"),
           rec["observed_order"])
    quotes("model-choices.md", _p(r"\((\d+\.\d), (\d+\.\d), (\d+\.\d) m/s at `km` = 15, 20, 30\)"),
           *[g["speed_m_s"] for g in rec["grids"]])
    from aeroplate.case import ModelChoices
    case = dataclasses.replace(aeroplate.Case.default(), model=ModelChoices("recommended"))
    best = aeroplate.build(case).flutter(alpha0_deg=[0], speeds="5:45:0.5",
                                         converge=True).converged[0][0]
    quotes("README.md", _p(r"# the number to quote: (\d+\.\d) \+- (\d\.\d) m/s, (\d+\.\d) Hz "
                           r"\(grid limit\)"),
           best.speed_m_s, best.uncertainty_m_s, best.frequency_hz)
    quotes("README.md", _p(r"`km` = 15, 20, 30, put it at (\d+\.\d) \+- (\d\.\d) m/s, (\d+\.\d) "
                           r"Hz\. Quote the latter"),
           best.speed_m_s, best.uncertainty_m_s, best.frequency_hz)


@pytest.mark.slow
def test_the_grid_check_of_the_mode_7_branch(study_model, quotes, capsys):
    """limits.md section 1: `aeroplate flutter --alpha0-deg 0.5 --grid-check --case
    examples/cases/study-configuration.toml` reports both boundaries of the mode-7 branch
    "gone" on 2 km (no fine-grid speed) and the branch as an artifact."""
    d = _cli(capsys, "flutter", "--alpha0-deg", "0.5", "--grid-check", "--case", STUDY)
    (point,) = d["points"]
    seven = [b for b in point["boundaries"] if b["dominant_modes"][:1] == [7]]
    assert [b["kind"] for b in seven] == ["onset", "recovery"], point["boundaries"]
    assert all(b["fine_grid_speed_m_s"] is None for b in seven), seven
    (branch,) = [b for b in point["branches"] if seven[0]["speed_m_s"] in b["onsets_m_s"]]
    assert branch["artifact"], branch
    m = quotes("limits.md", _p(r"reports both boundaries \"gone\" on (\d) km and the branch as an "
                               r"ARTIFACT"), None)
    assert m.group(1) == "2"


@pytest.mark.slow
def test_f2s_refined_classification_of_the_mode_7_branch(study_model, quotes):
    """limits.md section 1: `aeroplate reproduce F2` (the study configuration, alpha0 in
    steps of 0.1 deg, 5-45 m/s in 0.5, every branch classified with the lattice twice as fine)
    reports at 0.2-0.6 deg the mode-7 branch's onsets, 28.8-38.7 m/s, as artifacts and no
    physical onset in 5-45 m/s."""
    from aeroplate.analyses.branches import track_branches
    from aeroplate.model import variant_model
    from aeroplate.studies.figures import study_case
    # the case F2 runs: the default case in the study configuration
    assert study_case(aeroplate.Case.default())[0].to_dict() == study_model.case.to_dict()
    system = study_model.system("rom")
    speeds = np.arange(5.0, 45.01, 0.5)
    m = quotes("limits.md", _p(r"at (\d\.\d)-(\d\.\d) deg it reports this branch's onsets "
                               r"\((\d+\.\d)-(\d+\.\d) m/s\) as artifacts and no physical "
                               r"onset in 5-45 m/s"), None, None, None, None)
    lo, hi = float(m.group(1)), float(m.group(2))
    onsets = []
    for a in np.round(np.arange(lo, hi + 1e-9, 0.1), 10):
        t = track_branches(system, float(a), speeds, build=variant_model, refine=True)
        assert t.first_physical_onset is None, (a, t.first_physical_onset)
        arts = [u for b in t.branches if b.artifact for u in b.to_dict()["onsets_m_s"]]
        assert arts, a
        onsets += arts
    assert quotes.same(m.group(3), min(onsets)) and quotes.same(m.group(4), max(onsets)), onsets


# ------------------------------------------------------------------ docs/model-choices.md

ENTRY = re.compile(r"(on|off) (\d+\.\d) m/s (\d+\.\d) Hz, mode (\d+)( \(artifact\))?")
BELOW = re.compile(r"(\d+) branches unstable at 5 m/s \(onset below the scan; the most "
                   r"unstable (\d+\.\d) Hz, mode (\d+)\)")
WORDS = {2: "two", 3: "three", 4: "four", 5: "five"}


def _generated():
    """docs/_hooks/generated.py: the one of tests/test_generated_pages.py when that file is
    in the session (so that a slow session runs each model-choice sweep once), else loaded."""
    module = getattr(sys.modules.get("test_generated_pages"), "generated", None)
    if module is None:
        spec = importlib.util.spec_from_file_location(
            "generated_for_quotes", ROOT / "docs" / "_hooks" / "generated.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    return module


def _rows(table: str):
    for line in table.splitlines():
        if line.startswith("| ") and not line.startswith(("| variant", "|---")):
            yield [c.strip() for c in line.strip().strip("|").split("|")]


def _num(cell: str):
    try:
        return float(cell)
    except ValueError:
        return None


def _tables(headline: str, boundaries: str) -> tuple[dict, dict]:
    """The headline and boundary tables of one configuration, parsed: {variant: {...}} and
    {variant: [per angle 0, 1, 2 deg: {"entries": [...], "below": (n, Hz, mode) or None}]}."""
    h = {c[0]: {"static": float(c[1]), "onset": c[2].split(" / "), "freq0": c[3],
                "rms": c[4].split(" / "), "sweep": c[5].split(" / ")} for c in _rows(headline)}
    b = {}
    for c in _rows(boundaries):
        cells = []
        for text in c[1:4]:
            below = BELOW.search(text)
            cells.append({"entries": [dict(kind=e[0], speed=float(e[1]), freq=float(e[2]),
                                           mode=int(e[3]), artifact=bool(e[4]))
                                      for e in ENTRY.findall(text)],
                          "below": None if below is None else (
                              int(below[1]), float(below[2]), int(below[3]))})
        b[c[0]] = cells
    return h, b


def _check_model_choices_prose(quotes, study, published, fresh: bool):
    """model-choices.md's prose, outside its generated blocks, against the tables of a run
    of both specs (``study``, ``published``: (headline, boundaries) parsed).  ``fresh``: the
    tables of a new run, whose entries round-off moves (docs/model-choices.md, "Caveats": the
    published configuration's RMS-peak column; the 'participation' rows) are left out, as
    tests/test_generated_pages.py leaves them out."""
    page = "model-choices.md"
    h, b = study
    ref = h["reference"]
    on0 = _num(ref["onset"][0])

    def onset(v, k=0):
        return _num(h[v]["onset"][k])

    def static(v):
        return h[v]["static"]

    def pct_static(v):
        return _pct(static(v), static("reference"))

    def pct_onset(v, u=None):
        return _pct(onset(v) if u is None else u, on0)

    def low_mode(v, k=0):  # the modes 1-3 onset in the boundary table (below 60 Hz)
        return [e for e in b[v][k]["entries"] if e["kind"] == "on" and e["freq"] < 60][0]

    # n_inplane
    quotes(page, _p(rf"the static tip goes from {N} to {N} `h` from 5 to 40 in-plane modes"),
           static("n_inplane_5"), static("n_inplane_40"))
    quotes(page, _p(rf"The onset at 0 deg \({N} m/s\) does not move"), on0)
    for v in ("n_inplane_5", "n_inplane_20", "n_inplane_40"):
        assert h[v]["onset"][0] == ref["onset"][0], v
    m = quotes(page, _p(rf"20 and 40 in-plane modes bring a mode-7 branch \(about (\d+) Hz\) to "
                        rf"an onset at {N} and {N} m/s"), None, onset("n_inplane_20", 1),
               onset("n_inplane_40", 1))
    for v in ("n_inplane_20", "n_inplane_40"):
        e = b[v][1]["entries"][0]
        assert e["mode"] == 7 and abs(e["freq"] - float(m.group(1))) <= 5, (v, e)
    # the full condensation
    cf = [onset("condensation_full", k) for k in range(3)]
    quotes(page, _p(rf"almost doubles the static tip \({N} `h`, \+(\d+) %\), keeps the modes "
                    rf"1-3 branch unstable from {N}-{N} m/s at every angle"),
           static("condensation_full"), pct_static("condensation_full"), min(cf), max(cf))
    m = quotes(page, _p(r"and lowers the RMS peak to (\d+) Hz: the softer plate"), None)
    assert all(c == m.group(1) for c in h["condensation_full"]["rms"]), h["condensation_full"]
    quotes(page, _p(rf"the membrane hardly stiffens this cantilever at {N} `h`"),
           static("condensation_full"))
    # Poisson's ratio
    p444 = b["poisson_0_444"][0]["entries"]
    quotes(page, _p(rf"moves the static tip by {N} and {N} % and the modes 1-3 onset by {N} and "
                    rf"{N} % \({N} and {N} m/s\); at 0\.444 a mode-8 branch \((\d+) Hz\) goes "
                    rf"unstable first, at {N} m/s \({N} %\)"),
           pct_static("poisson_0_40"), pct_static("poisson_0_444"), pct_onset("poisson_0_40"),
           pct_onset(None, low_mode("poisson_0_444")["speed"]), onset("poisson_0_40"),
           low_mode("poisson_0_444")["speed"], p444[0]["freq"], p444[0]["speed"],
           pct_onset(None, p444[0]["speed"]))
    assert p444[0]["mode"] == 8
    # the load point, the leading edge, the ROM rule
    qc = b["load_point_quarter_chord"][0]["entries"][0]
    assert qc["mode"] == 8 and qc["artifact"]
    quotes(page, _p(rf"\(mode 8 from {N} m/s at 0 deg\) and lowers the physical onset by (\d+) % "
                    rf"\({N} m/s, {N} Hz\)"), qc["speed"],
           -pct_onset("load_point_quarter_chord"), onset("load_point_quarter_chord"),
           _num(h["load_point_quarter_chord"]["freq0"]))
    m = quotes(page, _p(rf"lowers the steady lift \(static tip {N} %\) and raises the onset by "
                        rf"(\d+) % \({N} m/s, a mode-(\d) branch at {N} Hz\)"),
               pct_static("leading_edge_trimmed"), pct_onset("leading_edge_trimmed"),
               onset("leading_edge_trimmed"), None, _num(h["leading_edge_trimmed"]["freq0"]))
    assert int(m.group(4)) == b["leading_edge_trimmed"][0]["entries"][0]["mode"]
    art7 = b["rom_published_rule"][1]["entries"][0]
    assert art7["mode"] == 7 and art7["artifact"]
    quotes(page, _p(rf"the first physical onset is a mode-8 branch at {N} m/s \((\d+) Hz\) and a "
                    rf"mode-7 artifact appears from {N} m/s at 1 deg"),
           onset("rom_published_rule"), _num(h["rom_published_rule"]["freq0"]), art7["speed"])
    if not fresh:  # the 'participation' rows: round-off ranks its modes
        m = quotes(page, _p(r"unstable already at 5 m/s at every angle \((\w+) branches, the "
                            rf"most unstable a mode-(\d) one at {N} Hz, with OpenBLAS's Haswell "
                            r"kernel"), None, None, b["rom_participation"][0]["below"][1])
        n, _, mode = b["rom_participation"][0]["below"]
        assert (m.group(1), int(m.group(2))) == (WORDS[n], mode)
    quotes(page, _p(rf"`R_a` = 6 and 15 move the onset by {N} and {N} % \({N} and {N} m/s\)"),
           pct_onset("rom_R_a_6"), pct_onset("rom_R_a_15"), onset("rom_R_a_6"),
           onset("rom_R_a_15"))
    # km (chordwise alone), kmm, the wall image
    k10 = b["km_10"][0]["entries"]
    assert k10[0]["mode"] == 8
    quotes(page, _p(rf"moves the static tip by {N} % and the onset at 0 deg by {N} % \({N} m/s\)"
                    rf"\. At `km` = 10 a mode-8 branch \((\d+) Hz\) goes unstable first, at {N} "
                    rf"m/s, and the modes 1-3 one at {N} m/s \({N} %\)"),
           pct_static("km_20"), pct_onset("km_20"), onset("km_20"), k10[0]["freq"],
           k10[0]["speed"], low_mode("km_10")["speed"],
           pct_onset(None, low_mode("km_10")["speed"]))
    quotes(page, _p(rf"move monotonically \({N}, {N}, {N} m/s at `km` = 10, 15, 20\)"),
           low_mode("km_10")["speed"], on0, onset("km_20"))
    quotes(page, _p(rf"moves the onset by {N} and {N} % \({N} and {N} m/s from 40 to 70 rows\), "
                    r"still rising"), pct_onset("kmm_40"), pct_onset("kmm_70"),
           onset("kmm_40"), onset("kmm_70"))
    m = quotes(page, _p(rf"The static tip does not move \({N} `h` at 40, 50 and 70 rows\)"),
               static("reference"))
    assert static("kmm_40") == static("kmm_70") == static("reference")
    quotes(page, _p(rf"without it the static tip drops by (\d+) % and the onset rises by {N} % "
                    rf"\({N} m/s\)"), -pct_static("no_wall_image"), pct_onset("no_wall_image"),
           onset("no_wall_image"))
    # the RMS peak and the sweep's dominant frequency
    rms = {v: [_num(c) for c in h[v]["rms"]] for v in h}
    quotes(page, _p(r"\*\*The RMS peak\*\* at 10 m/s \((\d+), (\d+) and (\d+) Hz at 0, 1 and 2 "
                    r"deg"), *rms["reference"])
    structural = [f for v in ("reference", "n_inplane_5", "n_inplane_20", "n_inplane_40",
                              "condensation_full") for f in rms[v]]
    m = quotes(page, _p(r"the in-plane modes and the condensation \((\d+)-(\d+) Hz\)"),
               min(structural), max(structural))
    aerodynamic = [v for v in h if v.startswith(("load_point", "leading_edge", "rom_", "km_",
                                                 "kmm_", "no_wall")) and v != "rom_participation"]
    m = quotes(page, _p(r"every aerodynamic choice but 'participation' leaves it within (\d+) "
                        r"Hz"), None)
    assert all(abs(a - r) <= float(m.group(1)) for v in aerodynamic
               for a, r in zip(rms[v], rms["reference"])), {v: rms[v] for v in aerodynamic}
    sw = {v: [_num(c) for c in h[v]["sweep"]] for v in h}
    quotes(page, _p(rf"stiffened by the static deflection \({N} Hz; {N}, {N} and {N} Hz with 5, "
                    rf"20 and 40 in-plane modes, as the stiffening falls; with the full "
                    rf"condensation the {N} Hz peak is the larger\)"),
           sw["reference"][1], sw["n_inplane_5"][1], sw["n_inplane_20"][1],
           sw["n_inplane_40"][1], sw["condensation_full"][1])
    quotes(page, _p(rf"\({N} Hz for 5 in-plane modes, {N} Hz for the reference\)"),
           sw["n_inplane_5"][0], sw["reference"][0])

    # the published configuration
    H, B = published
    pref = H["reference"]

    def ponset(v, k=0):
        return _num(H[v]["onset"][k])

    def pstatic(v):
        return _pct(H[v]["static"], pref["static"])

    quotes(page, _p(rf"the static tip rises from {N} to {N} `h` from 5 to 40 in-plane modes"),
           H["n_inplane_5"]["static"], H["n_inplane_40"]["static"])
    for v in ("n_inplane_5", "n_inplane_20", "n_inplane_40"):
        assert H[v]["onset"][0] == pref["onset"][0], v
    m = quotes(page, _p(rf"almost doubles the static tip \({N} `h`\) and keeps the modes 1-3 "
                        r"branch unstable from about (\d+) m/s at every angle"),
               H["condensation_full"]["static"], None)
    assert all(quotes.same(m.group(2), ponset("condensation_full", k)) for k in range(3))
    quotes(page, _p(rf"moves the static tip by {N} and {N} % and the onset by {N} and {N} % "
                    rf"\({N} and {N} m/s\), for the reasons"),
           pstatic("poisson_0_40"), pstatic("poisson_0_444"),
           _pct(ponset("poisson_0_40"), ponset("reference")),
           _pct(ponset("poisson_0_444"), ponset("reference")), ponset("poisson_0_40"),
           ponset("poisson_0_444"))
    m = quotes(page, _p(r"the mode-7 onsets near (\d+) m/s \(1 deg\) and (\d+) m/s \(2 deg\) are, "
                        rf"by speed, frequency and mode, the reference's own \({N} and {N} m/s\)"),
               None, None, *[[e["speed"] for e in B["reference"][k]["entries"]
                              if e["mode"] == 7 and e["kind"] == "on" and e["artifact"]][-1]
                             for k in (1, 2)])
    for k, g in ((1, 1), (2, 2)):
        found = [e["speed"] for v in ("poisson_0_40", "poisson_0_444")
                 for e in B[v][k]["entries"]
                 if e["mode"] == 7 and e["kind"] == "on" and not e["artifact"]]
        assert found and all(quotes.same(m.group(g), u) for u in found), (k, found)
    quotes(page, _p(rf"first physical onset at 0 deg is a high-mode branch at {N} m/s\."),
           ponset("load_point_centre"))
    moved = [ponset(v) for v in ("leading_edge_trimmed", "no_wall_image", "km_20")]
    quotes(page, _p(rf"\(static tip {N} %, {N} % and {N} %\) and the aerodynamic stiffness: the "
                    rf"modes 1-3 onset moves from {N} to (\d+)-(\d+) m/s"),
           pstatic("leading_edge_trimmed"), pstatic("no_wall_image"), pstatic("km_20"),
           ponset("reference"), min(moved), max(moved))
    below = B["km_10"][0]["below"]
    assert all(B["km_10"][k]["below"] == below for k in range(3))
    low = B["km_10"][0]["entries"][0]
    assert low["mode"] == 2 and low["artifact"]
    m = quotes(page, _p(rf"At `km` = 10 (\w+) branches are unstable already at 5 m/s at every "
                        rf"angle \(the most unstable at {N} Hz, mode (\d+)\) and the mode-2 onset "
                        rf"falls to {N} m/s, judged an artifact"),
               None, below[1], None, low["speed"])
    assert (m.group(1), int(m.group(3))) == (WORDS[below[0]], below[2])
    quotes(page, _p(rf"excluding the far-wake cluster puts the onset at {N} m/s \(the full order"),
           ponset("rom_excluding_wake_relaxation"))
    for v in ("rom_R_a_6", "rom_R_a_15"):  # "changes nothing" (the RMS column: round-off)
        assert {k: H[v][k] for k in ("static", "onset", "freq0", "sweep")} == \
            {k: pref[k] for k in ("static", "onset", "freq0", "sweep")}, v
        assert B[v] == B["reference"], v
    quotes(page, _p(rf"the wake length\) moves the onset by {N} and {N} % \({N} and {N} m/s from "
                    r"40 to 70 rows\)\."),
           _pct(ponset("kmm_40"), ponset("reference")),
           _pct(ponset("kmm_70"), ponset("reference")), ponset("kmm_40"), ponset("kmm_70"))
    m = quotes(page, _p(r"fails \(\"stopped at\"\), for (\d+) of the (\d+) variants at one angle "
                        r"or more"), None, len(H))
    if not fresh:  # the RMS column of the published configuration: round-off
        stopped = [v for v in H if any(c.startswith("stopped") for c in H[v]["rms"])]
        assert int(m.group(1)) == len(stopped), stopped
        m = quotes(page, _p(r"\(element-centre loads, the trimmed leading edge, the excluding "
                            r"rule, `km` = 20, no wall image: (\d+)-(\d+) Hz"), None, None)
        found = [_num(c) for v in ("load_point_centre", "leading_edge_trimmed",
                                   "rom_excluding_wake_relaxation", "km_20", "no_wall_image")
                 for c in H[v]["rms"]]
        assert [min(found), max(found)] == [float(g) for g in m.groups()], found
        quotes(page, _p(r"the (\d+) Hz of `n_inplane` = 5 at 1 deg and the (\d+) Hz of "
                        r"`n_inplane` = 40 at 0 deg"),
               _num(H["n_inplane_5"]["rms"][1]), _num(H["n_inplane_40"]["rms"][0]))
    quotes(page, _p(rf"\(the reference: {N} and {N} Hz against {N} and {N} Hz\)"),
           *[_num(c) for c in pref["sweep"]], *[_num(c) for c in ref["sweep"]])
    arts = [e["freq"] for k in range(3) for e in B["reference"][k]["entries"] if e["artifact"]]
    quotes(page, _p(r"the reference's artifact branches, at (\d+)-(\d+) Hz in the boundary "
                    r"table"), min(arts), max(arts))
    # the two configurations agree where they meet
    pairs = (("load_point_quarter_chord", "rom_excluding_wake_relaxation"),
             ("rom_published_rule", "load_point_centre"))
    for s, p in pairs:
        assert h[s] == H[p] and b[s] == B[p], (s, p)
    quotes(page, _p(rf"Their rows agree: {N} m/s at {N} Hz and {N} m/s at {N} Hz for the first "
                    rf"physical onset at 0 deg, the same static tips \({N} and {N} `h`\)"),
           *[_num(H[p][k][0] if k == "onset" else H[p][k]) for p in
             ("rom_excluding_wake_relaxation", "load_point_centre") for k in ("onset", "freq0")],
           H["rom_excluding_wake_relaxation"]["static"], H["load_point_centre"]["static"])


def _page_tables(name: str):
    g = _generated()
    text = (ROOT / "docs" / "model-choices.md").read_text()
    blocks = g.blocks(text)
    return _tables(blocks[f"model-choices-{name}-headline"],
                   blocks[f"model-choices-{name}-boundaries"])


def test_the_model_choice_prose_restates_its_tables(quotes):
    """model-choices.md's sentences on each variant against the page's own generated tables
    (which the slow tests/test_generated_pages.py checks against a run): a number the prose
    repeats cannot stay behind when the tables are written again.  Also the study's size from
    its specs: 162 points, nine per variant."""
    import tomllib
    _check_model_choices_prose(quotes, _page_tables("study"), _page_tables("published"),
                               fresh=False)
    sizes = []
    for spec in ("model_choices_study.toml", "model_choices.toml"):
        s = tomllib.loads((ROOT / "examples" / "sweeps" / spec).read_text())
        per = sum(math.prod(len(a) for a in st["axes"].values()) for st in
                  s["studies"].values())
        sizes.append((len(s["variants"]) * per, per))
    assert sizes[0] == sizes[1]
    m = quotes("model-choices.md", r"Each spec has (\d+) points", sizes[0][0])
    m = quotes("model-choices.md", r"a variant's (\w+) points", None)
    assert m.group(1) == {9: "nine"}.get(sizes[0][1]), sizes


@pytest.mark.slow
def test_the_model_choice_prose_against_a_fresh_sweep(default_model, quotes):
    """The same sentences against a fresh run of both specs (`aeroplate sweep
    examples/sweeps/model_choices_study.toml` and `model_choices.toml`, one worker, as
    docs/_hooks/generated.py runs them), without the entries round-off moves."""
    g = _generated()
    _check_model_choices_prose(quotes, _tables(*g._study()), _tables(*g._published()),
                               fresh=True)


@pytest.mark.slow
def test_the_model_choice_numbers_outside_the_tables(study_model, quotes):
    """model-choices.md's numbers that the tables do not hold, from the study configuration's
    variants built as the spec builds them: the linear static tips at 20 m/s, 1 deg (von
    Karman off) of Poisson's ratio 0.35, 0.40, 0.444, the full condensation's static tip at
    0.444 and against the linear one, the frequencies of modes 2-5 at 0.444; and the two peaks
    of the reference's tip-velocity spectrum in the 0-40 Hz sweep at 20 m/s, 0 deg (the F10
    rule, `velocity_spectrum_peak`)."""
    from aeroplate.analyses.response import velocity_spectrum_peak
    base = study_model.case

    def variant(poisson=None, condensation=None):
        case = base
        if poisson is not None:
            case = dataclasses.replace(case, material=dataclasses.replace(
                case.material, poisson_ratio=poisson))
        if condensation is not None:
            case = dataclasses.replace(case, modes=dataclasses.replace(
                case.modes, condensation=condensation))
        return aeroplate.build(case, warn=False)

    models = {nu: (study_model if nu == 0.35 else variant(nu)) for nu in (0.35, 0.40, 0.444)}
    lin = {nu: m.static(20.0, 1.0, nonlinear=False).tip_deflection_over_thickness
           for nu, m in models.items()}
    full = variant(condensation="full").static(20.0, 1.0).tip_deflection_over_thickness
    full444 = variant(0.444, "full").static(20.0, 1.0).tip_deflection_over_thickness
    page = "model-choices.md"
    quotes(page, _p(rf"Its static tip is within {N} % of the linear one \({N} `h`\)"),
           abs(_pct(full, lin[0.35])), lin[0.35])
    quotes(page, _p(rf"the linear static tip even rises \({N} to {N} and {N} `h`, as it does with "
                    rf"the full condensation: {N} `h` at 0\.444\)"),
           lin[0.35], lin[0.40], lin[0.444], full444)
    f0 = models[0.35].structure.frequencies_hz
    f4 = models[0.444].structure.frequencies_hz
    drop = [-_pct(f4[k], f0[k]) for k in range(1, 5)]
    assert f4[0] == pytest.approx(7.47, abs=1e-9)  # "leaves mode 1 at 7.47 Hz"
    quotes(page, _p(rf"and lowers modes 2-5 by {N}-{N} % \({N} to {N} Hz, {N} to {N} Hz at "
                    r"0\.444\)"), min(drop), max(drop), f0[1], f4[1], f0[2], f4[2])
    gust = aeroplate.gusts.Sweep(amplitude_deg=0.75, f_start=0.0, f_end=40.0, duration=2.8)
    r = study_model.simulate(20.0, 0.0, gust=gust, duration=2.8, transient_s=0.0)
    f, A, dominant = velocity_spectrum_peak(r.sensors["tip"][1][r.steady_from:], r.dt)
    low, high = (f >= 8) & (f <= 16), (f >= 30) & (f <= 40)
    peaks = [float(A[low].max()), float(A[high].max())]
    assert dominant in (f[low][np.argmax(A[low])], f[high][np.argmax(A[high])])
    quotes(page, _p(rf"\(for the reference {N} and {N} m/s\)"), *peaks)
