"""LCO amplitude and frequency versus airspeed, stepping up and down (docs/flutter-branches.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aeroplate import CaseError, build
from aeroplate.analyses.branches import other_load_point_case, track_branches
from aeroplate.analyses.lco import limit_cycle
from aeroplate.analyses.lco_map import lco_map

EXCLUDING = "slowest-excluding-wake-relaxation"
CONTRACT = {"alpha0_deg", "direction", "speed_m_s", "tip_rms_over_thickness",
            "tip_peak_to_peak_over_thickness", "frequency_hz", "settled", "dominant_modes"}


@pytest.fixture(scope="module")
def study_model(default_model):
    # element-centre loads: no quarter-chord high-mode artifact, so the LCO beyond the
    # modes 1-3 boundary (about 38.7 m/s at alpha0 = 0) is the only oscillation
    return build(other_load_point_case(default_model.case))


@pytest.fixture(scope="module")
def study(study_model):
    return study_model.system("rom", rule=EXCLUDING)


@pytest.fixture(scope="module")
def both_ways(study):
    return lco_map(study, 0.0, [37.0, 40.0, 42.0], direction="both")


def test_map_amplitudes_agree_with_single_limit_cycle_runs(study, both_ways):
    # Independent runs: aeroplate's limit_cycle marches 4 s from the perturbed static
    # state at each speed and measures over the last half.  Both reach the same
    # attracting cycle (the map at 42 m/s continued from 40 m/s); once settled (limit
    # cycle growth within 1 %, the map's windows within 1 %) amplitudes agree to ~2 %
    # and the dominant frequencies to the spectral resolution (~1 %).
    up = {p.speed: p for p in both_ways.branch("up")}
    for U in (40.0, 42.0):
        lc = limit_cycle(study, U, 0.0, duration=4.0)
        assert abs(lc.growth - 1) < 0.01  # the reference run itself has settled
        p = up[U]
        assert p.settled and p.status == "settled"
        h = study.structure.thickness
        assert p.tip_rms_over_thickness == pytest.approx(lc.rms_tip_deflection_over_thickness,
                                                         rel=0.02)
        assert p.tip_peak_to_peak_over_thickness == pytest.approx(
            lc.peak_to_peak_tip_deflection / h, rel=0.03)
        assert p.frequency_hz == pytest.approx(lc.frequency_hz, rel=0.01)
        assert set(p.dominant_modes) <= {1, 2, 3}


def test_lco_appears_at_the_linear_boundary_and_grows_like_a_hopf_cycle(study, both_ways):
    # The linear branch tracking (an independent analysis) puts the modes 1-3 onset
    # at U_f; below it the free response decays, above it settles on a cycle whose
    # amplitude near a supercritical Hopf bifurcation grows as sqrt(U - U_f)
    # (normal form; higher-order terms are O((U - U_f) / U_f) ~ 10 %, hence 20 %).
    scan = track_branches(study, 0.0, np.arange(36.0, 41.01, 1.0), classify=False)
    uf = min(c.speed for b in scan.branches for c in b.onsets)
    assert 37.0 < uf < 40.0
    up = {p.speed: p for p in both_ways.branch("up")}
    down = {p.speed: p for p in both_ways.branch("down")}
    assert up[37.0].status == "decayed" and down[37.0].status == "decayed"
    a40, a42 = up[40.0].tip_rms_over_thickness, up[42.0].tip_rms_over_thickness
    assert (a40 / a42) ** 2 == pytest.approx((40.0 - uf) / (42.0 - uf), rel=0.2)
    # stepping down from the larger cycle lands on the same one (no hysteresis here)
    assert down[40.0].tip_rms_over_thickness == pytest.approx(a40, rel=0.02)


def test_points_are_in_marching_order_with_the_contract_keys(both_ways):
    pts = [(p.direction, p.speed) for p in both_ways.points]
    assert pts == [("up", 37.0), ("up", 40.0), ("up", 42.0), ("down", 40.0), ("down", 37.0)]
    d = both_ways.to_dict()
    json.dumps(d)
    assert all(CONTRACT <= set(p) for p in d["points"])
    assert "settled" in d["settle_rule"] or "within" in d["settle_rule"]


def test_a_map_file_holds_every_point_with_its_case(both_ways, study, tmp_path):
    import xarray as xr

    from aeroplate import Case, __version__
    path = tmp_path / "map.nc"
    both_ways.to_xarray().to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert list(ds["speed"].values) == [p.speed for p in both_ways.points]
        assert list(ds["direction"].values) == [p.direction for p in both_ways.points]
        np.testing.assert_array_equal(
            ds["tip_rms_over_thickness"].values,
            [np.nan if p.tip_rms_over_thickness is None else p.tip_rms_over_thickness
             for p in both_ways.points])
        assert Case.from_toml_string(ds.attrs["case_toml"]) == study.case
        assert ds.attrs["package_version"] == __version__


def test_divergence_and_lost_equilibrium_are_data_not_errors(study_model, study):
    # Without the von Karman stiffening nothing limits the flutter oscillation: the
    # march runs away (DivergenceError) and the map records it.  Beyond static
    # divergence the equilibrium is lost (ConvergenceError from the statics).
    linear = study_model.system("rom", rule=EXCLUDING, nonlinear=False)
    m = lco_map(linear, 0.0, [44.0], runaway_over_thickness=2.0, max_duration=6.0)
    p = m.points[0]
    assert p.status == "diverged" and "runaway" in p.message and not p.settled
    assert p.tip_rms_over_thickness is None and p.duration_s > 0
    assert np.isnan(m.to_xarray()["tip_rms_over_thickness"].values[0])  # no value: NaN
    lost = lco_map(study, 0.0, [70.0]).points[0]
    assert lost.status == "static lost" and "static" in lost.message


def test_bad_input_is_rejected(study):
    with pytest.raises(CaseError, match="direction"):
        lco_map(study, 0.0, [40.0], direction="sideways")
    with pytest.raises(CaseError, match="speeds"):
        lco_map(study, 0.0, [-1.0])
    with pytest.raises(CaseError, match="settle_tol"):
        lco_map(study, 0.0, [40.0], settle_tol=0.0)
    # a window of a fraction of a period (it failed as an internal 'duration' shorter
    # than one time step)
    with pytest.raises(CaseError, match="window_periods must be at least 1"):
        lco_map(study, 0.0, [40.0], window_periods=0.001)
    # no settling window after the period probe (every speed had been 'not settled')
    with pytest.raises(CaseError, match=r"max_duration must exceed probe_s \(0.3 s"):
        lco_map(study, 0.0, [40.0], max_duration=0.3)


def test_a_last_window_shorter_than_half_a_step_ends_the_speed(default_model, monkeypatch):
    # The last window is what max_duration leaves; less than half a time step left, its march
    # was refused ("duration must cover at least one time step") out of the whole map,
    # losing every speed computed.  The period is fixed at 25 Hz (windows of 0.4 s): after
    # the 0.3 s probe and one window, 0.3 ms is left of 0.7003 s (dt 0.85 ms at 30 m/s).
    from aeroplate.analyses import lco_map as module
    monkeypatch.setattr(module, "dominant_frequency", lambda x, dt: 25.0)
    system = default_model.system("rom")
    p = lco_map(system, 0.0, [30.0], max_duration=0.3 + 0.4 + 3e-4).points[0]
    assert p.status == "not settled" and p.duration_s == pytest.approx(0.7)


def test_lco_plots_are_written(both_ways, tmp_path):
    from aeroplate.plots.branches import plot_lco_amplitude_map, plot_lco_map

    plot_lco_map(both_ways, tmp_path / "lco.png")
    plot_lco_amplitude_map([both_ways], tmp_path / "lco-map.png")
    assert (tmp_path / "lco.png").stat().st_size > 1000
    assert (tmp_path / "lco-map.png").stat().st_size > 1000
