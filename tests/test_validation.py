"""The AGARD 445.6 validation case and ``aeroplate validation``.

References (none produced by the package):
- Yates, NASA TM-100492 (1987) / AGARD-R-765 (1988): the flutter tests in air at Mach
  0.499 and 0.678 (flutter speed index 0.4459 and 0.4174);
- the established codes at the same points (doublet lattice with p-k, FLAAP; source-doublet
  panel method, SDPMflut): indices 0.4512-0.4750 at Mach 0.499, +1.2 to +6.5 % on the test.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import aeroplate
from aeroplate.case import Case
from aeroplate.validation import agard445

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def agard_model(_isolated_cache):
    return aeroplate.build(agard445.measured_modes_case(0.499), warn=False)


@pytest.mark.parametrize("name, make", [("agard445-measured-modes.toml",
                                          agard445.measured_modes_case),
                                         ("agard445.toml", agard445.plate_case)])
def test_example_case_file_is_the_validation_case(name, make):
    # examples/cases/agard445*.toml and the cases the validation builds are one case each
    # (a relative table path resolves to the packaged table).
    from_file = Case.from_toml(ROOT / "examples/cases" / name)
    built = make(0.499)
    a, b = from_file.to_dict(), built.to_dict()
    if "file" in b["modes"]:
        assert Path(a["modes"]["file"]).resolve() == Path(b["modes"]["file"]).resolve()
        a["modes"]["file"] = b["modes"]["file"]
    assert a.keys() == b.keys()
    for section in a:  # the file's decimals of the inch figures: equal to 1e-12
        assert a[section].keys() == b[section].keys(), section
        for key, value in a[section].items():
            if isinstance(value, (list, tuple)):
                assert list(value) == pytest.approx(list(b[section][key]), rel=1e-12), key
            else:
                assert value == pytest.approx(b[section][key], rel=1e-12) if isinstance(
                    value, float) else value == b[section][key], (section, key)


def test_agard_geometry_against_the_published_numbers():
    pf = agard445.measured_modes_case().geometry.planform_shape()
    assert pf.tip_chord == pytest.approx(14.496 * 0.0254, rel=1e-9)
    assert pf.area * 2 == pytest.approx(0.7064, rel=1e-3)  # both halves, m^2
    # quarter-chord sweep 45 deg (published)
    tan_quarter = (0.75 * pf.tan_sweep + 0.25 * pf.tan_trailing_sweep)
    assert math.degrees(math.atan(tan_quarter)) == pytest.approx(45.0, abs=0.05)
    # the test point's numbers are consistent: index 0.4459 is 172.46 m/s at mu = 33.465
    p = agard445.TEST_POINTS[0.499]
    assert agard445.flutter_speed_index(p.speed, p.mass_ratio) == pytest.approx(
        p.flutter_speed_index, rel=2e-3)


def test_imported_yates_modes_interpolate_to_a_few_per_cent(agard_model):
    # held-back error of the spline through the 121 published points (measured 0.3, 1.3,
    # 3.8, 1.5 %); the third mode, the most wavy chordwise, is the worst
    err = agard_model.structure.interpolation_error
    assert err.shape == (4,) and err.max() < 0.05
    quoted = ", ".join(f"{100 * e:.1f}" for e in err[:3]) + f", {100 * err[3]:.1f} %"
    assert quoted in " ".join((ROOT / "docs" / "imported-modes.md").read_text().split())
    assert agard_model.structure.frequencies_hz == pytest.approx(agard445.FE_FREQUENCIES_HZ,
                                                                 rel=1e-12)


def test_agard_flutter_at_mach_0499_within_the_established_codes(agard_model):
    # The package with the published modes must be as close to the test as the
    # established codes are: their indices lie +1.2 to +6.5 % above it (measured +2.4 %).
    # The branch that goes unstable is the coalescence of modes 1 and 2.
    p = agard445.TEST_POINTS[0.499]
    res = agard_model.flutter(0.0, speeds="140:210:2").to_dict()
    onsets = [b for b in res["points"][0]["boundaries"] if b["kind"] == "onset"]
    assert len(onsets) == 1 and onsets[0]["dominant_modes"] == [1, 2]
    index = agard445.flutter_speed_index(onsets[0]["speed_m_s"], p.mass_ratio)
    errors = agard445.peer_errors(0.499, "flutter_speed_index")
    assert min(errors) == pytest.approx(0.012, abs=1e-3)
    assert abs(index / p.flutter_speed_index - 1) <= max(abs(e) for e in errors)


def test_validation_command_json_contract(tmp_path, default_model, capsys):
    from aeroplate.cli import main
    out = tmp_path / "val"
    assert main(["validation", "--quick", "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)  # the whole of stdout is one object
    keys = {"name", "quantity", "value", "reference", "reference_kind", "relative_error",
            "tolerance", "passed"}
    assert all(keys <= set(row) for row in data["cases"])
    assert {r["reference_kind"] for r in data["cases"]} <= {"test", "other code", "analytic"}
    names = {(r["name"], r["quantity"]) for r in data["cases"]}
    for mach in ("0.499", "0.678"):
        for quantity in ("flutter_speed_index", "frequency_ratio"):
            assert (f"agard445-measured-modes-M{mach}", quantity) in names
    assert ("default-wing-modes", "frequency_hz_mode_2") in names
    for r in data["cases"]:
        assert r["passed"] == (abs(r["relative_error"]) <= r["tolerance"])
        assert r["relative_error"] == pytest.approx(r["value"] / r["reference"] - 1)
    assert (out / "validation.md").is_file() and (out / "agard445-vg-M0.499.png").is_file()
    assert "agard445-measured-modes-M0.499" in (out / "validation.md").read_text()
    # the docs page's table is this run's: every row, value to 4 digits, error to 0.1 %
    page = (ROOT / "docs" / "validation.md").read_text()
    rows = {(c[1], c[2]): c for c in (ln.split("|") for ln in page.splitlines()
                                      if ln.startswith("| ") and ln.count("|") == 9)}
    for r in data["cases"]:
        cells = [c.strip() for c in rows[(f" {r['name']} ", f" {r['quantity']} ")]]
        assert float(cells[3]) == pytest.approx(r["value"], rel=6e-4), (r, cells)
        assert cells[6] == f"{100 * r['relative_error']:+.1f} %", (r, cells)
        assert cells[8].strip("*") == ("yes" if r["passed"] else "no"), (r, cells)
    # and the README's summary of it
    readme = " ".join((ROOT / "README.md").read_text().split())
    err = {(r["name"], r["quantity"]): 100 * r["relative_error"] for r in data["cases"]}
    modes = [abs(v) for (n, _), v in err.items() if n == "default-wing-modes"]
    plate = [v for (n, _), v in err.items() if n == "agard445-plate-modes"]
    index = {n: v for (n, q), v in err.items() if q == "flutter_speed_index"}
    ratio = [v for (n, q), v in err.items() if q == "frequency_ratio"]
    assert f"within {max(modes):.1f} % of its ground-vibration test" in readme
    assert (f"index {index['agard445-measured-modes-M0.499']:+.1f} % (Mach 0.499) and "
            f"{index['agard445-measured-modes-M0.678']:+.1f} % (Mach 0.678)") in readme
    assert f"frequencies {min(plate):+.1f} to {max(plate):+.1f} %" in readme
    assert (f"{index['agard445-plate-M0.499']:+.1f} % and "
            f"{index['agard445-plate-M0.678']:+.1f} %") in readme
    assert f"is {min(ratio):.0f}-{max(ratio):.0f} % high" in readme


@pytest.mark.slow
def test_validation_full_run_sensitivities(_isolated_cache):
    # The full run adds the finer lattice and the full-order model: the flutter index of
    # the ROM on the case lattice moves by less than 1 % under either (measured: full
    # order +0.3 %, km 15 -0.3 % at Mach 0.499), so the rows do not hang on the
    # discretization.
    from aeroplate.validation import validation
    report = validation(quick=False)
    rows = {(r.name, r.quantity): r for r in report.cases}
    for s in report.sensitivity:
        base = rows[(s.name, "flutter_speed_index")].value
        assert s.flutter_speed_index == pytest.approx(base, rel=0.01), s
    assert {s.aero for s in report.sensitivity} == {"full", "rom"}


def test_agard_plate_model_modes_against_yates(_isolated_cache):
    # The package's own plate (orthotropic mahogany along the grain, NACA 65A004 thickness)
    # against Yates's finite-element frequencies 9.60, 38.17, 48.35, 91.55 Hz: within
    # 7.5 %, the error of Yates's own model against the test (mode 4: 7.1 %); measured
    # -1.0, +4.6, +2.4, +5.1 %.  Its mass: 1.72 kg, 7.7 % below what the test's mass ratio
    # implies (1.87 kg): stated, not scaled.
    model = aeroplate.build(agard445.plate_case(), warn=False)
    f = model.structure.frequencies_hz[:4]
    assert f == pytest.approx(agard445.FE_FREQUENCIES_HZ, rel=0.075)
    assert sorted(f) == list(f)
    # the mass against the section's area times the integral of chord^2 over the span:
    # rho 2 int (t/2c) d(x/c) b (c_r^2 + c_r c_t + c_t^2) / 3 (the table is piecewise
    # linear; the mesh's quadrature of it, 1e-4)
    cr, ct, b = agard445.ROOT_CHORD, agard445.TIP_CHORD, agard445.SEMI_SPAN
    exact = 381.98 * 2 * np.trapezoid(agard445.NACA_65A004_T_C, agard445.NACA_65A004_X_C) * \
        b * (cr * cr + cr * ct + ct * ct) / 3
    assert agard445.plate_mass(model.structure, model.case) == pytest.approx(exact, rel=1e-4)
