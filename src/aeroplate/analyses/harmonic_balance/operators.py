"""The linear part of harmonic balance: the step's operators harmonic by harmonic, the
alternating frequency/time (AFT) evaluation of the von Karman force, and the gust's
harmonics (the equations in :mod:`aeroplate.analyses.harmonic_balance`)."""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ...errors import CaseError
from ..fourier import real_basis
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
    from ...gusts import Harmonic, TwoHarmonic

    if not isinstance(gust, (Harmonic, TwoHarmonic)):
        raise CaseError(f"harmonic balance needs a Harmonic or TwoHarmonic gust; got {gust!r}")
    if getattr(gust, "onset", 0.0) not in (0, 0.0):
        raise CaseError(f"a periodic response needs a gust without onset; got onset = {gust.onset}")
    amps = [gust.amplitude_deg, getattr(gust, "second_amplitude_deg", 0.0)]
    if not all(isinstance(a, (int, float)) for a in amps):
        raise CaseError(f"harmonic balance needs constant gust amplitudes (deg); got {amps}")
    return GustHarmonics(float(amps[0]), float(amps[1]), float(getattr(gust, "phase_deg", 0.0)))
