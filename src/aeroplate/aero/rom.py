"""Reduced-order aerodynamics: lattice eigenmodes in an ordered real Schur basis (docs/model.md section 4).

Free aerodynamic modes solve (z A + B) x = 0, i.e. P x = z x with the one-step
propagator P = -A^-1 B.  The spectrum is nearly defective (the wake's
convection chains give a ring of almost repeated eigenvalues, and the far-wake
relaxation a cluster of kn eigenvalues near beta), so eigenvectors there are
ill-conditioned.  The retained subspace is therefore built from an ordered real
Schur form P = Q T Q^T (LAPACK dtrsen moves the selected eigenvalues to the
leading block T11, conjugate pairs together):

    right basis X = Q1,  left basis W^T = Q1^T - Y Q2^T with T11 Y - Y T22 = -T12,

so that W^T X = I and W^T P = T11 W^T: the reduced dynamics is the
quasi-triangular block T11 in place of diag(z), and with every mode kept the
ROM is the full-order model in an orthogonal basis.  W^T = Y_e^T A in the
notation of the eigenvectors (Y_e^T A X = I).

Static correction: Gamma = S w + X gamma_d, S = (A + B)^-1 T, and

    gamma_d^{t+1} = T11 gamma_d^t + T11 W^T S w^t + W^T (G - S) w^{t+1},  G = A^-1 T.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from ..errors import CaseError, ConvergenceError
from .._arrays import readonly as _readonly
from .vlm import VortexLattice

from ..case import AERO_MODE_SELECTIONS as SELECTION_RULES  # one source of truth
from ..runtime import blas_limited


@dataclass(frozen=True, eq=False)
class AeroSpectrum:
    """Real Schur form of the lattice propagator, computed once per lattice.

    Attributes
    ----------
    T, Q : real Schur form P = Q T Q^T
    eigenvalues : (N,) complex, the diagonal (blocks) of T in order
    block_start : (n_blocks,) index of each 1x1 or 2x2 diagonal block
    block_size : (n_blocks,)
    G, S : A^-1 T and (A + B)^-1 T, (N, n_wing)
    """

    T: np.ndarray
    Q: np.ndarray
    eigenvalues: np.ndarray
    block_start: np.ndarray
    block_size: np.ndarray
    G: np.ndarray
    S: np.ndarray


def _blocks(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = T.shape[0]
    starts, sizes, eig = [], [], []
    i = 0
    while i < n:
        if i + 1 < n and T[i + 1, i] != 0.0:
            a, b, c, d = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
            tr, det = a + d, a * d - b * c
            disc = np.sqrt(complex(0.25 * tr * tr - det))
            starts.append(i)
            sizes.append(2)
            eig.extend([0.5 * tr + disc, 0.5 * tr - disc])
            i += 2
        else:
            starts.append(i)
            sizes.append(1)
            eig.append(complex(T[i, i]))
            i += 1
    return np.array(starts), np.array(sizes), np.array(eig)


@blas_limited
def aero_spectrum(lattice: VortexLattice) -> AeroSpectrum:
    """Schur form of P = -A^-1 B and the static-correction maps of a lattice."""
    lu = sla.lu_factor(lattice.A)
    P = -sla.lu_solve(lu, lattice.B)
    G = sla.lu_solve(lu, lattice.T)
    S = np.linalg.solve(lattice.A + lattice.B, lattice.T)
    T, Q = sla.schur(P, output="real")
    starts, sizes, eig = _blocks(T)
    return AeroSpectrum(_readonly(T), _readonly(Q), _readonly(eig), _readonly(starts),
                        _readonly(sizes), _readonly(G), _readonly(S))


def wake_relaxation_cluster(spectrum: AeroSpectrum, lattice: VortexLattice) -> np.ndarray:
    """Indices of the kn eigenvalues closest to beta: the far-wake relaxation modes."""
    d = np.abs(spectrum.eigenvalues - lattice.wake_relaxation)
    return np.argsort(d)[:lattice.layout.n_strips]


def _participation(spectrum: AeroSpectrum, lattice: VortexLattice, loads: np.ndarray,
                   ) -> np.ndarray:
    """Score per eigenvalue: how much a unit normal-wash excites it and it loads the modes.

    For eigenvalue z_j with right/left eigenvectors x_j, y_j (from the Schur
    vectors; only for ranking): |loads x_j| |y_j^H (G - S)| / |1 - z_j|.
    """
    z, V = sla.eig(spectrum.T)
    VL = np.linalg.inv(V)
    X = spectrum.Q @ V
    Yh = VL @ spectrum.Q.T
    out = np.linalg.norm(loads @ X, axis=0)
    inp = np.linalg.norm(Yh @ (spectrum.G - spectrum.S), axis=1)
    score = out * inp / np.maximum(np.abs(1 - z), 1e-12)
    # map to the Schur ordering of eigenvalues by nearest value
    order = [int(np.argmin(np.abs(z - e))) for e in spectrum.eigenvalues]
    return score[order]


def select_modes(spectrum: AeroSpectrum, lattice: VortexLattice, n_modes: int, rule: str,
                 loads: np.ndarray | None = None) -> np.ndarray:
    """Boolean mask over the eigenvalues (Schur order) of the R_a retained modes.

    Conjugate pairs are kept together: a pair that does not fit in the remaining
    count is passed over for the next real eigenvalue.
    """
    N = spectrum.eigenvalues.size
    if rule not in SELECTION_RULES:
        raise CaseError(f"rom.selection must be one of {SELECTION_RULES}; got {rule!r}")
    if not 1 <= n_modes <= N:
        raise CaseError(f"rom.n_aero_modes must be within [1, {N}]; got {n_modes}")
    eig = spectrum.eigenvalues
    priority = -np.abs(eig)
    if rule == "slowest-excluding-wake-relaxation":
        excluded = wake_relaxation_cluster(spectrum, lattice)
        priority = priority.copy()
        priority[excluded] = np.inf
    elif rule == "participation":
        if loads is None:
            raise CaseError("the 'participation' rule needs the generalized-force matrix")
        priority = -_participation(spectrum, lattice, loads)
    selected = np.zeros(N, dtype=bool)
    block_of = np.repeat(np.arange(spectrum.block_start.size), spectrum.block_size)
    count = 0
    for idx in np.argsort(priority, kind="stable"):
        if count == n_modes:
            break
        if not np.isfinite(priority[idx]) or selected[idx]:
            continue
        blk = block_of[idx]
        size = spectrum.block_size[blk]
        if count + size > n_modes:
            continue
        s0 = spectrum.block_start[blk]
        selected[s0:s0 + size] = True
        count += size
    if count < n_modes:  # only pairs left: fall back to the excluded ones too
        for idx in np.argsort(-np.abs(eig), kind="stable"):
            blk = block_of[idx]
            size = spectrum.block_size[blk]
            s0 = spectrum.block_start[blk]
            if not selected[idx] and count + size <= n_modes:
                selected[s0:s0 + size] = True
                count += size
    return selected


@dataclass(frozen=True, eq=False)
class ReducedAerodynamics:
    """The retained aerodynamic subspace (docs/model.md section 4), ready for coupling.

    Attributes
    ----------
    Z : (R, R) reduced dynamics T11 (quasi-triangular)
    X : (N, R) right basis
    W : (N, R) left basis, W^T X = I
    S, G : (N, n_wing) static correction and input maps
    eigenvalues : (R,) retained eigenvalues
    rule, n_modes : how they were chosen
    sep : separation of the retained and discarded spectra (LAPACK dtrsen); small
        values mean an ill-conditioned projection
    """

    Z: np.ndarray
    X: np.ndarray
    W: np.ndarray
    S: np.ndarray
    G: np.ndarray
    eigenvalues: np.ndarray
    rule: str
    n_modes: int
    sep: float


def reduce(spectrum: AeroSpectrum, mask: np.ndarray, rule: str) -> ReducedAerodynamics:
    """Reorder the Schur form to put the selected eigenvalues first and build the ROM."""
    N = spectrum.T.shape[0]
    m = int(mask.sum())
    if m == N:
        return ReducedAerodynamics(spectrum.T, spectrum.Q, spectrum.Q, spectrum.S, spectrum.G,
                                   spectrum.eigenvalues, rule, m, float("inf"))
    lwork = max(1, 2 * m * (N - m)) + N
    Ts, Qs, wr, wi, mm, s, sep, info = lapack.dtrsen(
        mask.astype(np.int32), spectrum.T, spectrum.Q, job="V", lwork=lwork,
        liwork=max(1, m * (N - m)))
    if info != 0:
        raise ConvergenceError(f"Schur reordering failed (LAPACK dtrsen info = {info}); the "
                               "selected eigenvalues are too close to the others")
    T11, T12, T22 = Ts[:m, :m], Ts[:m, m:], Ts[m:, m:]
    Y = sla.solve_sylvester(T11, -T22, -T12)
    Q1, Q2 = Qs[:, :m], Qs[:, m:]
    W = Q1 - Q2 @ Y.T
    eig = (wr + 1j * wi)[:m]
    return ReducedAerodynamics(_readonly(T11), _readonly(Q1), _readonly(W), spectrum.S,
                               spectrum.G, _readonly(eig), rule, m, float(sep))
