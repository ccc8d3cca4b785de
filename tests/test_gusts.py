"""Gust signals checked against their definitions (docs/model.md section 7)."""

from __future__ import annotations

import numpy as np
import pytest

from aeroplate import CaseError
from aeroplate.gusts import (Harmonic, Measured, NoGust, Polynomial, Sweep, Tabulated,
                             TwoHarmonic)


def test_harmonic_and_chordwise_lag():
    g = Harmonic(amplitude_deg=0.75, frequency=10.0)
    t = np.linspace(0, 0.3, 301)
    U = 20.0
    x = np.array([0.0, 0.1, 0.381])
    w = g.normalwash(x, t, U)
    # frozen convected gust: the point x sees the apex signal delayed by x / U
    np.testing.assert_allclose(w[:, 0], -np.radians(0.75) * np.sin(2 * np.pi * 10 * t), atol=1e-15)
    lag = 0.381 / U
    later = t >= lag
    np.testing.assert_allclose(w[later, 2],
                               -np.radians(0.75) * np.sin(2 * np.pi * 10 * (t[later] - lag)),
                               atol=1e-15)
    # the gust front (onset 0 at the apex) has not reached x before t = x / U
    assert np.all(w[~later, 2] == 0)


def test_sweep_instantaneous_frequency_is_the_phase_derivative():
    for f1, f2 in ((0.0, 40.0), (40.0, 0.0)):
        sw = Sweep(amplitude_deg=1.0, f_start=f1, f_end=f2, duration=2.8)
        s = np.linspace(0.01, 2.79, 2000)
        T = 2.8
        phase = 2 * np.pi * (f1 * s + (f2 - f1) * s**2 / (2 * T))
        np.testing.assert_allclose(np.degrees(np.radians(sw.angle_deg(s))), np.sin(phase),
                                   atol=1e-12)
        dphi = np.gradient(phase, s) / (2 * np.pi)
        np.testing.assert_allclose(sw.instantaneous_frequency(s)[1:-1], dphi[1:-1], rtol=1e-6,
                                   atol=1e-6)
        assert sw.instantaneous_frequency(np.array([1.4]))[0] == pytest.approx(20.0)


def test_repeated_sweep_with_dead_time():
    sw = Sweep(amplitude_deg=1.0, f_start=0.0, f_end=40.0, duration=3.0, repeat=True,
               dead_time=0.3)
    s = np.array([0.1, 3.1, 6.2, 0.3 + 1.35, 3.0 + 0.3 + 1.35])
    a = sw.angle_deg(s)
    assert a[0] == 0 and a[1] == 0 and a[2] == 0  # dead time of each period
    f = sw.instantaneous_frequency(s)
    assert f[3] == pytest.approx(20.0) and f[4] == pytest.approx(20.0)


def test_two_harmonic_phase():
    g = TwoHarmonic(amplitude_deg=2.46, second_amplitude_deg=0.58, frequency=15.0,
                    phase_deg=30.0)
    s = np.linspace(0, 0.2, 500)
    th = 2 * np.pi * 15 * s
    np.testing.assert_allclose(g.angle_deg(s), 2.46 * np.sin(th) + 0.58 * np.sin(2 * th + np.pi / 6),
                               atol=1e-12)


def test_onset_and_no_gust():
    g = Harmonic(amplitude_deg=1.0, frequency=5.0, onset=1.2)
    s = np.array([0.5, 1.19, 1.25])
    a = g.angle_deg(s)
    assert a[0] == 0 and a[1] == 0 and a[2] != 0
    assert np.all(NoGust().angle_deg(s) == 0)


def test_envelopes():
    t = np.linspace(0.3, 3.0, 50)
    amp = 0.5 + 0.1 * t - 0.02 * t**2 + 0.003 * t**4
    env = Polynomial.fit(t, amp, degree=4)
    np.testing.assert_allclose(env(t, 0, 0), amp, rtol=1e-9)
    tab = Tabulated(x=(0.0, 20.0, 40.0), amplitude_deg=(1.0, 2.0, 0.0))
    sw = Sweep(amplitude_deg=tab, f_start=0.0, f_end=40.0, duration=2.0)
    s = np.array([0.5])  # 10 Hz -> amplitude 1.5
    phase = 2 * np.pi * (40 * 0.25 / 4)
    assert sw.angle_deg(s)[0] == pytest.approx(1.5 * np.sin(phase))
    by_speed = Tabulated(x=(10.0, 30.0), amplitude_deg=(1.0, 3.0), against="speed")
    g = Harmonic(amplitude_deg=by_speed, frequency=1.0)
    assert g.angle_deg(np.array([0.25]), speed=20.0)[0] == pytest.approx(2.0)


def test_measured_gust_from_csv(tmp_path):
    path = tmp_path / "gust.csv"
    t = np.linspace(0, 1, 101)
    path.write_text("time_s,angle_deg\n" + "\n".join(f"{a},{b}" for a, b in
                                                     zip(t, np.sin(2 * np.pi * 3 * t))))
    g = Measured.from_csv(path)
    s = np.array([0.123, 0.5, 2.0])
    a = g.angle_deg(s)
    assert a[0] == pytest.approx(np.interp(0.123, t, np.sin(2 * np.pi * 3 * t)))
    assert a[2] == 0.0
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,angle_deg\n0,1\nzero,2\n")
    with pytest.raises(CaseError, match="line 3"):
        Measured.from_csv(bad)


def test_bad_gusts_are_case_errors():
    with pytest.raises(CaseError):
        Sweep(amplitude_deg=1.0, duration=0.0)
    with pytest.raises(CaseError):
        Harmonic(amplitude_deg=1.0, frequency=-1.0)
    with pytest.raises(TypeError):
        Harmonic(1.0, 2.0)  # keyword-only: no positional mix-ups of amplitude and onset


@pytest.mark.parametrize("make, field", [
    # a NaN had surfaced as "Newton did not converge" in the march, or as no gust at all
    (lambda: Harmonic(amplitude_deg=float("nan")), "amplitude_deg"),
    (lambda: Harmonic(phase_deg=float("nan")), "phase_deg"),
    (lambda: Harmonic(onset=float("nan")), "onset"),
    (lambda: Harmonic(onset=float("inf")), "onset"),  # never starts
    (lambda: Harmonic(frequency="10"), "frequency"),
    (lambda: TwoHarmonic(frequency=-5.0), "frequency"),
    (lambda: TwoHarmonic(frequency=float("nan")), "frequency"),
    (lambda: Sweep(f_start=float("nan")), "f_start"),
    # beyond the small-angle limit of the lattice (10 deg, as for alpha0)
    (lambda: Harmonic(amplitude_deg=50.0), "amplitude_deg"),
    (lambda: TwoHarmonic(amplitude_deg=6.0, second_amplitude_deg=6.0), "second_amplitude_deg"),
])
def test_gust_parameters_are_checked_when_the_gust_is_made(make, field):
    with pytest.raises(CaseError, match=field):
        make()


@pytest.mark.parametrize("onset", [-np.inf, 0.0, 0.013, 0.05, -0.2])
def test_harmonic_normalwash_equals_the_generic_one(onset):
    # Harmonic.normalwash builds sin(w (t - x / U) + phi) by the angle-addition formula;
    # it must equal the generic Gust.normalwash (a sine per point, zero before the onset
    # reaches each point) to the round-off of the argument (|w t| ~ 200 rad here, so
    # about 200 * 2.2e-16 of the amplitude), with the same zeros, for any onset, also
    # on times that are not increasing and on times that fall on a front exactly.
    from aeroplate.gusts import Gust
    g = Harmonic(amplitude_deg=0.75, frequency=11.0, phase_deg=30.0, onset=onset)
    x = np.linspace(-0.05, 0.4, 120)
    U = 20.0
    t = np.arange(3001) * 1e-3
    edges = onset + x / U if np.isfinite(onset) else np.array([])
    for times in (t, t[::-1], np.sort(np.concatenate([t, edges]))):
        fast, generic = g.normalwash(x, times, U), Gust.normalwash(g, x, times, U)
        before = ~(times[:, None] - x[None, :] / U >= onset)  # the front has not arrived
        assert np.all(fast[before] == 0) and np.all(generic[before] == 0)
        np.testing.assert_allclose(fast, generic, rtol=0, atol=1e-13 * np.abs(generic).max()
                                   if np.any(generic) else 0.0)


def test_a_sweep_given_from_high_to_low_runs_down_unless_a_direction_says_otherwise():
    from aeroplate.gusts.options import from_options
    common = dict(amplitude_deg=0.75, sweep_duration=2.8, onset=0.0)
    down = from_options("sweep", sweep_from=40.0, sweep_to=0.0, **common)
    assert (down.f_start, down.f_end) == (40.0, 0.0)
    up = from_options("sweep", sweep_from=0.0, sweep_to=40.0, **common)
    assert (up.f_start, up.f_end) == (0.0, 40.0)
    # a direction given sweeps the range that way (the documented README example)
    given = from_options("sweep", sweep_from=0.0, sweep_to=40.0, direction="down", **common)
    assert (given.f_start, given.f_end) == (40.0, 0.0)
