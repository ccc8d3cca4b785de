"""Linear plate modes: calibration, published ratios, mesh convergence, element cross-check,
a textbook plate, and the evaluation of shapes and slopes at points."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import skfem

from aeroplate import Case
from aeroplate.case import FiniteElements, Geometry, Material
from aeroplate.reference import PUBLISHED_FE_FREQUENCIES_HZ
from aeroplate.structure import fe
from aeroplate.structure.calibration import fit_material, frequency_convergence
from aeroplate.structure.modal import bending_modes, plate_mesh


def _level(case: Case, level: int, element: str = "morley") -> Case:
    return dataclasses.replace(case, fe=FiniteElements(element=element, mesh_level=level))


def test_frequencies_scale_with_the_square_root_of_the_modulus(default_model):
    # The calibration of E to f1 = 7.47 Hz rests on f being proportional to sqrt(E) at
    # fixed density and nu (K is linear in E, M does not depend on it).  Check it on the
    # discrete eigenproblem: four times E must give exactly twice every frequency (to the
    # eigensolver's tolerance, 1e-10 relative).
    case = _level(Case.default(), 0)
    mesh, facets = plate_mesh(case)
    mat, h = case.material, case.geometry.thickness
    f = [bending_modes(mesh, facets, "morley", E, mat.poisson_ratio, mat.density, h, 4)[0]
         .frequencies_hz for E in (1.0e9, 4.0e9)]
    np.testing.assert_allclose(f[1], 2 * f[0], rtol=1e-8)
    # docs/reference-case.md: "about 3.3 GPa" with rho_m = 1180 kg/m^3 and nu = 0.35.
    assert 3.1e9 < default_model.structure.youngs_modulus < 3.5e9


def test_frequency_ratios_match_the_published_fe_model(default_model):
    # docs/reference-case.md: published FE f2/f1..f5/f1 = 3.96, 4.53, 9.41, 11.2.  A converged
    # Kirchhoff model with nu = 0.35 lies 1.5-3 % above them; the issue bounds the gap at 3 %.
    f = default_model.structure.frequencies_hz
    published = np.array(PUBLISHED_FE_FREQUENCIES_HZ)
    gap = (f[1:5] / f[0]) / (published[1:] / published[0]) - 1.0
    assert np.all(np.abs(gap) < 0.03), gap
    assert np.all(gap > 0), "the converged model is stiffer in the higher modes (docs/reference-case.md)"


def test_modes_are_mass_normalized_and_orthogonal():
    case = _level(Case.default(), 1)
    mesh, facets = plate_mesh(case)
    mat, h = case.material, case.geometry.thickness
    lin, basis = bending_modes(mesh, facets, "morley", 3.3e9, mat.poisson_ratio, mat.density, h, 8)
    M = fe.mass(basis, mat.density * h)
    D = 3.3e9 * h**3 / (12 * (1 - mat.poisson_ratio**2))
    K = fe.bending_stiffness(basis, D, mat.poisson_ratio)
    phi = lin.modes
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(8), atol=1e-10)
    np.testing.assert_allclose(phi.T @ K @ phi, np.diag(lin.omega**2), rtol=1e-9,
                               atol=1e-9 * lin.omega[-1] ** 2)


def test_the_same_modes_come_out_of_every_solve():
    # Bit for bit, also after other eigen-solves in the process: ARPACK's default start
    # vector is random, and a model rebuilt by a resumed sweep must equal the first build.
    case = _level(Case.default(), 1)
    mesh, facets = plate_mesh(case)
    mat, h = case.material, case.geometry.thickness
    first = bending_modes(mesh, facets, "morley", 3.3e9, mat.poisson_ratio, mat.density, h, 8)[0]
    again = bending_modes(mesh, facets, "morley", 3.3e9, mat.poisson_ratio, mat.density, h, 8)[0]
    assert np.array_equal(first.omega, again.omega) and np.array_equal(first.modes, again.modes)


def test_default_mesh_is_within_half_a_percent_of_the_extrapolated_limit():
    # docs/model.md section 2.1: first six frequencies at three mesh levels; the default (level 3)
    # within 0.5 % of the Richardson limit.  The graded mesh should restore the
    # second-order convergence of Morley eigenvalues (observed order near 2).
    conv = frequency_convergence(Case.default(), levels=(1, 2, 3), n_modes=6)
    err = conv.relative_error(3)
    assert np.all(np.abs(err) < 0.005), err
    assert np.all(err < 0), "Morley converges from below"
    assert np.all(np.diff(conv.frequencies_hz, axis=0) > 0)
    # Morley eigenvalues converge at second order on a mesh graded to the clamp-end
    # singularities; levels 1-3 are not yet asymptotic (measured 1.78-1.88), so the bound
    # is 2 -0.3/+0.2.  A lost grading drops the order to about 1 and fails it.
    assert np.all((conv.observed_order > 1.7) & (conv.observed_order < 2.2)), conv.observed_order


def test_morley_and_argyris_agree_and_bracket(default_model):
    # Morley converges from below and Argyris (conforming) from above: the two must
    # agree within 1 % (issue) and Argyris must lie above Morley.
    case = _level(Case.default(), 1, "argyris")
    mesh, facets = plate_mesh(case)
    mat = case.material
    lin, _ = bending_modes(mesh, facets, "argyris", default_model.structure.youngs_modulus,
                           mat.poisson_ratio, mat.density, case.geometry.thickness, 6)
    f_m = default_model.structure.frequencies_hz[:6]
    f_a = lin.frequencies_hz
    assert np.all(np.abs(f_a / f_m - 1) < 0.01), f_a / f_m - 1
    assert np.all(f_a > f_m)


# Leissa, Vibration of Plates, NASA SP-160 (1969), cantilevered square plate (C-F-F-F),
# nu = 0.3: omega a^2 sqrt(rho h / D).  Those are Ritz results with few terms, hence
# upper bounds that later, more complete solutions lowered by up to about 1 %.
LEISSA_CFFF = np.array([3.494, 8.547, 21.44, 27.46, 31.17])


@pytest.mark.parametrize("element, level", [("morley", 2), ("argyris", 1)])
def test_cantilevered_square_plate_matches_leissa(element, level):
    a, h, E, nu, rho = 1.0, 0.01, 1e9, 0.3, 1000.0
    case = Case(geometry=Geometry(planform="trapezoid", root_chord=a, leading_edge_sweep_deg=0.0,
                                  semi_span=a, thickness=h, clamp_start=0.0, clamp_end=a),
                material=Material(youngs_modulus=E, poisson_ratio=nu, density=rho),
                fe=FiniteElements(element=element, mesh_level=level))
    mesh, facets = plate_mesh(case)
    lin, _ = bending_modes(mesh, facets, element, E, nu, rho, h, 5)
    D = E * h**3 / (12 * (1 - nu**2))
    lam = lin.omega * a**2 * np.sqrt(rho * h / D)
    rel = lam / LEISSA_CFFF - 1
    assert np.all(np.abs(rel) < 0.015), rel
    assert np.all(rel < 0), "Leissa's Ritz values are upper bounds"


def test_material_fit_recovers_a_known_material():
    # Targets made by the model itself at a known (E, nu) must be recovered: the fit
    # is then exact up to the optimiser's tolerance on nu.
    case = dataclasses.replace(_level(Case.default(), 1),
                               material=Material(youngs_modulus=3.0e9, poisson_ratio=0.4))
    mesh, facets = plate_mesh(case)
    lin, _ = bending_modes(mesh, facets, "morley", 3.0e9, 0.4, case.material.density,
                           case.geometry.thickness, 5)
    fit = fit_material(case, lin.frequencies_hz)
    assert fit.poisson_ratio == pytest.approx(0.4, abs=2e-3)
    assert fit.youngs_modulus == pytest.approx(3.0e9, rel=2e-3)
    assert fit.rms_relative_error < 1e-4


def test_material_fit_to_the_published_frequencies_narrows_the_gap():
    # docs/reference-case.md: a larger nu narrows the gap to the published FE ratios.
    case = _level(Case.default(), 2)
    fit = fit_material(case, PUBLISHED_FE_FREQUENCIES_HZ)
    assert fit.poisson_ratio > 0.35
    base = fit_material(case, PUBLISHED_FE_FREQUENCIES_HZ, poisson_bounds=(0.3499, 0.3501))
    assert fit.rms_relative_error < base.rms_relative_error


@pytest.mark.parametrize("element", ["morley", "argyris"])
def test_point_values_and_slopes_are_exact_for_polynomials(element):
    # The Morley space contains every quadratic and the Argyris space every quintic,
    # so the L2 projection reproduces them and point evaluation must return the
    # polynomial and its exact gradient (to round-off) at arbitrary interior points.
    mesh = skfem.MeshTri.init_tensor(np.linspace(0, 0.4, 6), np.linspace(0, 0.3, 5))
    basis = fe.bending_basis(mesh, element)
    if element == "morley":
        def f(x, y): return 1 + 2 * x - 3 * y + 4 * x**2 - 5 * x * y + 6 * y**2
        def fx(x, y): return 2 + 8 * x - 5 * y
        def fy(x, y): return -3 - 5 * x + 12 * y
    else:
        def f(x, y): return x**5 - 2 * x**2 * y**3 + y**4 + x
        def fx(x, y): return 5 * x**4 - 4 * x * y**3 + 1
        def fy(x, y): return -6 * x**2 * y**2 + 4 * y**3
    dofs = basis.project(lambda x: f(x[0], x[1]))
    rng = np.random.default_rng(1)
    pts = np.vstack([rng.uniform(0, 0.4, 50), rng.uniform(0, 0.3, 50)])
    ev = fe.point_evaluator(basis, pts)
    np.testing.assert_allclose(ev.value @ dofs, f(*pts), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(ev.dx @ dofs, fx(*pts), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(ev.dy @ dofs, fy(*pts), rtol=1e-7, atol=1e-9)


def test_points_outside_the_plate_are_rejected(default_model):
    from aeroplate import CaseError
    with pytest.raises(CaseError, match="outside"):
        default_model.structure.shapes([[0.1], [0.3]])  # ahead of the leading edge


def test_tip_shapes_and_sign_convention(default_model):
    s = default_model.structure
    tip = s.shapes(np.array(default_model.case.geometry.sensors["tip"]))
    assert tip.value.shape == (1, s.n_modes)
    # Mode 1 is the first bending mode: largest at the tip, positive by convention.
    vertex = s.vertex_values()
    assert tip.value[0, 0] == pytest.approx(vertex[:, 0].max(), rel=1e-9)
    assert tip.value[0, 0] > 0


def test_damping_follows_the_constant_decay_rule(default_model):
    # docs/model.md section 2.3: zeta_n omega_n = zeta_1 omega_1, i.e. C = 2 zeta_1 omega_1 I.
    s = default_model.structure
    np.testing.assert_allclose(s.damping_matrix, 2 * 0.023 * s.omega[0] * np.eye(s.n_modes))
    np.testing.assert_allclose(s.damping_ratios * s.omega, 0.023 * s.omega[0])
    assert s.damping_ratios[0] == pytest.approx(0.023)
