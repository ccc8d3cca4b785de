"""Imported modes: the CSV table, the surface spline, the case section, the linear-only rule.

References (none produced by the package's own import):
- the thin-plate spline reproduces affine fields exactly (its polynomial part), values and
  slopes, whatever the points (Duchon 1977; Harder and Desmarais 1972);
- the package's own plate modes, written to a table with numpy (not the package's
  writers) and imported again, must give the plate model's linear flutter onset: an
  independent path (spline through sampled points) to the same physics.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import aeroplate
from aeroplate.case import Case, Modes
from aeroplate.errors import CaseError
from aeroplate.structure.imported import (MASS_UNITS, SurfaceSpline, held_back_error,
                                          read_mode_table)


def _grid(pf, n_chord=11, n_span=11):
    """Points from the local leading to the trailing edge at each span station (m)."""
    pts = []
    for y in np.linspace(0.0, pf.semi_span, n_span):
        le, te = float(pf.leading_edge_x(y)), float(pf.trailing_edge_x(y))
        if te - le < 1e-9:
            pts.append((le, y))
            continue
        pts += [(x, y) for x in np.linspace(le, te, n_chord)]
    return np.array(pts).T


def test_spline_reproduces_an_affine_field_and_its_slopes_exactly():
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 1.0, (2, 40))
    w = 0.3 + 2.0 * p[0] - 1.5 * p[1]
    spline = SurfaceSpline.fit(p, w[:, None])
    q = rng.uniform(-0.2, 1.2, (2, 25))  # inside and outside the points
    sh = spline.evaluate(q)
    assert np.allclose(sh.value[:, 0], 0.3 + 2.0 * q[0] - 1.5 * q[1], atol=1e-10)
    assert np.allclose(sh.dx[:, 0], 2.0, atol=1e-9) and np.allclose(sh.dy[:, 0], -1.5,
                                                                   atol=1e-9)


def test_spline_slope_matches_a_finite_difference_of_itself():
    # The analytic slope d(r^2 ln r)/dx = (x - x_i)(2 ln r + 1) against a central
    # difference of the spline (step 1e-6 of the span: truncation ~1e-10).
    rng = np.random.default_rng(4)
    p = rng.uniform(0.0, 1.0, (2, 30))
    spline = SurfaceSpline.fit(p, np.sin(3 * p[0])[:, None] * p[1][:, None] ** 2)
    q = rng.uniform(0.1, 0.9, (2, 10))
    h = 1e-6
    fd = (spline.evaluate(q + [[h], [0]]).value - spline.evaluate(q - [[h], [0]]).value) / (2 * h)
    assert np.allclose(spline.evaluate(q).dx, fd, atol=1e-6)


def test_held_back_error_measures_a_smooth_field_and_catches_a_rough_one():
    # A smooth mode-like field on an 11 x 11 grid is interpolated to about a per cent
    # between the points (the spline's error is O(h^2), h = 0.1; measured 1.06 %); white
    # noise is not (the error is of its own size).
    x, y = np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 11))
    p = np.vstack([x.ravel(), y.ravel()])
    smooth = (p[1] ** 2 * np.cos(1.5 * p[0]))[:, None]
    noise = np.random.default_rng(5).normal(size=(p.shape[1], 1))
    assert held_back_error(p, smooth)[0] < 0.02
    assert held_back_error(p, noise)[0] > 0.3


def test_mode_table_units_from_the_header(tmp_path):
    f = tmp_path / "modes.csv"
    f.write_text("# a comment line\npoint,x_in,y_in,m1_in\n1,0,0,0\n2,1,0,1\n3,0,1,2\n4,1,1,3\n")
    t = read_mode_table(f)
    assert t.length_unit == "in" and t.names == ("m1",)
    assert np.allclose(t.points[:, 1], [0.0254, 0.0])
    g = tmp_path / "brackets.csv"
    g.write_text("x [mm],y [mm],a [mm],b [mm]\n0,0,0,1\n10,0,1,1\n0,10,2,1\n")
    assert read_mode_table(g).length_unit == "mm"
    with pytest.raises(CaseError, match="share one unit"):
        read_mode_table(f, length_unit="m")


@pytest.mark.parametrize("text, match", [
    ("x,y,m1\n0,0,0\n1,0,1\n0,1,2\n", "states no length unit"),
    ("x_m,y_m,m1 [furlong]\n0,0,0\n1,0,1\n0,1,2\n", "expected a length unit"),
    ("x_m,y_m\n0,0\n1,0\n0,1\n", "no mode columns"),
    ("y_m,x_m,m1_m\n0,0,0\n1,0,1\n0,1,2\n", r"must be \[point,\] x, y"),
    ("x_m,y_m,m1_m\n0,0,0\n0,0,1\n0,1,2\n", "lists a point twice"),
    ("x_m,y_m,m1_m\n0,0,0\n1,0,nan\n0,1,2\n", "not a finite number"),
    ("x_m,y_m,m1_m\n0,0,0\n1,0,one\n0,1,2\n", "could not convert"),
])
def test_bad_mode_tables_are_refused_naming_the_problem(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(CaseError, match=match):
        read_mode_table(f)


def test_modes_section_checks():
    with pytest.raises(CaseError, match="modes.file must name"):
        Modes(source="file", frequencies_hz=[1.0])
    with pytest.raises(CaseError, match="modes.frequencies_hz must be a list"):
        Modes(source="file", file="m.csv")
    with pytest.raises(CaseError, match="applies to modes.source = 'file'"):
        Modes(frequencies_hz=[1.0])
    with pytest.raises(CaseError, match="modes.mass_unit must be one of"):
        Modes(source="file", file="m.csv", frequencies_hz=[1.0], mass_unit="stone")


def test_inch_pound_mass_unit():
    # 1 lbf s^2/in = 4.4482216152605 N / (0.0254 m/s^2) = 175.127 kg (the figure the
    # AGARD 445.6 sources use to convert their unit generalized mass)
    assert MASS_UNITS["lbf s^2/in"] == pytest.approx(175.127, rel=1e-5)


@pytest.fixture(scope="module")
def plate_and_imported(tmp_path_factory, default_model):
    """The default case, and the same case with its own modes written by numpy and read
    back through the imported-mode path (frequencies and unit generalized mass in kg)."""
    model = default_model
    pf = model.case.geometry.planform_shape()
    pts = _grid(pf, 21, 21)
    W = model.structure.shapes(pts).value
    folder = tmp_path_factory.mktemp("modes")
    table = folder / "plate-modes.csv"
    header = "point,x_m,y_m," + ",".join(f"mode{k + 1}_m" for k in range(W.shape[1]))
    np.savetxt(table, np.column_stack([np.arange(1, pts.shape[1] + 1), pts.T, W]),
               delimiter=",", header=header, comments="")
    case = dataclasses.replace(model.case, modes=Modes(
        n_bending=model.structure.n_modes, source="file", file=str(table),
        frequencies_hz=list(model.structure.frequencies_hz)))
    return model, aeroplate.build(case, warn=False)


def test_imported_own_modes_give_the_plate_models_flutter_onset(plate_and_imported):
    # Linear flutter at alpha0 = 0 (the equilibrium is flat, so the von Karman terms do not
    # enter).  The spline through 21 x 21 sampled points carries the ten mode shapes to the
    # lattice to 0.06-2.4 % (held-back error, measured), the flutter modes 1-2 to 0.2 %, so
    # the onset moves by less than 2 %.
    plate, imported = plate_and_imported
    assert imported.structure.interpolation_error.max() < 0.03
    a = plate.flutter(0.0, speeds="20:45:0.5").to_dict()["points"][0]["boundaries"]
    b = imported.flutter(0.0, speeds="20:45:0.5").to_dict()["points"][0]["boundaries"]
    onset = lambda bs: next(x for x in bs if x["kind"] == "onset")  # noqa: E731
    assert onset(b)["speed_m_s"] == pytest.approx(onset(a)["speed_m_s"], rel=0.02)
    assert onset(b)["frequency_hz"] == pytest.approx(onset(a)["frequency_hz"], rel=0.02)


def test_nonlinear_analyses_are_refused_on_imported_modes(plate_and_imported):
    _, imported = plate_and_imported
    for call in (lambda m: m.simulate(20.0, 1.0, duration=0.1),
                 lambda m: m.lco(20.0, 0.0, duration=0.1),
                 lambda m: m.static(20.0, 1.0, nonlinear=True)):
        with pytest.raises(CaseError, match="no von Karman coefficients"):
            call(imported)
    eq = imported.static(20.0, 1.0)  # linear: allowed
    assert eq.nonlinear is False and math.isfinite(float(eq.q[0]))


def test_case_file_with_a_relative_table_and_its_cache_key(tmp_path):
    table = tmp_path / "m.csv"
    table.write_text("x_m,y_m,m1_m\n0,0,0\n0.3,0,0.1\n0.3,0.3,1\n0.2,0.1,0.2\n")
    text = Case.default().to_toml().replace("[modes]\n", '[modes]\nsource = "file"\n'
                                            'file = "m.csv"\nfrequencies_hz = [5.0]\n', 1)
    (tmp_path / "case.toml").write_text(text)
    case = Case.from_toml(tmp_path / "case.toml")
    assert case.modes.file == str(table.resolve())
    key = case.key("modes")
    table.write_text("x_m,y_m,m1_m\n0,0,0\n0.3,0,0.1\n0.3,0.3,2\n0.2,0.1,0.2\n")
    assert case.key("modes") != key  # the table's content is in the key


def _write_uff(path, points_m, modes, freqs, masses, units_164=True, analysis_type=2,
               mode_numbers=None, nodes_dataset=True):
    """A universal file written with pyuff directly (15 nodes, 164 units, 55 modes)."""
    pyuff = pytest.importorskip("pyuff")
    from pyuff.datasets import dataset_55
    n = points_m.shape[1]
    ids = np.arange(1, n + 1)
    sets = []
    if units_164:
        sets.append({"type": 164, "units_code": 1, "units_description": "SI", "temp_mode": 1,
                     "length": 1.0, "force": 1.0, "temp": 1.0, "temp_offset": 273.15})
    if nodes_dataset:
        sets.append({"type": 15, "node_nums": ids, "def_cs": np.zeros(n, dtype=int),
                     "disp_cs": np.zeros(n, dtype=int), "color": np.zeros(n, dtype=int),
                     "x": points_m[0], "y": points_m[1], "z": np.zeros(n)})
    for k in range(modes.shape[1]):
        number = (mode_numbers or list(range(1, modes.shape[1] + 1)))[k]
        if analysis_type == 3:
            kind = dict(eig=-1.0 + 2j * np.pi * freqs[k], modal_a=1.0 + 0j, modal_b=1.0 + 0j,
                        data_type=5, r1=np.zeros(n) + 0j, r2=np.zeros(n) + 0j)
        else:
            kind = dict(freq=float(freqs[k]), modal_m=float(masses[k]), modal_damp_vis=0.0,
                        modal_damp_his=0.0, data_type=2, r1=np.zeros(n), r2=np.zeros(n))
        sets.append(dataset_55.prepare_55(
            model_type=1, analysis_type=analysis_type, data_ch=2, spec_data_type=8,
            n_data_per_node=3, r3=modes[:, k], load_case=1, mode_n=number, node_nums=ids,
            id1=f"mode {k + 1}", **kind))
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")


def test_modes_from_a_universal_file_equal_those_from_a_table(plate_and_imported, tmp_path):
    # The same sampled plate modes written as UFF (datasets 164, 15, 55 by pyuff) and read
    # back: the frequencies and masses come from the file, and the flutter onset equals the
    # CSV path's to the file's 5-digit print precision.
    plate, from_csv = plate_and_imported
    pts = from_csv.structure.table.points
    W = from_csv.structure.table.deflections
    f = plate.structure.frequencies_hz
    uff = tmp_path / "plate-modes.uff"
    _write_uff(uff, pts, W, f, np.ones(f.size))
    case = dataclasses.replace(plate.case, modes=Modes(
        n_bending=plate.structure.n_modes, source="file", file=str(uff)))
    imported = aeroplate.build(case, warn=False)
    assert imported.structure.frequencies_hz == pytest.approx(f, rel=1e-5)
    a = from_csv.flutter(0.0, speeds="20:45:0.5").to_dict()["points"][0]["boundaries"]
    b = imported.flutter(0.0, speeds="20:45:0.5").to_dict()["points"][0]["boundaries"]
    assert b[0]["speed_m_s"] == pytest.approx(a[0]["speed_m_s"], rel=1e-4)


@pytest.mark.parametrize("kw, match", [
    ({"analysis_type": 3}, "analysis type 3; only normal modes"),
    ({"nodes_dataset": False}, "no node coordinates"),
    ({"mode_numbers": [1, 1]}, "lists a mode number twice"),
    ({"units_164": False}, "states no units"),
])
def test_bad_universal_files_are_refused_naming_the_problem(tmp_path, kw, match):
    from aeroplate.structure.imported import read_uff_modes
    pts = np.array([[0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    modes = np.array([[0.0, 0.1], [0.1, 0.2], [0.2, 0.3], [0.4, 0.5]])
    path = tmp_path / "bad.unv"
    if kw.get("analysis_type") == 3:  # complex modes: complex shapes and eigenvalues
        modes = modes + 0.1j
    _write_uff(path, pts, modes, [1.0, 2.0], [1.0, 1.0], **kw)
    with pytest.raises(CaseError, match=match):
        read_uff_modes(path)
