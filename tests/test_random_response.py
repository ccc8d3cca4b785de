"""Linear PSD analysis, the load outputs and the Monte Carlo checks.

References: Rice (1944), "Mathematical analysis of random noise" (N0); Hoblit (1988),
"Gust Loads on Aircraft", ch. 4 (sigma^2 = int |H|^2 Phi df for a linear system);
Student-t intervals over independent realizations for the Monte Carlo estimator.
The default case is used at U = 10 m/s: at 20 m/s its linearized step has
|z| = 1.0008 (the quarter-chord-load artifact near 130 Hz, docs/limits.md section 1),
and there is no stationary response to compare with.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aeroplate.errors import CaseError
from aeroplate.analyses.random_response import (OUTPUTS, UnstableLinearization, inertia_integrals,
                                       linearize, monte_carlo, psd_response,
                                       turbulence_response)
from aeroplate.gusts.turbulence import turbulence_gust

RULE = "slowest-excluding-wake-relaxation"
U, ALPHA0 = 10.0, 1.0


@pytest.fixture(scope="module")
def systems(default_model):
    return (default_model.system("rom", rule=RULE),
            default_model.system("rom", rule=RULE, nonlinear=False))


@pytest.fixture(scope="module")
def lin(systems):
    return linearize(systems[1], U, ALPHA0)


def test_inertia_integrals(systems):
    s = systems[0].structure
    m0, m1 = inertia_integrals(s)
    # int W_k dA: the structure's own unit-load assembly (independent code, same mesh)
    np.testing.assert_allclose(m0, s.density * s.thickness * np.asarray(s.mode_integrals),
                               rtol=1e-10, atol=1e-14)
    # int y W_k dA: centroid rule on n^2 similar sub-triangles of the planform triangle
    # (0,0), (c,0), (c,b), mode values from the point evaluator.  The rule converges as
    # O(n^-2) (the error falls by 4.0 from n = 15 to 30 and 30 to 60), so the Richardson
    # extrapolation (4 I_30 - I_15) / 3 is accurate to O(n^-3) ~ 1e-4 of the largest:
    # tolerance 1e-3 relative on the first six modes
    c, b = 0.381, 0.381

    def centroid_rule(n):
        pts = []
        for i in range(n):
            for j in range(i + 1):
                x0, y0 = i * c / n, j * b / n
                pts.append((x0 + 2 * c / (3 * n), y0 + b / (3 * n)))        # upward
                if j < i:
                    pts.append((x0 + c / (3 * n), y0 + 2 * b / (3 * n)))    # downward
        pts = np.array(pts).T
        return s.density * s.thickness * 0.5 * c * b / n**2 * (pts[1] @ s.shapes(pts).value)

    ref = (4 * centroid_rule(30) - centroid_rule(15)) / 3
    np.testing.assert_allclose(m1[:6], ref[:6], rtol=1e-3)


def test_frequency_response_is_the_transform_of_the_impulse_response(lin):
    # H(f) from the eigen-decomposed resolvent against sum_j h_j z^-j b(f) from the Markov
    # parameters h_j (iterated matrix-vector products).  Lightly damped high modes
    # (106.7 Hz decays at 0.11 / s) make the tail long, so the sum stops at n = 5000 and
    # the tail j > n is added in closed form, a geometric series:
    # sum_{j>n} (O0 + O1 Phi) Phi^(j-1) G z^-j = (O0 + O1 Phi) Phi^n (z I - Phi)^-1 G z^-n
    f = np.array([0.0, 2.0, 7.5, 31.0, 106.67])
    H = lin.frequency_response(f)
    z = np.exp(2j * np.pi * f * lin.dt)
    b = lin.gust_input(f)
    n = 5000
    G = lin.Phi @ lin.Bn + lin.Bc
    Pn = np.linalg.matrix_power(lin.Phi, n)
    for name in OUTPUTS:
        O0, O1, _, _ = lin.outputs[name]
        h = lin.impulse_response(n, name)
        j = np.arange(-1, n + 1)
        r = (O0 + O1 @ lin.Phi) @ Pn
        ref = np.array([np.sum((h @ b[i]) * z[i] ** (-j)) + z[i] ** (-n) * (r @ np.linalg.solve(
            z[i] * np.eye(lin.n_states) - lin.Phi, G @ b[i])) for i in range(f.size)])
        np.testing.assert_allclose(H[name], ref, rtol=1e-8, atol=1e-10 * np.max(np.abs(ref)))


def test_zero_frequency_limit_is_the_static_sensitivity(systems, lin):
    # |H(0)| per m/s of gust = d(static output)/d(alpha) / U, from two static Newton solves
    # at alpha0 -+ 0.01 deg (central difference, O(delta^2) ~ 1e-8 relative)
    _, linear = systems
    H0 = lin.frequency_response([0.0])
    d = 0.01
    lo, hi = (linearize(linear, U, ALPHA0 + s) for s in (-d, d))
    for name in ("tip_deflection_m", "root_shear_n", "root_bending_moment_n_m"):
        sens = (hi.static_outputs[name] - lo.static_outputs[name]) / np.radians(2 * d) / U
        assert H0[name][0].real == pytest.approx(sens, rel=1e-6)
    # and the rigid-plate lift: static root shear = C_L q S of the steady lattice
    from aeroplate.aero.vlm import steady_aerodynamics
    st = steady_aerodynamics(linear.lattice, linear.case.geometry.planform_shape(), ALPHA0)
    rigid = linearize(linear, U, ALPHA0, static=dataclasses.replace(
        lin.static, q=np.zeros_like(lin.static.q)))
    qS = 0.5 * linear.case.air.density * U**2 * st.reference_area
    assert rigid.static_outputs["root_shear_n"] == pytest.approx(st.lift_coefficient * qS,
                                                                 rel=1e-10)


def test_psd_quadrature_is_converged(systems, lin):
    # the default grid against one with every part (log, uniform, per-pole points) doubled.
    # The trapezoidal rule converges as O(n^-2), so doubling changes the answer by 3/4 of
    # the default grid's error: measured 2e-6 (RMS) and 8e-5 (N0, whose f^2 weight reaches
    # the lightly damped high modes); tolerances 1e-5 and 2e-4
    from aeroplate.analyses.random_response import frequency_grid
    _, linear = systems
    coarse = psd_response(linear, U, ALPHA0, "von-karman", 25.0, 1.0, lin=lin)
    fine = psd_response(linear, U, ALPHA0, "von-karman", 25.0, 1.0, lin=lin,
                        frequencies=frequency_grid(lin, 16000, 6000, 384))
    for name in OUTPUTS:
        assert coarse.outputs[name].rms == pytest.approx(fine.outputs[name].rms, rel=1e-5)
        assert coarse.outputs[name].n0_hz == pytest.approx(fine.outputs[name].n0_hz, rel=2e-4)


def test_linear_monte_carlo_matches_the_psd_integral(systems, lin):
    # The check: the linear Monte Carlo RMS holds the PSD answer within its 95 %
    # interval.  A short scale (L = 2 m, L / U = 0.2 s) keeps the records many integral
    # times long; 8 realizations of 4 s, 1 s transient (the slowest relevant decay, mode 1
    # at U = 10 m/s, is 5.6 / s)
    _, linear = systems
    L, sigma = 2.0, 0.1
    psd = psd_response(linear, U, ALPHA0, "von-karman", L, sigma, lin=lin)
    gusts = [turbulence_gust("von-karman", L, sigma, seed, 4.0, U, lin.dt, chord_m=0.381)
             for seed in range(8)]
    mc = monte_carlo(linear, U, ALPHA0, gusts, 4.0, transient_s=1.0, static=lin.static)
    lo, hi = mc.ci95
    assert lo <= psd.rms_deflection_over_thickness <= hi
    # the interval is informative: narrower than +-20 % here
    assert hi - lo < 0.4 * mc.rms_deflection_over_thickness
    # with the apex gust's mean square as a control variate (known expectation) the
    # interval must still hold the PSD answer, and shrinks by about sqrt(1 - r^2) (0.4 at
    # the correlation r = 0.92 of this short scale): below 0.6 of the plain one
    lo, hi = mc.ci95_cv
    assert lo <= psd.rms_deflection_over_thickness <= hi
    assert hi - lo < 0.6 * (mc.ci95[1] - mc.ci95[0])
    # N0 (Rice) lies between the quasi-static gust band and the first bending mode
    assert 0.5 < psd.n0_hz < 7.5


def test_turbulence_response_contract(systems):
    nonlinear, linear = systems
    r = turbulence_response(nonlinear, linear, U, ALPHA0, "dryden", 2.0, 0.05, realizations=2,
                            duration=1.5, seed=3, transient_s=0.5)
    d = r.to_dict()
    assert set(d["linear"]) >= {"rms_deflection_over_thickness", "n0_hz"}
    assert set(d["nonlinear"]) >= {"rms_deflection_over_thickness", "ci95"}
    assert set(d["linear_monte_carlo"]) >= {"rms_deflection_over_thickness", "ci95"}
    assert set(d["gust_check"]) >= {"sigma_target_m_s", "sigma_measured_m_s"}
    # the synthesized records (64 integral times each, two of them) hold the target sigma
    # within their sampling error: std of the variance estimate ~ sigma^2 sqrt(L / (U T_tot))
    # ~ 9 %, so sigma within 20 % (better than 4 deviations of sigma)
    assert d["gust_check"]["sigma_measured_m_s"] == pytest.approx(0.05, rel=0.2)
    assert d["tangent_linear"]["rms_deflection_over_thickness"] > 0
    import json
    json.dumps(d)  # JSON-ready
    ds = r.to_xarray()
    assert ds["nonlinear_rms_over_thickness"].shape == (2,)
    assert list(ds["realization"].values) == [3, 4]  # the seeds
    from aeroplate import Case, __version__
    assert Case.from_toml_string(ds.attrs["case_toml"]) == nonlinear.case
    assert ds.attrs["package_version"] == __version__


def test_unstable_linearization_is_reported(lin):
    bad = dataclasses.replace(lin, Phi=1.001 * np.eye(lin.n_states))
    with pytest.raises(UnstableLinearization, match="unstable"):
        psd_response(None, U, ALPHA0, "dryden", 5.0, 1.0, lin=bad)


@pytest.mark.parametrize("kwargs, match", [
    (dict(spectrum="kolmogorov"), "spectrum"),
    (dict(scale_m=0.0), "scale_m"),
    (dict(sigma_m_s=-1.0), "sigma_m_s"),
    (dict(realizations=0), "realizations"),
    (dict(realizations=2.5), "realizations"),
    (dict(seed=-1), "seed"),
    (dict(duration=0.0), "duration"),
    (dict(transient_s=2.0), "transient_s"),
    (dict(speed=-3.0), "speed"),
    (dict(alpha0_deg=float("nan")), "alpha0_deg"),
])
def test_inputs_are_validated(systems, kwargs, match):
    nonlinear, linear = systems
    args = dict(speed=U, alpha0_deg=ALPHA0, spectrum="dryden", scale_m=2.0, sigma_m_s=0.1,
                realizations=2, duration=1.0, seed=0, transient_s=0.2)
    args.update(kwargs)
    with pytest.raises(CaseError, match=match):
        turbulence_response(nonlinear, linear, **args)


def test_default_transient_needs_a_long_enough_run(systems):
    nonlinear, linear = systems
    with pytest.raises(CaseError, match="default transient"):
        turbulence_response(nonlinear, linear, U, ALPHA0, "dryden", 2.0, 0.1, 2, 3.0, 0)


def test_linear_system_must_be_linear(systems):
    nonlinear, _ = systems
    with pytest.raises(CaseError, match="nonlinear=False"):
        turbulence_response(nonlinear, nonlinear, U, ALPHA0, "dryden", 2.0, 0.1, 2, 1.0, 0)


@pytest.mark.slow
def test_nonlinear_and_linear_monte_carlo_at_a_uav_scale(systems):
    # Von Karman, L = 25 m (2 L_w = h at 50 m above ground, MIL-HDBK-1797), light
    # turbulence sigma_w = 0.1 W20 = 0.77 m/s at 10 m/s: 16 realizations of 30 s.
    # The plain interval is about +-7 % and, for seeds 0-15, misses the PSD answer by 2 %:
    # the gusts of those seeds carry 16 % less variance in their windows than expected
    # (sigma_measured_run_m_s), a 3-sigma draw of the slow gusts.  The control variate
    # removes exactly that: its interval (about +-0.3 %) must hold the PSD answer, which
    # tests the whole linear chain (synthesis, convection, march) against the integral.
    nonlinear, linear = systems
    r = turbulence_response(nonlinear, linear, U, ALPHA0, "von-karman", 25.0, 0.772,
                            realizations=16, duration=30.0, seed=0)
    lo, hi = r.linear_monte_carlo.ci95_cv
    assert lo <= r.linear.rms_deflection_over_thickness <= hi
    assert hi - lo < 0.01 * r.linear.rms_deflection_over_thickness
    # the membrane stiffening of the nonlinear plate halves the response
    assert r.nonlinear.ci95[1] < 0.6 * r.linear_monte_carlo.ci95[0]
