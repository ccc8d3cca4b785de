"""Von Karman cubic modal stiffness: equality with a direct nonlinear in-plane solve,
consistency of force, Jacobian and energy, and the two condensations."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aeroplate import Case
from aeroplate.case import FiniteElements, Modes
from aeroplate.structure import fe, vonkarman
from aeroplate.structure.modal import build_structure, bending_modes, plate_mesh


@pytest.fixture(scope="module")
def coarse():
    """The default delta wing on mesh level 1 with its FE pieces (same code path, fast)."""
    case = dataclasses.replace(Case.default(), fe=FiniteElements(mesh_level=1))
    s = build_structure(case)
    mesh, facets = plate_mesh(case)
    mat, h = case.material, case.geometry.thickness
    _, basis = bending_modes(mesh, facets, "morley", s.youngs_modulus, mat.poisson_ratio,
                             mat.density, h, case.modes.n_bending)
    ubasis = fe.inplane_basis(mesh, like=basis)
    Ku = fe.membrane_stiffness(ubasis, s.youngs_modulus, mat.poisson_ratio, h)
    Mu = fe.mass(ubasis, mat.density * h)
    ufixed = fe.inplane_fixed_dofs(ubasis, facets)
    _, umodes = fe.generalized_modes(Ku, Mu, fe.free_dofs(ubasis.N, ufixed), case.modes.n_inplane)
    return dict(case=case, s=s, basis=basis, ubasis=ubasis, ufixed=ufixed, umodes=umodes)


def test_symmetric_monomial_form_has_220_terms_for_10_modes(coarse):
    # docs/model.md section 2.2: one coefficient per distinct j <= k <= l: C(12, 3) = 220 for 10 modes.
    cs = coarse["s"].cubic
    assert cs.cubic_index.shape == (220, 3)
    assert cs.coefficients.shape == (10, 220)


@pytest.mark.parametrize("variant", ["inplane-modes", "full"])
def test_quartic_energy_equals_a_direct_nonlinear_inplane_solve(coarse, variant):
    # docs/model.md section 2.2: U_m(q) from the stored coefficients equals the membrane energy of a
    # direct in-plane solve loaded by the whole field's w-strains (assembled through
    # scikit-fem forms, not through the pair terms) to round-off.
    s = coarse["s"]
    cubic = s.cubic_full if variant == "full" else s.cubic_inplane_modes
    rng = np.random.default_rng(7)
    h = coarse["case"].geometry.thickness
    for _ in range(4):
        q = rng.normal(size=s.n_modes) * h * rng.uniform(0.1, 3.0)
        direct = vonkarman.direct_membrane_energy(
            coarse["basis"], coarse["ubasis"], s.modes, q, s.youngs_modulus, s.poisson_ratio, h,
            coarse["ufixed"], inplane_modes=coarse["umodes"] if variant != "full" else None)
        assert float(cubic.energy(q)) == pytest.approx(direct, rel=1e-9)


def test_force_is_the_energy_gradient_and_jacobian_its_derivative(coarse):
    cs = coarse["s"].cubic
    rng = np.random.default_rng(3)
    q = rng.normal(size=cs.n_modes) * 1e-3
    eps = 1e-7
    eye = np.eye(cs.n_modes)
    grad = np.array([(cs.energy(q + eps * e) - cs.energy(q - eps * e)) / (2 * eps) for e in eye])
    np.testing.assert_allclose(cs.force(q), grad, rtol=1e-6, atol=1e-9 * np.abs(grad).max())
    jac = np.array([(cs.force(q + eps * e) - cs.force(q - eps * e)) / (2 * eps) for e in eye]).T
    J = cs.jacobian(q)
    np.testing.assert_allclose(J, jac, rtol=1e-6, atol=1e-8 * np.abs(J).max())
    np.testing.assert_allclose(J, J.T, rtol=1e-10, atol=1e-12 * np.abs(J).max())
    # Homogeneity: F_N is cubic, J(q) q = 3 F_N(q), U = q . F_N / 4.
    np.testing.assert_allclose(J @ q, 3 * cs.force(q), rtol=1e-10)


def test_batched_evaluation_matches_single(coarse):
    cs = coarse["s"].cubic
    Q = np.random.default_rng(5).normal(size=(4, 3, cs.n_modes))
    F = cs.force(Q)
    J = cs.jacobian(Q)
    assert F.shape == (4, 3, cs.n_modes) and J.shape == (4, 3, cs.n_modes, cs.n_modes)
    np.testing.assert_allclose(F[2, 1], cs.force(Q[2, 1]))
    np.testing.assert_allclose(J[3, 0], cs.jacobian(Q[3, 0]))


def test_truncated_inplane_basis_is_stiffer_and_converges_from_above(coarse):
    # Condensation through a subspace minimises over fewer in-plane fields, so its
    # energy is never below the full condensation's and it decreases as modes are
    # added (a Ritz argument).  docs/limits.md: (a) converges to (b) very slowly.
    s = coarse["s"]
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = rng.normal(size=s.n_modes)
        assert s.cubic_inplane_modes.energy(q) >= s.cubic_full.energy(q) > 0
    case = coarse["case"]
    g1111 = []
    for n_in in (5, 10, 20, 40):
        c = dataclasses.replace(case, modes=Modes(n_bending=2, n_inplane=n_in))
        g1111.append(build_structure(c).cubic_inplane_modes.coefficients[0, 0])
    full = build_structure(dataclasses.replace(case, modes=Modes(n_bending=2))).cubic_full
    g1111.append(full.coefficients[0, 0])
    assert np.all(np.diff(g1111) < 0), g1111
    # Orders of magnitude, not a pin: the prototype of docs/limits.md saw ratios of
    # thousands for 5-20 in-plane modes.
    assert g1111[1] / g1111[-1] > 100


def test_membrane_coefficients_scale_with_the_modulus(coarse):
    # U_m is linear in E at fixed mode shapes (strains fixed by q, stress ~ E).
    case = dataclasses.replace(coarse["case"], material=dataclasses.replace(
        coarse["case"].material, youngs_modulus=2 * coarse["s"].youngs_modulus))
    s2 = build_structure(case)
    np.testing.assert_allclose(s2.cubic_full.coefficients, 2 * coarse["s"].cubic_full.coefficients,
                               rtol=1e-6, atol=1e-6 * np.abs(s2.cubic_full.coefficients).max())


def test_the_full_condensation_solves_no_inplane_modes_and_does_not_depend_on_them(coarse):
    # A case that condenses fully needs the in-plane stiffness's factors alone: its build
    # solves no in-plane modes (the reference work's condensation is not built), and its
    # cubic stiffness is bit for bit the one a build that also solved them gives: f^T K^-1 f
    # reads no mode.  The `modes` command says so; a comparison of the two condensations
    # is refused, naming the field.
    from aeroplate.errors import CaseError
    from aeroplate.structure.statics import compare_condensations

    case = dataclasses.replace(coarse["case"], modes=Modes(condensation="full"))
    s, both = build_structure(case), coarse["s"]
    assert s.condensation == "full" and both.condensation == "inplane-modes"
    assert s.cubic_inplane_modes is None and s.inplane_frequencies_hz.shape == (0,)
    assert s.cubic is s.cubic_full
    assert s.cubic_full.coefficients.tobytes() == both.cubic_full.coefficients.tobytes()
    assert s.cubic_full.jacobian_coefficients.tobytes() == \
        both.cubic_full.jacobian_coefficients.tobytes()
    back = type(s).from_arrays(s.to_arrays())  # the disk cache's round trip
    assert back.cubic_inplane_modes is None
    # only a full entry may lack the in-plane-modes cubic: any other gap is a damaged
    # entry (KeyError, which load_or_build answers by building again)
    for entry, name in ((both.to_arrays(), "cubic_inplane_modes"),
                        (s.to_arrays(), "cubic_full")):
        damaged = {k: v for k, v in entry.items() if not k.startswith(name + ".")}
        with pytest.raises(KeyError):
            type(s).from_arrays(damaged)
    assert back.cubic_full.coefficients.tobytes() == s.cubic_full.coefficients.tobytes()
    with pytest.raises(CaseError, match=r"modes\.condensation = 'full'"):
        compare_condensations(s, case.geometry.sensors["tip"])
