"""Gust response: the linear limit against an independent transfer function, superposition,
stepping up vs down, result files."""

from __future__ import annotations

import numpy as np
import pytest

from aeroplate import Case, ConvergenceError, build
from aeroplate.gusts import Harmonic, TwoHarmonic
from aeroplate.signals import rms_about_mean
from aeroplate.analyses.simulation import simulate
from aeroplate.studies import frequency_response
from aeroplate.studies.figures import study_case

SPEED = 20.0


@pytest.fixture(scope="module")
def linear():
    """The study configuration (stable at 20 m/s), von Karman terms off."""
    case, _ = study_case(Case.default())
    return build(case).system("rom", nonlinear=False)


def transfer_rms(system, frequency, amplitude_deg):
    """Steady-state tip RMS from the linearized discrete-time system in the frequency domain."""
    Phi = system.transition_matrix(SPEED)
    Bn, Bc = system.gust_input_matrices(SPEED)
    dt = system.blocks(SPEED).dt
    z = np.exp(2j * np.pi * frequency * dt)
    x = system.lattice.layout.collocation_x
    g = -np.radians(amplitude_deg) * np.exp(-2j * np.pi * frequency * x / SPEED) / 1j
    X = np.linalg.solve(z * np.eye(Phi.shape[0]) - Phi, (z * Bn + Bc) @ g)
    n = system.n_modes
    tip = system.tip_shape
    return abs(tip @ X[-n:]) / np.sqrt(2)


@pytest.mark.parametrize("frequency", [4.0, 8.0, 12.0, 25.0])
def test_linear_limit_matches_the_transfer_function(linear, frequency):
    # Issue: tiny gust, nonlinear terms off: the simulated steady RMS equals the
    # frequency response of the linearized discrete-time system within 1 %.
    amp = 0.01
    r = simulate(linear, SPEED, 0.0, Harmonic(amplitude_deg=amp, frequency=frequency), 8.0)
    assert r.settled
    expected = transfer_rms(linear, frequency, amp)
    assert r.tip.rms_deflection_m == pytest.approx(expected, rel=0.01)
    assert r.tip.dominant_frequency_hz == pytest.approx(frequency, rel=0.01)


def test_superposition_in_the_linear_limit(linear):
    a = simulate(linear, SPEED, 0.0, TwoHarmonic(amplitude_deg=0.01, second_amplitude_deg=0.004,
                                                  frequency=9.0, phase_deg=40.0), 2.0)
    b = simulate(linear, SPEED, 0.0, TwoHarmonic(amplitude_deg=0.01, second_amplitude_deg=0.0,
                                                  frequency=9.0), 2.0)
    c = simulate(linear, SPEED, 0.0, TwoHarmonic(amplitude_deg=0.0, second_amplitude_deg=0.004,
                                                  frequency=9.0, phase_deg=40.0), 2.0)
    wa, wb, wc = a.sensors["tip"][0], b.sensors["tip"][0], c.sensors["tip"][0]
    np.testing.assert_allclose(wa, wb + wc, atol=1e-9 * np.abs(wa).max())


def test_stepping_up_and_down_agree_in_the_linear_limit(linear):
    f = [5.0, 10.0, 15.0]
    up = frequency_response(linear, SPEED, 0.0, f, "up", amplitude_deg=0.01, duration=3.0)
    down = frequency_response(linear, SPEED, 0.0, f, "down", amplitude_deg=0.01, duration=3.0)
    u = dict(zip(up.frequency, up.rms_deflection_over_thickness))
    d = dict(zip(down.frequency, down.rms_deflection_over_thickness))
    for k in f:
        assert u[k] == pytest.approx(d[k], rel=0.01)


def test_nonlinear_hardening_raises_the_peak_frequency():
    # docs/reference-case.md: the plate stiffens as it deflects statically, so the resonance
    # seen in the gust response rises with alpha0.
    case, _ = study_case(Case.default())
    system = build(case).system("rom")
    freqs = np.arange(6.0, 18.1, 1.0)
    p0 = frequency_response(system, SPEED, 0.0, freqs, duration=2.0).peak_frequency_hz
    p2 = frequency_response(system, SPEED, 2.0, freqs, duration=2.0).peak_frequency_hz
    assert p2 > p0 > 7.47


def test_result_file_records_the_settings(linear, tmp_path):
    import xarray as xr
    r = simulate(linear, SPEED, 1.0, Harmonic(amplitude_deg=0.5, frequency=10.0), 0.5)
    path = tmp_path / "run.nc"
    r.to_xarray().to_netcdf(path, engine="h5netcdf")
    ds = xr.open_dataset(path, engine="h5netcdf")
    assert ds.attrs["speed_m_s"] == SPEED and "package_version" in ds.attrs
    assert Case.from_toml_string(ds.attrs["case_toml"]).lattice.load_point == "centre"
    np.testing.assert_allclose(ds["tip_deflection"].values, r.sensors["tip"][0])
    # every variable says its unit (docs/model.md: q in m kg^1/2, mass-normalized modes)
    assert {k: ds[k].attrs.get("units") for k in ("q", "q_dot", "gust_angle_deg")} == \
        {"q": "m kg^1/2", "q_dot": "m kg^1/2 / s", "gust_angle_deg": "deg"}
    # and the tip history is W_tip . q, in metres
    np.testing.assert_allclose(ds["q"].values @ linear.tip_shape, r.sensors["tip"][0],
                               rtol=1e-12, atol=1e-15)
    ds.close()


def test_static_start_without_gust_stays_at_equilibrium(linear):
    r = simulate(linear, SPEED, 1.0, None, 0.3)
    w = r.sensors["tip"][0]
    eq = linear.static(SPEED, 1.0)
    assert rms_about_mean(w) < 1e-9 * abs(eq.tip_deflection)
    assert w[-1] == pytest.approx(eq.tip_deflection, rel=1e-9)
    assert r.tip.dominant_frequency_hz == 0.0  # no oscillation: not the round-off's frequency


def test_a_design_gust_beyond_the_small_angle_limit_is_refused(linear):
    # 11.3 m/s at 10 m/s is a 65 deg gust angle (w_g / U): far outside the attached-flow,
    # small-angle lattice; 1 m/s (5.7 deg) runs
    from aeroplate.gusts.design import OneMinusCosine
    from aeroplate.errors import CaseError
    with pytest.raises(CaseError, match=r"peak angle at U = 10 m/s is 64.7 deg"):
        simulate(linear, 10.0, 1.0, OneMinusCosine(gradient_m=9.0, velocity_m_s=11.3), 0.05)
    assert simulate(linear, 10.0, 1.0, OneMinusCosine(gradient_m=9.0, velocity_m_s=1.0),
                    0.05).n_steps > 0


def test_a_gust_the_time_step_would_alias_is_refused(linear):
    # Sampled every dt, a frequency at or above 1 / (2 dt) shows as a lower one (a 900 Hz
    # gust at 20 m/s, dt = 1.27 ms, came out as 112 Hz): refused, naming the limit.
    from aeroplate.errors import CaseError
    nyquist = 0.5 / linear.blocks(SPEED).dt
    for gust in (Harmonic(frequency=nyquist), Harmonic(frequency=2.3 * nyquist),
                 TwoHarmonic(frequency=0.6 * nyquist, second_amplitude_deg=0.1)):
        with pytest.raises(CaseError, match=rf"highest frequency, [0-9.]+ Hz, is at or above "
                                            rf"the Nyquist frequency {nyquist:.4g} Hz"):
            simulate(linear, SPEED, 1.0, gust, 0.05)
    for gust in (Harmonic(frequency=0.99 * nyquist),
                 TwoHarmonic(frequency=0.6 * nyquist, second_amplitude_deg=0.0)):
        assert simulate(linear, SPEED, 1.0, gust, 0.05).n_steps > 0
    # a stepping is refused up front, in either direction (stepping down used to stop at
    # its first frequency and report nothing)
    for direction in ("up", "down"):
        with pytest.raises(CaseError, match="Nyquist"):
            frequency_response(linear, SPEED, 1.0, [0.5 * nyquist, 1.01 * nyquist], direction,
                               duration=0.05)


@pytest.mark.parametrize("rows, kept", [(40, 39), (4, None), (3, None)])
def test_a_kept_partial_run_ends_at_its_last_finite_state(linear, monkeypatch, rows, kept):
    # A march that ends on a non-finite state: the kept run stops one state before it, and
    # one too short for statistics (fewer than 4 finite states) raises as before.
    import dataclasses

    from aeroplate.errors import DivergenceError

    real = type(linear).march

    def ends_on_nan(self, *args, **kw):
        r = real(self, *args, **kw)
        q, v = r.q[:rows].copy(), r.v[:rows].copy()
        q[-1] = np.nan
        raise DivergenceError("non-finite state (injected)", partial=dataclasses.replace(
            r, q=q, v=v, newton_iterations=r.newton_iterations[:rows - 1], completed=False))

    monkeypatch.setattr(type(linear), "march", ends_on_nan)
    gust = Harmonic(frequency=8.0)
    if kept is None:
        with pytest.raises(DivergenceError, match="injected"):
            simulate(linear, SPEED, 1.0, gust, 0.1, keep_partial=True)
        return
    r = simulate(linear, SPEED, 1.0, gust, 0.1, keep_partial=True)
    assert (r.completed, r.settled) == (False, False) and "injected" in r.message
    assert r.q.shape[0] == r.time.size == kept and np.isfinite(r.q).all()
    assert np.isfinite(r.tip.rms_deflection_over_thickness)
    assert r.simulated_s == pytest.approx((kept - 1) * r.dt)


def test_phase_continuous_stepping_continues_the_excitation(linear):
    # Two steps at the same frequency with a continuous phase are one longer run cut in
    # two: the second continues the gust (already over the whole plate) and the state of
    # the first, so the stepping ends in the single run's final state, to the round-off of
    # the phase bookkeeping.  Restarting the phase breaks that: the excitation jumps at
    # the cut (here by 2 pi f T = 0.64 turn) and the gust front crosses the plate again.
    f = 8.0
    dt = linear.blocks(SPEED).dt
    T = 400 * dt  # a whole number of steps, so both paths march the same instants
    steps = frequency_response(linear, SPEED, 0.0, [f, f], "up", 0.01, T, first_duration=T)
    restarted = frequency_response(linear, SPEED, 0.0, [f, f], "up", 0.01, T, first_duration=T,
                                   phase="restart")
    single = simulate(linear, SPEED, 0.0, Harmonic(amplitude_deg=0.01, frequency=f), 800 * dt)
    q_single = single.final_state.q
    scale = np.abs(q_single).max()
    assert steps.phase == "continuous"
    np.testing.assert_allclose(steps.final_state.q, q_single, atol=1e-9 * scale)
    assert np.abs(restarted.final_state.q - q_single).max() > 1e-2 * scale  # 4.5 % here


def test_batched_steppings_equal_the_steppings_run_alone():
    # The steppings of F3 run as chains through the batched march: every run is bit-identical
    # to the same run alone, so the curves are identical, not merely close.
    from aeroplate.analyses.response import frequency_responses
    case, _ = study_case(Case.default())
    system = build(case).system("rom")
    freqs = [6.0, 9.0, 12.0]
    conditions = [(15.0, 0.0, "up"), (20.0, 1.0, "down"), (25.0, 2.0, "up")]
    batched = frequency_responses(system, conditions, freqs, 0.75, 1.0)
    for (U, a, d), b in zip(conditions, batched):
        alone = frequency_response(system, U, a, freqs, d, 0.75, 1.0)
        assert np.array_equal(b.rms_deflection_over_thickness, alone.rms_deflection_over_thickness)
        assert np.array_equal(b.final_state.q, alone.final_state.q)
        assert b.peak_frequency_hz == alone.peak_frequency_hz


def test_batched_speed_scans_and_sweeps_equal_the_runs_alone(monkeypatch):
    # F5/F6 speed scans and F9 sweeps go through one batched march (simulate_batch): every
    # run is bit-identical to simulate() of it alone, and a failing run stops only its own
    # scan at that speed, as the one-by-one scan did.
    from aeroplate.analyses import simulation
    from aeroplate.gusts import Sweep
    from aeroplate.analyses.response import (responses_vs_speed, sweep_response,
                                            sweep_responses)
    case, _ = study_case(Case.default())
    system = build(case).system("rom")
    h = system.structure.thickness
    speeds = [12.0, 18.0, 24.0]
    conditions = [(10.0, 0.0), (20.0, 2.0)]
    calls = []
    scans = responses_vs_speed(system, conditions, speeds, 0.75, 0.6,
                               progress=lambda i, n, label: calls.append((i, n)))
    assert calls[0] == (0, 6) and calls[-1] == (6, 6)  # 2 scans x 3 speeds
    for (f, a), scan in zip(conditions, scans):
        for i, u in enumerate(speeds):
            r = simulate(system, u, a, Harmonic(amplitude_deg=0.75, frequency=f), 0.6)
            assert scan.rms_deflection_over_thickness[i] == r.tip.rms_deflection_m / h
            assert scan.rms_velocity[i] == r.tip.rms_velocity_m_s
            assert scan.dominant_frequency[i] == r.tip.dominant_frequency_hz
        assert scan.stopped == ""
    sweep = Sweep(amplitude_deg=0.75, f_start=0.0, f_end=20.0, duration=0.6)
    for (u, a), b in zip([(15.0, 1.0), (22.0, 0.0)],
                         sweep_responses(system, [(15.0, 1.0, sweep), (22.0, 0.0, sweep)])):
        alone = sweep_response(system, u, a, sweep)
        assert np.array_equal(b.tip_deflection, alone.tip_deflection)
        assert b.dominant_frequency_hz == alone.dominant_frequency_hz
    # the static solution failing at 18 m/s, 2 deg: that scan stops there, the other goes on
    real = type(system).static

    def failing(self, speed, alpha0_deg, *args, **kw):
        if (speed, alpha0_deg) == (18.0, 2.0):
            raise ConvergenceError("injected static failure")
        return real(self, speed, alpha0_deg, *args, **kw)

    monkeypatch.setattr(type(system), "static", failing)
    first, second = responses_vs_speed(system, conditions, speeds, 0.75, 0.6)
    assert first.stopped == "" and np.all(np.isfinite(first.rms_deflection_over_thickness))
    assert second.stopped.startswith("stopped at 18 m/s: injected static failure")
    assert np.isfinite(second.rms_deflection_over_thickness[0])
    assert np.all(np.isnan(second.rms_deflection_over_thickness[1:]))
    assert isinstance(simulation.simulate_batch(system, [(18.0, 2.0, None, 0.1)])[0],
                      ConvergenceError)
    monkeypatch.undo()
    # chunks (here one run each) change nothing: every run is its own single march
    runs = [(u, a, Harmonic(amplitude_deg=0.75, frequency=f), 0.3)
            for f, a in conditions for u in speeds]
    whole = simulation.simulate_batch(system, runs)
    apart = simulation.simulate_batch(system, runs, max_case_steps=1)
    for w, p in zip(whole, apart):
        assert np.array_equal(w.q, p.q) and np.array_equal(w.v, p.v)


def test_the_progress_names_no_frequency_after_the_stepping_stopped(default_model):
    # the README's frequency-response example on the default case stops where the mode-8
    # artifact has grown (3.5-5.5 Hz: the step at which Newton fails depends on the BLAS
    # kernel's round-off, docs/reproducibility.md); the progress had then named the next
    # frequency ("50/57 5 Hz"), one never marched
    system = default_model.system("rom")
    labels = []
    r = frequency_response(system, 20.0, 1.0, np.arange(2.0, 30.01, 0.5), "down",
                           progress=lambda i, n, label: labels.append(label))
    assert r.stopped_hz is not None and 2.0 < r.stopped_hz < 12.0, r.stopped
    assert r.stopped.startswith(f"stopped at {r.stopped_hz:g} Hz"), r.stopped
    assert labels[-1] == "done" and labels[-2] == f"{r.stopped_hz:g} Hz", labels[-3:]
    assert len(labels) == 1 + int(np.sum(r.frequency >= r.stopped_hz))
    # the summary's peak is a settled run's: 12 Hz, however far the stepping went
    assert r.peak_frequency_hz == 12.0 and r.settled[r.frequency == 12.0].all()
    # and it says why the runs stopped settling: the unstable, unresolved mode-8 branch
    lin = r.linearization
    assert lin is not None and not lin.stable and lin.known_artifact and 8 in lin.dominant_modes
    assert "mode" in r.summary and "artifact" in r.summary and "try" in r.summary


def test_the_peak_is_a_settled_runs_and_the_others_are_listed(default_model, monkeypatch):
    # a run that did not settle (the 11 Hz run made so here, its RMS ten times the others')
    # is listed in unsettled_hz and never read as the peak; the summary names it and the
    # linearization that explains it
    import dataclasses

    import aeroplate.analyses.simulation as simulation
    real = simulation.simulation_result

    def unsettle_11_hz(system, speed, alpha0_deg, gust, duration, t, run, transient_s=None):
        r = real(system, speed, alpha0_deg, gust, duration, t, run, transient_s)
        if getattr(gust, "frequency", None) == 11.0:
            tip = dataclasses.replace(r.tip, rms_deflection_m=10 * r.tip.rms_deflection_m)
            return dataclasses.replace(r, settled=False, tip=tip)
        return r

    monkeypatch.setattr(simulation, "simulation_result", unsettle_11_hz)
    system = build(study_case(Case.default())[0]).system("rom")
    r = frequency_response(system, SPEED, 1.0, [9.0, 10.0, 11.0, 12.0], "up", duration=1.0)
    rms = r.rms_deflection_over_thickness
    assert np.nanargmax(rms) == 2 and r.unsettled_hz == (11.0,)
    assert r.settled.tolist() == [True, True, False, True], r.settled
    settled_best = int(np.argmax(np.where(r.settled, rms, -1)))
    assert r.peak_frequency_hz == r.frequency[settled_best] != 11.0
    assert r.peak_rms_over_thickness == rms[settled_best]
    d = r.to_dict()
    assert d["unsettled_hz"] == [11.0] and d["peak_frequency_hz"] == r.peak_frequency_hz
    assert "1 of 4 runs did not settle (11 Hz)" in r.summary
    # the study configuration is stable at 20 m/s, 1 deg: the linearization says so
    assert r.linearization is not None and r.linearization.stable
