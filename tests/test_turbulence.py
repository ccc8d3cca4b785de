"""Turbulence spectra, the low-altitude rules and the synthesized gust series.

References: MIL-F-8785C section 3.7 and MIL-HDBK-1797 (spectra, scale lengths,
intensities); Hoblit, "Gust Loads on Aircraft" (1988), ch. 2 (the closed-form
Dryden correlation function); the chi-square statistics of periodogram averages
(Bendat & Piersol, "Random Data", ch. 8) for the Welch tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, signal
from scipy.special import gamma

from aeroplate.errors import CaseError
from aeroplate.gusts.turbulence import (SPECTRA, VON_KARMAN_A, Turbulence, gust_psd,
                                  low_altitude_turbulence, spatial_psd, synthesize,
                                  turbulence_gust, variance_below)

FT = 0.3048
KT = 1852.0 / 3600.0


def test_von_karman_constant_is_the_gamma_function_ratio():
    # a = Gamma(1/3) / (sqrt(pi) Gamma(5/6)) = 1.33899 makes int Phi = sigma^2 exactly; the
    # standards print 1.339 (four figures)
    exact = gamma(1 / 3) / (math.sqrt(math.pi) * gamma(5 / 6))
    assert VON_KARMAN_A == pytest.approx(exact, abs=5e-5)


@pytest.mark.parametrize("spectrum, tol", [("dryden", 1e-9), ("von-karman", 3e-5)])
def test_spectra_integrate_to_the_variance(spectrum, tol):
    # Dryden: (1/pi) int (1 + 3u^2)/(1 + u^2)^2 du = 1 exactly.  Von Karman with the
    # printed a = 1.339 instead of 1.33899: the integral scales as a_exact / a, so
    # 1 - 1.1e-5 (tolerance 3e-5)
    L, sigma = 37.0, 1.7
    val = sum(integrate.quad(lambda W: float(spatial_psd(spectrum, W, L, sigma)), a, b,
                             limit=400)[0]
              for a, b in [(0, 1 / L), (1 / L, 100 / L), (100 / L, np.inf)])
    assert val == pytest.approx(sigma**2, rel=tol)


def test_temporal_psd_is_the_spatial_psd_at_omega_2_pi_f_over_u():
    # frozen turbulence: the variance per Hz at speed U, int_0^inf Phi(f) df = sigma^2
    U, L = 23.0, 12.0
    val = integrate.quad(lambda f: float(gust_psd("dryden", f, U, L, 1.0)), 0, np.inf,
                         limit=400)[0]
    assert val == pytest.approx(1.0, rel=1e-8)
    assert variance_below("dryden", 1e7, U, L, 1.0) == pytest.approx(1.0, rel=1e-6)


def test_dryden_psd_is_the_cosine_transform_of_its_correlation():
    # Hoblit (1988) eq. 2.7: R_w(xi) = sigma^2 (1 - xi / (2 L)) exp(-xi / L); the one-sided
    # PSD per rad/m is (2 / pi) int_0^inf R cos(Omega xi) dxi
    L = 10.0
    for W in (0.0, 0.03, 0.1, 0.7):
        R = lambda xi: (1 - xi / (2 * L)) * np.exp(-xi / L) * np.cos(W * xi)  # noqa: E731
        ref = 2 / np.pi * integrate.quad(R, 0, 60 * L, limit=800)[0]
        assert float(spatial_psd("dryden", W, L, 1.0)) == pytest.approx(ref, rel=1e-6, abs=1e-9)


def test_low_altitude_rules():
    # MIL-F-8785C / MIL-HDBK-1797 below 1000 ft: sigma_w = 0.1 W20, W20 = 15 / 30 / 45 kt;
    # L_w = h (Dryden), 2 L_w = h (von Karman, MIL-HDBK-1797), L_w = h (von Karman, 8785C)
    p = low_altitude_turbulence("von-karman", 50.0, severity="moderate")
    assert p.sigma_m_s == pytest.approx(0.1 * 30 * KT)
    assert p.scale_m == pytest.approx(25.0)
    assert low_altitude_turbulence("dryden", 50.0, severity="light").scale_m == 50.0
    assert low_altitude_turbulence("von-karman", 50.0, severity="severe",
                                   rule="mil-f-8785c").scale_m == 50.0
    assert low_altitude_turbulence("dryden", 1.0, wind_20ft_m_s=10.0).scale_m == \
        pytest.approx(10 * FT)  # clamped to the rules' 10 ft floor
    assert low_altitude_turbulence("dryden", 100.0, wind_20ft_m_s=10.0).sigma_m_s == 1.0


def _series(spectrum="von-karman", seed=3, L=2.0, U=10.0, dt=2.54e-3, duration=30.0):
    return synthesize(spectrum, L, 1.0, U, dt, duration, seed, min_integral_times=64)


@pytest.mark.parametrize("spectrum", SPECTRA)
def test_synthesized_variance_matches_the_target(spectrum):
    # The record variance is sum_k P_k (a_k^2 + b_k^2) / 2 with independent unit normals:
    # mean sum P_k (the in-band variance), standard deviation sqrt(sum P_k^2).  Pooled
    # over 8 seeds the sample variance must lie within 4 of those deviations of the
    # in-band target, int_0^{f_N} Phi df (quadrature).
    U, dt, L = 10.0, 2.54e-3, 2.0
    s = [_series(spectrum, seed, L, U, dt) for seed in range(8)]
    df = 1.0 / s[0].period_m * U
    k = np.arange(1, s[0].values_m_s.size // 2)
    P = gust_psd(spectrum, k * df, U, L, 1.0) * df
    P[k * df > 0.5 / dt] = 0
    std = math.sqrt((P**2).sum() / len(s))
    var = np.mean([x.values_m_s.var() + x.values_m_s.mean() ** 2 for x in s])
    assert abs(var - s[0].expected_variance) < 4 * std
    band = variance_below(spectrum, 0.5 / dt, U, L, 1.0)
    # harmonics carry their bins' variance by the midpoint rule on a smooth spectrum,
    # bins df = U / T_rec: O(df^2) relative error
    assert s[0].expected_variance == pytest.approx(band, rel=2e-3)


@pytest.mark.parametrize("spectrum", SPECTRA)
def test_welch_psd_matches_the_spectrum(spectrum):
    # Welch (Hann, 50 % overlap, K segments) estimates are chi-square distributed with about
    # 2 * 0.9 K degrees of freedom per bin (Bendat & Piersol ch. 8): relative standard
    # deviation ~ 1/sqrt(0.9 K) = 6 % for K ~ 310.  A band of >= 8 bins (Hann makes
    # neighbours correlated: >= 4 independent) averages that to <= 3 %; the tolerance
    # 12 % is four of those deviations.
    U, dt, L = 10.0, 2.54e-3, 2.0
    s = synthesize(spectrum, L, 1.0, U, dt, 1.0, 11, min_integral_times=4000)
    w = s.values_m_s[::4]  # the integer-step samples: t = k dt
    f, P = signal.welch(w, fs=1 / dt, nperseg=2048)
    ref = gust_psd(spectrum, f, U, L, 1.0)
    edges = np.geomspace(f[4], 0.8 / (2 * dt), 12)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (f >= lo) & (f < hi)
        if band.sum() < 8:
            continue
        assert P[band].mean() / ref[band].mean() == pytest.approx(1.0, abs=0.12)


def test_series_is_reproducible_and_frozen():
    a, b, c = _series(seed=5), _series(seed=5), _series(seed=6)
    np.testing.assert_array_equal(a.values_m_s, b.values_m_s)
    assert not np.allclose(a.values_m_s, c.values_m_s)
    g = Turbulence(series=a)
    U, dt = 10.0, 2.54e-3
    # collocation points of whole elements sit at (i + 3/4) dx: delays on the dt/4 grid,
    # so the convected gust there is the stored sample itself (no interpolation error)
    x = np.array([0.75, 3.75]) * U * dt
    t = np.arange(40, 60) * dt
    wn = g.normalwash(x, t, U)
    for j, xj in enumerate(x):
        idx = np.round((U * t - xj) / a.distance_step_m).astype(int)
        np.testing.assert_allclose(-wn[:, j] * U, a.values_m_s[idx], rtol=1e-12, atol=1e-14)
    # the field is periodic: one record length later it repeats
    np.testing.assert_allclose(a.at_distance([1.0]), a.at_distance([1.0 + a.period_m]))


def test_turbulence_gust_reports_a_steady_window():
    g = turbulence_gust("dryden", 5.0, 0.5, 1, 2.0, 10.0, 2.54e-3)
    assert g.steady_window_s(10.0) == pytest.approx(5.0)
    assert np.all(g.instantaneous_frequency(np.array([0.0, 1.0])) == 0)
    assert "dryden" in repr(g)


@pytest.mark.parametrize("call, match", [
    (lambda: spatial_psd("kolmogorov", 1.0, 1.0, 1.0), "spectrum"),
    (lambda: spatial_psd("dryden", 1.0, -1.0, 1.0), "scale_m"),
    (lambda: spatial_psd("dryden", -1.0, 1.0, 1.0), "spatial frequency"),
    (lambda: gust_psd("dryden", 1.0, 0.0, 1.0, 1.0), "speed"),
    (lambda: gust_psd("dryden", 1.0, 1.0, 1.0, float("nan")), "sigma_m_s"),
    (lambda: synthesize("dryden", 1.0, 1.0, 10.0, 1e-3, 1.0, -1), "seed"),
    (lambda: synthesize("dryden", 1.0, 1.0, 10.0, 1e-3, 1.0, 1.5), "seed"),
    (lambda: synthesize("dryden", 1.0, 1.0, 10.0, 1e-3, 0.0, 1), "duration"),
    (lambda: synthesize("dryden", 1.0, 1.0, 10.0, 0.0, 1.0, 1), "dt"),
    (lambda: synthesize("dryden", 1.0, 1.0, 10.0, 1e-3, 1.0, 1, oversample=0), "oversample"),
    (lambda: low_altitude_turbulence("dryden", 400.0, severity="light"), "altitude_m"),
    (lambda: low_altitude_turbulence("dryden", 40.0), "exactly one"),
    (lambda: low_altitude_turbulence("dryden", 40.0, 5.0, "light"), "exactly one"),
    (lambda: low_altitude_turbulence("dryden", 40.0, severity="extreme"), "severity"),
    (lambda: low_altitude_turbulence("dryden", 40.0, severity="light", rule="x"), "rule"),
    (lambda: Turbulence(series=None), "series"),
])
def test_inputs_are_validated(call, match):
    with pytest.raises(CaseError, match=match):
        call()


def test_docstring_examples():
    import doctest

    import aeroplate.gusts.turbulence as module
    res = doctest.testmod(module)
    assert res.failed == 0 and res.attempted > 0
