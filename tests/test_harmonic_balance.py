"""Harmonic balance, continuation and Hill stability against independent references:
the transfer function of the linearized step, the static equilibrium, the time march
(settled amplitude, staying on or leaving an HB orbit), and the exact one-period map when
the period is a whole number of steps."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aeroplate import Case, build
from aeroplate.analyses import floquet
from aeroplate.analyses import harmonic_balance as hb
from aeroplate.errors import CaseError, ConvergenceError
from aeroplate.gusts import Harmonic

from aeroplate.analyses.lco import limit_cycle
from aeroplate.analyses.simulation import simulate
from aeroplate.studies.figures import study_case

SPEED = 20.0


@pytest.fixture(scope="module")
def model():
    """The study configuration (element-centre loads, stable at 20 m/s)."""
    case, _ = study_case(Case.default())
    return build(case)


@pytest.fixture(scope="module")
def rom(model):
    return model.system("rom")


@pytest.fixture(scope="module")
def fold_curve(rom):
    # U = 20 m/s, alpha0 = 0, 0.75 deg: a narrow hysteresis loop near 12.4 Hz (see the docs)
    return hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, n_harmonics=5)


def transfer(system, frequency, amplitude_deg, q_static=None):
    """Complex q amplitude from the linearized discrete-time system in the frequency domain
    (as tests/test_gust_response.py transfer_rms): (z I - Phi) X = (z Bn + Bc) g."""
    Phi = system.transition_matrix(SPEED, q_static)
    Bn, Bc = system.gust_input_matrices(SPEED, q_static)
    dt = system.blocks(SPEED).dt
    z = np.exp(2j * np.pi * frequency * dt)
    x = system.lattice.layout.collocation_x
    g = -np.radians(amplitude_deg) * np.exp(-2j * np.pi * frequency * x / SPEED) / 1j
    X = np.linalg.solve(z * np.eye(Phi.shape[0]) - Phi, (z * Bn + Bc) @ g)
    return X[-system.n_modes:]


@pytest.mark.parametrize("frequency", [4.0, 9.0, 15.0])
def test_linear_limit_equals_the_transfer_function(model, frequency):
    # With F_N off the HB linear part is exact (no truncation): the first harmonic is the
    # transfer function of Phi, computed here by a different elimination (state space),
    # so the two agree to round-off (1e-13 seen; 1e-9 leaves room for the 2/dt^2 cancellation).
    lin = model.system("rom", nonlinear=False)
    p = hb.forced_problem(lin, SPEED, 1.0, hb.GustHarmonics(0.5), 3)
    x, _ = hb.solve_forced(p, 2 * np.pi * frequency)
    X = x.reshape(-1, lin.n_modes)
    expected = transfer(lin, frequency, 0.5)
    np.testing.assert_allclose(X[1] - 1j * X[2], expected, rtol=0, atol=1e-9 * abs(expected).max())
    assert np.abs(X[3:]).max() == 0.0  # a linear system makes no higher harmonics
    eq = lin.static(SPEED, 1.0)
    np.testing.assert_allclose(X[0], eq.q, rtol=1e-10, atol=1e-12 * abs(eq.q).max())


def test_tiny_gust_tends_to_the_linearization_about_the_static_deflection(rom):
    # Nonlinear system, alpha0 = 1 deg, gust 1e-3 deg: the first harmonic equals the
    # transfer function linearized about q_s up to the cubic's O(amplitude^2) relative error
    # (amplitude ~ 1e-3 h here, so 1e-5 is generous), and the mean is the static equilibrium.
    eq = rom.static(SPEED, 1.0)
    p = hb.forced_problem(rom, SPEED, 1.0, hb.GustHarmonics(1e-3), 3)
    x, _ = hb.solve_forced(p, 2 * np.pi * 10.0)
    X = x.reshape(-1, rom.n_modes)
    expected = transfer(rom, 10.0, 1e-3, eq.q)
    np.testing.assert_allclose(X[1] - 1j * X[2], expected, rtol=0, atol=1e-5 * abs(expected).max())
    np.testing.assert_allclose(X[0], eq.q, rtol=1e-5)


def test_symmetric_plate_has_no_even_harmonics_at_zero_incidence(rom):
    # alpha0 = 0: F_N is odd in q, so the periodic response to a sine gust has only odd
    # harmonics (half-wave symmetry); even ones vanish to round-off.
    p = hb.forced_problem(rom, SPEED, 0.0, hb.GustHarmonics(0.75), 5)
    x, _ = hb.solve_forced(p, 2 * np.pi * 10.0)
    X = x.reshape(-1, rom.n_modes)
    odd = np.abs(X[1:3]).max()
    assert np.abs(X[0]).max() < 1e-12 * odd and np.abs(X[3:5]).max() < 1e-12 * odd
    assert np.abs(X[5:7]).max() > 1e-3 * odd  # the third harmonic is really there


@pytest.mark.parametrize("alpha0_deg, frequency", [(0.0, 10.0), (1.0, 14.0)])
def test_stable_point_agrees_with_the_settled_march(rom, alpha0_deg, frequency):
    # Issue 11: within 1 % away from folds.  HB with the converged H (7 here) differs from
    # H + 2 by < 0.1 %; the march RMS is a sampled RMS over a window of whole gust periods
    # but not whole steps (error << 0.1 % over 5 s).
    p = hb.forced_problem(rom, SPEED, alpha0_deg, hb.GustHarmonics(0.75), 7)
    x, _ = hb.solve_forced(p, 2 * np.pi * frequency)
    tip = hb._tip(rom)
    rms = hb.tip_statistics(x.reshape(-1, rom.n_modes), tip)[1]
    r = simulate(rom, SPEED, alpha0_deg, Harmonic(amplitude_deg=0.75, frequency=frequency), 6.0)
    assert r.settled
    assert rms == pytest.approx(r.tip.rms_deflection_m, rel=0.01)


def test_hill_multipliers_of_a_linear_system_are_the_eigenvalues_of_phi(model):
    # Without F_N the Hill matrix is block diagonal; the central block is Phi itself.
    lin = model.system("rom", nonlinear=False)
    res = floquet.hill_stability(lin, SPEED, 2 * np.pi * 10.0, np.zeros((7, lin.n_modes)))
    z = np.linalg.eigvals(lin.transition_matrix(SPEED))
    np.testing.assert_allclose(np.sort(np.abs(res.multipliers)), np.sort(np.abs(z)), rtol=1e-10)


def test_hill_agrees_with_the_exact_one_period_map(rom):
    # When the period is a whole number N of steps the sampled map over one period is the
    # product of the N linearized step maps (an independent, truncation-free computation
    # about the same orbit).  f = 1 / (64 dt) = 12.30 Hz lies on the resonant branch at
    # 0.75 deg.  Hill with H_s = H + 3 matches the per-step |mu| to 1e-4 (its
    # truncation error seen against H_s = H + 5 is 1e-5).
    dt = rom.blocks(SPEED).dt
    N = 64
    f = 1.0 / (N * dt)
    H = 5
    p = hb.forced_problem(rom, SPEED, 0.0, hb.GustHarmonics(0.75), H)
    x, _ = hb.solve_forced(p, 2 * np.pi * f)
    X = x.reshape(-1, rom.n_modes)
    E0, A0, _ = floquet._matrices(rom, SPEED)
    n = rom.n_modes
    th = 2 * np.pi * np.arange(N + 1) / N
    basis = np.stack([np.ones(N + 1)] + [g(k * th) for k in range(1, H + 1)
                                         for g in (np.cos, np.sin)], axis=1)
    J = rom.structure.cubic.jacobian(basis @ X)
    M = np.eye(E0.shape[0])
    for j in range(N):
        E, A = E0.copy(), A0.copy()
        E[-n:, -n:] += 0.5 * J[j + 1]
        A[-n:, -n:] -= 0.5 * J[j]
        M = np.linalg.solve(E, A @ M)
    exact = np.abs(np.linalg.eigvals(M)).max() ** (1.0 / N)
    res = floquet.hill_stability(rom, SPEED, 2 * np.pi * f, X)
    assert res.max_abs == pytest.approx(exact, abs=1e-4)


def test_monodromy_of_a_linear_system_is_the_eigenvalues_of_phi(model):
    # Without F_N every step map is Phi itself: the monodromy's multipliers are eig(Phi).
    lin = model.system("rom", nonlinear=False)
    res = floquet.monodromy_stability(lin, SPEED, 2 * np.pi * 10.0, np.zeros((7, lin.n_modes)))
    z = np.linalg.eigvals(lin.transition_matrix(SPEED))
    np.testing.assert_allclose(np.sort(np.abs(res.multipliers)), np.sort(np.abs(z)), rtol=1e-10)
    assert res.method == "monodromy" and res.max_abs == pytest.approx(np.abs(z).max(), rel=1e-12)


def test_monodromy_steps_cover_whole_periods():
    # 64 steps a period exactly: one period, no phase left over.  T / dt = 64.3: p = 10
    # periods are 643 steps exactly.  An irrational T / dt: the phase miss per step is
    # within the bound asked for (the rational approximations of T / dt reach it).
    assert floquet.monodromy_steps(64.0) == (64, 0.0)
    N, delta = floquet.monodromy_steps(64.3)
    assert N == 643 and abs(delta) < 1e-12
    for tol in (1e-4, 1e-6):
        N, delta = floquet.monodromy_steps(20 * np.pi, tol=tol)
        p = round(N / (20 * np.pi))
        assert abs(delta - 2 * np.pi * (N / (20 * np.pi) - p)) < 1e-12
        assert abs(delta) / N <= tol


def test_monodromy_equals_the_exact_one_period_map(rom):
    # The same orbit as test_hill_agrees_with_the_exact_one_period_map (f = 1 / (64 dt)):
    # there the product over one period is exact, and the monodromy forms it (block
    # elimination of the structural rows, rescaled product) to round-off.
    dt = rom.blocks(SPEED).dt
    f = 1.0 / (64 * dt)
    p = hb.forced_problem(rom, SPEED, 0.0, hb.GustHarmonics(0.75), 5)
    x, _ = hb.solve_forced(p, 2 * np.pi * f)
    X = x.reshape(-1, rom.n_modes)
    exact = np.abs(np.linalg.eigvals(_period_map(rom, X))).max() ** (1.0 / 64)
    res = floquet.monodromy_stability(rom, SPEED, 2 * np.pi * f, X)
    assert res.steps == 64
    assert res.max_abs == pytest.approx(exact, rel=1e-10)


def _period_map(rom, X):
    """The one-period map of the orbit X (64 steps a period), one full step at a time."""
    E0, A0, _ = floquet._matrices(rom, SPEED)
    n = rom.n_modes
    J = rom.structure.cubic.jacobian(hb_basis(5, 2 * np.pi * np.arange(65) / 64) @ X)
    M = np.eye(E0.shape[0])
    for j in range(64):
        E, A = E0.copy(), A0.copy()
        E[-n:, -n:] += 0.5 * J[j + 1]
        A[-n:, -n:] -= 0.5 * J[j]
        M = np.linalg.solve(E, A @ M)
    return M


def test_a_longer_monodromy_extends_the_shorter_one_in_blocks(rom):
    # The product is formed in blocks of maps, each multiplied pairwise, and a longer
    # product (a finer phase bound) continues the shorter one.  On the orbit of 64 steps
    # a period, 3 periods in blocks of 50 steps (odd lengths at the pairwise rounds),
    # after 64 steps asked first, are the one-period map cubed: the same multipliers.
    dt = rom.blocks(SPEED).dt
    f = 1.0 / (64 * dt)
    p = hb.forced_problem(rom, SPEED, 0.0, hb.GustHarmonics(0.75), 5)
    X = hb.solve_forced(p, 2 * np.pi * f)[0].reshape(-1, rom.n_modes)
    exact = np.sort(np.abs(np.linalg.eigvals(_period_map(rom, X)))) ** (1.0 / 64)
    product = floquet._Monodromy(rom, floquet._step_parts(rom, SPEED), 2 * np.pi * f, X,
                                 block=50)
    one = np.sort(np.abs(product.multipliers(64)))
    three = np.sort(np.abs(product.multipliers(192)))
    # a multiplier whose |mu|^N is a share r of the largest one's carries round-off of
    # about 1e-16 / r in |mu|^N (the monodromy_stability docstring): the comparison to
    # 1e-10 is of those with r above 1e-6 over the 192 steps, the largest among them
    resolved = exact ** 192 > 1e-6 * exact.max() ** 192
    assert resolved.sum() >= 4
    np.testing.assert_allclose(one[resolved], exact[resolved], rtol=1e-10)
    np.testing.assert_allclose(three[resolved], exact[resolved], rtol=1e-10)
    with pytest.raises(ValueError):
        product.multipliers(100)


def test_a_monodromy_of_a_non_finite_orbit_is_not_stable(rom):
    # An orbit with a NaN coefficient (a failed solve passed on) has no multipliers: NaN,
    # and the point is not labelled stable (the product's rescaling must not turn the NaN
    # into a zero product, which would read as decaying).
    dt = rom.blocks(SPEED).dt
    X = np.zeros((11, rom.n_modes))
    X[1, 0] = np.nan
    res = floquet.monodromy_stability(rom, SPEED, 2 * np.pi / (64 * dt), X)
    assert np.isnan(res.max_abs) and not res.stable and np.all(np.isnan(res.multipliers))


def hb_basis(H, theta):
    """The columns 1, cos k theta, sin k theta written out (independent of fourier.basis_at)."""
    return np.stack([np.ones(theta.size)] + [g(k * theta) for k in range(1, H + 1)
                                             for g in (np.cos, np.sin)], axis=1)


def test_monodromy_is_the_limit_of_hills_method(rom, fold_curve):
    # Hill's method converges in its harmonics H_s; the monodromy truncates none.  On the
    # fold curve (H = 5), at the points where Hill's H_s = H + 1 is furthest off, the
    # monodromy with a tight phase bound (1e-8) lies within Hill's last step of
    # convergence (H_s = 15 to 21) of Hill's H_s = 21, and the default (bound 1e-5, error
    # measured up to 15 times the bound) within 1.5e-4; Hill's H_s = 6 is off by up to 2.5e-3
    # there, so this test tells the two apart.
    X, f = fold_curve.coefficients, fold_curve.frequency_hz
    w = 2 * np.pi * f
    off = [abs(floquet.hill_stability(rom, SPEED, w[i], X[i]).max_abs
               - fold_curve.max_multiplier[i]) if np.isfinite(fold_curve.max_multiplier[i])
           else 0.0 for i in range(len(X))]
    worst = np.argsort(off)[-3:]
    assert max(off) > 5e-4  # the test points are where the truncation matters
    for i in worst:
        h15, h21 = (floquet.hill_stability(rom, SPEED, w[i], X[i], hill_harmonics=k).max_abs
                    for k in (15, 21))
        tight = floquet.monodromy_stability(rom, SPEED, w[i], X[i], tol=1e-8,
                                            max_steps=200000).max_abs
        default = floquet.monodromy_stability(rom, SPEED, w[i], X[i]).max_abs
        assert abs(tight - h21) <= max(abs(h21 - h15), 2e-6)
        assert abs(default - h21) <= 1.5e-4


def test_stability_labels_equal_hills_where_hill_is_converged(rom, fold_curve):
    # The fold curve labelled by Hill's method (H_s = H + 1, the earlier default): the same
    # folds, and the same stable / unstable labels wherever Hill's verdict is the one it
    # converges to (Hill at H_s = 3 H); a label that differs is Hill's truncation.
    hill = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, n_harmonics=5,
                                    stability_method="hill")
    assert hill.stability_method == "hill" and hill.to_dict()["stability_method"] == "hill"
    assert hill.folds == fold_curve.folds
    differ = np.flatnonzero(hill.stable != fold_curve.stable)
    assert differ.size <= 2
    for i in differ:
        converged = floquet.hill_stability(rom, SPEED, 2 * np.pi * hill.frequency_hz[i],
                                           hill.coefficients[i], hill_harmonics=15)
        assert converged.stable == fold_curve.stable[i]
    with pytest.raises(CaseError, match="stability_method must be 'monodromy' or 'hill'"):
        hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, stability_method="floquet")


@pytest.mark.slow
@pytest.mark.parametrize("speed, alpha0_deg, at_most", [(20.0, 0.0, 1), (20.0, 1.0, 0),
                                                       (30.0, 0.0, 1), (30.0, 2.0, 3)])
def test_reference_curve_labels_equal_hills_where_hill_is_converged(rom, speed, alpha0_deg,
                                                                    at_most):
    # F3's harmonic-balance curves (2-25 Hz, 0.75 deg; H by the criterion: 5, 13, 15, 9)
    # labelled both ways: the same points and folds; every label that differs (one at
    # 12.438 Hz at 20 m/s; at 30 m/s one at 12.000 Hz, between two folds 3e-4 Hz apart,
    # and three at 18.96-18.98 Hz between the folds at 18.87 and 19.01 Hz, where a
    # saddle-node makes the branch unstable and Hill at H + 1 says stable) is Hill's
    # truncation at H_s = H + 1, shown by Hill at H_s = 2 H + 3.
    from aeroplate.studies.figures import GUST_DEG, HB_STOP_HZ
    mono, hill = (hb.frequency_response_hb(rom, speed, alpha0_deg, 2.0, HB_STOP_HZ,
                                           amplitude_deg=GUST_DEG, stability_method=m)
                  for m in ("monodromy", "hill"))
    np.testing.assert_array_equal(mono.frequency_hz, hill.frequency_hz)
    assert mono.folds == hill.folds
    differ = np.flatnonzero(mono.stable != hill.stable)
    assert differ.size <= at_most
    for i in differ:
        converged = floquet.hill_stability(rom, speed, 2 * np.pi * mono.frequency_hz[i],
                                           mono.coefficients[i],
                                           hill_harmonics=2 * mono.harmonics + 3)
        assert converged.stable == mono.stable[i]


def _march_from_orbit(rom, frequency, X, periods):
    q, v, a = hb.periodic_state(rom, SPEED, 0.0, frequency, X, hb.GustHarmonics(0.75))
    dt = rom.blocks(SPEED).dt
    MarchState = type(rom.march(SPEED, 0.0, dt).final_state)  # the march's own state type
    duration = periods / frequency
    n_steps = int(round(duration / dt))
    t = np.arange(n_steps + 1) * dt
    x = rom.lattice.layout.collocation_x
    # the gust has reached the whole wing after max(x) / U: start a whole number of gust
    # periods later, where the gust phase is again zero
    t0 = np.ceil(x.max() / SPEED * frequency) / frequency
    wg = Harmonic(amplitude_deg=0.75, frequency=frequency).normalwash(x, t0 + t, SPEED)
    run = rom.march(SPEED, 0.0, duration, state=MarchState(q, v, a), gust_normalwash=wg)
    Hn = (X.shape[0] - 1) // 2
    th = 2 * np.pi * frequency * t
    basis = np.stack([np.ones_like(th)] + [g(k * th) for k in range(1, Hn + 1)
                                           for g in (np.cos, np.sin)], axis=1)
    tip = hb._tip(rom)
    dev = np.abs(run.q @ tip - basis @ X @ tip) / rom.structure.thickness
    return dev


def _early_late(dev, frequency, dt, periods=5):
    n = int(round(periods / (frequency * dt)))
    return dev[:n].max(), dev[-n:].max()


def test_march_started_on_a_stable_orbit_stays_on_it(rom, fold_curve):
    # Started on the HB orbit the march is off the exact discrete orbit by the truncation
    # error (< 0.1 % at H), which excites a decaying transient: the deviation must not grow.
    i = int(np.argmin(np.abs(fold_curve.frequency_hz - 12.0)))
    assert fold_curve.stable[i]
    f = fold_curve.frequency_hz[i]
    dev = _march_from_orbit(rom, f, fold_curve.coefficients[i], 60)
    early, late = _early_late(dev, f, rom.blocks(SPEED).dt)
    print("stable", early, late)
    assert late < 1.5 * early


def test_unstable_point_marched_leaves_the_branch(rom, fold_curve):
    # A point between the two folds is unstable (Hill: |mu| > 1 per step): the same march,
    # started on it, departs: the deviation grows far beyond its initial transient.
    unstable = np.flatnonzero(~fold_curve.stable)
    assert unstable.size > 0
    i = int(unstable[unstable.size // 2])
    f = fold_curve.frequency_hz[i]
    dev = _march_from_orbit(rom, f, fold_curve.coefficients[i], 60)
    early, late = _early_late(dev, f, rom.blocks(SPEED).dt)
    print("unstable", early, late)
    assert late > 5 * early


def test_folds_bound_the_unstable_segment(fold_curve):
    # A saddle-node changes stability: the unstable points lie between the located folds,
    # whose frequencies are where the curve turns (extremes of f along the middle segment).
    assert len(fold_curve.folds) == 2
    f_fold = sorted(f for f, _ in fold_curve.folds)
    fu = fold_curve.frequency_hz[~fold_curve.stable]
    assert f_fold[0] - 1e-6 <= fu.min() and fu.max() <= f_fold[1] + 1e-6


def test_curve_dictionary_is_the_cli_contract(fold_curve):
    d = fold_curve.to_dict()
    # the contract's keys, and the labels of the model that every analysis result carries
    assert set(d) == {"method", "harmonics", "points", "folds", "peak_frequency_hz", "aero",
                      "condensation", "condensation_note", "lattice", "package_version",
                      "model_choices", "warnings", "status", "completed", "message",
                      "harmonics_converged", "steps", "convergence", "stability_method"}
    assert d["stability_method"] == "monodromy"  # the default
    assert d["method"] == "hb" and d["harmonics"] == fold_curve.harmonics
    # the 11.8-12.8 Hz curve covers its range; H = 5 is fixed there and the criterion's
    # verdict is reported, not imposed
    assert (d["status"], d["completed"], d["message"]) == ("completed", True, "completed")
    assert d["steps"] == len(d["points"]) - 1
    assert d["harmonics_converged"] == d["convergence"]["converged"]
    assert set(d["points"][0]) == {"frequency_hz", "rms_deflection_over_thickness", "stable"}
    assert set(d["folds"][0]) == {"frequency_hz", "rms_deflection_over_thickness"}
    json.dumps(d)


def test_bad_input_is_rejected(rom):
    with pytest.raises(CaseError, match="f_start"):
        hb.frequency_response_hb(rom, SPEED, 0.0, -1.0, 10.0)
    with pytest.raises(CaseError, match="n_harmonics"):
        hb.frequency_response_hb(rom, SPEED, 0.0, 4.0, 10.0, n_harmonics=0)
    with pytest.raises(CaseError, match="Harmonic"):
        hb.gust_harmonics(object())


def test_curve_without_stability_says_unknown(rom):
    c = hb.frequency_response_hb(rom, SPEED, 0.0, 5.0, 6.0, n_harmonics=5, stability=False)
    assert all(p["stable"] is None for p in c.to_dict()["points"])


def test_lco_amplitude_grows_as_the_square_root_of_the_speed_excess(rom, tmp_path):
    # Normal form of a supercritical Hopf (Neimark-Sacker) bifurcation: amplitude^2 is
    # proportional to U - U_c near the onset, with an O(U - U_c) relative correction
    # (about 1 m/s above a 38.7-m/s onset: a few per cent), and the frequency tends to the
    # critical eigenvalue's.  The onset itself comes from the linearized eigenvalues.
    b = hb.lco_branch_hb(rom, 0.0, 40.5)
    # the onset, bisected to 1e-4 m/s on |z| = 1, is the flutter scan's modes 1-3 onset of
    # this configuration (the regression pin 38.694 m/s, 22.75 Hz; bisected to 0.01 m/s)
    assert b.onset_speed == pytest.approx(38.694, abs=0.02)
    assert b.onset_frequency_hz == pytest.approx(22.75, abs=0.2)
    du = b.speed[:3] - b.onset_speed
    ratio = b.rms_deflection_over_thickness[:3] ** 2 / du
    assert np.ptp(ratio) < 0.05 * ratio.mean()
    assert b.frequency_hz[0] == pytest.approx(b.onset_frequency_hz, rel=0.01)
    assert b.stable.all()
    d = b.to_dict()
    json.dumps(d)
    assert set(d["points"][0]) == {"speed_m_s", "rms_deflection_over_thickness", "frequency_hz",
                                   "stable"}
    # the branch as NetCDF, reopened: its points, units and provenance (the case TOML)
    import xarray as xr

    from aeroplate import Case
    b.to_xarray().to_netcdf(tmp_path / "branch.nc", engine="h5netcdf")
    with xr.open_dataset(tmp_path / "branch.nc", engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["speed"].values, b.speed)
        np.testing.assert_array_equal(ds["stable"].values, b.stable.astype(int))
        assert ds["speed"].attrs["units"] == "m/s" and ds.attrs["onset_speed_m_s"] == b.onset_speed
        assert Case.from_toml_string(ds.attrs["case_toml"]) == rom.case


@pytest.mark.slow
def test_full_order_linear_limit_equals_the_transfer_function(model):
    # Full-order lattice (645 vortices): the Schur-based elimination against Phi.
    lin = model.system("full", nonlinear=False)
    p = hb.forced_problem(lin, SPEED, 0.0, hb.GustHarmonics(0.5), 1)
    x, _ = hb.solve_forced(p, 2 * np.pi * 9.0)
    X = x.reshape(-1, lin.n_modes)
    expected = transfer(lin, 9.0, 0.5)
    np.testing.assert_allclose(X[1] - 1j * X[2], expected, rtol=0, atol=1e-8 * abs(expected).max())


@pytest.mark.slow
def test_full_order_periodic_response_is_close_to_the_rom(model, rom):
    # The study ROM rule is stated to be within 2 % of the full-order lattice
    # (studies.figures.study_case); the nonlinear periodic response keeps that.
    full = model.system("full")
    out = []
    for s in (rom, full):
        p = hb.forced_problem(s, SPEED, 0.0, hb.GustHarmonics(0.75), 5)
        x, _ = hb.solve_forced(p, 2 * np.pi * 10.0)
        out.append(hb.tip_statistics(x.reshape(-1, s.n_modes), hb._tip(s))[1])
    assert out[1] == pytest.approx(out[0], rel=0.02)


@pytest.mark.slow
def test_lco_branch_agrees_with_the_march(rom):
    # Beyond the flutter onset the march from the perturbed equilibrium settles on the LCO;
    # its amplitude agrees with the HB branch within 1 % once settled.
    b = hb.lco_branch_hb(rom, 0.0, 43.0)
    assert b.onset_speed < 43.0 and b.stable.all()
    lc = limit_cycle(rom, 43.0, 0.0, duration=12.0)
    expected = np.interp(43.0, b.speed, b.rms_deflection_over_thickness)
    assert lc.rms_tip_deflection_over_thickness == pytest.approx(expected, rel=0.01)
    assert lc.frequency_hz == pytest.approx(np.interp(43.0, b.speed, b.frequency_hz), rel=0.01)


@pytest.mark.slow
def test_stepping_jumps_lie_within_one_step_of_the_folds(rom, fold_curve):
    # Issue 11: the up- and down-stepping march (aeroplate.studies.frequency_response, each
    # run from the previous end state) jumps between the two stable branches; the jump lies
    # within one frequency step of a located fold.
    from aeroplate.studies import frequency_response

    # The grid starts at 12.1 Hz: from 12.0 to 12.1 Hz the upper branch itself falls by
    # 0.12 h per step, as steep as the jump of the phase-continuous stepping, whose 3-s runs
    # end mid-transition at 12.4 Hz (critical slowing down next to a fold) and so spread the
    # jump over two steps (measured: 0.956, 1.024, 1.136 h at 12.5, 12.4, 12.3 Hz down).
    step = 0.1
    f = np.round(np.arange(12.1, 12.81, step), 3)
    folds = np.array([fd for fd, _ in fold_curve.folds])
    for direction in ("up", "down"):
        ds = frequency_response(rom, SPEED, 0.0, f, direction, duration=3.0)
        fr = np.asarray(getattr(ds.frequency, "values", ds.frequency))
        r = np.asarray(getattr(ds.rms_deflection_over_thickness, "values",
                               ds.rms_deflection_over_thickness))
        jump = int(np.argmax(np.abs(np.diff(r))))
        where = 0.5 * (fr[jump] + fr[jump + 1])
        assert np.min(np.abs(folds - where)) <= step


def test_stability_along_recovers_every_verdict_from_a_subset():
    # A synthetic branch: a fold between points 29 and 30 and a non-fold change at 71;
    # labelling from segment ends, every 10th point and bisection reproduces the verdicts
    # of evaluating every point.
    truth = np.ones(100, dtype=bool)
    truth[30:50] = False  # unstable from the fold at 29|30 to the fold at 49|50
    truth[71:] = False    # e.g. a secondary bifurcation at 70|71
    calls = []

    def evaluate(i):
        calls.append(i)
        return floquet.FloquetResult(np.array([1.0]), 0.5 if truth[i] else 1.5, 0.0,
                                     bool(truth[i]), 0)

    stable, _, done = floquet.stability_along(evaluate, 100, breaks=[29, 49], stride=10)
    np.testing.assert_array_equal(stable, truth)
    assert len(set(calls)) < 40


def test_stability_along_on_threads_equals_one_thread_and_a_real_curve(rom, fold_curve):
    # The first evaluations run on worker threads; the verdicts and the multipliers must not
    # depend on the number of workers (same evaluations, stored by index), for a synthetic
    # branch and for Hill's method along the fold curve.
    # Three changes that are not folds (32|33, 40|41, 49|50) are bisected in the same
    # rounds; every one must still be found, through the same points.
    truth = np.ones(60, dtype=bool)
    truth[17:33] = False
    truth[41:50] = False

    def evaluate(i):
        return floquet.FloquetResult(np.array([1.0]), 0.5 + i / 100, 0.0, bool(truth[i]), 0)

    one = floquet.stability_along(evaluate, 60, breaks=[16], stride=7, workers=1)
    two = floquet.stability_along(evaluate, 60, breaks=[16], stride=7, workers=3)
    np.testing.assert_array_equal(one[0], truth)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a, b)
    X = fold_curve.coefficients
    w = 2 * np.pi * fold_curve.frequency_hz

    def hill(i):
        return floquet.hill_stability(rom, SPEED, w[i], X[i])

    breaks = [int(np.argmin(np.abs(fold_curve.frequency_hz - f))) for f, _ in fold_curve.folds]
    one = floquet.stability_along(hill, len(X), breaks, stride=10, workers=1)
    two = floquet.stability_along(hill, len(X), breaks, stride=10, workers=2)
    np.testing.assert_array_equal(one[0], two[0])
    np.testing.assert_array_equal(one[1], two[1])  # NaN where not evaluated, in both


def test_curves_together_equal_each_alone_and_a_failure_stops_only_its_own(rom, fold_curve,
                                                                         monkeypatch):
    # frequency_responses_hb continues each curve while the previous one's stability
    # runs on a background thread: each curve must be what frequency_response_hb gives alone
    # (the same calls on the same inputs), point for point and verdict for verdict.
    conditions = [(SPEED, 0.0), (SPEED, 0.5)]
    alone = hb.frequency_response_hb(rom, SPEED, 0.5, 11.8, 12.8, n_harmonics=5)
    together = hb.frequency_responses_hb(rom, conditions, 11.8, 12.8, n_harmonics=5)
    for a, b in zip((fold_curve, alone), together):
        assert isinstance(b, hb.PeriodicCurve)
        assert a.to_dict() == b.to_dict()
        np.testing.assert_array_equal(a.coefficients, b.coefficients)
        np.testing.assert_array_equal(a.max_multiplier, b.max_multiplier)
    assert not together[0].stable.all()  # the fold curve's unstable segment is there
    # a curve whose stability fails is reported as its error; the next one still runs
    real = floquet.monodromy_stability

    def failing(system, speed, omega, X, *a, **k):
        if np.abs(X[0]).max() < 1e-12 * np.abs(X).max():  # alpha0 = 0: no mean deflection
            raise ConvergenceError("stability test failure")
        return real(system, speed, omega, X, *a, **k)

    monkeypatch.setattr(floquet, "monodromy_stability", failing)
    out = hb.frequency_responses_hb(rom, conditions, 11.8, 12.8, n_harmonics=5)
    assert isinstance(out[0], ConvergenceError) and "stability test failure" in str(out[0])
    assert out[1].to_dict() == alone.to_dict()
    out = hb.frequency_responses_hb(rom, [(SPEED, 0.0), (SPEED, 0.5)], 12.0, 12.8,
                                    n_harmonics=5, stability=False)
    assert all(isinstance(c, hb.PeriodicCurve) and not c.stability_computed for c in out)
    with pytest.raises(CaseError, match="unknown harmonic-balance option"):
        hb.frequency_responses_hb(rom, conditions, 11.8, 12.8, harmonics=5)
    # bad inputs of one curve are that curve's error; a malformed condition stops the call
    bad = hb.frequency_responses_hb(rom, [(SPEED, float("nan")), (-1.0, 0.0)], 11.8, 12.8)
    assert isinstance(bad[0], CaseError)
    assert "alpha0_deg must be a finite angle of attack" in str(bad[0])
    assert isinstance(bad[1], CaseError) and "speed must be a positive number" in str(bad[1])
    with pytest.raises(CaseError, match=r"conditions must be \(speed m/s, alpha0 deg\) pairs"):
        hb.frequency_responses_hb(rom, [SPEED], 11.8, 12.8)


def test_forcing_harmonics_only_equal_the_whole_blocks(rom):
    # harmonic_blocks(n_forcing=F) forms B_k only for k < F and L_k from precomputed
    # (m, n) products: the same numbers as all blocks, to round-off (a reassociated product).
    ops = hb.discrete_operators(rom, SPEED)
    L, B, dL, dB = ops.harmonic_blocks(2 * np.pi * 13.0, 7, derivative=True)
    Lf, Bf, dLf, dBf = ops.harmonic_blocks(2 * np.pi * 13.0, 7, derivative=True, n_forcing=3)
    assert Bf.shape[0] == 3 and dBf.shape[0] == 3
    for full, part in ((L, Lf), (dL, dLf), (B[:3], Bf), (dB[:3], dBf)):
        np.testing.assert_allclose(part, full, rtol=0, atol=1e-13 * np.abs(full).max())
    # and against the direct resolvent Ra (z I - Pa)^-1 (z Gn + Gc) of the state-space
    b, z = rom.blocks(SPEED), np.exp(1j * 2 * np.pi * 13.0 * ops.dt)
    aero = rom.aero
    T = np.linalg.solve(z * np.eye(aero.Pa.shape[0]) - aero.Pa, z * aero.Gn + aero.Gc)
    c = 0.5 * (z + 1)
    Bref = (ops.Ra @ T + z * b.Qn + b.Qc) / c
    np.testing.assert_allclose(Bf[1], Bref, rtol=0, atol=1e-10 * np.abs(Bref).max())
    # L_k = [z H - Rq - Rv D - Ra T (Ev D + Eq)] / c with T from that direct resolvent
    # (harmonic_blocks never forms T Ev: it uses the precomputed (m, n) products)
    for k in (0, 1, 3, 7):
        zk = np.exp(1j * k * 2 * np.pi * 13.0 * ops.dt)
        D = (2.0 / ops.dt) * (zk - 1.0) / (zk + 1.0)
        Tk = np.linalg.solve(zk * np.eye(aero.Pa.shape[0]) - aero.Pa, zk * aero.Gn + aero.Gc)
        Lref = (zk * ops.H - ops.Rq - D * ops.Rv - ops.Ra @ Tk @ (D * b.Ev + b.Eq)) / (
            0.5 * (zk + 1.0))
        np.testing.assert_allclose(Lf[k], Lref, rtol=0, atol=1e-10 * np.abs(Lref).max())


def test_a_curve_beyond_the_time_steps_nyquist_frequency_is_refused(rom):
    # at 5 m/s the step is 5.08 ms (Nyquist 98.4 Hz): a 50-120 Hz curve is refused, as the
    # march refuses the gust, before any continuation
    with pytest.raises(CaseError, match=r"Nyquist frequency 98.4\d* Hz"):
        hb.frequency_response_hb(rom, 5.0, 0.0, 50.0, 120.0)


def test_a_curve_file_carries_its_case_and_version(rom, fold_curve, tmp_path):
    import xarray as xr

    from aeroplate import Case, __version__
    path = tmp_path / "curve.nc"
    fold_curve.to_xarray().to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        assert Case.from_toml_string(back.attrs["case_toml"]) == rom.case
        assert back.attrs["package_version"] == __version__
        np.testing.assert_array_equal(back["frequency"].values, fold_curve.frequency_hz)


def test_a_failed_harmonic_check_keeps_the_curve(rom, monkeypatch):
    # The H + 2 solve at the peak is made to fail: the check falls back on the whole H + 2
    # curve, whose peak RMS against the H curve's is the RMS change (computed here from the
    # two curves continued separately); when that fallback fails too, the continued curve
    # is kept (it covered its range) with the criterion reported as not verified.
    def fail(*args, **kwargs):
        raise ConvergenceError("injected")
    monkeypatch.setattr(hb.curves, "_raise_harmonics", fail)
    c = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, n_harmonics=5, stability=False)
    c7 = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, n_harmonics=7, stability=False)
    expected = abs(c7.rms_deflection_over_thickness.max() /
                   c.rms_deflection_over_thickness.max() - 1)
    assert c.completed and c.convergence.rms_change == pytest.approx(expected, rel=1e-9)
    assert c.steps == len(c.frequency_hz) - 1 + len(c7.frequency_hz) - 1
    monkeypatch.setattr(hb.curves, "_check_by_curve", lambda *args: None)
    c = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, stability=False)
    assert c.completed and c.status == "completed" and c.harmonics == 5
    assert not c.harmonics_converged and np.isnan(c.convergence.rms_change)
    assert any("not verified" in w and "injected" in w for w in c.warnings)
    d = c.to_dict()
    assert d["convergence"]["rms_change"] is None and d["harmonics_converged"] is False
    json.dumps(d, allow_nan=False)


def test_a_curve_that_stopped_short_is_not_continued_again_to_check_it(rom, monkeypatch):
    # A curve that stops short (here the step limit, a few steps before f_stop) whose
    # harmonic check fails at the peak and near it is not continued again from its start
    # with H + 2 over the range just to check it: it is kept, stopped, with its criterion
    # "not verified" and the reason.  (The one that covered its range is checked against
    # the whole H + 2 curve: test_a_failed_harmonic_check_keeps_the_curve.)
    from aeroplate.analyses.continuation import ContinuationSettings

    whole = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, n_harmonics=5,
                                     stability=False)
    assert whole.completed
    settings = ContinuationSettings(ds=0.1, ds_max=0.3, max_steps=whole.steps - 3,
                                    max_folds=20)

    def fail(*args, **kwargs):
        raise ConvergenceError("injected")

    def no_whole_curve(*args):
        raise AssertionError("the whole H + 2 curve was continued")

    monkeypatch.setattr(hb.curves, "_raise_harmonics", fail)
    monkeypatch.setattr(hb.curves, "_check_by_segment", lambda *args: None)
    monkeypatch.setattr(hb.curves, "_check_by_curve", no_whole_curve)
    c = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, stability=False,
                                 settings=settings)
    assert not c.completed and c.status == "stopped" and c.harmonics == 5
    assert c.frequency_hz.size == whole.frequency_hz.size - 3
    assert not c.harmonics_converged
    assert any("not verified" in w and "H = 5 stopped short" in w for w in c.warnings)


@pytest.mark.parametrize("f_start, f_stop", [(4.0, 14.0), (14.0, 4.0)])
def test_a_harmonic_check_that_fails_at_the_peak_is_made_near_it(rom, monkeypatch, f_start,
                                                                 f_stop):
    # The H + 2 solve at the peak is made to fail (injected): the check continues the H + 2
    # curve from below the peak through it, not over the whole range.  Its peak RMS is the
    # peak of the H + 2 curve continued over the whole range by itself, to within the
    # sampling of the two peaks: the largest RMS of the points of a curve lies within the
    # RMS difference to its lower neighbour of the curve's own maximum.  Up and down in
    # frequency; the segment's steps are counted in the curve's.
    from aeroplate.analyses import continuation
    real_raise, real_continue = hb.curves._raise_harmonics, continuation.continue_branch
    segments = []

    def raise_but_not_at_the_peak(*args, **kwargs):
        if "to" not in kwargs:  # the solve at the peak (the segment names its H)
            raise ConvergenceError("injected")
        return real_raise(*args, **kwargs)

    def continue_and_keep(*args, **kwargs):
        branch = real_continue(*args, **kwargs)
        segments.append(branch)
        return branch

    def no_whole_curve(*args):
        raise AssertionError("the whole H + 2 curve was continued")

    monkeypatch.setattr(hb.curves, "_raise_harmonics", raise_but_not_at_the_peak)
    monkeypatch.setattr(continuation, "continue_branch", continue_and_keep)
    monkeypatch.setattr(hb.curves, "_check_by_curve", no_whole_curve)
    c = hb.frequency_response_hb(rom, SPEED, 0.0, f_start, f_stop, n_harmonics=5,
                                 stability=False)
    monkeypatch.undo()
    c7 = hb.frequency_response_hb(rom, SPEED, 0.0, f_start, f_stop, n_harmonics=7,
                                  stability=False)
    segment = segments[-1]  # the curve at H = 5 first, then the segment at H = 7
    assert segment.message == "stopped by the amplitude limit"
    assert len(segment.points) < len(c7.frequency_hz) / 2
    assert c.steps == len(c.frequency_hz) - 1 + segment.steps
    h, xs, tip = rom.structure.thickness, hb.curves._coordinate_scale(rom), rom.tip_shape
    r_seg = np.array([hb.tip_statistics((p.x * xs).reshape(-1, rom.n_modes), tip)[1] / h
                      for p in segment.points])
    r7 = c7.rms_deflection_over_thickness

    def sampling(r):
        k = int(np.argmax(r))
        return r[k] - min(r[max(k - 1, 0)], r[min(k + 1, r.size - 1)])

    assert 0 < np.argmax(r_seg) < r_seg.size - 1
    assert abs(r_seg.max() - r7.max()) <= sampling(r_seg) + sampling(r7)
    r5 = c.rms_deflection_over_thickness.max()
    assert c.convergence.rms_change == pytest.approx(abs(r_seg.max() / r5 - 1), rel=1e-9)


def test_a_curve_reports_a_stage_per_continuation_and_for_its_stability(rom):
    # The stage lines of the command line (progress on stderr, issue 33): one per
    # continuation, named by its H, and one for the stability, naming its method and the
    # curve's points, in the order they ran.
    from aeroplate.runtime import reporting_stages
    stages = []
    with reporting_stages(lambda name, seconds: stages.append(name)):
        c = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8)
    runs = [s for s in stages if s.startswith("continuation with H = ")]
    assert runs[0] == "continuation with H = 5"
    assert runs[-1] == f"continuation with H = {c.harmonics}"
    assert stages[-1] == f"stability (monodromy) of {c.frequency_hz.size} points"


def test_a_stopped_curve_keeps_its_points_and_raises_for_status(rom):
    from aeroplate.analyses.continuation import ContinuationSettings
    from aeroplate.errors import StoppedError
    c = hb.frequency_response_hb(rom, SPEED, 0.0, 11.8, 12.8, n_harmonics=5, stability=False,
                                 settings=ContinuationSettings(ds=0.1, ds_max=0.3,
                                                               max_steps=3))
    assert (c.completed, c.status, c.steps, c.frequency_hz.size) == (False, "stopped", 3, 4)
    assert c.frequency_hz[-1] < 12.8 and "step limit" in c.message
    with pytest.raises(StoppedError) as info:
        c.raise_for_status()
    assert info.value.partial is c


def test_the_harmonic_check_corrects_across_the_tangent_at_a_fold(fold_curve, rom):
    # At a located fold the curve is vertical in frequency: the H + 2 point is found by the
    # corrector across the H curve's tangent (regular there), and lies within the harmonic
    # criterion's tolerance of the H point (the 11.8-12.8 Hz loop converges at H = 5, see
    # docs/harmonic-balance.md) and near its frequency.
    from aeroplate.analyses.continuation import BranchPoint, tangent
    fd = fold_curve.folds[0]
    i = int(np.argmin(np.abs(fold_curve.frequency_hz - fd[0])))
    xs = hb.curves._coordinate_scale(rom)
    job = hb.curves._CurveJob(rom, SPEED, 0.0, 11.8, 12.8, 0.75, 0.0, 0.0, 5, 1e-3, 1e-4, 15,
                              False, 10, None, None)
    p5 = hb.forced_problem(rom, SPEED, 0.0, hb.GustHarmonics(0.75), 5)
    x = fold_curve.coefficients[i].ravel()
    r, Jx, Jp = hb.curves._scaled_jacobian(p5, xs)(x / xs, fold_curve.frequency_hz[i])
    point = BranchPoint(x / xs, float(fold_curve.frequency_hz[i]), tangent(Jx, Jp, None), 0)
    x7, f7, _ = hb.curves._raise_harmonics(job, 5, point, xs)
    r7 = np.linalg.norm(hb.forced_problem(rom, SPEED, 0.0, hb.GustHarmonics(0.75), 7)
                        .jacobian(x7, 2 * np.pi * f7)[0])
    assert r7 < 1e-6 * np.linalg.norm(x7) and abs(f7 - point.p) < 0.05
