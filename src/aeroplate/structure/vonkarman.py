"""Von Karman geometric nonlinearity in modal form.

With w = sum_k q_k W_k the membrane strains carry the squares of the slopes,

    eps = eps_L(u, v) + eps_N(q),  eps_N = (w_x^2/2, w_y^2/2, w_x w_y)   (Voigt),

and eps_N = sum_p m_p(q) e_p over the pairs p = (j <= k) with
m_p = c_p q_j q_k (c_p = 1/2 for j = k, 1 otherwise) and
e_p = (W_j,x W_k,x, W_j,y W_k,y, W_j,x W_k,y + W_j,y W_k,x).

In-plane inertia is neglected and the in-plane field condensed statically:
for given q, u minimises U_m = 1/2 u^T K u + u^T g(q) + U_0(q) with
g = sum_p m_p f_p, f_p = int h B^T C e_p dA and U_0 = 1/2 m^T S m,
S_pq = int h e_p^T C e_q dA.  Hence u = -K^-1 g and

    U_m(q) = 1/2 m(q)^T (S - P) m(q),   P = f^T K^-1 f,

a quartic form in q; its gradient is the cubic modal force F_N(q).  Two
condensations are offered (docs/model.md section 2.2): ``"inplane-modes"``, u restricted to
the lowest n in-plane vibration modes (the reference work's model), and
``"full"``, the complete in-plane finite-element stiffness (the converged
limit of the first).  A truncated basis relaxes the membrane less, so the
first is stiffer.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations_with_replacement

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
from skfem.helpers import ddot, sym_grad, trace

from .._arrays import readonly
from ..case import CONDENSATIONS  # noqa: F401 (re-exported: one source of truth)


def monomial_index(n: int, degree: int) -> np.ndarray:
    """All index tuples j <= k <= ... of the given degree over n variables."""
    return np.array(list(combinations_with_replacement(range(n), degree)),
                    dtype=np.int64).reshape(-1, degree)


def _multiplicity(index: np.ndarray) -> np.ndarray:
    """Number of distinct orderings of each sorted index tuple."""
    from math import factorial
    out = np.empty(index.shape[0])
    for r, row in enumerate(index):
        _, counts = np.unique(row, return_counts=True)
        out[r] = factorial(index.shape[1]) / np.prod([factorial(k) for k in counts])
    return out


@dataclass(frozen=True)
class CubicStiffness:
    """Cubic modal stiffness F_N,i(q) = sum_r N[i, r] q_j q_k q_l, r = (j <= k <= l).

    Stored in symmetric monomial form (220 monomials for 10 modes), so that the
    force and its Jacobian cost O(number of monomials).  Units follow the modal
    coordinates: with mass-normalized modes q is in m kg^0.5 and F_N in
    N kg^-0.5 (acceleration of q).

    Attributes
    ----------
    cubic_index : (n_cubic, 3) int
    coefficients : (n_modes, n_cubic)
    quadratic_index : (n_quadratic, 2) int
    jacobian_coefficients : (n_modes, n_modes, n_quadratic)
        dF_i/dq_m = sum_s J[i, m, s] q_a q_b, s = (a <= b).
    condensation : str
        ``"inplane-modes"`` or ``"full"``.
    n_inplane_modes : int
        In-plane modes used (0 for ``"full"``).
    """

    cubic_index: np.ndarray
    coefficients: np.ndarray
    quadratic_index: np.ndarray
    jacobian_coefficients: np.ndarray
    condensation: str
    n_inplane_modes: int

    def __post_init__(self):
        # C-contiguous and read-only, as the arrays loaded from the disk cache are: the
        # products of the march differ by round-off between memory layouts, and a model
        # built here must give what the same model loaded from the cache gives
        for name in ("cubic_index", "coefficients", "quadratic_index", "jacobian_coefficients"):
            object.__setattr__(self, name, readonly(getattr(self, name)))

    @property
    def n_modes(self) -> int:
        """The number of modal coordinates the cubic stiffness acts on, n."""
        return self.coefficients.shape[0]

    def force(self, q: np.ndarray) -> np.ndarray:
        """F_N(q) for q of shape (..., n_modes)."""
        q = np.asarray(q, dtype=float)
        i = self.cubic_index
        mono = q[..., i[:, 0]] * q[..., i[:, 1]] * q[..., i[:, 2]]
        return mono @ self.coefficients.T

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """dF_N/dq, shape (..., n_modes, n_modes)."""
        q = np.asarray(q, dtype=float)
        i = self.quadratic_index
        mono = q[..., i[:, 0]] * q[..., i[:, 1]]
        return np.einsum("ims,...s->...im", self.jacobian_coefficients, mono)

    def energy(self, q: np.ndarray) -> np.ndarray:
        """Membrane energy U_m(q) = q . F_N(q) / 4 (a homogeneous quartic), J."""
        q = np.asarray(q, dtype=float)
        return 0.25 * np.sum(q * self.force(q), axis=-1)

    def scaled(self, factor: float) -> "CubicStiffness":
        """The same stiffness times a factor (membrane terms scale with E)."""
        return CubicStiffness(self.cubic_index, self.coefficients * factor, self.quadratic_index,
                              self.jacobian_coefficients * factor, self.condensation,
                              self.n_inplane_modes)


def slope_fields(bending_basis: skfem.CellBasis, modes: np.ndarray) -> np.ndarray:
    """Slopes of each mode at the quadrature points, shape (2, n_modes, n_elements, n_qp)."""
    return np.stack([bending_basis.interpolate(modes[:, k]).grad for k in range(modes.shape[1])],
                    axis=1)


def pair_strains(slopes: np.ndarray, points: slice = slice(None),
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Voigt strains e_p of the mode pairs at the quadrature points.

    Parameters
    ----------
    slopes : (2, n_modes, n_elements, n_qp) from :func:`slope_fields`
    points : the quadrature points (flattened element x point index) to form them at

    Returns
    -------
    pairs : (n_pairs, 2) int, j <= k
    e : (3, n_points, n_pairs)
    c : (n_pairs,) the factors c_p (1/2 on the diagonal)
    """
    n = slopes.shape[1]
    pairs, c = mode_pairs(n)
    gx = slopes[0].reshape(n, -1)[:, points]
    gy = slopes[1].reshape(n, -1)[:, points]
    j, k = pairs[:, 0], pairs[:, 1]
    e = np.stack([(gx[j] * gx[k]).T, (gy[j] * gy[k]).T, (gx[j] * gy[k] + gy[j] * gx[k]).T])
    return pairs, e, c


def mode_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The mode pairs (j, k), j <= k, of n modes and their factors c_p (1/2 on the
    diagonal)."""
    pairs = monomial_index(n, 2)
    return pairs, np.where(pairs[:, 0] == pairs[:, 1], 0.5, 1.0)


def strain_operator(inplane_basis: skfem.CellBasis, elements: slice = slice(None),
                    ) -> tuple[sp.csr_matrix, ...]:
    """Sparse maps from in-plane dofs to (eps_xx, eps_yy, gamma_xy) at the quadrature points
    of ``elements`` (rows: element by element, point by point within each)."""
    b = inplane_basis
    nel, nqp = b.dx[elements].shape
    rows = np.arange(nel * nqp).reshape(nel, nqp)
    out = []
    for comp in ("xx", "yy", "xy"):
        data, r, cidx = [], [], []
        for i in range(b.Nbfun):
            g = b.basis[i][0].grad[..., elements, :]  # (component, derivative, nel, nqp)
            if comp == "xx":
                val = g[0, 0]
            elif comp == "yy":
                val = g[1, 1]
            else:
                val = g[0, 1] + g[1, 0]
            data.append(val.ravel())
            r.append(rows.ravel())
            cidx.append(np.repeat(b.element_dofs[i][elements], nqp))
        out.append(sp.coo_matrix((np.concatenate(data), (np.concatenate(r), np.concatenate(cidx))),
                                 shape=(nel * nqp, b.N)).tocsr())
    return tuple(out)


#: Elements per block when the pair terms are summed: the strains and stresses of a block
#: (2 x 3 x points x pairs floats) and its strain operator stay near 50 MB at 55 pairs.
PAIR_BLOCK_ELEMENTS = 4_000


def membrane_pair_terms(inplane_basis: skfem.CellBasis, slopes: np.ndarray, voigt: np.ndarray,
                        thickness) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The membrane terms of the mode-pair strains, summed over blocks of quadrature points.

    Parameters
    ----------
    inplane_basis : the in-plane basis (its quadrature points are those of ``slopes``)
    slopes : (2, n_modes, n_elements, n_qp) from :func:`slope_fields`
    voigt : (3, 3) plane-stress matrix, Pa
    thickness : m, a constant or (n_elements, n_qp) at the quadrature points

    Returns
    -------
    pairs : (n_pairs, 2) int, j <= k
    c : (n_pairs,) the factors c_p (1/2 on the diagonal)
    S : (n_pairs, n_pairs) the pair-strain energy matrix
    f : (n_dofs, n_pairs) the in-plane loads of the pair strains
    """
    nel, nqp = inplane_basis.dx.shape
    w = (np.asarray(thickness, dtype=float) * inplane_basis.dx).ravel()
    pairs, c = mode_pairs(slopes.shape[1])
    S = np.zeros((len(pairs), len(pairs)))
    f = np.zeros((inplane_basis.N, len(pairs)))
    for start in range(0, nel, PAIR_BLOCK_ELEMENTS):
        elements = slice(start, min(start + PAIR_BLOCK_ELEMENTS, nel))
        points = slice(elements.start * nqp, elements.stop * nqp)
        e = pair_strains(slopes, points)[1]
        stress = np.tensordot(voigt, e, axes=(1, 0)) * w[None, points, None]
        B = strain_operator(inplane_basis, elements)
        for a in range(3):
            S += e[a].T @ stress[a]
            f += B[a].T @ stress[a]
    return pairs, c, 0.5 * (S + S.T), f


def condense_full(stiffness_factor, free: np.ndarray, f: np.ndarray) -> np.ndarray:
    """P = f^T K^-1 f with the full in-plane stiffness (``fe.StiffnessFactor`` of the free
    dofs)."""
    ff = f[free]
    lu = stiffness_factor
    P = ff.T @ lu.solve(ff)
    return 0.5 * (P + P.T)


def condense_modal(inplane_modes: np.ndarray, inplane_omega: np.ndarray, f: np.ndarray,
                   ) -> np.ndarray:
    """P = f^T Phi diag(1/omega^2) Phi^T f with mass-normalized in-plane modes Phi."""
    fr = inplane_modes.T @ f
    return fr.T @ (fr / inplane_omega[:, None] ** 2)


def cubic_stiffness(G: np.ndarray, pairs: np.ndarray, pair_factor: np.ndarray, n: int,
                    condensation: str, n_inplane_modes: int) -> CubicStiffness:
    """Symmetric monomial form of U_m = 1/2 m^T G m, m_p = c_p q_j q_k."""
    lookup = np.zeros((n, n), dtype=np.int64)
    lookup[pairs[:, 0], pairs[:, 1]] = np.arange(len(pairs))
    lookup[pairs[:, 1], pairs[:, 0]] = np.arange(len(pairs))
    # U = 1/2 sum_pq G_pq c_p c_q q_j q_k q_l q_m over sorted pairs
    #   = sum_{jklm} T[j,k,l,m] q_j q_k q_l q_m over all indices, T = G[lookup]/8
    T = G[lookup[:, :, None, None], lookup[None, None, :, :]] / 8.0
    Q = (T + T.transpose(0, 2, 1, 3) + T.transpose(0, 3, 2, 1)) / 3.0  # fully symmetric
    cubic = monomial_index(n, 3)
    quad = monomial_index(n, 2)
    N = 4.0 * Q[:, cubic[:, 0], cubic[:, 1], cubic[:, 2]] * _multiplicity(cubic)[None, :]
    J = 12.0 * Q[:, :, quad[:, 0], quad[:, 1]] * _multiplicity(quad)[None, None, :]
    return CubicStiffness(cubic, N, quad, J, condensation, n_inplane_modes)


def direct_membrane_energy(bending_basis: skfem.CellBasis, inplane_basis: skfem.CellBasis,
                           modes: np.ndarray, q: np.ndarray, youngs_modulus: float,
                           poisson_ratio: float, thickness: float, inplane_fixed: np.ndarray,
                           inplane_modes: np.ndarray | None = None) -> float:
    """Membrane energy of w = modes @ q by a direct in-plane solve (J).

    An independent path for verification: the nonlinear strain of the whole
    field w is formed at the quadrature points, the in-plane problem loaded by
    it is assembled with scikit-fem forms and solved (on the full stiffness,
    or within the span of ``inplane_modes``), and the energy integrated.
    """
    E, nu, h = youngs_modulus, poisson_ratio, thickness
    gw = bending_basis.interpolate(modes @ q).grad
    eps_n = 0.5 * np.einsum("i...,j...->ij...", gw, gw)

    def sigma(eps):
        return E / (1 - nu**2) * ((1 - nu) * eps + nu * np.einsum("ii...->...", eps) *
                                  np.eye(2)[:, :, None, None])

    @skfem.BilinearForm
    def kform(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return h * E / (1 - nu**2) * ((1 - nu) * ddot(eu, ev) + nu * trace(eu) * trace(ev))

    @skfem.LinearForm
    def gform(v, w):
        return h * ddot(sigma(w["en"]), sym_grad(v))

    K = kform.assemble(inplane_basis)
    g = gform.assemble(inplane_basis, en=eps_n)
    u = np.zeros(inplane_basis.N)
    if inplane_modes is None:
        free = np.setdiff1d(np.arange(inplane_basis.N), inplane_fixed)
        u[free] = spla.spsolve(K[free][:, free].tocsc(), -g[free])
    else:
        Kr = inplane_modes.T @ (K @ inplane_modes)
        u = inplane_modes @ np.linalg.solve(Kr, -(inplane_modes.T @ g))
    eps = np.asarray(sym_grad(inplane_basis.interpolate(u))) + eps_n

    @skfem.Functional
    def energy(w):
        return 0.5 * h * ddot(sigma(w["eps"]), w["eps"])

    return float(energy.assemble(inplane_basis, eps=eps))
