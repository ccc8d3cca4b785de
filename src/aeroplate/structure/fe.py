"""Finite-element matrices of the plate: Kirchhoff bending and plane-stress membrane.

Bending: Morley (quadratic, nonconforming, converges from below) or Argyris
(quintic, C1-conforming, converges from above) triangles.  Membrane: vector
P2 triangles.  All in SI units on meshes in metres.

Energies (Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells):
    bending   U_b = 1/2 int D [(1 - nu) w_ab w_ab + nu (lap w)^2] dA,
              D = E h^3 / (12 (1 - nu^2))
    membrane  U_m = 1/2 int h eps : C : eps dA (plane stress)
    kinetic   T   = 1/2 int rho_m h (dw/dt)^2 dA
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
from skfem.helpers import ddot, dd, sym_grad, trace

from ..errors import CaseError, ConvergenceError

from ..case import ELEMENTS as BENDING_ELEMENTS  # one source of truth
from ..case import orthotropic_voigt  # noqa: F401  (the material's matrix, with the case)

# Clamped dofs per element: w = dw/dn = 0 on the clamped facets.  For Argyris the
# vertex dofs w, w_x, w_y, w_xx, w_xy vanish on a clamped edge along x, and so do
# they at its end points by continuity; w_yy does not, and is left free.  The
# Argyris clamp is written for edges along the x axis (the root), as the case
# descriptions use it; other edges are rejected.
_ARGYRIS_CLAMPED = ["u", "u_x", "u_y", "u_xx", "u_xy", "u_n"]
_ARGYRIS_CLAMPED_SKEW = ["u", "u_x", "u_y", "u_n"]


def bending_element(name: str) -> skfem.Element:
    """A fresh bending element instance.

    A new instance per basis is required: scikit-fem's global elements cache
    their Vandermonde inverse on the instance, for the mesh first used.
    """
    if name == "morley":
        return skfem.ElementTriMorley()
    if name == "argyris":
        return skfem.ElementTriArgyris()
    raise CaseError(f"fe.element must be one of {BENDING_ELEMENTS}; got {name!r}")


def quadrature_order(name: str) -> int:
    """Quadrature order exact for the bending mass and the products of slopes.

    Morley: slopes are linear, the quartic membrane integrand of products of
    four slopes is degree 4.  Argyris: degree 10 is exact for the mass and
    accurate (not exact) for the slope products, which only the nonlinear
    coefficients use.
    """
    return 4 if name == "morley" else 10


def bending_basis(mesh: skfem.MeshTri, element: str) -> skfem.CellBasis:
    return skfem.CellBasis(mesh, bending_element(element), intorder=quadrature_order(element))


def inplane_basis(mesh: skfem.MeshTri, like: skfem.CellBasis | None = None) -> skfem.CellBasis:
    """Vector P2 basis, on the quadrature points of ``like`` when given."""
    elem = skfem.ElementVector(skfem.ElementTriP2())
    if like is None:
        return skfem.CellBasis(mesh, elem, intorder=4)
    return skfem.CellBasis(mesh, elem, quadrature=(like.X, like.W))


def bending_stiffness(basis: skfem.CellBasis, bending_rigidity: float, poisson_ratio: float):
    """Kirchhoff bending stiffness (N m per rad^2 scaled to the dofs)."""
    nu = poisson_ratio

    @skfem.BilinearForm
    def form(u, v, w):
        T = dd(u)
        return bending_rigidity * ((1.0 - nu) * ddot(T, dd(v)) + nu * trace(T) * trace(dd(v)))

    return form.assemble(basis)


def _at(value, w):
    """A constant, or a field ``value(x, y)`` (m) at the quadrature points of a form."""
    return value(w.x[0], w.x[1]) if callable(value) else value


def _curvature(T):
    """Voigt curvature (w_xx, w_yy, 2 w_xy) of a Hessian field."""
    return (T[0, 0], T[1, 1], 2.0 * T[0, 1])


def bending_stiffness_voigt(basis: skfem.CellBasis, voigt: np.ndarray, thickness):
    """Kirchhoff bending stiffness of a general (orthotropic, rotated) plane-stress matrix
    ``voigt`` (Pa, for (eps_xx, eps_yy, gamma_xy)) and a thickness that may vary:
    U_b = 1/2 int kappa . (h^3 / 12) C kappa dA, kappa = (w_xx, w_yy, 2 w_xy).  For an
    isotropic C it is :func:`bending_stiffness`."""
    C = np.asarray(voigt, dtype=float)

    @skfem.BilinearForm
    def form(u, v, w):
        ku, kv = _curvature(dd(u)), _curvature(dd(v))
        e = sum(C[i, j] * ku[i] * kv[j] for i in range(3) for j in range(3) if C[i, j])
        return _at(thickness, w) ** 3 / 12.0 * e

    return form.assemble(basis)


def membrane_stiffness_voigt(basis: skfem.CellBasis, voigt: np.ndarray, thickness):
    """Plane-stress membrane stiffness h eps . C eps of a general ``voigt`` matrix (Pa) and
    a thickness that may vary (m, or a field of (x, y))."""
    C = np.asarray(voigt, dtype=float)

    @skfem.BilinearForm
    def form(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        su, sv = (eu[0, 0], eu[1, 1], 2.0 * eu[0, 1]), (ev[0, 0], ev[1, 1], 2.0 * ev[0, 1])
        e = sum(C[i, j] * su[i] * sv[j] for i in range(3) for j in range(3) if C[i, j])
        return _at(thickness, w) * e

    return form.assemble(basis)


def mass(basis: skfem.CellBasis, mass_per_area):
    """Consistent mass matrix for a scalar or vector field (kg scaled to the dofs);
    ``mass_per_area`` (kg/m^2) a constant or a field of (x, y)."""

    @skfem.BilinearForm
    def form(u, v, w):
        return _at(mass_per_area, w) * (u * v if u.ndim == 2 else (u * v).sum(axis=0))

    return form.assemble(basis)


def membrane_stiffness(basis: skfem.CellBasis, youngs_modulus: float, poisson_ratio: float,
                       thickness: float):
    """Plane-stress membrane stiffness, h C : eps(u) : eps(v)."""
    E, nu, h = youngs_modulus, poisson_ratio, thickness

    @skfem.BilinearForm
    def form(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return h * E / (1 - nu**2) * ((1 - nu) * ddot(eu, ev) + nu * trace(eu) * trace(ev))

    return form.assemble(basis)


def unit_load(basis: skfem.CellBasis) -> np.ndarray:
    """Load vector of a unit uniform pressure, int N_i dA (m^2 per dof)."""

    @skfem.LinearForm
    def form(v, w):
        return 1.0 * v

    return form.assemble(basis)


def plane_stress_voigt(youngs_modulus: float, poisson_ratio: float) -> np.ndarray:
    """Plane-stress constitutive matrix for (eps_xx, eps_yy, gamma_xy), Pa."""
    E, nu = youngs_modulus, poisson_ratio
    return E / (1 - nu**2) * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1 - nu)]])


def bending_clamped_dofs(basis: skfem.CellBasis, facets: np.ndarray, element: str,
                         mesh: skfem.MeshTri) -> np.ndarray:
    """Bending dofs fixed by a clamp on the given facets."""
    if facets.size == 0:
        return np.zeros(0, dtype=np.int64)
    dofs = basis.get_dofs(facets=facets)
    if element == "morley":
        return np.asarray(dofs.all(), dtype=np.int64)
    ends = mesh.p[:, mesh.facets[:, facets]]
    along_x = np.all(np.abs(ends[1, 0] - ends[1, 1]) < 1e-12 * np.ptp(mesh.p[0]))
    return np.asarray(dofs.all(_ARGYRIS_CLAMPED if along_x else _ARGYRIS_CLAMPED_SKEW),
                      dtype=np.int64)


def inplane_fixed_dofs(basis: skfem.CellBasis, facets: np.ndarray) -> np.ndarray:
    """In-plane dofs with u = v = 0 on the given facets."""
    if facets.size == 0:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(basis.get_dofs(facets=facets).all(), dtype=np.int64)


def free_dofs(n: int, fixed: np.ndarray) -> np.ndarray:
    mask = np.ones(n, dtype=bool)
    mask[fixed] = False
    return np.flatnonzero(mask)


def sign_normalize(vectors: np.ndarray, reference_rows: np.ndarray) -> np.ndarray:
    """Flip each column so that its largest entry among reference_rows is positive."""
    v = vectors.copy()
    sub = v[reference_rows]
    k = np.argmax(np.abs(sub), axis=0)
    signs = np.sign(sub[k, np.arange(v.shape[1])])
    signs[signs == 0] = 1.0
    return v * signs


@dataclass(frozen=True, eq=False)
class StiffnessFactor:
    """Sparse Cholesky factors of a symmetric positive-definite stiffness on its free dofs.

    CHOLMOD (through ``cholespy``, which carries its own reference BLAS: the same bits on
    every CPU kernel and thread count) with its fill-reducing ordering.  On the default
    case's bending and in-plane stiffness a solve took 1.2 and 10.5 ms against SuperLU's
    11.2 and 45 ms with its default ordering, the factorization 0.19 and 0.55 s against
    0.24 and 1.19 s.
    """

    solver: object
    size: int

    def solve(self, b: np.ndarray) -> np.ndarray:
        """K^-1 b for b of shape (size,) or (size, k)."""
        b = np.asarray(b, dtype=float)
        rhs = np.ascontiguousarray(b.reshape(self.size, -1))
        x = np.zeros_like(rhs)
        self.solver.solve(rhs, x)
        return x.reshape(b.shape)


def factorize(K, free: np.ndarray) -> StiffnessFactor:
    """Cholesky factors of K restricted to the free dofs; a K that is not positive
    definite there (a structure the clamp does not restrain) is a ConvergenceError."""
    import os
    import sys

    from cholespy import CholeskySolverD, MatrixType

    A = K[free][:, free].tocoo()
    n = A.shape[0]
    # CHOLMOD prints its warnings on the C-level standard output, which belongs to the
    # JSON of the command line: point it at standard error while factorizing
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        solver = CholeskySolverD(n, A.row.astype(np.int32), A.col.astype(np.int32),
                                 A.data.astype(np.float64), MatrixType.COO)
    except ValueError as exc:
        raise ConvergenceError(f"the stiffness is not positive definite on the free dofs "
                               f"({exc}): the structure is not restrained (check the clamp)"
                               ) from None
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return StiffnessFactor(solver, n)


def generalized_modes(K, M, free: np.ndarray, n_modes: int,
                      stiffness_factor: StiffnessFactor | None = None):
    """Lowest n_modes of K phi = omega^2 M phi on the free dofs (shift-invert about 0).

    ``stiffness_factor`` (from :func:`factorize`) is reused when given.

    Returns
    -------
    omega : (n_modes,) rad/s, ascending
    phi : (n_dofs, n_modes), mass-normalized (phi^T M phi = I), zero on fixed dofs
    """
    Kf = K[free][:, free].tocsc()
    Mf = M[free][:, free].tocsc()
    n_free = free.size
    if n_modes >= n_free - 1:
        raise CaseError(f"the mesh has {n_free} free dofs; cannot extract {n_modes} modes "
                        "(expected fewer modes or a finer mesh)")
    lu = stiffness_factor if stiffness_factor is not None else factorize(K, free)
    OPinv = spla.LinearOperator(Kf.shape, matvec=lu.solve, dtype=float)
    # A fixed start vector: ARPACK's default is random (a seed that advances with every
    # call in the process), so two builds of one model would differ by round-off.
    v0 = np.random.default_rng(0).uniform(0.5, 1.5, n_free)
    try:
        lam, vec = spla.eigsh(Kf, k=n_modes, M=Mf, sigma=0.0, which="LM", OPinv=OPinv, v0=v0)
    except (spla.ArpackNoConvergence, RuntimeError) as exc:  # pragma: no cover
        raise ConvergenceError(f"eigen solve for {n_modes} modes did not converge: {exc}")
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    if np.any(lam <= 0):
        raise ConvergenceError(
            f"non-positive eigenvalue {lam.min():.3e}: the structure is not restrained "
            "(check the clamp)")
    norms = np.sqrt(np.einsum("ij,ij->j", vec, Mf @ vec))
    phi = np.zeros((K.shape[0], n_modes))
    phi[free] = vec / norms
    return np.sqrt(lam), phi


@dataclass(frozen=True)
class PointEvaluator:
    """Sparse maps from dofs to values and slopes at fixed points.

    ``value @ dofs`` gives w at the points (m), ``dx @ dofs`` and ``dy @ dofs``
    the slopes dw/dx, dw/dy.  Each point is evaluated inside one element with
    that element's own basis gradients: Morley fields are discontinuous across
    element edges, so differencing across an edge would give false slopes.
    """

    value: sp.csr_matrix
    dx: sp.csr_matrix
    dy: sp.csr_matrix


def locate(mesh: skfem.MeshTri, points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Element containing each point (shape (2, n), m); on ties the first found.

    Points within tol (relative to the mesh size) outside the mesh are taken by
    the nearest element; further outside is an error.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    P = mesh.p[:, mesh.t]  # (2, 3, ne)
    a, b, c = P[:, 0], P[:, 1], P[:, 2]
    det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
    cells = np.empty(pts.shape[1], dtype=np.int64)
    chunk = max(1, 2_000_000 // mesh.t.shape[1])
    for s in range(0, pts.shape[1], chunk):
        x = pts[0, s:s + chunk, None]
        y = pts[1, s:s + chunk, None]
        l1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / det
        l2 = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / det
        lmin = np.minimum(np.minimum(l1, l2), 1.0 - l1 - l2)
        best = np.argmax(lmin, axis=1)
        worst = lmin[np.arange(best.size), best]
        if np.any(worst < -tol):
            bad = s + int(np.argmin(worst))
            raise CaseError(f"point ({pts[0, bad]:.6g}, {pts[1, bad]:.6g}) m lies outside "
                            "the plate mesh (expected a point on the planform)")
        cells[s:s + chunk] = best
    return cells


def point_evaluator(basis: skfem.CellBasis, points: np.ndarray) -> PointEvaluator:
    """Build value and slope maps for a scalar basis at points (shape (2, n), m)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    cells = locate(basis.mesh, pts)
    X = basis.mapping.invF(pts[:, :, None], tind=cells)
    vals, gx, gy = [], [], []
    for k in range(basis.Nbfun):
        field = basis.elem.gbasis(basis.mapping, X, k, tind=cells)[0]
        vals.append(np.asarray(field)[:, 0])
        gx.append(field.grad[0][:, 0])
        gy.append(field.grad[1][:, 0])
    rows = np.tile(np.arange(pts.shape[1]), basis.Nbfun)
    cols = basis.element_dofs[:, cells].ravel()
    shape = (pts.shape[1], basis.N)

    def build(data):
        return sp.coo_matrix((np.ravel(data), (rows, cols)), shape=shape).tocsr()

    return PointEvaluator(build(vals), build(gx), build(gy))
