"""The case description: defaults, TOML round trip, plausible ranges, relative clamp and
sensors, and errors that name field, value and range."""

from __future__ import annotations

import dataclasses
import doctest
import math
import tomllib
from pathlib import Path

import pytest

from aeroplate import Case, CaseError
from aeroplate.case import (AERO_MODE_SELECTIONS, CONDENSATIONS, ELEMENTS, FIELD_CHOICES,
                            FIELD_RANGES, Geometry, Lattice, Material, Modes)


def test_docstring_examples():
    import aeroplate.case
    import aeroplate.geometry
    for module in (aeroplate.case, aeroplate.geometry):
        res = doctest.testmod(module)
        assert res.failed == 0 and res.attempted > 0, module.__name__


def test_default_case_is_the_reference_model():
    # docs/reference-case.md (published): c = 15 in, h = 3/32 in, clamp 0.2c..0.8c,
    # 45 deg sweep so b = c; the reference work's km = kn = 15, kmm = 50, R_a = 9.
    c = Case.default()
    g = c.geometry
    assert g.root_chord == 15 * 0.0254
    assert g.thickness == pytest.approx(3 / 32 * 0.0254, rel=1e-15)
    assert g.semi_span == g.root_chord  # tan 45 deg is exactly 1
    assert (g.clamp_start, g.clamp_end) == pytest.approx((0.2 * 0.381, 0.8 * 0.381))
    assert g.sensors["tip"] == (0.381, 0.381)
    assert c.material.calibrate and c.material.calibration_frequency_hz == 7.47
    assert (c.modes.n_bending, c.modes.n_inplane) == (10, 10)
    assert c.damping.zeta_1 == 0.023
    assert (c.lattice.chordwise_elements, c.lattice.spanwise_elements,
            c.lattice.total_rows) == (15, 15, 50)
    assert c.rom.n_aero_modes == 9
    # the reference work's lattice: 120 wing + 525 wake elements
    assert c.lattice.n_unknowns(g.planform_shape()) == 120 + 525


def test_toml_round_trip_is_exact():
    c = Case.default()
    assert Case.from_toml_string(c.to_toml()) == c
    other = dataclasses.replace(
        c, modes=Modes(n_bending=6, n_inplane=20, condensation="full"),
        geometry=Geometry(root_chord=0.3, thickness=0.001, clamp_start=0.05, clamp_end=0.2,
                          sensors={"mid": (0.2, 0.1), "odd name.x": (0.29, 0.01)}),
        material=Material(youngs_modulus=3.3e9))
    assert Case.from_toml_string(other.to_toml()) == other
    rect = dataclasses.replace(c, geometry=Geometry(
        planform="trapezoid", leading_edge_sweep_deg=0.0, semi_span=0.5, clamp_start_c=0.0,
        clamp_end_c=1.0))
    assert Case.from_toml_string(rect.to_toml()) == rect


def test_toml_has_no_float_noise_and_honest_comments():
    text = Case.default().to_toml()
    assert "thickness = 0.00238125  # m (3/32 in, published)" in text
    assert "root_chord = 0.381  # m (15 in, published)" in text
    assert "00000000" not in text and "99999999" not in text
    assert "REFERENCE.md" not in text and "docs/reference-case.md" in text
    edited = dataclasses.replace(Case.default(), geometry=Geometry(root_chord=0.5))
    text = edited.to_toml()
    # another wing: its file claims nothing of the reference case's values
    assert "root_chord = 0.5  # m\n" in text and "published" not in text
    assert "assumed (typical PMMA)" not in text
    air = tomllib.loads(Case.default().to_toml())
    assert "semi_span" not in air["geometry"]  # derived for a delta
    # the model choices of the study configuration are marked as changed, too
    study = Case.from_toml(Path(__file__).resolve().parent.parent / "examples" / "cases" /
                           "study-configuration.toml").to_toml()
    assert 'load_point = "centre"  # changed from the default "quarter-chord"' in study
    assert 'selection = "slowest-excluding-wake-relaxation"  # changed from the default' in study
    # the default case names its model choices once; what they give is not written, so
    # that a file switched to choices = "recommended" gets every recommended value
    default = Case.default().to_toml()
    assert '[model]\nchoices = "reference-work"' in default and "load_point" not in default
    assert Case.from_toml_string(default).lattice.load_point == "quarter-chord"
    switched = Case.from_toml_string(default.replace('choices = "reference-work"',
                                                     'choices = "recommended"'))
    assert (switched.modes.condensation, switched.lattice.load_point, switched.rom.selection) \
        == ("full", "centre", "slowest-excluding-wake-relaxation")


def test_editing_root_chord_moves_clamp_and_sensors():
    c = dataclasses.replace(Case.default(), geometry=Geometry(sensors={"mid": (0.3, 0.1)}))
    text = c.to_toml().replace("root_chord = 0.381", "root_chord = 0.762")
    g = Case.from_toml_string(text).geometry
    # everything scales with c (b = c for the 45-degree delta)
    assert (g.clamp_start, g.clamp_end) == pytest.approx((0.1524, 0.6096), rel=1e-12)
    assert g.sensors["mid"] == pytest.approx((0.6, 0.2), rel=1e-12)
    assert g.sensors["tip"] == (0.762, 0.762)


def test_old_case_files_with_absolute_clamp_and_sensors_still_load(tmp_path):
    path = tmp_path / "wing.toml"
    path.write_text("[modes]\nn_bending = 8\n[geometry]\nclamp_start = 0.0762\nclamp_end = 0.3048\n"
                    "[geometry.sensors]\nmid = [0.3, 0.1]\ntip = [0.381, 0.381]\n")
    c = Case.from_toml(path)
    assert c.modes.n_bending == 8
    assert (c.geometry.clamp_start_c, c.geometry.clamp_end_c) == pytest.approx((0.2, 0.8))
    assert c.geometry.sensors["mid"] == pytest.approx((0.3, 0.1), rel=1e-15)
    assert c.material == Case.default().material
    # relative and absolute clamp ends in one file: refused rather than guessed
    path.write_text("[geometry]\nclamp_start = 0.0762\nclamp_start_c = 0.2\n")
    with pytest.raises(CaseError, match="not both"):
        Case.from_toml(path)


def test_a_file_written_by_the_previous_version_loads(tmp_path):
    # verbatim from the previous to_toml() (absolute clamp, float noise, tip in the file)
    path = tmp_path / "old.toml"
    path.write_text(
        "[geometry]\nplanform = \"delta\"\nroot_chord = 0.381\nleading_edge_sweep_deg = 45.0\n"
        "thickness = 0.0023812499999999997\nclamp_start = 0.07619999999999999\n"
        "clamp_end = 0.30479999999999996\n\n[geometry.sensors]\nmid = [0.3, 0.1]\n"
        "tip = [0.381, 0.38100000000000006]\n")
    c = Case.from_toml(path)
    assert (c.geometry.clamp_start, c.geometry.clamp_end) == pytest.approx((0.0762, 0.3048))
    assert list(c.geometry.sensors) == ["mid", "tip"]
    assert c.geometry.sensors["mid"] == pytest.approx((0.3, 0.1), rel=1e-15)
    assert c.geometry.sensors["tip"] == (0.381, 0.381)
    assert "3/32 in, published" in c.to_toml()  # 1 ulp from 3/32 in is still the published value
    assert Case.from_toml_string(c.to_toml()) == c


def test_python_api_in_metres():
    g = Geometry(clamp_start=0.0, clamp_end=0.381, sensors={"mid": (0.3, 0.1)})
    assert (g.clamp_start_c, g.clamp_end_c) == (0.0, 1.0)
    # metres win over the carried fractions, so replace() takes either
    h = dataclasses.replace(g, clamp_end=0.3048)
    assert h.clamp_end == pytest.approx(0.3048, rel=1e-15) and h.clamp_start == 0.0
    assert dataclasses.replace(g, clamp_end_c=0.5).clamp_end == pytest.approx(0.1905)
    assert dataclasses.replace(g, root_chord=0.762).sensors["mid"] == pytest.approx((0.6, 0.2))


def test_sensors_are_immutable_and_the_case_hashable():
    g = Geometry(sensors={"mid": (0.3, 0.1)})
    with pytest.raises(TypeError):
        g.sensors["mid"] = (0.0, 0.0)  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.sensors = {}  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        Case.default().modes = Modes()  # type: ignore[misc]
    a = Case.default()
    b = Case.from_toml_string(a.to_toml())
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert Geometry(sensors={"a": (0.3, 0.1), "b": (0.2, 0.0)}) == \
        Geometry(sensors={"b": (0.2, 0.0), "a": (0.3, 0.1)})


@pytest.mark.parametrize("text, words", [
    ("[geometry]\nthicknes = 0.002\n", ["geometry.thicknes", "did you mean 'thickness'"]),
    ("[modes]\nn_bendng = 3\n", ["modes.n_bendng", "'n_bending'"]),
    ("[materials]\ndensity = 1.0\n", ["[materials]", "'material'"]),
    ("[geometry.sensors]\nm = {x_c = 0.5, yb = 0.1}\n", ["geometry.sensors.m.yb", "'y_b'"]),
])
def test_unknown_keys_name_the_nearest_valid_one(text, words):
    with pytest.raises(CaseError) as err:
        Case.from_toml_string(text)
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize("text, words", [
    # the examples of the issue "Every command answers fast and fails cleanly"
    ("[geometry]\nroot_chord = 1e300\n", ["geometry.root_chord", "1e+300", "[0.001, 100] m"]),
    ("[geometry]\nthickness = 1e-300\n", ["geometry.thickness", "1e-300", "[1e-05, 0.0381] m"]),
    ("[material]\nyoungs_modulus = 1\n", ["material.youngs_modulus", "got 1.0", "[1e+06, 1e+12]"]),
    ("[material]\nyoungs_modulus = 1e300\n", ["material.youngs_modulus", "1e+300", "Pa"]),
    ("[fe]\nmesh_level = 6\n", ["fe.mesh_level", "got 6", "[0, 5]"]),
    ("[lattice]\ntotal_rows = 100000\n", ["lattice.total_rows", "100000", "6000"]),
    # others
    ("[geometry]\nthickness = -0.001\n", ["geometry.thickness", "-0.001", "[1e-05,"]),
    ("[geometry]\nclamp_end = 0.5\n", ["geometry.clamp_end", "0.5", "0.381"]),
    ("[geometry]\nclamp_start = -0.1\n", ["geometry.clamp_start", "-0.1"]),
    ("[geometry]\nclamp_end_c = 1.5\n", ["geometry.clamp_end_c", "1.5", "1]"]),
    ("[geometry]\nclamp_start_c = 0.9\n", ["geometry.clamp_end_c", "(0.9, 1]", "0.8"]),
    ("[geometry]\nclamp_start_c = 0.05\n[fe]\nmesh_level = 0\n",
     ["geometry.clamp_start_c", "0.05", "one root element", "fe.mesh_level"]),
    ("[modes]\nn_bending = 0\n", ["modes.n_bending", "got 0", "[1,"]),
    ("[modes]\nn_bending = 1" + "0" * 100 + "\n", ["modes.n_bending", "333 bits", "[1, 60]"]),
    ("[damping]\ndensity = 1.0\n", ["damping.density", "belongs in [material] or [air]"]),
    ("root_chord = 0.5\n", ["root_chord", "outside any section", "[geometry]"]),
    ("[geometry]\nroot_chord = " + "9" * 400 + "\n", ["geometry.root_chord", "finite", "bits"]),
    ("[geometry]\nleading_edge_sweep_deg = 85.0\n", ["leading_edge_sweep_deg", "85", "80"]),
    ("[geometry]\nleading_edge_sweep_deg = 0.0\n", ["leading_edge_sweep_deg", "[2.862,", "20 c"]),
    ("[modes]\nn_bending = 2.5\n", ["modes.n_bending", "integer", "2.5"]),
    ("[material]\ndensity = \"heavy\"\n", ["material.density", "number", "heavy"]),
    ("[material]\ndensity = inf\n", ["material.density", "finite", "inf"]),
    ("[material]\nyoungs_modulus = \"soft\"\n", ["material.youngs_modulus", "calibrate"]),
    ("[air]\ndensity = 1000.0\n", ["air.density", "1000.0", "10] kg/m^3"]),
    ("[fe]\nelement = \"quad\"\n", ["fe.element", "'morley'", "'quad'"]),
    ("[fe]\nbase_divisions = 80\n", ["fe.base_divisions", "80", "[2, 40]", "mesh_level = 3"]),
    ("[fe]\ngrading = 8\n", ["fe.grading", "8", "[0, 7]"]),
    ("[lattice]\nwall_image = 1\n", ["lattice.wall_image", "true or false"]),
    ("[lattice]\nwake_relaxation = 1.0\n", ["lattice.wake_relaxation", "1"]),
    ("[lattice]\nchordwise_elements = 100\nspanwise_elements = 100\ntotal_rows = 150\n",
     ["lattice", "N = 5050 wing + 5000 wake = 10050 unknowns", "6000"]),
    ("[rom]\nn_aero_modes = 1000\n", ["rom.n_aero_modes", "[1, 645]", "1000"]),
    ("[geometry.sensors]\nfar = [1.0, 1.0]\n", ["geometry.sensors.far", "planform"]),
    ("[geometry.sensors]\nfar = {x_c = 0.2, y_b = 0.5}\n",
     ["geometry.sensors.far", "planform", "x_c = 0.5", "0.2"]),
    ("[geometry.sensors]\ntip = {x_c = 0.5, y_b = 0.5}\n",
     ["geometry.sensors.tip", "another name"]),
    ("[geometry.sensors]\nfar = 3\n", ["geometry.sensors.far", "x_c", "got 3"]),
    ("[geometry]\nsensors = 3\n", ["geometry.sensors", "table"]),
    ("[geometry]\nplanform = \"trapezoid\"\n", ["geometry.semi_span", "required"]),
    ("[geometry]\nplanform = \"trapezoid\"\nleading_edge_sweep_deg = 0.0\nsemi_span = 100.0\n",
     ["geometry.semi_span", "100.0", "root chords"]),
])
def test_bad_values_name_field_value_and_range(text, words):
    with pytest.raises(CaseError) as err:
        Case.from_toml_string(text)
    message = str(err.value)
    assert "\n" not in message
    for w in words:
        assert w in message, message


def test_every_field_has_a_range_or_choices():
    for section in dataclasses.fields(Case):
        for f in dataclasses.fields(section.type if isinstance(section.type, type)
                                    else getattr(Case.default(), section.name)):
            key = f"{section.name}.{f.name}"
            if key == "geometry.sensor_points":
                key = "geometry.sensors.x_c"
            if key == "modes.file":
                continue  # a path: checked when the table is read
            assert key in FIELD_RANGES or key in FIELD_CHOICES, key
    for key, r in FIELD_RANGES.items():
        assert r.low < r.high and r.reason, key


def test_reference_case_lies_inside_every_range():
    d = Case.default().to_dict()
    for key, r in FIELD_RANGES.items():
        section, name = key.split(".")[:2]
        value = d[section].get(name)
        if isinstance(value, (int, float)) and key != "geometry.semi_span":
            assert r.low <= value <= r.high, key


def test_option_tuples_have_one_source():
    from aeroplate.aero.rom import SELECTION_RULES
    from aeroplate.structure.fe import BENDING_ELEMENTS
    from aeroplate.structure.vonkarman import CONDENSATIONS as VK_CONDENSATIONS
    assert BENDING_ELEMENTS is ELEMENTS
    assert VK_CONDENSATIONS is CONDENSATIONS
    assert SELECTION_RULES is AERO_MODE_SELECTIONS


@pytest.mark.parametrize("geometry, km, kn", [
    (Geometry(), 15, 15), (Geometry(), 7, 12), (Geometry(leading_edge_sweep_deg=60.0), 20, 9),
    (Geometry(planform="trapezoid", leading_edge_sweep_deg=30.0, semi_span=0.4,
              clamp_start_c=0.0, clamp_end_c=0.5), 11, 13),
    (Geometry(planform="trapezoid", leading_edge_sweep_deg=0.0, semi_span=0.4,
              clamp_start_c=0.0, clamp_end_c=1.0), 5, 3),
])
def test_wing_element_count_matches_the_lattice_layout(geometry, km, kn):
    # The case bounds N before any lattice exists; its count must be the layout's.
    from aeroplate.aero.lattice import layout
    from aeroplate.geometry import lattice_wing_elements
    pf = geometry.planform_shape()
    settings = Lattice(chordwise_elements=km, spanwise_elements=kn, total_rows=km + 10)
    lay = layout(pf, settings)
    assert lattice_wing_elements(pf, km, kn) == lay.n_wing
    assert settings.n_unknowns(pf) == lay.n_unknowns


def test_lattice_size_limit_uses_the_planform():
    # 60 x 60 on the delta: 60 * 61 / 2 = 1830 wing + 60 * 60 wake elements, within the limit,
    # although kn * kmm = 7200 would exceed it on a rectangle.
    lat = Lattice(chordwise_elements=60, spanwise_elements=60, total_rows=120)
    c = dataclasses.replace(Case.default(), lattice=lat)
    assert lat.n_unknowns(c.geometry.planform_shape()) == 1830 + 3600
    rect = Geometry(planform="trapezoid", leading_edge_sweep_deg=0.0, semi_span=0.381,
                    clamp_start_c=0.0, clamp_end_c=1.0)
    with pytest.raises(CaseError, match="3600 wing"):
        Case(geometry=rect, lattice=lat)


@pytest.mark.parametrize("make, words", [
    (lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00"), ["not UTF-8", "0x89", "offset 0"]),
    (lambda p: p.write_bytes("[modes]\nn_bending = 8\n".encode("utf-16")), ["not UTF-8"]),
    (lambda p: p.write_text("[modes\n"), ["not valid TOML"]),
    (lambda p: p.write_text("\x00\x01binary"), ["not valid TOML"]),
    (lambda p: p.write_text("[fe]\nmesh_level = 6\n"), ["fe.mesh_level"]),
    (lambda p: p.mkdir(), ["cannot read case file"]),
    (lambda p: p.write_bytes(b"#" * 1_000_001), ["larger than 1000000 bytes"]),
    (lambda p: None, ["cannot read case file", "No such file"]),
])
def test_bad_case_files_are_case_errors_naming_the_file(tmp_path, make, words):
    path = tmp_path / "wing.toml"
    make(path)
    with pytest.raises(CaseError) as err:
        Case.validate_file(path)
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    for w in words:
        assert w in message, message


def test_a_case_file_with_a_byte_order_mark_reads_as_without(tmp_path):
    # Some Windows editors save UTF-8 with a byte-order mark; tomllib refuses it.
    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    text = "[modes]\nn_bending = 8\n"
    plain.write_text(text, encoding="utf-8")
    marked.write_text(text, encoding="utf-8-sig")
    assert marked.read_bytes()[:3] == b"\xef\xbb\xbf"
    assert Case.from_toml(marked) == Case.from_toml(plain)
    assert Case.from_toml(marked).modes.n_bending == 8


def test_validate_file_returns_the_case(tmp_path):
    path = tmp_path / "wing.toml"
    path.write_text(Case.default().to_toml())
    assert Case.validate_file(path) == Case.default()


def test_case_errors_are_value_errors():
    with pytest.raises(ValueError):
        Geometry(thickness=0.0)


def test_other_planforms():
    rect = Geometry(planform="trapezoid", leading_edge_sweep_deg=0.0, semi_span=0.5,
                    clamp_start=0.0, clamp_end=0.381)
    assert rect.planform_shape().tip_chord == pytest.approx(0.381)
    assert rect.sensors["tip"] == (0.381, 0.5)
    delta60 = Geometry(leading_edge_sweep_deg=60.0)
    # Sweep from the spanwise axis: b = c / tan(sweep).
    assert delta60.semi_span == pytest.approx(0.381 / math.tan(math.radians(60)))
    with pytest.raises(CaseError, match="semi_span"):
        Geometry(planform="trapezoid", leading_edge_sweep_deg=45.0, semi_span=0.5)


def test_key_changes_with_the_case():
    a = Case.default()
    b = dataclasses.replace(a, modes=Modes(n_bending=9))
    assert a.key() != b.key()
    assert a.key("geometry") == b.key("geometry")
