"""Regression pins for the headline numbers of the default case.

These are the second tier of the house's two-tier tests: the physics bounds
(with their references) live beside each model part; here the numbers this
package produced are pinned so that an unintended change shows.  Each pin says
where its number came from and what change should move it.  All were measured
on the default (published) case at the reference grid with the package at
version 0.1.0 (the commit that added this file), from the library calls below.

Tolerances: the structure's eigenvectors come from ARPACK with a random start
vector, so rebuilt modes differ at about 1e-6 relative; static and flutter pins
allow 1e-4 (static) and 0.01 m/s (the bisection tolerance of the boundary
location); marched quantities allow the spread of their settling rules.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroplate import Case, build
from aeroplate.analyses.flutter import flutter_scan
from aeroplate.analyses.lco import limit_cycle
from aeroplate.studies import frequency_response
from aeroplate.studies.figures import study_case

EXCLUDING = "slowest-excluding-wake-relaxation"


@pytest.fixture(scope="module")
def study_system():
    case, _ = study_case(Case.default())
    return build(case).system("rom")


def test_static_tip_deflection_pin(default_model):
    # 1.38826 h at U = 20 m/s, alpha0 = 1 deg (nonlinear, 10 in-plane modes): moves with
    # the condensation, the steady lattice (load point, leading edge, wall image) or E.
    eq = default_model.static(20.0, 1.0)
    assert eq.tip_deflection_over_thickness == pytest.approx(1.38826, rel=1e-4)


@pytest.mark.parametrize("rule, alpha0, expected", [
    # published rule "slowest": the mode-8 quarter-chord artifact at 7.47 m/s (92.9 Hz),
    # then the modes 1-3 branch at 20.19 m/s (27.7 Hz); both move with km and R_a.
    ("slowest", 0.0, [("onset", 7.475, 92.9, 8), ("onset", 20.194, 27.7, 2)]),
    # the ROM rule that skips the far-wake cluster: modes 1-3 onset at 33.99 m/s, 24.0 Hz
    # (within 2 % of the full order); the artifact moves to 12.76 m/s.
    (EXCLUDING, 0.0, [("onset", 12.76, 116.6, 8), ("onset", 33.988, 24.0, 2)]),
    # at alpha0 = 2 deg the static stiffening removes the modes 1-3 branch from 5-45 m/s
    # and a high-mode (7, 8) branch recovers at 20.80 m/s and returns at 30.11 m/s.
    (EXCLUDING, 2.0, [("onset", 11.804, 109.5, 7), ("recovery", 20.797, 129.3, 7),
                      ("onset", 30.106, 128.3, 7)]),
])
def test_flutter_boundary_pins(default_model, rule, alpha0, expected):
    sc = flutter_scan(default_model.system("rom", rule=rule), alpha0,
                      np.arange(5.0, 45.01, 0.5))
    got = [(b.kind, b.speed, b.frequency_hz, b.dominant_modes[0]) for b in sc.boundaries]
    assert len(got) == len(expected), got
    for (k, u, f, m), (ke, ue, fe, me) in zip(got, expected):
        assert (k, m) == (ke, me)
        assert u == pytest.approx(ue, abs=0.02)
        assert f == pytest.approx(fe, abs=0.2)


def test_study_configuration_has_no_artifact_pin(study_system):
    # With element-centre loads the high-mode artifact is gone: the only boundary in
    # 5-45 m/s at alpha0 = 0 is the modes 1-3 onset at 38.69 m/s, 22.75 Hz.
    sc = flutter_scan(study_system, 0.0, np.arange(5.0, 45.01, 0.5))
    assert [(b.kind, b.dominant_modes[0]) for b in sc.boundaries] == [("onset", 2)]
    assert sc.boundaries[0].speed == pytest.approx(38.694, abs=0.02)
    assert sc.boundaries[0].frequency_hz == pytest.approx(22.75, abs=0.2)


def test_limit_cycle_amplitude_pin(default_model):
    # Quarter-chord loads, excluding rule, U = 38 m/s (4 m/s past the 34 m/s onset):
    # tip RMS 0.1807 h at 25.08 Hz over the last half of a 3 s run (growth 0.983, still
    # settling by about 2 % per quarter, hence 3 %).  Moves with the condensation (the
    # hardening that limits the cycle) and with the flutter boundary.
    lc = limit_cycle(default_model.system("rom", rule=EXCLUDING), 38.0, 0.0, duration=3.0)
    assert lc.completed
    assert lc.rms_tip_deflection_over_thickness == pytest.approx(0.1807, rel=0.03)
    assert lc.frequency_hz == pytest.approx(25.08, abs=0.3)


@pytest.mark.parametrize("speed, alpha0, peak_hz, peak_rms", [
    # The F3 quick stepping (0-40 Hz in 2 Hz steps, 2 s runs, study configuration): the
    # resonance rises with U and alpha0 as the plate stiffens statically (8 -> 12 -> 18 Hz).
    (10.0, 0.0, 8.0, 0.820),
    (20.0, 1.0, 12.0, 1.559),
    (30.0, 2.0, 18.0, 1.374),
])
def test_frequency_response_peak_pins(study_system, speed, alpha0, peak_hz, peak_rms):
    fr = frequency_response(study_system, speed, alpha0, np.arange(0.0, 40.01, 2.0), "up",
                            0.75, 2.0)
    assert fr.peak_frequency_hz == peak_hz
    # the RMS window rule settles within 0.5 % per window: allow 2 %
    assert np.nanmax(fr.rms_deflection_over_thickness) == pytest.approx(peak_rms, rel=0.02)


def test_results_become_netcdf_with_their_provenance(default_model, tmp_path):
    # Every analysis result writes a NetCDF file that carries the package version (and,
    # where the result knows it, the case TOML), and reads back the same numbers.
    import xarray as xr

    from aeroplate import __version__
    from aeroplate.analyses.static import static_report
    system = default_model.system("rom")
    results = {"static": static_report(system, 20.0, 1.0),
               "stability": default_model.stability(20.0, 0.0),
               "flutter": default_model.flutter([0.0], "15:25:5", track=False),
               "lco": default_model.limit_cycle(30.0, 0.0, duration=0.2)}
    for name, res in results.items():
        path = tmp_path / f"{name}.nc"
        res.to_xarray().to_netcdf(path, engine="h5netcdf")
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            assert ds.attrs["package_version"] == __version__, name
            assert "[geometry]" in ds.attrs["case_toml"], name
    with xr.open_dataset(tmp_path / "flutter.nc", engine="h5netcdf") as ds:
        assert ds["alpha0_deg"].attrs["units"] == "deg"
    with xr.open_dataset(tmp_path / "static.nc", engine="h5netcdf") as ds:
        np.testing.assert_allclose(ds["q"].values, results["static"].equilibrium.q)
