"""Normal-wash and generalized forces of the plate modes on the lattice.

Sign conventions of docs/model.md section 3.3: positive alpha0 and positive w_g give positive
lift and positive deflection; a plate bent nose-down loses lift.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aeroplate.aero import build_lattice, steady_circulation
from aeroplate.aero.coupling import (coupling, gust_normalwash, shapes_on_lattice_points,
                                     steady_normalwash)
from aeroplate.case import Lattice

SPEED, RHO = 20.0, 1.225


@pytest.fixture(scope="module")
def model(default_model):
    return default_model


def steady_forces(model, w):
    lat = model.lattice
    G = steady_circulation(lat, w)
    C1, C2 = model.coupling.force_matrices(lat, SPEED, RHO)
    F = lat.load_scale(SPEED, RHO) * ((lat.L1 + lat.L2) @ G)
    return F, -(C1 + C2) @ G


def test_positive_incidence_lifts_and_deflects_the_plate_up(model):
    F, Q = steady_forces(model, steady_normalwash(model.lattice, 1.0))
    assert F.sum() > 0
    q = Q / model.structure.omega**2
    tip = model.structure.shapes(model.case.geometry.sensors["tip"]).value[0]
    assert tip @ q > 0


def test_positive_gust_lifts(model):
    F, _ = steady_forces(model, gust_normalwash(np.full(model.lattice.n_wing, 0.5), SPEED))
    assert F.sum() > 0


def test_plate_bent_nose_down_loses_lift(model):
    # Mode 1 raises the trailing-edge tip: its mean streamwise slope on the wing is
    # positive (nose-down incidence, docs/model.md section 3.3), so its deflection loses lift.
    c = model.coupling
    slope = c.collocation_slope[:, 0] @ model.lattice.layout.area
    assert slope > 0
    E = c.normalwash_matrix(SPEED)
    n = model.structure.n_modes
    F, Q = steady_forces(model, E[:, n:] @ np.eye(n)[0])
    assert F.sum() < 0
    assert Q[0] < 0  # aerodynamic stiffness of mode 1 is stabilising (swept-back wing)


def test_upward_plate_velocity_loses_lift(model):
    c = model.coupling
    n = model.structure.n_modes
    F, _ = steady_forces(model, c.normalwash_matrix(SPEED)[:, :n] @ np.eye(n)[0])
    assert F.sum() < 0


def test_normalwash_matrix_scales_with_one_over_speed(model):
    c = model.coupling
    n = model.structure.n_modes
    E10, E20 = c.normalwash_matrix(10.0), c.normalwash_matrix(20.0)
    np.testing.assert_allclose(E10[:, :n], 2 * E20[:, :n])
    np.testing.assert_array_equal(E10[:, n:], E20[:, n:])


def test_extrapolation_ahead_of_the_leading_edge(model):
    # Full (untrimmed) leading-edge elements put their quarter-chord load points
    # ahead of the leading edge; the shape is extended linearly from the edge.
    s = model.structure
    pf = model.case.geometry.planform_shape()
    y = 0.2
    x_le = float(pf.leading_edge_x(y))
    v, _, outside = shapes_on_lattice_points(s, pf, np.array([[x_le - 0.004, x_le], [y, y]]))
    edge = s.shapes([[x_le], [y]])
    assert outside.tolist() == [True, False]
    np.testing.assert_allclose(v[0], edge.value[0] - 0.004 * edge.dx[0], rtol=1e-12)
    assert model.coupling.extrapolated.sum() == model.lattice.layout.n_strips


def direct_generalized_force(structure, planform, lattice, pressure, n_gauss=4):
    """Q_k = sum_i Delta p_i * integral over element i of W_k, by Gauss quadrature."""
    g, wg = np.polynomial.legendre.leggauss(n_gauss)
    L = lattice.layout
    xs, ys, ws, owner = [], [], [], []
    for i in range(L.n_wing):
        y0 = L.strip_edges[L.strip[i]]
        for a, wa in zip(g, wg):
            for b, wb in zip(g, wg):
                xs.append(L.front[i] + 0.5 * (a + 1) * L.chord[i])
                ys.append(y0 + 0.5 * (b + 1) * L.dy)
                ws.append(0.25 * wa * wb * L.area[i])
                owner.append(i)
    W, _, _ = shapes_on_lattice_points(structure, planform, np.array([xs, ys]))
    return (np.array(ws) * pressure[np.array(owner)]) @ W


@pytest.mark.parametrize("load_point, tol", [("centre", 0.01), ("quarter-chord", 0.05)])
def test_generalized_forces_converge_to_the_pressure_integral(model, load_point, tol):
    # The lattice evaluates W_k at one load point per element; the direct integral of
    # the (piecewise constant) pressure times W_k over the elements is the reference.
    # The difference is O(dx^2) at the element centre, O(dx) at the quarter chord.
    s = model.structure
    pf = model.case.geometry.planform_shape()
    diffs = []
    for km in (10, 20, 40):
        lat = build_lattice(pf, Lattice(chordwise_elements=km, spanwise_elements=km,
                                        total_rows=km + 10, leading_edge="trimmed",
                                        load_point=load_point))
        cpl = coupling(s, lat, pf)
        G = steady_circulation(lat, cpl.normalwash_matrix(SPEED)[:, s.n_modes:] @ np.eye(
            s.n_modes)[0] + steady_normalwash(lat, 1.0))
        F = lat.load_scale(SPEED, RHO) * ((lat.L1 + lat.L2) @ G)
        C1, C2 = cpl.force_matrices(lat, SPEED, RHO)
        Q = -(C1 + C2) @ G
        Qd = direct_generalized_force(s, pf, lat, F / lat.layout.area)
        diffs.append(np.abs(Q[:4] - Qd[:4]).max() / np.abs(Qd[:4]).max())
    assert diffs[0] > diffs[1] > diffs[2] and diffs[2] < tol, diffs


def test_load_matrices_differ_only_by_the_unsteady_term(model):
    lat = model.lattice
    nw = lat.n_wing
    np.testing.assert_allclose((lat.L1 + lat.L2)[:, :nw], np.eye(nw), atol=1e-15)
    np.testing.assert_array_equal((lat.L1 + lat.L2)[:, nw:], 0.0)
    half = build_lattice(model.case.geometry.planform_shape(),
                         dataclasses.replace(model.case.lattice, potential_jump="half-own"))
    d = np.diag(half.running_sum)
    np.testing.assert_array_equal(d, 0.5)


def test_march_under_prescribed_modal_motion(model):
    # A modal motion held still after a ramp: the march's generalized forces settle on
    # the steady ones, Q = -(C1 + C2) Gamma_steady.
    from aeroplate.aero import march
    lat, cpl = model.lattice, model.coupling
    n = model.structure.n_modes
    steps = 1500
    ramp = np.clip(np.arange(steps + 1) / 50.0, 0, 1)
    q = np.outer(ramp, np.eye(n)[0]) * 1e-4
    qd = np.gradient(q, lat.time_step(SPEED), axis=0)
    w = cpl.modal_normalwash(q, qd, SPEED)
    hist = march(lat, w, SPEED, RHO, load_shapes=cpl.load_value)
    _, Q = steady_forces(model, w[-1])
    np.testing.assert_allclose(hist.generalized_forces[-1], Q, rtol=2e-3,
                               atol=2e-3 * np.abs(Q).max())
