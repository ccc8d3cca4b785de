"""Harmonic balance (HB) of the coupled discrete-time aeroelastic system.

The time march (:mod:`aeroplate.aeroelastic`) advances, with dt = dx / U,

    H q' + F_N(q') / 2 = Rq q + Rv v + Ra a - F_N(q) / 2 + Qn w_e' + Qc w_e,
    v' = 2 / dt (q' - q) - v,
    a' = Pa a + Gn w' + Gc w,   w = Ev v + Eq q + w_e,   w_e = w_alpha + w_gust,

primes at t + dt.  A periodic response of angular frequency omega, sampled at the
steps, is q_j = q(t_j) with q(t) = sum_k Q_k exp(i k omega t), the same for v, a
and F_N(q(t)).  Shifting by one step multiplies harmonic k by
z_k = exp(i k omega dt), so every linear relation holds harmonic by harmonic and
v and a are eliminated exactly:

    V_k = D_k Q_k,            D_k = (2 / dt) (z_k - 1) / (z_k + 1),
    A_k = (z_k I - Pa)^-1 (z_k Gn + Gc) (Ev V_k + Eq Q_k + W_k),

which leaves for the structural harmonics (c_k = (z_k + 1) / 2)

    L_k Q_k + N_k = B_k W_k,
    L_k = [z_k H - Rq - Rv D_k - Ra T_k (Ev D_k + Eq)] / c_k,
    B_k = [Ra T_k + z_k Qn + Qc] / c_k,     T_k = (z_k I - Pa)^-1 (z_k Gn + Gc),

with N_k the harmonics of F_N(q(t)), found by alternating frequency/time (AFT):
q(t) on a uniform grid of M points over one period (M >= 4 H + 2, so the cubic
folds no alias onto the kept harmonics), F_N there, back by the discrete Fourier
transform.  The period need not be a whole number of time steps.  At k = 0,
L_0 = K - Kaero and B_0 W_0 = Qalpha alpha0: the zeroth harmonic is the static
equilibrium problem, so a mean deflection (alpha0 != 0) comes out with the
oscillation.  The linear part is exact (no truncation): with F_N off, HB is the
transfer function of the linearized step.

Unknowns are real: X = [Q_0; a_1; b_1; ...; a_H; b_H] with
q(t) = Q_0 + sum_k (a_k cos k omega t + b_k sin k omega t), i.e. 2 Q_k = a_k - i b_k.

Gust: a frozen convected gust seen at collocation point x delayed by x / U;
``Harmonic`` (amplitude A): w_gust = -A sin(omega (t - x / U)); ``TwoHarmonic``
adds -A2 sin(2 omega (t - x / U) + phi12) (:mod:`aeroplate.gusts`).

Number of harmonics: H is raised from 5 in steps of two until, at the largest
response of the curve (tip RMS), (i) the tip RMS changes by less
than ``rms_tol`` (0.1 %) from H to H + 2 and (ii) the two highest harmonics
carry less than ``energy_tol`` (1e-4) of the energy of the tip-deflection signal,
sum_k>=1 |tip . Q_k|^2 (H = 3 never passed in the cases of docs/harmonic-balance.md).
Steps of two because at alpha0 = 0 the cubic plate is symmetric and the even
harmonics vanish: the highest kept harmonic alone may be empty while the next odd
one is not.  The curve is computed with H = 5, checked at its peak, and computed
once more if the check raised H.

Autonomous LCO: no gust, omega unknown, closed by the phase condition that the
sine part of the first harmonic of the tip deflection vanishes.
"""

from __future__ import annotations

import numbers
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import CaseError, ConvergenceError
from ..results import labelled as _labelled, provenance
from .fourier import real_basis
from ..runtime import blas_limited

__all__ = [
    "frequency_response_hb", "frequency_responses_hb", "lco_branch_hb", "PeriodicCurve",
    "LcoBranch", "HarmonicConvergence", "neimark_sacker_point", "periodic_state",
    "DiscreteOperators", "discrete_operators", "HarmonicBasis", "harmonic_basis",
    "ForcedProblem", "forced_problem", "LcoProblem", "lco_problem", "GustHarmonics",
    "gust_harmonics", "solve_forced", "solve_lco", "tip_statistics", "harmonic_energy",
]


# ----------------------------------------------------------------------------- linear part

_SCHUR: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _aero_schur(aero):
    """Pa = Z T Z^-1 with T diagonal (eigenvectors) or upper triangular (complex Schur).

    The ROM propagator is diagonalized (its eigenvector matrix is well conditioned,
    about 1e2), so (z I - Pa)^-1 is a division.  The full-order propagator is far from
    normal (eigenvector condition number near 1e17): there the complex Schur form is
    used and (z I - Pa)^-1 applied by triangular solves.  Returns (T, Z, Z^-1 Gn,
    Z^-1 Gc, diagonal).
    """
    try:
        return _SCHUR[aero]
    except (KeyError, TypeError):
        pass
    Pa = np.asarray(aero.Pa)
    Gc = aero.Gc if aero.Gc is not None else np.zeros_like(aero.Gn)
    out = None
    if Pa.shape[0] <= 64:
        lam, V = np.linalg.eig(Pa)
        if np.linalg.cond(V) < 1e6:
            Vi = np.linalg.inv(V)
            out = (lam, V, Vi @ aero.Gn, Vi @ Gc, True)
    if out is None:
        T, Z = sla.schur(Pa.astype(complex), output="complex")
        out = (T, Z, Z.conj().T @ aero.Gn, Z.conj().T @ Gc, False)
    try:
        _SCHUR[aero] = out
    except TypeError:  # not weak-referenceable: no caching
        pass
    return out


@dataclass(frozen=True, eq=False)
class DiscreteOperators:
    """The matrices of the coupled step at one airspeed, ready for harmonic evaluation.

    Attributes
    ----------
    speed, dt : m/s, s
    H, Rq, Rv, Ra : the q' equation of the step (about q = 0; F_N kept apart)
    Ev, Eq, Qn, Qc : normal-wash per modal velocity/displacement, force per w', w
    collocation_x : (n_wing,) m, streamwise positions of the collocation points
    """

    speed: float
    dt: float
    H: np.ndarray
    Rq: np.ndarray
    Rv: np.ndarray
    Ra: np.ndarray
    Ev: np.ndarray
    Eq: np.ndarray
    Qn: np.ndarray
    Qc: np.ndarray
    collocation_x: np.ndarray
    _T: np.ndarray
    _RaZ: np.ndarray
    _ZGn: np.ndarray
    _ZGc: np.ndarray
    _GnEv: np.ndarray
    _GnEq: np.ndarray
    _GcEv: np.ndarray
    _GcEq: np.ndarray
    _diagonal: bool = False

    @property
    def n(self) -> int:
        return self.H.shape[0]

    def harmonic_blocks(self, omega: float, n_harmonics: int, derivative: bool = False,
                        n_forcing: int | None = None):
        """L_k (H + 1, n, n) and B_k (F, n, n_wing), complex, k = 0..H (module docstring).

        ``n_forcing`` = F: B_k only for k < F (default all H + 1; a gust of one or two
        harmonics needs F = 2 or 3, so the (m, n_wing) products of the other harmonics are
        skipped).  L_k never forms them: T_k (Ev D_k + Eq) is Y_k (z_k G_nE + G_cE) with the
        (m, n) products G_nE = Z^-1 Gn (Ev D_k + Eq), G_cE likewise, precomputed.
        With ``derivative`` also dL_k/domega and dB_k/domega (exact, from dz_k/domega =
        i k dt z_k and d(zI - Pa)^-1/dz = -(zI - Pa)^-2).
        """
        n, dt = self.n, self.dt
        m = self._T.shape[0]
        nf = n_harmonics + 1 if n_forcing is None else max(1, min(int(n_forcing),
                                                                n_harmonics + 1))
        k = np.arange(n_harmonics + 1)
        z = np.exp(1j * k * omega * dt)
        c = 0.5 * (z + 1.0)
        D = (2.0 / dt) * (z - 1.0) / (z + 1.0)
        I_m = np.eye(m)
        # Y_k = Ra (z I - Pa)^-1 Z = RaZ (z I - T)^-1: solves with n right-hand sides
        if self._diagonal:
            inv = 1.0 / (z[:, None] - self._T[None, :])  # (H + 1, m)
            Y = self._RaZ[None] * inv[:, None, :]
            Y2 = Y * inv[:, None, :] if derivative else None
        elif m <= 64:
            At = np.swapaxes(z[:, None, None] * I_m - self._T[None], 1, 2)
            Y = np.swapaxes(np.linalg.solve(At, np.broadcast_to(self._RaZ.T, (k.size, m, n))),
                            1, 2)
            Y2 = np.swapaxes(np.linalg.solve(At, np.swapaxes(Y, 1, 2)), 1, 2) if derivative \
                else None
        else:
            Y = np.stack([sla.solve_triangular(zk * I_m - self._T, self._RaZ.T, trans="T").T
                          for zk in z])
            Y2 = np.stack([sla.solve_triangular(zk * I_m - self._T, Yk.T, trans="T").T
                           for zk, Yk in zip(z, Y)]) if derivative else None
        zc, Dc, cc = z[:, None, None], D[:, None, None], c[:, None, None]
        GnE = Dc * self._GnEv[None] + self._GnEq[None]   # Z^-1 Gn Ew_k
        GzE = zc * GnE + Dc * self._GcEv[None] + self._GcEq[None]   # Z^-1 (z Gn + Gc) Ew_k
        L = (zc * self.H[None] - self.Rq[None] - Dc * self.Rv[None] - Y @ GzE) / cc
        Gz = z[:nf, None, None] * self._ZGn[None] + self._ZGc[None]
        Ta = Y[:nf] @ Gz
        B = (Ta + zc[:nf] * self.Qn[None] + self.Qc[None]) / cc[:nf]
        if not derivative:
            return L, B
        dD = ((4.0 / dt) / (z + 1.0) ** 2)[:, None, None]
        TaEv = Y @ (zc * self._GnEv[None] + self._GcEv[None])
        dLnum = (self.H[None] - dD * self.Rv[None] - (Y @ GnE - Y2 @ GzE) - dD * TaEv)
        dzw = (1j * k * dt * z)[:, None, None]
        dL = (dLnum - 0.5 * L) / cc * dzw
        dTa = Y[:nf] @ self._ZGn[None] - Y2[:nf] @ Gz
        dB = (dTa + self.Qn[None] - 0.5 * B) / cc[:nf] * dzw[:nf]
        return L, B, dL, dB


def discrete_operators(system, speed: float) -> DiscreteOperators:
    """Collect the step matrices of ``system`` at airspeed ``speed`` (m/s)."""
    b = system.blocks(speed)
    H, Rq, Rv, Ra = system.step_matrices(speed)
    T, Z, ZGn, ZGc, diagonal = _aero_schur(system.aero)
    x = np.asarray(system.lattice.layout.collocation_x, dtype=float)
    return DiscreteOperators(float(speed), float(b.dt), H, Rq, Rv, Ra, b.Ev, b.Eq, b.Qn, b.Qc, x,
                             T, np.asarray(Ra) @ Z, ZGn, ZGc, ZGn @ b.Ev, ZGn @ b.Eq,
                             ZGc @ b.Ev, ZGc @ b.Eq, diagonal)


def _real_blocks(L: np.ndarray) -> np.ndarray:
    """Real matrix of X -> [L_0 Q_0; Re/Im rows of L_k (a_k - i b_k)] (module docstring)."""
    Hn, n = L.shape[0] - 1, L.shape[1]
    nb = 2 * Hn + 1
    out = np.zeros((nb, n, nb, n))
    out[0, :, 0, :] = L[0].real
    ic = np.arange(1, nb, 2)   # rows/columns of a_k
    Lr, Li = L[1:].real, L[1:].imag
    out[ic, :, ic, :] = Lr
    out[ic, :, ic + 1, :] = Li
    out[ic + 1, :, ic, :] = -Li
    out[ic + 1, :, ic + 1, :] = Lr
    return out.reshape(nb * n, nb * n)


def _real_forcing(B: np.ndarray, W: np.ndarray, n_harmonics: int) -> np.ndarray:
    """Right-hand side [B_0 W_0; Re 2 B_k W_k; -Im 2 B_k W_k] for complex gust harmonics W
    (harmonics above those of B or W are zero)."""
    Hn, n = int(n_harmonics), B.shape[1]
    out = np.zeros((2 * Hn + 1) * n)
    out[:n] = (B[0] @ W[0]).real
    for k in range(1, min(Hn, B.shape[0] - 1, W.shape[0] - 1) + 1):
        g = 2.0 * (B[k] @ W[k])
        i = (2 * k - 1) * n
        out[i:i + n] = g.real
        out[i + n:i + 2 * n] = -g.imag
    return out


# ----------------------------------------------------------------------------- AFT

@dataclass(frozen=True, eq=False)
class HarmonicBasis:
    """Real Fourier basis on a uniform grid of one period.

    Attributes
    ----------
    n_harmonics : H
    n_time : M grid points, theta_j = 2 pi j / M
    values : (M, 2H + 1) [1, cos theta, sin theta, ..., cos H theta, sin H theta]
    projector : (2H + 1, M) least-squares (exact DFT) inverse of ``values``
    weights : (M, 2H + 1, 2H + 1) products projector[r, t] values[t, s] (AFT Jacobian)
    """

    n_harmonics: int
    n_time: int
    values: np.ndarray
    projector: np.ndarray
    weights: np.ndarray

    def to_time(self, X: np.ndarray) -> np.ndarray:
        """q(theta_j), shape (M, n), from coefficients X (2H + 1, n)."""
        return self.values @ X

    def to_coefficients(self, f: np.ndarray) -> np.ndarray:
        return self.projector @ f


def harmonic_basis(n_harmonics: int, n_time: int | None = None) -> HarmonicBasis:
    """Basis for H harmonics; M defaults to max(32, 4H + 4) rounded up to even (alias-free)."""
    Hn = int(n_harmonics)
    if Hn < 1:
        raise CaseError(f"n_harmonics must be an integer >= 1; got {n_harmonics!r}")
    M = max(32, 4 * Hn + 4) if n_time is None else int(n_time)
    if M < 4 * Hn + 2:
        raise CaseError(f"n_time must be >= 4 n_harmonics + 2 = {4 * Hn + 2} for an alias-free "
                        f"cubic; got {M}")
    V, P, W = real_basis(Hn, M)
    return HarmonicBasis(Hn, M, V, P, W)


def _aft(cubic, basis: HarmonicBasis, X: np.ndarray, jacobian: bool = True):
    """Harmonics of F_N(q(t)) (2H + 1, n) and their Jacobian ((2H + 1) n, (2H + 1) n)."""
    q = basis.to_time(X)
    F = basis.to_coefficients(cubic.force(q))
    if not jacobian:
        return F, None
    J = cubic.jacobian(q)  # (M, n, n)
    nb = basis.values.shape[1]
    n = X.shape[1]
    # dF[r, i] / dX[s, j] = sum_t P[r, t] V[t, s] J[t, i, j]: one matrix product
    D = (basis.weights.reshape(basis.n_time, nb * nb).T @ J.reshape(basis.n_time, n * n))
    D = D.reshape(nb, nb, n, n).transpose(0, 2, 1, 3)
    return F, D.reshape(nb * n, nb * n)


# ----------------------------------------------------------------------------- gust

@dataclass(frozen=True)
class GustHarmonics:
    """A one- or two-harmonic frozen convected gust (amplitudes in deg, phase in deg)."""

    amplitude_deg: float
    second_amplitude_deg: float = 0.0
    phase_deg: float = 0.0

    def coefficients(self, omega: float, speed: float, x: np.ndarray, alpha0_deg: float,
                     n_harmonics: int) -> np.ndarray:
        """Complex harmonics W_k (H + 1, n_wing) of w_e = w_alpha + w_gust (module docstring).

        w(t) = W_0 + sum_k 2 Re(W_k exp(i k omega t)).  -A sin(theta - phi) gives
        2 W_1 = i A exp(-i phi), phi = omega x / U.
        """
        W = np.zeros((n_harmonics + 1, x.size), dtype=complex)
        W[0] = -np.radians(alpha0_deg)
        phi = omega * x / speed
        W[1] = 0.5j * np.radians(self.amplitude_deg) * np.exp(-1j * phi)
        if n_harmonics >= 2 and self.second_amplitude_deg:
            W[2] = 0.5j * np.radians(self.second_amplitude_deg) * np.exp(
                1j * (np.radians(self.phase_deg) - 2 * phi))
        return W

    def derivative(self, W: np.ndarray, speed: float, x: np.ndarray) -> np.ndarray:
        """dW_k/domega of the harmonics ``W`` (the phase of harmonic k is -k omega x / U)."""
        k = np.arange(W.shape[0])[:, None]
        return -1j * k * (x / speed)[None, :] * W


def gust_harmonics(gust) -> GustHarmonics:
    """GustHarmonics of an :mod:`aeroplate.gusts` ``Harmonic`` or ``TwoHarmonic`` (constant
    amplitudes, no onset)."""
    from ..gusts import Harmonic, TwoHarmonic

    if not isinstance(gust, (Harmonic, TwoHarmonic)):
        raise CaseError(f"harmonic balance needs a Harmonic or TwoHarmonic gust; got {gust!r}")
    if getattr(gust, "onset", 0.0) not in (0, 0.0):
        raise CaseError(f"a periodic response needs a gust without onset; got onset = {gust.onset}")
    amps = [gust.amplitude_deg, getattr(gust, "second_amplitude_deg", 0.0)]
    if not all(isinstance(a, (int, float)) for a in amps):
        raise CaseError(f"harmonic balance needs constant gust amplitudes (deg); got {amps}")
    return GustHarmonics(float(amps[0]), float(amps[1]), float(getattr(gust, "phase_deg", 0.0)))


# ----------------------------------------------------------------------------- problems

def harmonic_energy(X: np.ndarray, omega_modes: np.ndarray) -> np.ndarray:
    """Linear strain energy sum_i omega_i^2 (a_ki^2 + b_ki^2) / 2 of harmonics k = 1..H
    (a diagnostic: it weighs the higher modes that the higher harmonics excite)."""
    Hn = (X.shape[0] - 1) // 2
    ab = X[1:].reshape(Hn, 2, -1)
    return 0.5 * np.sum(omega_modes**2 * (ab**2).sum(axis=1), axis=1)


def tip_statistics(X: np.ndarray, tip: np.ndarray) -> tuple[float, float]:
    """(mean, RMS about the mean) of the tip deflection tip . q(t), m, from X (2H + 1, n)."""
    c = X @ tip
    return float(c[0]), float(np.sqrt(0.5 * np.sum(c[1:] ** 2)))


def _forced_harmonics(W: np.ndarray) -> int:
    """1 + the highest harmonic with a non-zero gust coefficient (at least 1)."""
    nz = np.flatnonzero(np.any(W != 0, axis=1))
    return int(nz[-1]) + 1 if nz.size else 1


@dataclass(frozen=True, eq=False)
class ForcedProblem:
    """HB residual of the gust-forced periodic response at fixed (U, alpha0, gust).

    R(X, omega) = Lin(omega) X + N(X) - G(omega), X flattened (2H + 1) n.  The
    parameter is the gust frequency omega (rad/s).
    """

    system: object
    ops: DiscreteOperators
    basis: HarmonicBasis
    gust: GustHarmonics
    alpha0_deg: float
    nonlinear: bool

    @property
    def n_harmonics(self) -> int:
        return self.basis.n_harmonics

    @property
    def size(self) -> int:
        return (2 * self.n_harmonics + 1) * self.ops.n

    def linear(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        Hn = self.n_harmonics
        W = self.gust.coefficients(omega, self.ops.speed, self.ops.collocation_x,
                                   self.alpha0_deg, Hn)
        L, B = self.ops.harmonic_blocks(omega, Hn, n_forcing=_forced_harmonics(W))
        return _real_blocks(L), _real_forcing(B, W, Hn)

    def linear_with_derivative(self, omega: float):
        """(Lin, G, dLin/domega, dG/domega), exact."""
        Hn = self.n_harmonics
        x = self.ops.collocation_x
        W = self.gust.coefficients(omega, self.ops.speed, x, self.alpha0_deg, Hn)
        L, B, dL, dB = self.ops.harmonic_blocks(omega, Hn, derivative=True,
                                                n_forcing=_forced_harmonics(W))
        dW = self.gust.derivative(W, self.ops.speed, x)
        dG = _real_forcing(dB, W, Hn) + _real_forcing(B, dW, Hn)
        return _real_blocks(L), _real_forcing(B, W, Hn), _real_blocks(dL), dG

    def residual(self, x: np.ndarray, omega: float) -> np.ndarray:
        A, g = self.linear(omega)
        r = A @ x - g
        if self.nonlinear:
            r = r + _aft(self.system.structure.cubic, self.basis, x.reshape(-1, self.ops.n),
                         jacobian=False)[0].ravel()
        return r

    def jacobian(self, x: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R, dR/dX, dR/domega), all exact."""
        A, g, dA, dg = self.linear_with_derivative(omega)
        r = A @ x - g
        J = A
        if self.nonlinear:
            F, D = _aft(self.system.structure.cubic, self.basis, x.reshape(-1, self.ops.n))
            r = r + F.ravel()
            J = A + D
        return r, J, dA @ x - dg

    def linear_solution(self, omega: float) -> np.ndarray:
        """Solution with F_N linearized about the static equilibrium (start guess)."""
        A, g = self.linear(omega)
        if not self.nonlinear:
            return np.linalg.solve(A, g)
        eq = self.system.static(self.ops.speed, self.alpha0_deg)
        n = self.ops.n
        x0 = np.zeros(self.size)
        x0[:n] = eq.q
        F, D = _aft(self.system.structure.cubic, self.basis, x0.reshape(-1, n))
        Jt = A + D
        return x0 + np.linalg.solve(Jt, g - A @ x0 - F.ravel())


def forced_problem(system, speed: float, alpha0_deg: float, gust: GustHarmonics,
                   n_harmonics: int, n_time: int | None = None) -> ForcedProblem:
    return ForcedProblem(system, discrete_operators(system, speed),
                         harmonic_basis(n_harmonics, n_time), gust, float(alpha0_deg),
                         bool(system.nonlinear))


def newton(fun, x0: np.ndarray, tol: float = 1e-10, max_iter: int = 30, what: str = "HB"):
    """Damped Newton on fun(x) -> (r, J); converged when |dx| <= tol (|x| + 1e-12 scale).

    Returns (x, iterations).  Raises ConvergenceError with the last iterate.
    """
    x = np.array(x0, dtype=float)
    r, J = fun(x)
    rn = np.linalg.norm(r)
    scale = max(np.linalg.norm(x), 1e-300)
    for it in range(1, max_iter + 1):
        try:
            dx = np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            raise ConvergenceError(f"{what}: singular Jacobian at Newton iteration {it}",
                                   last_iterate=x, residual=rn) from None
        lam = 1.0
        for _ in range(10):
            xt = x - lam * dx
            rt, Jt = fun(xt)
            rtn = np.linalg.norm(rt)
            if np.isfinite(rtn) and (rtn < rn or lam < 0.02 or rn < 1e-300):
                break
            lam *= 0.5
        x, r, J, rn = xt, rt, Jt, rtn
        if np.linalg.norm(lam * dx) <= tol * max(np.linalg.norm(x), scale):
            return x, it
    raise ConvergenceError(f"{what}: Newton did not converge in {max_iter} iterations "
                           f"(residual {rn:.3e})", last_iterate=x, residual=rn)


@blas_limited
def solve_forced(problem: ForcedProblem, omega: float, x0: np.ndarray | None = None,
                 tol: float = 1e-10, max_iter: int = 30) -> tuple[np.ndarray, int]:
    """Periodic response at gust frequency omega (rad/s): (X flattened, Newton iterations)."""
    x0 = problem.linear_solution(omega) if x0 is None else x0
    A, g = problem.linear(omega)
    if not problem.nonlinear:
        return np.linalg.solve(A, g), 0
    cubic = problem.system.structure.cubic
    n = problem.ops.n

    def fun(x):
        F, D = _aft(cubic, problem.basis, x.reshape(-1, n))
        return A @ x - g + F.ravel(), A + D

    return newton(fun, x0, tol, max_iter, what=f"forced HB at {omega / (2 * np.pi):.4g} Hz")


def resize(x: np.ndarray, n: int, n_harmonics: int) -> np.ndarray:
    """Coefficients padded with zeros (or truncated) to ``n_harmonics`` harmonics."""
    X = x.reshape(-1, n)
    out = np.zeros((2 * n_harmonics + 1, n))
    k = min(X.shape[0], out.shape[0])
    out[:k] = X[:k]
    return out.ravel()


# ----------------------------------------------------------------------------- LCO

@dataclass(frozen=True, eq=False)
class LcoProblem:
    """HB residual of the autonomous limit cycle at airspeed U (the parameter).

    Unknowns y = [X; omega]; equations [R(X, omega; U); tip . b_1].  Without gust
    the excitation is only alpha0 (zeroth harmonic).
    """

    system: object
    basis: HarmonicBasis
    alpha0_deg: float
    tip: np.ndarray

    @property
    def n_harmonics(self) -> int:
        return self.basis.n_harmonics

    @property
    def size(self) -> int:
        return (2 * self.n_harmonics + 1) * self.system.n_modes + 1

    def _lin(self, omega: float, speed: float):
        ops = discrete_operators(self.system, speed)
        L, B = ops.harmonic_blocks(omega, self.n_harmonics, n_forcing=1)
        W = np.zeros((1, ops.collocation_x.size), dtype=complex)
        W[0] = -np.radians(self.alpha0_deg)
        return _real_blocks(L), _real_forcing(B, W, self.n_harmonics)

    def _core(self, y: np.ndarray, speed: float, jac: bool):
        n = self.system.n_modes
        x, omega = y[:-1], float(y[-1])
        A, g = self._lin(omega, speed)
        F, D = _aft(self.system.structure.cubic, self.basis, x.reshape(-1, n), jacobian=jac)
        r = np.empty(y.size)
        r[:-1] = A @ x - g + (F.ravel() if self.system.nonlinear else 0.0)
        r[-1] = self.tip @ x[2 * n:3 * n] / self.system.structure.thickness * 1e3
        return r, A, D

    def residual(self, y: np.ndarray, speed: float) -> np.ndarray:
        return self._core(y, speed, False)[0]

    def jacobian(self, y: np.ndarray, speed: float):
        """(R, dR/dy, dR/dU); omega and U derivatives by central differences."""
        n = self.system.n_modes
        x, omega = y[:-1], float(y[-1])
        r, A, D = self._core(y, speed, True)
        N = y.size
        J = np.zeros((N, N))
        J[:-1, :-1] = A + (D if self.system.nonlinear else 0.0)
        J[-1, 2 * n:3 * n] = self.tip / self.system.structure.thickness * 1e3
        h = 1e-6 * max(abs(omega), 1.0)
        Ap, gp = self._lin(omega + h, speed)
        Am, gm = self._lin(omega - h, speed)
        J[:-1, -1] = ((Ap - Am) @ x - (gp - gm)) / (2 * h)
        hu = 1e-6 * speed
        Ap, gp = self._lin(omega, speed + hu)
        Am, gm = self._lin(omega, speed - hu)
        dU = np.zeros(N)
        dU[:-1] = ((Ap - Am) @ x - (gp - gm)) / (2 * hu)
        return r, J, dU


def lco_problem(system, alpha0_deg: float, n_harmonics: int,
                n_time: int | None = None) -> LcoProblem:
    return LcoProblem(system, harmonic_basis(n_harmonics, n_time), float(alpha0_deg),
                      _tip(system))


@blas_limited
def solve_lco(problem: LcoProblem, speed: float, y0: np.ndarray, tol: float = 1e-10,
              max_iter: int = 40) -> tuple[np.ndarray, int]:
    """Limit cycle at airspeed U from the guess y0 = [X; omega]."""
    def fun(y):
        r, J, _ = problem.jacobian(y, speed)
        return r, J

    return newton(fun, y0, tol, max_iter, what=f"LCO HB at {speed:.4g} m/s")


# ----------------------------------------------------------------------------- results

def _frozen(a) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class HarmonicConvergence:
    """How the number of harmonics H was chosen, at the largest response of the curve.

    Attributes
    ----------
    harmonics : the H used
    frequency_hz : where the check was made (the point of largest tip RMS)
    rms_change : |RMS(H + 2) / RMS(H) - 1| there
    top_energy_fraction : share of the tip-deflection signal energy (sum_k |tip . Q_k|^2,
        k >= 1) in harmonics H - 1 and H
    rms_tol, energy_tol : the criterion; converged : both held
    history : ((H, rms_change, top_energy_fraction), ...) for every H tried
    """

    harmonics: int
    frequency_hz: float
    rms_change: float
    top_energy_fraction: float
    rms_tol: float
    energy_tol: float
    converged: bool
    history: tuple

    def to_dict(self) -> dict:
        return {"harmonics": self.harmonics, "frequency_hz": self.frequency_hz,
                "rms_change": self.rms_change, "top_energy_fraction": self.top_energy_fraction,
                "rms_tol": self.rms_tol, "energy_tol": self.energy_tol,
                "converged": self.converged,
                "history": [{"harmonics": h, "rms_change": r, "top_energy_fraction": e}
                            for h, r, e in self.history]}


@dataclass(frozen=True, eq=False)
class PeriodicCurve:
    """Frequency-response curve of the periodic gust response, in continuation order.

    Attributes
    ----------
    method : ``"hb"``
    harmonics : number of harmonics H
    speed (m/s), alpha0_deg, amplitude_deg : the condition
    frequency_hz : (n_points,) gust frequency of each point (a frequency can repeat on
        several branches)
    rms_deflection_over_thickness : (n_points,) tip RMS about the mean over h
    mean_deflection : (n_points,) m, mean tip deflection
    stable : (n_points,) bool, from Hill's method (:mod:`.floquet`); ``to_dict`` gives
        None for every point when ``stability_computed`` is False
    max_multiplier : (n_points,) largest |mu| per step (stable below 1; NaN where not
        evaluated, see ``floquet.stability_along``)
    stability_computed : whether Hill's method ran
    coefficients : (n_points, 2H + 1, n) real harmonic coefficients of q
    folds : ((frequency_hz, rms_deflection_over_thickness), ...) located folds
    peak_frequency_hz : frequency of the largest RMS on the curve
    convergence : how H was chosen
    message : why the continuation stopped
    """

    method: str
    harmonics: int
    speed: float
    alpha0_deg: float
    amplitude_deg: float
    frequency_hz: np.ndarray
    rms_deflection_over_thickness: np.ndarray
    mean_deflection: np.ndarray
    stable: np.ndarray
    max_multiplier: np.ndarray
    coefficients: np.ndarray
    folds: tuple
    peak_frequency_hz: float
    convergence: HarmonicConvergence
    message: str
    stability_computed: bool = True
    labels: object = None  # ModelLabels of the system that produced it
    case: object = None  # the case of that system

    def to_xarray(self):
        """The curve as a Dataset over its points in continuation order (NetCDF-ready), with
        the case TOML and the package version attached (when the case is known)."""
        import xarray as xr
        ds = xr.Dataset(
            {"frequency": ("point", self.frequency_hz, {"units": "Hz"}),
             "rms_deflection_over_thickness": ("point", self.rms_deflection_over_thickness),
             "mean_deflection": ("point", self.mean_deflection, {"units": "m"}),
             "stable": ("point", self.stable.astype(int) if self.stability_computed
                        else np.full(self.frequency_hz.shape, -1)),
             "max_multiplier": ("point", self.max_multiplier)},
            attrs={"method": self.method, "harmonics": int(self.harmonics),
                   "speed_m_s": float(self.speed), "alpha0_deg": float(self.alpha0_deg),
                   "gust_amplitude_deg": float(self.amplitude_deg),
                   "peak_frequency_hz": float(self.peak_frequency_hz),
                   "folds_hz": ", ".join(f"{f:.4f}" for f, _ in self.folds),
                   "message": self.message})
        if self.case is not None:
            ds.attrs.update(provenance(self.case, self.labels))
        return ds

    def to_dict(self) -> dict:
        """The JSON form, with the labels of the model that produced it."""
        out = self._plain_dict()
        return out | ({} if self.labels is None else self.labels.to_dict())

    def _plain_dict(self) -> dict:
        known = self.stability_computed
        return {"method": self.method, "harmonics": int(self.harmonics),
                "points": [{"frequency_hz": float(f), "rms_deflection_over_thickness": float(r),
                            "stable": bool(s) if known else None}
                           for f, r, s in zip(self.frequency_hz,
                                              self.rms_deflection_over_thickness, self.stable)],
                "folds": [{"frequency_hz": float(f), "rms_deflection_over_thickness": float(r)}
                          for f, r in self.folds],
                "peak_frequency_hz": float(self.peak_frequency_hz)}


@dataclass(frozen=True, eq=False)
class LcoBranch:
    """Limit-cycle branch in airspeed from the flutter onset (Neimark-Sacker point).

    Attributes
    ----------
    harmonics, alpha0_deg
    onset_speed, onset_frequency_hz : where the linearized eigenvalue crosses |z| = 1
    speed : (n_points,) m/s; rms_deflection_over_thickness, mean_deflection (m),
    frequency_hz, stable, max_multiplier : per point, in continuation order
    coefficients : (n_points, 2H + 1, n)
    folds : ((speed, rms_deflection_over_thickness), ...)
    message : why the continuation stopped; stability_computed : whether Hill's method ran
    """

    method: str
    harmonics: int
    alpha0_deg: float
    onset_speed: float
    onset_frequency_hz: float
    speed: np.ndarray
    rms_deflection_over_thickness: np.ndarray
    mean_deflection: np.ndarray
    frequency_hz: np.ndarray
    stable: np.ndarray
    max_multiplier: np.ndarray
    coefficients: np.ndarray
    folds: tuple
    message: str
    stability_computed: bool = True
    labels: object = None  # ModelLabels of the system that produced it
    case: object = None  # the case of that system

    def to_xarray(self):
        """The branch as a Dataset over its points in continuation order (NetCDF-ready),
        with the case TOML and the package version attached (when the case is known).
        ``stable`` is 1 / 0, or -1 everywhere when Hill's method did not run."""
        import xarray as xr
        ds = xr.Dataset(
            {"speed": ("point", self.speed, {"units": "m/s"}),
             "frequency": ("point", self.frequency_hz, {"units": "Hz"}),
             "rms_deflection_over_thickness": ("point", self.rms_deflection_over_thickness),
             "mean_deflection": ("point", self.mean_deflection, {"units": "m"}),
             "stable": ("point", self.stable.astype(int) if self.stability_computed
                        else np.full(self.speed.shape, -1)),
             "max_multiplier": ("point", self.max_multiplier)},
            attrs={"method": self.method, "harmonics": int(self.harmonics),
                   "alpha0_deg": float(self.alpha0_deg),
                   "onset_speed_m_s": float(self.onset_speed),
                   "onset_frequency_hz": float(self.onset_frequency_hz),
                   "folds_m_s": ", ".join(f"{u:.4f}" for u, _ in self.folds),
                   "message": self.message})
        if self.case is not None:
            ds.attrs.update(provenance(self.case, self.labels))
        return ds

    def to_dict(self) -> dict:
        """The JSON form, with the labels of the model that produced it."""
        out = self._plain_dict()
        return out | ({} if self.labels is None else self.labels.to_dict())

    def _plain_dict(self) -> dict:
        known = self.stability_computed
        return {"method": self.method, "harmonics": int(self.harmonics),
                "alpha0_deg": float(self.alpha0_deg),
                "onset_speed_m_s": float(self.onset_speed),
                "onset_frequency_hz": float(self.onset_frequency_hz),
                "points": [{"speed_m_s": float(u), "rms_deflection_over_thickness": float(r),
                            "frequency_hz": float(f), "stable": bool(s) if known else None}
                           for u, r, f, s in zip(self.speed, self.rms_deflection_over_thickness,
                                                 self.frequency_hz, self.stable)],
                "folds": [{"speed_m_s": float(u), "rms_deflection_over_thickness": float(r)}
                          for u, r in self.folds]}


# ----------------------------------------------------------------------------- forced curve

def _tip(system) -> np.ndarray:
    return np.asarray(system.tip_shape, dtype=float)


def _coordinate_scale(system) -> float:
    """Modal amplitude that moves the tip by one thickness (scales the continuation)."""
    return system.structure.thickness / max(np.abs(_tip(system)).max(), 1e-300)


def _top_energy(X: np.ndarray, tip: np.ndarray) -> float:
    c = X[1:] @ tip
    e = (c.reshape(-1, 2) ** 2).sum(axis=1)
    tot = e.sum()
    return float(e[-2:].sum() / tot) if tot > 0 else 0.0


def _forced_branch(problem: ForcedProblem, f_start: float, f_stop: float, settings, xs: float):
    from .continuation import continue_branch

    def jac(u, f):
        r, J, dr = problem.jacobian(u * xs, 2 * np.pi * f)
        return r, J * xs, dr * 2 * np.pi

    x0, _ = solve_forced(problem, 2 * np.pi * f_start)
    return continue_branch(jac, x0 / xs, f_start, f_stop, settings)


def _check_harmonics(system, speed, alpha0_deg, gust, H, x, f, tip, n_time):
    """(rms_change, top_energy_fraction) at (x, f) comparing H with H + 2."""
    n = system.n_modes
    p2 = forced_problem(system, speed, alpha0_deg, gust, H + 2, n_time)
    x2, _ = solve_forced(p2, 2 * np.pi * f, resize(x, n, H + 2))
    r1 = tip_statistics(x.reshape(-1, n), tip)[1]
    r2 = tip_statistics(x2.reshape(-1, n), tip)[1]
    return (abs(r2 / r1 - 1) if r1 > 0 else 0.0), _top_energy(x.reshape(-1, n), tip)


@blas_limited
def frequency_response_hb(system, speed: float, alpha0_deg: float, f_start: float,
                          f_stop: float, amplitude_deg: float = 0.75,
                          second_amplitude_deg: float = 0.0, phase_deg: float = 0.0,
                          n_harmonics: int | None = None, rms_tol: float = 1e-3,
                          energy_tol: float = 1e-4, max_harmonics: int = 15,
                          stability: bool = True, stability_stride: int = 10, settings=None,
                          n_time: int | None = None) -> PeriodicCurve:
    """Periodic tip response vs gust frequency by harmonic balance and pseudo-arclength
    continuation, with the stability of every point.

    Parameters
    ----------
    system : an AeroelasticSystem (ROM or full order, nonlinear or not)
    speed : airspeed, m/s; alpha0_deg : incidence, deg
    f_start, f_stop : gust frequency range, Hz (continued from f_start; f_start > f_stop
        continues downwards)
    amplitude_deg, second_amplitude_deg, phase_deg : gust A1, A2 (deg) and phi12 (deg)
        of a ``TwoHarmonic`` gust (A2 = 0: ``Harmonic``)
    n_harmonics : fixed H; default: chosen by the criterion (module docstring), raised
        from 5 in steps of two up to ``max_harmonics``
    rms_tol, energy_tol : the criterion (0.1 % RMS change, 1e-4 energy in the two
        highest harmonics)
    stability : label every point stable or not by Hill's method (:mod:`.floquet`; ROM
        sizes only: a CaseError names the size for the full-order lattice),
        evaluated at the ends of every fold-free segment and every ``stability_stride``-th
        point, a change of verdict inside a segment bisected to adjacent points
        (``floquet.stability_along``); False leaves ``stable`` all True and
        ``max_multiplier`` NaN
    settings : :class:`.continuation.ContinuationSettings` in the scaled variables
        (tip deflection over h, frequency in Hz); default ds = 0.1, ds_max = 0.3 and up
        to 2000 points (the 2-25 Hz curve at 30 m/s, 1 deg, with its six folds, needs 403)

    Returns
    -------
    PeriodicCurve

    Examples
    --------
    >>> curve = frequency_response_hb(model.system("rom"), 20.0, 0.0, 4.0, 16.0)  # doctest: +SKIP
    >>> curve.to_dict()["peak_frequency_hz"]  # doctest: +SKIP
    """
    job = _CurveJob(system, speed, alpha0_deg, f_start, f_stop, amplitude_deg,
                    second_amplitude_deg, phase_deg, n_harmonics, rms_tol, energy_tol,
                    max_harmonics, bool(stability), stability_stride, settings, n_time)
    branch = _curve_branch(job)
    return _curve(job, branch, _curve_stability(job, branch) if job.stability else None)


@blas_limited
def frequency_responses_hb(system, conditions, f_start: float, f_stop: float,
                           **options) -> list:
    """Several harmonic-balance curves, each continued while the last one's stability runs.

    The continuation of a curve is interpreter-bound and runs on this thread; Hill's
    eigenproblems release the interpreter lock, so the stability of each curve runs on a
    background thread (with its own ``floquet.stability_along`` workers) while the next
    curve is continued.  Each curve is computed exactly as by :func:`frequency_response_hb`
    alone (the same calls on the same inputs).

    Parameters
    ----------
    conditions : iterable of (speed m/s, alpha0 deg)
    f_start, f_stop, options : as for :func:`frequency_response_hb`

    Returns
    -------
    list, in the order of ``conditions``, of a PeriodicCurve or, for a curve that
    failed, the :class:`aeroplate.errors.AeroplateError` it raised (the others go on)
    """
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from ..errors import AeroplateError

    options = _job_options(options)
    pairs = []
    for c in conditions:
        if not (isinstance(c, (tuple, list)) and len(c) == 2):
            raise CaseError(f"conditions must be (speed m/s, alpha0 deg) pairs; got {c!r}")
        pairs.append(tuple(c))
    stop = threading.Event()  # set on an error or Ctrl-C: the stability runs stop early
    background = ThreadPoolExecutor(max_workers=1)
    pending = []
    try:
        for U, a in pairs:
            try:  # a curve's inputs, its continuation and then its stability, in its slot
                job = _CurveJob(system, U, a, f_start, f_stop, **options)
                branch = _curve_branch(job)
            except AeroplateError as exc:
                pending.append((None, exc, None))
                continue
            pending.append((job, branch, background.submit(_curve_stability, job, branch, stop)
                            if job.stability else None))
        out = []
        for job, branch, future in pending:
            if isinstance(branch, AeroplateError):
                out.append(branch)
                continue
            try:
                out.append(_curve(job, branch, None if future is None else future.result()))
            except AeroplateError as exc:
                out.append(exc)
        return out
    finally:  # on an error or Ctrl-C, stop the stability runs and drop those not started
        stop.set()
        background.shutdown(wait=True, cancel_futures=True)


class _Stopped(Exception):
    """Raised inside a stability run that its caller no longer waits for."""


def _job_options(options: dict) -> dict:
    """``options`` completed by frequency_response_hb's defaults (its signature is the one
    source of them); an unknown name is a CaseError."""
    import inspect

    defaults = {k: p.default for k, p in inspect.signature(frequency_response_hb)
                .parameters.items() if p.default is not inspect.Parameter.empty}
    bad = sorted(set(options) - set(defaults))
    if bad:
        raise CaseError(f"unknown harmonic-balance option(s) {bad}; expected some of "
                        f"{', '.join(defaults)}")
    return {**defaults, **options}


@dataclass(frozen=True, eq=False)
class _CurveJob:
    """The inputs of one frequency-response curve, checked (see frequency_response_hb)."""

    system: object
    speed: float
    alpha0_deg: float
    f_start: float
    f_stop: float
    amplitude_deg: float
    second_amplitude_deg: float
    phase_deg: float
    n_harmonics: int | None
    rms_tol: float
    energy_tol: float
    max_harmonics: int
    stability: bool
    stability_stride: int
    settings: object
    n_time: int | None

    def __post_init__(self):
        from .continuation import ContinuationSettings

        for name in ("speed", "f_start", "f_stop"):
            v = getattr(self, name)
            if not (isinstance(v, numbers.Real) and np.isfinite(v) and v > 0):
                raise CaseError(f"{name} must be a positive number; got {v!r}")
            object.__setattr__(self, name, float(v))
        from ..gusts import Harmonic
        from ..inputs import alpha0_deg as checked_alpha0
        from .simulation import check_resolved
        object.__setattr__(self, "alpha0_deg", checked_alpha0(self.alpha0_deg))
        if self.f_start == self.f_stop:
            raise CaseError(f"f_start and f_stop must differ; got {self.f_start} and "
                            f"{self.f_stop}")
        # the gust of the discrete-time system must be resolvable at this speed, as in
        # the march (its response harmonics above the Nyquist frequency alias onto lower
        # ones, as the sampled system has them)
        check_resolved(Harmonic(frequency=max(self.f_start, self.f_stop)), self.speed,
                       self.system.blocks(self.speed).dt)
        H = self.n_harmonics
        if H is not None and (int(H) != H or H < 1):
            raise CaseError(f"n_harmonics must be a positive integer or None; got {H!r}")
        system = self.system
        hill_size = (2 * (H or 5) + 3) * (system.aero.n_states + 2 * system.n_modes)
        if self.stability and hill_size > 2000:
            raise CaseError(f"stability=True needs a Hill eigenproblem of size {hill_size} for "
                            f"this system ({system.aero.n_states} aerodynamic states): use the "
                            "ROM, or stability=False for the full-order curve")
        if self.settings is None:
            object.__setattr__(self, "settings",
                               ContinuationSettings(ds=0.1, ds_max=0.3, max_steps=2000))

    @property
    def gust(self) -> GustHarmonics:
        return GustHarmonics(float(self.amplitude_deg), float(self.second_amplitude_deg),
                             float(self.phase_deg))


@dataclass(frozen=True, eq=False)
class _CurveBranch:
    """A continued curve at its final H, before its stability."""

    harmonics: int
    X: np.ndarray          # (n_points, 2H + 1, n) coefficients
    freq: np.ndarray       # (n_points,) Hz
    rms: np.ndarray        # (n_points,) tip RMS, m
    peak: int              # index of the largest RMS
    convergence: HarmonicConvergence
    branch: object         # the continuation's Branch (folds, message)


def _curve_branch(job: _CurveJob) -> _CurveBranch:
    """Continue the curve, raising H at its peak until the criterion holds."""
    system, speed, alpha0_deg, gust = job.system, job.speed, job.alpha0_deg, job.gust
    tip = _tip(system)
    xs = _coordinate_scale(system)
    n = system.n_modes
    H = 5 if job.n_harmonics is None else int(job.n_harmonics)
    history = []
    while True:
        problem = forced_problem(system, speed, alpha0_deg, gust, H, job.n_time)
        branch = _forced_branch(problem, float(job.f_start), float(job.f_stop), job.settings,
                                xs)
        xsol = np.array([p.x * xs for p in branch.points])
        freq = np.array([p.p for p in branch.points])
        rms = np.array([tip_statistics(x.reshape(-1, n), tip)[1] for x in xsol])
        ipk = int(np.argmax(rms))
        if not system.nonlinear:
            change, top = 0.0, _top_energy(xsol[ipk].reshape(-1, n), tip)
            history.append((H, change, top))
            break
        # raise H at the peak point (fixed frequency) until the criterion holds
        Hc, xc = H, xsol[ipk]
        while True:
            change, top = _check_harmonics(system, speed, alpha0_deg, gust, Hc, xc, freq[ipk],
                                           tip, job.n_time)
            history.append((Hc, change, top))
            ok = change < job.rms_tol and top < job.energy_tol
            if ok or job.n_harmonics is not None or Hc + 2 > job.max_harmonics:
                break
            xc, _ = solve_forced(forced_problem(system, speed, alpha0_deg, gust, Hc + 2,
                                                job.n_time),
                                 2 * np.pi * freq[ipk], resize(xc, n, Hc + 2))
            Hc += 2
        if Hc == H:
            break
        H = Hc  # rerun the curve once with the converged H
    conv = HarmonicConvergence(H, float(freq[ipk]), float(change), float(top), job.rms_tol,
                               job.energy_tol,
                               bool(change < job.rms_tol and top < job.energy_tol),
                               tuple(history))
    return _CurveBranch(H, xsol.reshape(len(xsol), 2 * H + 1, n), freq, rms, ipk, conv, branch)


def _curve_stability(job: _CurveJob, curve: _CurveBranch,
                     stop=None) -> tuple[np.ndarray, np.ndarray]:
    """(stable, max_multiplier) of every point by Hill's method (floquet.stability_along);
    once the event ``stop`` is set, no further point is evaluated (raises _Stopped)."""
    from .floquet import hill_stability, stability_along

    X, freq = curve.X, curve.freq

    def evaluate(i):
        if stop is not None and stop.is_set():
            raise _Stopped
        return hill_stability(job.system, job.speed, 2 * np.pi * freq[i], X[i])

    stable, mult, _ = stability_along(evaluate, len(X), [fd.index for fd in curve.branch.folds],
                                      job.stability_stride)
    return stable, mult


def _curve(job: _CurveJob, curve: _CurveBranch, stability) -> PeriodicCurve:
    """The PeriodicCurve of a continued branch and its stability (None: not computed)."""
    system = job.system
    tip = _tip(system)
    h = system.structure.thickness
    xs = _coordinate_scale(system)
    n = system.n_modes
    X = curve.X
    if stability is None:
        stable, mult = np.ones(len(X), dtype=bool), np.full(len(X), np.nan)
    else:
        stable, mult = stability
    means = np.array([tip_statistics(x, tip)[0] for x in X])
    folds = tuple((float(fd.p), tip_statistics((fd.x * xs).reshape(-1, n), tip)[1] / h)
                  for fd in curve.branch.folds)
    return _labelled(system, PeriodicCurve(
        method="hb", harmonics=curve.harmonics, speed=job.speed, alpha0_deg=job.alpha0_deg,
        amplitude_deg=float(job.amplitude_deg), frequency_hz=_frozen(curve.freq),
        rms_deflection_over_thickness=_frozen(curve.rms / h), mean_deflection=_frozen(means),
        stable=_frozen(stable), max_multiplier=_frozen(mult), coefficients=_frozen(X),
        folds=folds, peak_frequency_hz=float(curve.freq[curve.peak]),
        convergence=curve.convergence, message=curve.branch.message,
        stability_computed=stability is not None))


# ----------------------------------------------------------------------------- LCO branch

@blas_limited
def neimark_sacker_point(system, alpha0_deg: float, speed_start: float, speed_stop: float,
                         step: float = 0.5, tol: float = 1e-4):
    """Flutter onset: the first airspeed where the largest |z| of the step linearized about
    the static equilibrium (``system.transition_matrix(U, eq.q)``) crosses 1.

    Scans [speed_start, speed_stop] in ``step`` m/s, then bisects to ``tol`` m/s.
    Returns (speed, omega (rad/s), q-part of the critical eigenvector (n,) complex,
    static equilibrium) or None when the system stays stable.
    """
    def crit(U):
        eq = system.static(U, alpha0_deg)
        z, V = np.linalg.eig(system.transition_matrix(U, eq.q))
        i = int(np.argmax(np.abs(z) - 1e-12 * (z.imag < 0)))
        return abs(z[i]) - 1.0, z[i], V[-system.n_modes:, i], eq

    speeds = np.arange(speed_start, speed_stop + 1e-9, step)
    prev = None
    for U in speeds:
        g = crit(U)
        if g[0] >= 0:
            if prev is None:
                raise CaseError(f"the system is already unstable at speed_start = {U} m/s; "
                                "start the LCO search below the flutter onset")
            lo, hi = prev, U
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                if crit(mid)[0] >= 0:
                    hi = mid
                else:
                    lo = mid
            _, z, phi, eq = crit(hi)
            dt = system.blocks(hi).dt
            return float(hi), float(abs(np.angle(z)) / dt), phi if np.angle(z) >= 0 else \
                phi.conj(), eq
        prev = U
    return None


@blas_limited
def lco_branch_hb(system, alpha0_deg: float, speed_stop: float, speed_start: float = 5.0,
                  n_harmonics: int = 5, start_amplitude_over_thickness: float = 0.05,
                  max_amplitude_over_thickness: float = 20.0, stability: bool = True,
                  stability_stride: int = 4, settings=None) -> LcoBranch:
    """Limit-cycle branch in airspeed by HB, switched on at the flutter onset.

    The onset (Neimark-Sacker point of the discrete-time step, ``neimark_sacker_point``)
    gives the airspeed, frequency and eigenvector; the branch is entered at a small tip
    amplitude (``start_amplitude_over_thickness``, RMS over h) by solving the HB
    equations with the amplitude fixed and the airspeed free, then continued in
    airspeed (pseudo-arclength, unknowns: harmonics and frequency) to ``speed_stop`` or
    until the amplitude exceeds ``max_amplitude_over_thickness``.

    Returns an LcoBranch (empty of points when there is no onset below speed_stop).
    """
    from .continuation import ContinuationSettings, continue_branch, tangent
    from .floquet import hill_stability, stability_along

    found = neimark_sacker_point(system, alpha0_deg, speed_start, speed_stop)
    H = int(n_harmonics)
    n = system.n_modes
    h = system.structure.thickness
    empty = np.zeros(0)
    if found is None:
        return _labelled(system, LcoBranch("hb", H, float(alpha0_deg), float("nan"), float("nan"), _frozen(empty),
                         _frozen(empty), _frozen(empty), _frozen(empty),
                         _frozen(empty.astype(bool)),
                         _frozen(empty), _frozen(np.zeros((0, 2 * H + 1, n))), (),
                         f"no flutter onset in [{speed_start}, {speed_stop}] m/s"))
    Uc, wc, phi, eq = found
    problem = lco_problem(system, alpha0_deg, H)
    tip = problem.tip
    xs = _coordinate_scale(system)
    phi = phi * np.conj(tip @ phi) / abs(tip @ phi)  # tip motion real: phase condition holds
    amp = start_amplitude_over_thickness * h * np.sqrt(2)  # first-harmonic amplitude of the tip
    X = np.zeros((2 * H + 1, n))
    X[0] = eq.q
    X[1] = amp * phi.real / (tip @ phi).real
    X[2] = -amp * phi.imag / (tip @ phi).real
    # amplitude fixed, airspeed free
    Nn = X.size

    def fixed_amplitude(zv):
        y, U = zv[:-1], zv[-1]
        r, J, dU = problem.jacobian(np.append(y[:Nn] * xs, y[Nn] * 2 * np.pi), U)
        Jy = J.copy()
        Jy[:, :Nn] *= xs
        Jy[:, Nn] *= 2 * np.pi
        rr = np.append(r, (tip @ y[n:2 * n] * xs - amp) / h)
        JJ = np.zeros((Nn + 2, Nn + 2))
        JJ[:Nn + 1, :Nn + 1] = Jy
        JJ[:Nn + 1, -1] = dU
        JJ[-1, n:2 * n] = tip * xs / h
        return rr, JJ

    z0 = np.concatenate([X.ravel() / xs, [wc / (2 * np.pi), Uc]])
    z1, _ = newton(fixed_amplitude, z0, what="LCO branch switching")

    def jac(y, U):
        r, J, dU = problem.jacobian(np.append(y[:Nn] * xs, y[Nn] * 2 * np.pi), U)
        J = J.copy()
        J[:, :Nn] *= xs
        J[:, Nn] *= 2 * np.pi
        return r, J, dU

    settings = ContinuationSettings(ds=0.2, ds_max=1.0) if settings is None else settings
    r, Jy, dU = jac(z1[:-1], z1[-1])
    t = tangent(Jy, dU, None)
    if tip @ t[n:2 * n] < 0:  # follow growing amplitude
        t = -t
    lim = (min(speed_start, Uc) * 0.5, speed_stop)
    branch = continue_branch(jac, z1[:-1], float(z1[-1]), speed_stop, settings, direction=t,
                             p_limits=lim,
                             x_limit=lambda y: (tip @ y[n:2 * n] * xs / h
                                                > max_amplitude_over_thickness * np.sqrt(2)))
    Y = np.array([p.x for p in branch.points])
    U = np.array([p.p for p in branch.points])
    Xs = (Y[:, :Nn] * xs).reshape(len(Y), 2 * H + 1, n)
    freq = Y[:, Nn]
    stats = np.array([tip_statistics(x, tip) for x in Xs])
    stable = np.ones(len(Xs), dtype=bool)
    mult = np.full(len(Xs), np.nan)
    if stability:
        stable, mult, _ = stability_along(
            lambda i: hill_stability(system, U[i], 2 * np.pi * freq[i], Xs[i], autonomous=True),
            len(Xs), [fd.index for fd in branch.folds], stability_stride)
    folds = tuple((float(fd.p), tip_statistics((fd.x[:Nn] * xs).reshape(-1, n), tip)[1] / h)
                  for fd in branch.folds)
    return _labelled(system, LcoBranch("hb", H, float(alpha0_deg), Uc, wc / (2 * np.pi), _frozen(U),
                     _frozen(stats[:, 1] / h), _frozen(stats[:, 0]), _frozen(freq),
                     _frozen(stable), _frozen(mult), _frozen(Xs), folds, branch.message,
                     bool(stability)))


def periodic_state(system, speed: float, alpha0_deg: float, frequency_hz: float,
                   coefficients: np.ndarray, gust: GustHarmonics | None = None,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State (q, v, a) of the periodic solution at t = 0 (gust phase zero), to start a march on it.

    V_k = D_k Q_k and A_k = (z_k I - Pa)^-1 (z_k Gn + Gc)(Ev V_k + Eq Q_k + W_k), summed at t = 0.
    """
    X = np.asarray(coefficients, dtype=float)
    Hn = (X.shape[0] - 1) // 2
    ops = discrete_operators(system, speed)
    aero = system.aero
    Gc = aero.Gc if aero.Gc is not None else np.zeros_like(aero.Gn)
    omega = 2 * np.pi * float(frequency_hz)
    gust = GustHarmonics(0.0) if gust is None else gust
    W = gust.coefficients(omega, speed, ops.collocation_x, alpha0_deg, Hn)
    Q = np.empty((Hn + 1, X.shape[1]), dtype=complex)
    Q[0] = X[0]
    Q[1:] = 0.5 * (X[1::2] - 1j * X[2::2])
    q, v, a = np.zeros(X.shape[1]), np.zeros(X.shape[1]), np.zeros(aero.n_states)
    dt = ops.dt
    for k in range(Hn + 1):
        z = np.exp(1j * k * omega * dt)
        D = (2.0 / dt) * (z - 1.0) / (z + 1.0)
        w = ops.Ev @ (D * Q[k]) + ops.Eq @ Q[k] + W[k]
        A = np.linalg.solve(z * np.eye(aero.n_states) - aero.Pa, z * (aero.Gn @ w) + Gc @ w)
        f = 1.0 if k == 0 else 2.0
        q += f * Q[k].real
        v += f * (D * Q[k]).real
        a += f * A.real
    return q, v, a
