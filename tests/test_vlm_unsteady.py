"""Unsteady vortex lattice: Theodorsen, Wagner, Kelvin's theorem, the step algebra,
and insensitivity to the far-wake relaxation and the wake length.

References: T. Theodorsen, NACA Report 496 (1935), C(k) = H1(k) / (H1(k) + i H0(k))
(Hankel functions of the second kind); H. Wagner (1925) indicial lift, in R. T. Jones'
approximation phi(s) = 1 - 0.165 e^{-0.0455 s} - 0.335 e^{-0.3 s} (within about 1 %
of the exact function), s = 2 U t / c.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.special import hankel2

from aeroplate import Case
from aeroplate.aero import build_lattice, frequency_response, march, steady_circulation
from aeroplate.aero.sensitivity import sensitivity_table
from aeroplate.aero.vlm import dense_propagator, propagator
from aeroplate.case import Lattice
from aeroplate.geometry import Planform


def theodorsen(k):
    return hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))


def jones_wagner(s):
    return 1 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def rectangle(aspect_ratio, km, wake_chords, kn=8):
    pf = Planform(1.0, aspect_ratio / 2.0, 0.0)
    return build_lattice(pf, Lattice(chordwise_elements=km, spanwise_elements=kn,
                                     total_rows=km + wake_chords * km,
                                     load_point="quarter-chord"))


def root_section_response(lattice, k):
    """Root-strip lift for a uniform harmonic normal-wash (plunge), over its steady value."""
    root = lattice.layout.strip == 0
    w = np.ones(lattice.n_wing)
    km = round(1.0 / lattice.layout.dx)
    F = frequency_response(lattice, w, np.concatenate([[0.0], 2 * np.asarray(k) / km]))
    section = F[:, root].sum(axis=1)
    return section[1:] / section[0]


K = np.array([0.1, 0.2, 0.5, 1.0])


def test_plunge_response_approaches_theodorsen_as_the_span_grows():
    # Uniform normal-wash w = dh/dt / U: 2-D lift over its steady value is C(k) + i k/2
    # (circulatory plus apparent mass).  The root section of a rectangle (the
    # mid-span with the wall image) approaches it as the aspect ratio grows.
    errors = []
    for AR in (8, 32, 128):
        F = root_section_response(rectangle(AR, km=20, wake_chords=30), K)
        errors.append(np.abs(F / (theodorsen(K) + 0.5j * K) - 1))
    errors = np.array(errors)
    assert np.all(np.diff(errors, axis=0) < 0), errors
    # At AR 128 the remaining error is the time discretization, O(omega dt) =
    # O(2 k / km): below 4 % up to k = 1 at km = 20.
    assert np.all(errors[-1] < 0.04), errors[-1]


def test_plunge_response_converges_with_the_time_step():
    errs = [abs(root_section_response(rectangle(128, km=km, wake_chords=20), [1.0])[0] /
                (theodorsen(1.0) + 0.5j) - 1) for km in (10, 20, 40)]
    assert errs[0] > errs[1] > errs[2]
    assert 1.5 < errs[0] / errs[1] < 2.5  # first order in dt


def test_indicial_lift_approaches_wagner_as_the_span_grows():
    km = 20
    worst = []
    for AR in (8, 32, 128):
        lat = rectangle(AR, km=km, wake_chords=12)
        n = 10 * km
        w = -np.ones((n + 1, lat.n_wing))
        w[0] = 0.0  # at rest, then a unit step in incidence
        hist = march(lat, w, speed=1.0, air_density=1.0)
        root = lat.layout.strip == 0
        steady = steady_circulation(lat, -np.ones(lat.n_wing))[:lat.n_wing][root].sum()
        ratio = hist.element_loads[:, root].sum(axis=1) / (steady * lat.load_scale(1.0, 1.0))
        s = 2 * np.arange(n) / km  # semi-chords travelled since the step (half steps)
        sel = (s >= 2) & (s <= 20)
        worst.append(np.abs(ratio[sel] - jones_wagner(s[sel])).max())
    # Wagner: half the final lift at once (after the apparent-mass impulse of step 0)
    assert ratio[1] == pytest.approx(jones_wagner(s[1]), abs=0.05)
    assert worst[0] > worst[1] > worst[2] and worst[2] < 0.02, worst


def test_kelvin_total_circulation_is_conserved_but_for_the_relaxation():
    lat = build_lattice(Case.default().geometry.planform_shape(), Case.default().lattice)
    rng = np.random.default_rng(0)
    n = 200
    w = rng.normal(size=(n + 1, lat.n_wing)) * 0.01
    hist = march(lat, w, speed=20.0, air_density=1.225)
    G = hist.gamma
    total = G.sum(axis=1)
    last = G[:, lat.n_wing:].reshape(n + 1, lat.layout.n_strips, -1)[:, :, -1].sum(axis=1)
    beta = lat.wake_relaxation
    np.testing.assert_allclose(total[1:], total[:-1] - (1 - beta) * last[:-1],
                               atol=1e-13 * np.abs(G).max() * G.shape[1])


def test_structured_step_equals_the_dense_equations():
    lat = build_lattice(Case.default().geometry.planform_shape(), Case.default().lattice)
    prop = propagator(lat)
    P, G = dense_propagator(lat)
    rng = np.random.default_rng(2)
    gamma = rng.normal(size=lat.n_unknowns)
    w = rng.normal(size=lat.n_wing)
    new = prop.step(gamma, w)
    np.testing.assert_allclose(new, P @ gamma + G @ w, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(lat.A @ new + lat.B @ gamma, lat.T @ w, atol=1e-11)


def test_frequency_response_equals_the_dense_pencil_solve():
    lat = build_lattice(Case.default().geometry.planform_shape(), Case.default().lattice)
    w = np.random.default_rng(4).normal(size=lat.n_wing)
    for wdt in (0.0, 0.3, 1.1):
        z = np.exp(1j * wdt)
        gamma = np.linalg.solve(z * lat.A + lat.B, z * (lat.T @ w))
        dense = (z * lat.L2 + lat.L1) @ gamma * np.exp(-0.5j * wdt)
        np.testing.assert_allclose(frequency_response(lat, w, [wdt])[0], dense, rtol=1e-9,
                                   atol=1e-12 * np.abs(dense).max())


def test_march_reaches_the_steady_solution():
    case = Case.default()
    lat = build_lattice(case.geometry.planform_shape(), case.lattice)
    n = 3000  # the wake tail decays slowly (Wagner), and the far wake by beta^n
    w = -0.01 * np.ones((n + 1, lat.n_wing))
    hist = march(lat, w, speed=20.0, air_density=1.225)
    steady = steady_circulation(lat, w[0])
    assert hist.gamma[-1, :lat.n_wing] == pytest.approx(steady[:lat.n_wing], rel=1e-3)


def test_results_are_insensitive_to_the_wake_relaxation_and_length():
    # Steady loads do not depend on beta or kmm at all (legs to infinity); the
    # unsteady response at k = 0.3 and the indicial lift after two chords change by
    # less than 0.5 % over beta = 0.99-0.999 and by less than 1 % from kmm = 50 to 100.
    case = Case.default()
    base = dataclasses.replace(case.lattice, leading_edge="trimmed")
    table = sensitivity_table(case.geometry.planform_shape(), base, {
        "beta 0.99": {"wake_relaxation": 0.99}, "beta 0.999": {"wake_relaxation": 0.999},
        "kmm 100": {"total_rows": 100}})
    ref = table.pop("base")
    for name, m in table.items():
        assert m.lift_slope_per_rad == pytest.approx(ref.lift_slope_per_rad, rel=1e-12)
        tol = 0.01 if name.startswith("kmm") else 0.005
        assert m.harmonic_ratio == pytest.approx(ref.harmonic_ratio, rel=tol), name
        assert m.indicial_ratio == pytest.approx(ref.indicial_ratio, rel=tol), name
