"""The coupled aeroelastic system: ROM against full order, statics, stability, marching."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aeroplate import CaseError, ConvergenceError, DivergenceError, build
from aeroplate.aero import steady_circulation
from aeroplate.aero.rom import select_modes, wake_relaxation_cluster
from aeroplate.case import Case, Lattice
from aeroplate.analyses.flutter import flutter_scan, grid_check, stability

EXCLUDING = "slowest-excluding-wake-relaxation"


@pytest.fixture(scope="module")
def systems(default_model):
    m = default_model
    return {"full": m.system("full"),
            "all": m.system("rom", n_aero_modes=m.lattice.n_unknowns),
            "slowest": m.system("rom"),
            "excluding": m.system("rom", rule=EXCLUDING)}


def test_rom_with_all_modes_is_the_full_order_model(systems):
    # docs/model.md section 4: in the Schur basis the ROM with every mode kept equals the full
    # order to round-off: same linearized spectrum, same nonlinear time history.
    full, rom = systems["full"], systems["all"]
    eq = full.static(25.0, 1.0)
    zf = np.sort_complex(np.linalg.eigvals(full.transition_matrix(25.0, eq.q)))
    zr = np.sort_complex(np.linalg.eigvals(rom.transition_matrix(25.0, eq.q)))
    assert np.max(np.abs(np.abs(zf).max() - np.abs(zr).max())) < 1e-12
    pert = np.zeros(full.n_modes)
    pert[:2] = 1e-4
    a = full.march(25.0, 1.0, 0.1, initial=eq, perturbation=pert)
    b = rom.march(25.0, 1.0, 0.1, initial=eq, perturbation=pert)
    np.testing.assert_allclose(b.tip_deflection, a.tip_deflection, rtol=1e-10, atol=1e-14)


def test_schur_bases_are_biorthogonal_and_invariant(default_model, systems):
    rom = systems["excluding"].aero
    sp = default_model.aero_spectrum
    P = sp.Q @ sp.T @ sp.Q.T
    X, W, Z = rom.Xa, None, rom.Pa
    # recover W from Gn = W^T (G - S) is not possible; rebuild through the public path
    from aeroplate.aero.rom import reduce
    mask = select_modes(sp, default_model.lattice, 9, EXCLUDING)
    red = reduce(sp, mask, EXCLUDING)
    W = red.W
    np.testing.assert_allclose(W.T @ X, np.eye(9), atol=1e-8)
    np.testing.assert_allclose(P @ X, X @ Z, atol=1e-10)
    np.testing.assert_allclose(W.T @ P, Z @ W.T, atol=1e-8 * np.abs(W).max())
    assert red.sep > 1e-8  # a well-separated subspace: the projection is trustworthy


def test_selection_rules(default_model):
    sp, lat = default_model.aero_spectrum, default_model.lattice
    cluster = set(wake_relaxation_cluster(sp, lat).tolist())
    assert len(cluster) == lat.layout.n_strips
    assert np.allclose(sp.eigenvalues[list(cluster)], lat.wake_relaxation, atol=5e-3)
    for rule in ("slowest", EXCLUDING):
        for R in (3, 5, 9, 15):
            mask = select_modes(sp, lat, R, rule)
            assert mask.sum() == R
            z = sp.eigenvalues[mask]
            for v in z[np.abs(z.imag) > 0]:  # conjugate pairs together
                assert np.min(np.abs(z - np.conj(v))) < 1e-10
    slow = np.flatnonzero(select_modes(sp, lat, 9, "slowest"))
    assert set(slow.tolist()) <= cluster  # docs/limits.md: "slowest" keeps far-wake modes only
    excl = np.flatnonzero(select_modes(sp, lat, 9, EXCLUDING))
    assert not set(excl.tolist()) & cluster


def _onset_of_modes_1_3(system, lo=28.0, hi=44.0):
    sc = flutter_scan(system, 0.0, np.arange(lo, hi + 0.1, 2.0))
    return [b for b in sc.boundaries if b.branch == "modes 1-3" and b.kind == "onset"][0]


def test_rom_excluding_the_wake_cluster_is_within_two_percent_of_full_order(systems):
    # Issue: with the rule that skips the far-wake relaxation cluster, R_a = 9 gives the
    # modes 1-3 flutter speed within 2 % of the full order (measured: 1.6 %); the
    # reference rule is far off (it keeps almost no wake dynamics, docs/limits.md).
    full = _onset_of_modes_1_3(systems["full"])
    excl = _onset_of_modes_1_3(systems["excluding"])
    slow = _onset_of_modes_1_3(systems["slowest"], lo=10.0)
    assert abs(excl.speed / full.speed - 1) < 0.02, (excl.speed, full.speed)
    assert abs(excl.frequency_hz / full.frequency_hz - 1) < 0.03
    assert abs(slow.speed / full.speed - 1) > 0.2
    assert set(full.dominant_modes) <= {1, 2, 3}


def test_static_deflection_grows_with_incidence_and_speed(systems):
    sysm = systems["slowest"]
    tips = [[sysm.static(U, a).tip_deflection for a in (0.5, 1.0, 2.0)] for U in (10, 20, 30)]
    tips = np.array(tips)
    assert np.all(np.diff(tips, axis=0) > 0) and np.all(np.diff(tips, axis=1) > 0)
    assert sysm.static(20.0, 0.0).tip_deflection == pytest.approx(0.0, abs=1e-15)
    # Hardening: doubling alpha0 less than doubles the deflection.
    assert tips[1, 2] < 2 * tips[1, 1]


def test_linear_static_equals_an_independent_steady_solve(default_model):
    # With the nonlinear terms off the deflection is linear in alpha0 and solves
    # K q = Q(q): here Q is assembled column by column from steady lattice solves.
    m = default_model
    lin = m.system("rom", nonlinear=False)
    e1, e2 = lin.static(20.0, 1.0), lin.static(20.0, 2.0)
    np.testing.assert_allclose(e2.q, 2 * e1.q, rtol=1e-12)
    lat, cpl = m.lattice, m.coupling
    C1, C2 = cpl.force_matrices(lat, 20.0, m.case.air.density)
    n = m.structure.n_modes
    Eq = cpl.normalwash_matrix(20.0)[:, n:]

    def Q(w):
        return -(C1 + C2) @ steady_circulation(lat, w)

    A = np.column_stack([Q(Eq[:, k]) for k in range(n)])
    q = np.linalg.solve(np.diag(m.structure.omega**2) - A, Q(-np.radians(1.0) * np.ones(lat.n_wing)))
    np.testing.assert_allclose(e1.q, q, rtol=1e-9)


def test_low_speed_frequencies_and_aerodynamic_damping(systems, default_model):
    # docs/limits.md: only modes with f well below U / (pi dx) are resolved by dt = dx / U.
    # At 6 m/s mode 1 (7.47 Hz, omega dt = 0.2) is, and its aeroelastic frequency
    # lies within 3 % of the in-vacuo value (added air mass and the trapezoidal
    # rule's frequency compression, both small).  The aerodynamic damping of mode 1
    # is positive and of the order of the quasi-steady estimate
    # zeta_a = d11 / (2 omega_1), d11 the steady generalized force per unit q1'.
    m, sysm = default_model, systems["full"]
    s = m.structure
    U = 6.0
    p = stability(sysm, U, 0.0)
    dt = sysm.blocks(U).dt
    f = p.frequencies_hz()
    k = int(np.argmax(p.all_participation[:, 0] * (p.eigenvalues.imag > 0)))
    assert abs(f[k] / s.frequencies_hz[0] - 1) < 0.03
    z = p.eigenvalues[k]
    lam = np.log(z) / dt
    zeta = -lam.real / abs(lam)
    zeta_aero = zeta - s.damping_ratios[0]
    b = sysm.blocks(U)
    S = np.linalg.solve(m.lattice.A + m.lattice.B, m.lattice.T)
    d11 = ((b.C1 + b.C2) @ (S @ b.Ev))[0, 0]
    zeta_qs = d11 / (2 * s.omega[0])
    assert zeta_aero > 0 and zeta_qs > 0
    # The shed wake lags the circulation, so the unsteady in-phase damping lies below the
    # quasi-steady estimate (Theodorsen's F(k) < 1 in two dimensions); on this low
    # aspect-ratio plate the lag is mild: measured ratio 0.92 at 6 m/s.
    assert 0.8 < zeta_aero / zeta_qs < 1.0, (zeta_aero, zeta_qs)


def test_spurious_high_mode_branch_moves_with_the_grid_and_physical_one_converges():
    # docs/limits.md: with quarter-chord loads a mode 7-10 branch goes unstable at low
    # speed on the reference grid and moves away when the lattice is refined; the
    # modes 1-3 branch moves much less.  Checked on km = 10 vs 20 (fast).
    def scan(km):
        case = dataclasses.replace(Case.default(), lattice=Lattice(
            chordwise_elements=km, spanwise_elements=km, total_rows=round(50 * km / 15)))
        system = build(case).system("rom", rule=EXCLUDING)
        return flutter_scan(system, 0.0, np.arange(5.0, 45.1, 2.0))

    checks = grid_check(scan(10), scan(20), tolerance=0.3)
    high = [c for c in checks if c.boundary.branch == "modes 7+"]
    low = [c for c in checks if c.boundary.branch == "modes 1-3"]
    assert high and all(not c.grid_converged or abs(c.relative_shift) > 1.0 for c in high)
    assert low and all(c.grid_converged and 0 < c.relative_shift < 0.3 for c in low)


def test_limit_cycle_beyond_flutter(systems):
    from aeroplate.analyses.lco import limit_cycle
    sysm = systems["excluding"]
    below = limit_cycle(sysm, 30.0, 0.0, duration=1.5)
    above = limit_cycle(sysm, 38.0, 0.0, duration=3.0)
    assert below.growth < 0.9  # decays below the modes 1-3 boundary (34 m/s)
    assert abs(above.growth - 1) < 0.05  # settled on a limit cycle
    # A limit cycle just past a supercritical onset oscillates near the flutter frequency
    # (24.0 Hz at the 34 m/s onset); the amplitude is pinned in test_regression.py.
    assert above.frequency_hz == pytest.approx(24.0, rel=0.1)


def test_a_limit_cycle_amplitude_comes_from_a_settled_run_only(systems, default_model):
    # the README's first lco example: the default case at 38 m/s, past the modes 1-3 onset
    # (20.2 m/s, docs/flutter-branches.md), grows until Newton's method fails; its last-half
    # RMS (about 8 h) is not a limit cycle, and the unstable branch is named
    from aeroplate.analyses.lco import limit_cycle
    lc = limit_cycle(default_model.system("rom"), 38.0, 0.0, duration=4.0)
    assert lc.status == "stopped" and not lc.settled and lc.lco_rms_over_thickness is None
    lin = lc.linearization
    assert not lin.stable and lin.resolved and not lin.known_artifact
    assert set(lin.dominant_modes) <= {1, 2, 3} and lin.growth_rate_per_s > 0
    d = lc.to_dict()
    assert d["status"] == "stopped" and d["lco_rms_over_thickness"] is None
    assert d["summary"].startswith("no limit cycle") and "modes" in d["summary"]
    # below the excluding rule's modes 1-3 boundary (34 m/s) the run decays: no limit cycle
    # either (the quarter-chord mode-8 branch, unstable there, docs/limits.md section 1, is
    # named but resolved: omega dt < 1); above it, a settled run's RMS is the amplitude
    below = limit_cycle(systems["excluding"], 30.0, 0.0, duration=1.5)
    assert below.status == "decaying" and below.lco_rms_over_thickness is None
    assert below.linearization.dominant_modes == (8,) and below.linearization.resolved
    above = limit_cycle(systems["excluding"], 38.0, 0.0, duration=3.0)
    assert above.status == "settled" and above.linearization is None
    assert above.lco_rms_over_thickness == above.rms_tip_deflection_over_thickness > 0


def test_runaway_keeps_what_was_computed(systems, default_model):
    lin = default_model.system("rom", rule=EXCLUDING, nonlinear=False)
    pert = np.zeros(lin.n_modes)
    pert[1] = 1e-3
    with pytest.raises(DivergenceError) as err:
        lin.march(40.0, 0.0, 10.0, perturbation=pert, runaway_over_thickness=5.0)
    part = err.value.partial
    assert not part.completed and part.q.shape[0] > 10
    assert abs(part.tip_deflection[-1]) > 5.0 * default_model.structure.thickness
    assert np.all(np.isfinite(part.q))


@pytest.mark.parametrize("nonlinear", [True, False])
def test_compiled_march_equals_the_numpy_loop(default_model, nonlinear):
    sysm = default_model.system("rom", rule=EXCLUDING, nonlinear=nonlinear)
    pert = np.zeros(sysm.n_modes)
    pert[:3] = 2e-5  # about 0.2 h at the tip
    a = sysm.march(36.0, 1.0, 0.3, perturbation=pert, compiled=True)
    b = sysm.march(36.0, 1.0, 0.3, perturbation=pert, compiled=False)
    np.testing.assert_allclose(a.q, b.q, rtol=1e-9, atol=1e-12 * np.abs(b.q).max())
    # v' = 2 (q' - q) / dt - v amplifies round-off (explicit inverse vs LU solve)
    np.testing.assert_allclose(a.v, b.v, rtol=1e-9, atol=1e-10 * np.abs(b.v).max())


@pytest.mark.parametrize("call, words", [
    # the Python API refuses what the CLI refuses, naming the argument
    (lambda m: m.static(20.0, 45.0), ["alpha0_deg", "[-10, 10] deg", "45.0"]),
    (lambda m: m.static(20.0, "1"), ["alpha0_deg", "'1'"]),
    (lambda m: m.static(20.0, None), ["alpha0_deg", "None"]),
    (lambda m: m.static(20.0, float("nan")), ["alpha0_deg", "nan"]),
    (lambda m: m.simulate(10.0, 1.0, None, 0.5, transient_s=2.0),
     ["transient_s", "[0, duration = 0.5) s", "2.0"]),
    (lambda m: m.simulate(10.0, 1.0, None, float("nan")), ["duration", "nan"]),
    (lambda m: m.simulate(10.0, 1.0, None, "1.0"), ["duration", "'1.0'"]),
    (lambda m: m.simulate(10.0, 1.0, None, 0.2, state=np.zeros(3)), ["state", "MarchState"]),
    (lambda m: m.flutter([0.0], "5:10:0"), ["speeds", "step > 0", "'5:10:0'"]),
    (lambda m: m.flutter([0.0], (40.0, 5.0)), ["speeds must be ascending", "(40.0, 5.0)"]),
    (lambda m: m.flutter([0.0, 0.0], "5:10:1"), ["distinct angles"]),
    (lambda m: m.system("rom", nonlinear="no"), ["nonlinear", "'no'"]),
    (lambda m: m.system("rom", n_aero_modes=2.7), ["n_aero_modes", "2.7"]),
])
def test_bad_arguments_of_the_python_api_are_named(default_model, call, words):
    with pytest.raises(CaseError) as info:
        call(default_model)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_a_limit_cycle_beyond_static_divergence_says_so(default_model):
    # 60 m/s is past the static divergence of the default case: the static solve's own
    # error, not an AttributeError of reading its iterate as a march
    with pytest.raises(ConvergenceError, match="statically unstable"):
        default_model.limit_cycle(60.0, 0.0, 0.2)
