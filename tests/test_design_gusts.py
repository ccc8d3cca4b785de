"""The 1-cosine gust, the CS-25.341 / FAR 25.341 design velocity and the gust envelope.

References: CS-25.341(a) and FAR 25.341(a) (Amendment 25-86, 1996): the profile
U = (U_ds / 2)(1 - cos(pi s / H)) for 0 <= s <= 2H, U_ds = U_ref F_g (H / 350 ft)^(1/6)
(H / 107 m in CS-25's metric text), H from 30 ft to 350 ft, U_ref = 56 ft/s EAS at sea
level, 44 ft/s at 15 000 ft, 20.86 ft/s at 60 000 ft (the FAR's wording of the last leg:
44 ft/s at 15 000 ft to 26 ft/s at 50 000 ft, the same straight line).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from aeroplate.analyses.gust_envelope import default_gust_duration_s, gust_envelope, gust_peaks
from aeroplate.gusts.design import (GRADIENT_RANGE_M, OneMinusCosine, design_gust_velocity,
                                    flight_profile_alleviation, one_minus_cosine,
                                    reference_gust_velocity)
from aeroplate.errors import CaseError
from aeroplate.analyses.random_response import linearize, march

FT = 0.3048
RULE = "slowest-excluding-wake-relaxation"
U = 10.0  # m/s: the default case's linearized system is stable here (see test_random_response)


# ----------------------------------------------------------------------------- the standard

@pytest.mark.parametrize("altitude_ft, u_ref_ft_s", [(0, 56.0), (15000, 44.0), (60000, 20.86),
                                                     (10000, 48.0), (50000, 26.0)])
def test_reference_velocity_matches_the_standard_in_feet(altitude_ft, u_ref_ft_s):
    # 25.341(a)(5)(i) in ft/s EAS; (10 000 ft, 48 ft/s) is on the first linear leg and
    # (50 000 ft, 26 ft/s) is the FAR's own statement of the second leg.  The metric table
    # (17.07, 13.41, 6.36 m/s) is rounded to 0.01 m/s: tolerance 0.006 m/s
    assert reference_gust_velocity(altitude_ft * FT) == pytest.approx(u_ref_ft_s * FT, abs=6e-3)
    assert reference_gust_velocity(altitude_ft * FT, dive_speed=True) == pytest.approx(
        0.5 * u_ref_ft_s * FT, abs=3e-3)  # 25.341(a)(5)(ii): half at V_D


@pytest.mark.parametrize("H_ft", [30.0, 100.0, 200.0, 350.0])
@pytest.mark.parametrize("altitude_ft", [0.0, 15000.0, 60000.0])
def test_design_velocity_matches_the_imperial_formula(H_ft, altitude_ft):
    # U_ds = U_ref F_g (H / 350 ft)^(1/6) with the FAR's ft/s values.  CS-25 writes
    # (H / 107 m): 107 m is 351.05 ft, a factor (351.05 / 350)^(1/6) = 1.0005, plus the
    # 0.01 m/s rounding of U_ref: tolerance 0.1 %
    u_ref = {0.0: 56.0, 15000.0: 44.0, 60000.0: 20.86}[altitude_ft]
    fg = 0.8
    ref = u_ref * fg * (H_ft / 350.0) ** (1 / 6) * FT
    H = max(H_ft * FT, GRADIENT_RANGE_M[0])  # 30 ft = 9.144 m is inside 9 .. 107 m
    assert design_gust_velocity(H, altitude_ft * FT, fg) == pytest.approx(ref, rel=1e-3)


def test_tas_conversion_and_alleviation_factor():
    # EAS -> TAS by sqrt(rho0 / rho); at rho = rho0 / 4 the gust doubles
    u = design_gust_velocity(50.0, 0.0, 1.0)
    assert design_gust_velocity(50.0, 0.0, 1.0, air_density=1.225 / 4) == pytest.approx(2 * u)
    # 25.341(a)(6): F_gz = 1 - Zmo / 250 000 ft, F_gm = sqrt(R2 tan(pi R1 / 4)); sea-level
    # F_g = (F_gz + F_gm) / 2, rising linearly to 1 at Zmo.  R1 = 1: tan(pi/4) = 1
    zmo = 41000 * FT
    fg0 = 0.5 * ((1 - 41000 / 250000) + np.sqrt(0.8))
    assert flight_profile_alleviation(0.0, zmo, 1.0, 0.8) == pytest.approx(fg0, rel=1e-4)
    assert flight_profile_alleviation(zmo, zmo, 1.0, 0.8) == pytest.approx(1.0)


def test_profile_shape_and_convection():
    g = OneMinusCosine(gradient_m=20.0, velocity_m_s=3.0, onset=0.5)
    speed = 10.0
    s = np.array([0.4, 0.5, 0.5 + 2.0, 0.5 + 4.0, 5.0])  # before, front, peak (s' = H), end, after
    np.testing.assert_allclose(g.velocity(s, speed), [0, 0, 3.0, 0, 0], atol=1e-12)
    # int_0^{2H} (U/2)(1 - cos(pi s/H)) ds = U H
    area = integrate.quad(lambda t: float(g.velocity(t, speed)), 0.5, 4.5, points=[2.5])[0]
    assert area * speed == pytest.approx(3.0 * 20.0, rel=1e-10)
    # alpha_g = w_g / U in degrees; a point at x sees the apex gust x / U later
    assert g.angle_deg(2.5, speed) == pytest.approx(np.degrees(0.3))
    x = np.array([0.0, 0.2])
    wn = g.normalwash(x, np.array([2.5, 2.52]), speed)
    assert wn[1, 1] == pytest.approx(wn[0, 0])
    assert g.steady_window_s(speed) == pytest.approx(4.0)


def test_design_gust_helper():
    g = one_minus_cosine(50.0, design="cs25", altitude_m=0.0, fg=1.0)
    assert g.velocity_m_s == pytest.approx(17.07 * (50 / 107) ** (1 / 6))
    assert one_minus_cosine(5.0, velocity_m_s=-1.0).velocity_m_s == -1.0  # down gust


@pytest.mark.parametrize("kwargs, match", [
    (dict(gradient_m=10.0), "exactly one"),
    (dict(gradient_m=10.0, velocity_m_s=1.0, design="cs25"), "exactly one"),
    (dict(gradient_m=10.0, design="cs23", altitude_m=0.0, fg=1.0), "design"),
    (dict(gradient_m=10.0, design="cs25", fg=1.0), "altitude_m"),
    (dict(gradient_m=5.0, design="cs25", altitude_m=0.0, fg=1.0), "gradient_m"),
    (dict(gradient_m=120.0, design="far25", altitude_m=0.0, fg=1.0), "gradient_m"),
    (dict(gradient_m=10.0, design="cs25", altitude_m=20000.0, fg=1.0), "altitude_m"),
    (dict(gradient_m=10.0, design="cs25", altitude_m=0.0, fg=1.5), "fg"),
    (dict(gradient_m=10.0, design="cs25", altitude_m=0.0, fg=0.0), "fg"),
    (dict(gradient_m=-1.0, velocity_m_s=1.0), "gradient_m"),
    (dict(gradient_m=10.0, velocity_m_s=float("inf")), "velocity_m_s"),
    (dict(gradient_m=10.0, velocity_m_s=1.0, fg=1.0), "design gust only"),
    (dict(gradient_m=10.0, velocity_m_s=1.0, speed=0.0), "speed"),
])
def test_inputs_are_validated(kwargs, match):
    with pytest.raises(CaseError, match=match):
        one_minus_cosine(**kwargs)


def test_gust_object_validates():
    with pytest.raises(CaseError, match="gradient_m"):
        OneMinusCosine(gradient_m=0.0, velocity_m_s=1.0)
    with pytest.raises(CaseError, match="speed"):
        OneMinusCosine(gradient_m=1.0, velocity_m_s=1.0).velocity(0.0, -1.0)


# ----------------------------------------------------------------------------- coupled checks

@pytest.fixture(scope="module")
def systems(default_model):
    return (default_model.system("rom", rule=RULE),
            default_model.system("rom", rule=RULE, nonlinear=False))


def _convolve(h, u):
    """y_k = sum_j h_j . u_{k-j} (h rows from j = -1): the linear impulse-response answer."""
    n = u.shape[0]
    y = np.zeros(n)
    for i in range(u.shape[1]):
        y += np.convolve(h[1:, i], u[:, i])[:n]          # j = 0, 1, ...
        y[:-1] += h[0, i] * u[1:, i]                      # j = -1 (direct term)
    return y


def test_small_gust_response_is_the_impulse_response_convolution(systems):
    # The impulse response is built from Phi, Bn, Bc alone (x_k = Bn u_k +
    # sum Phi^{j-1}(Phi Bn + Bc) u_{k-j}), independent of the march.  The linear system's
    # march must equal it to round-off; the nonlinear march about its deflected equilibrium
    # differs by the quadratic terms of F_N, so the relative error is O(amplitude) and
    # halves with the amplitude.
    nonlinear, linear = systems
    alpha0, H = 1.0, 1.0
    errors = []
    for system, amplitudes in ((linear, (0.05,)), (nonlinear, (0.02, 0.01))):
        lin = linearize(system, U, alpha0)
        eq = lin.static
        for amp in amplitudes:
            g = OneMinusCosine(gradient_m=H, velocity_m_s=amp)
            T = 2 * H / U + 0.5
            n = int(round(T / lin.dt))
            t = np.arange(n + 1) * lin.dt
            u = g.normalwash(system.lattice.layout.collocation_x, t, U)
            h = lin.impulse_response(n, "tip_deflection_m")
            y_conv = _convolve(h, u)
            run = march(system, U, alpha0, n * lin.dt, initial=eq, gust_normalwash=u)
            y_march = run.tip_deflection - eq.tip_deflection
            errors.append(np.max(np.abs(y_march - y_conv)) / np.max(np.abs(y_conv)))
    assert errors[0] < 1e-9                         # linear: round-off
    assert errors[1] < 0.05                         # nonlinear, 0.02 m/s (0.11 deg)
    assert errors[2] / errors[1] == pytest.approx(0.5, abs=0.1)   # first order in amplitude


def test_root_bending_moment_of_the_march_matches_the_linearized_outputs(systems):
    # the loads rebuilt from a march (aerodynamic state replayed, inertia from v) against
    # the half-step output rows of the linearized state: two derivations, equal to round-off
    from aeroplate.analyses.random_response import time_domain_outputs
    _, linear = systems
    lin = linearize(linear, U, 1.0)
    g = OneMinusCosine(gradient_m=1.0, velocity_m_s=0.1)
    n = int(round(0.4 / lin.dt))
    t = np.arange(n + 1) * lin.dt
    u = g.normalwash(linear.lattice.layout.collocation_x, t, U)
    run = march(linear, U, 1.0, n * lin.dt, initial=lin.static, gust_normalwash=u)
    out = time_domain_outputs(linear, U, 1.0, run, u)
    for name in ("root_bending_moment_n_m", "root_shear_n"):
        h = lin.impulse_response(n, name)
        y = _convolve(h, u)[:-1] + lin.static_outputs[name]
        scale = np.max(np.abs(y - lin.static_outputs[name]))
        assert np.max(np.abs(out[name] - y)) < 1e-8 * scale


def test_long_gust_peak_is_the_quasi_static_increment(systems):
    # H >> U / f1: the gust rises over H / U = 10 s against a plate response time of
    # ~0.1 s, so the peak is the static response to alpha0 + U_ds / U (quasi-static; the
    # dynamic overshoot of a ramp of rise time tau on a mode of period T1 is of order
    # (T1 / tau)^2 ~ 1e-4, and the lattice's lag c / U is 0.04 s): tolerance 0.5 %
    nonlinear, _ = systems
    amp = 0.1
    g = OneMinusCosine(gradient_m=100.0, velocity_m_s=amp)
    eq = nonlinear.static(U, 1.0)
    peaks = gust_peaks(nonlinear, U, 1.0, g, duration=100.0 / U + 0.3, static=eq)
    eq2 = nonlinear.static(U, 1.0 + np.degrees(amp / U))
    ref = (eq2.tip_deflection - eq.tip_deflection) / nonlinear.structure.thickness
    assert peaks["deflection_over_thickness"] == pytest.approx(ref, rel=5e-3)
    # and the root bending moment: the steady lattice moment of the two equilibria
    from aeroplate.analyses.random_response import static_root_loads
    _, m1 = static_root_loads(nonlinear, U, 1.0, eq)
    _, m2 = static_root_loads(nonlinear, U, 1.0 + np.degrees(amp / U), eq2)
    assert peaks["root_bending_moment_n_m"] == pytest.approx(m2 - m1, rel=5e-3)


def test_gust_envelope(systems, tmp_path):
    nonlinear, _ = systems
    env = gust_envelope(nonlinear, U, 1.0, [0.25, 0.5, 0.75, 1.0, 2.0, 4.0], velocity_m_s=0.05)
    d = env.to_dict()
    # The tuned gradient against an independent model: one degree of freedom at the
    # first-mode branch of the linearization (frequency and damping ratio at 10 m/s,
    # 1 deg), forced by the 1-cosine pulse of duration 2H / U; its peak deflection is
    # largest at H = 0.624 m, and the plate's envelope tunes at 0.627 m (measured). The
    # one-mode model leaves out the gust's passage along the chord (c / U = 0.038 s,
    # 30 % of the 0.125-s pulse) and the lift's lag: 15 %.
    from scipy.signal import lsim

    from aeroplate.analyses.flutter import stability
    p = stability(nonlinear, U, 1.0)
    z, f = p.eigenvalues, p.frequencies_hz()
    i = int(np.argmax(p.all_participation[:, 0] * (z.imag > 0)))
    lnr, ang = np.log(abs(z[i])), abs(np.angle(z[i]))
    w, zeta = 2 * np.pi * f[i], -lnr / np.hypot(lnr, ang)
    peaks = []
    for H in np.linspace(0.1, 3.0, 146):
        td = 2 * H / U
        t = np.linspace(0.0, td + 1.0, 4000)
        _, y, _ = lsim(([w * w], [1, 2 * zeta * w, w * w]),
                       np.where(t <= td, 0.5 * (1 - np.cos(2 * np.pi * t / td)), 0.0), t)
        peaks.append((np.max(np.abs(y)), H))
    one_mode = max(peaks)[1]
    assert d["tuned_gradient_m"] == pytest.approx(one_mode, rel=0.15), (d, one_mode)
    assert len(d["gradients_m"]) in (6, 7)  # the refinement may add the parabola's vertex
    assert all(p > 0 for p in d["peak_root_bending_moment_n_m"])
    assert d["peak_gust_angle_deg"][0] == pytest.approx(np.degrees(0.05 / U))
    assert env.to_xarray()["peak_deflection_over_thickness"].shape == env.gradients_m.shape
    _assert_written_with_provenance(env.to_xarray(), nonlinear, tmp_path)
    # a design gust is checked before any march: H outside 9 .. 107 m
    with pytest.raises(CaseError, match="gradient_m"):
        gust_envelope(nonlinear, U, 1.0, [2.0, 20.0], design="cs25", altitude_m=0.0, fg=1.0)
    with pytest.raises(CaseError, match="gradients_m"):
        gust_envelope(nonlinear, U, 1.0, [], velocity_m_s=0.1)
    # the standard's gust at a small wing's airspeed: 11.3 m/s at 10 m/s is 1.13 rad
    with pytest.raises(CaseError, match="max_gust_angle_deg"):
        gust_envelope(nonlinear, U, 1.0, [9.0, 20.0], design="cs25", altitude_m=0.0, fg=1.0)
    assert default_gust_duration_s(nonlinear, U, 9.0) > 18.0 / U
    # a design gust small enough for the model (F_g = 0.1): U_ds from the standard's formula
    env = gust_envelope(nonlinear, U, 1.0, [9.0, 30.0], design="cs25", altitude_m=0.0, fg=0.1,
                        refine=False)
    np.testing.assert_allclose(env.velocities_m_s, design_gust_velocity([9.0, 30.0], 0.0, 0.1))
    assert env.peak_deflection_over_thickness.min() > 0


def test_docstring_examples():
    import doctest

    import aeroplate.gusts.design as module
    res = doctest.testmod(module)
    assert res.failed == 0 and res.attempted > 0


def _assert_written_with_provenance(ds, system, tmp_path):
    """The dataset writes to NetCDF (h5netcdf: no bool attributes) and reads back with the
    case that produced it and the package version."""
    import xarray as xr

    from aeroplate import Case, __version__
    path = tmp_path / "out.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        assert Case.from_toml_string(back.attrs["case_toml"]) == system.case
        assert back.attrs["package_version"] == __version__
