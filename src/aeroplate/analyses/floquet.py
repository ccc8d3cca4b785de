"""Stability of periodic solutions of the discrete-time coupled system: Hill's method.

A gust period is in general not a whole number of time steps, so there is no
sampled one-period map to take eigenvalues of.  Instead the perturbation
dx_j about the periodic response q(theta), theta_j = omega j dt, is sought in
Floquet form dx_j = mu^j sum_k P_k exp(i k theta_j), |k| <= H_s: mu is the growth
factor per step (the per-period multiplier is mu^(T / dt)), stable when all
|mu| < 1.  The linearized step, x = [a; v; q],

    E(theta') x' = A(theta) x,
    E = [[I, -Gn Ev, -Gn Eq], [0, I, -2/dt I], [0, 0, H + J(q(theta'))/2]],
    A = [[Pa, Gc Ev, Gc Eq], [0, -I, -2/dt I], [Ra, Rv, Rq - J(q(theta))/2]],

with J = dF_N/dq, becomes, harmonic by harmonic (J_m the harmonics of J(q(theta))),

    mu z_k (E_0 P_k + 1/2 [0; 0; sum_l J_{k-l} P_q,l]) = A_0 P_k - 1/2 [0; 0; sum_l J_{k-l} P_q,l],

z_k = exp(i k omega dt): the generalized eigenproblem of Hill's method
(G. W. Hill 1886; for harmonic balance, Lazarus and Thomas, "A harmonic-based
method for computing the stability of periodic solutions of dynamical systems",
C. R. Mecanique 338, 2010).  Each true mu appears 2 H_s + 1 times as
mu exp(-i m omega dt) with the eigenvector shifted by m harmonics; the
truncation spoils the copies whose eigenvectors reach the edge |k| = H_s.  The
filter keeps, of the d (2 H_s + 1) eigenvalues, the d whose eigenvectors are
most central (smallest mean |k| weighted by |P_k|^2), as Lazarus and Thomas do.

For an autonomous limit cycle one multiplier is 1 (the phase shift along the
orbit); it is reported but not counted in the stability decision.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..runtime import blas_limited, usable_cpus
from .fourier import real_basis

__all__ = ["FloquetResult", "hill_stability", "stability_along"]


@dataclass(frozen=True)
class FloquetResult:
    """Floquet analysis of one periodic solution.

    Attributes
    ----------
    multipliers : (d,) kept per-step growth factors mu (complex)
    max_abs : largest |mu| (excluding the trivial phase multiplier of an LCO)
    per_period : max_abs ** (T / dt), the largest |Floquet multiplier| over one period
    stable : max_abs < 1
    hill_harmonics : H_s used in the Hill matrix
    """

    multipliers: np.ndarray
    max_abs: float
    per_period: float
    stable: bool
    hill_harmonics: int


def _matrices(system, speed):
    b = system.blocks(speed)
    a = system.aero
    n, m, dt = system.n_modes, a.n_states, b.dt
    H, Rq, Rv, Ra = system.step_matrices(speed)
    Gc = a.Gc if a.Gc is not None else np.zeros_like(a.Gn)
    I_n, I_m = np.eye(n), np.eye(m)
    Z = np.zeros
    E0 = np.block([[I_m, -a.Gn @ b.Ev, -a.Gn @ b.Eq],
                   [Z((n, m)), I_n, -2 / dt * I_n],
                   [Z((n, m)), Z((n, n)), H]])
    A0 = np.block([[a.Pa, Gc @ b.Ev, Gc @ b.Eq],
                   [Z((n, m)), -I_n, -2 / dt * I_n],
                   [Ra, Rv, Rq]])
    return E0, A0, dt


def _eig_by_parity(Ereal, Areal, d, Hs):
    """Eigenpairs of Ereal^-1 Areal; split into even and odd harmonics when they decouple.

    With a symmetric orbit (alpha0 = 0: only odd harmonics in q, so only even ones in
    J(q(theta))) perturbations of even and odd harmonics do not couple, and the two
    half-size problems cost about a third of the whole.
    """
    nb = 2 * Hs + 1
    block = np.array([0] + [k for k in range(1, Hs + 1) for _ in (0, 1)])
    even = np.repeat(block % 2 == 0, d)
    odd = ~even
    scale = max(np.abs(Areal).max(), np.abs(Ereal).max())
    cross = max(np.abs(Areal[np.ix_(even, odd)]).max(), np.abs(Areal[np.ix_(odd, even)]).max(),
                np.abs(Ereal[np.ix_(even, odd)]).max(), np.abs(Ereal[np.ix_(odd, even)]).max())
    if Hs < 1 or cross > 1e-13 * scale:
        return np.linalg.eig(np.linalg.solve(Ereal, Areal))
    mus, vecs = [], []
    for sel in (even, odd):
        m, v = np.linalg.eig(np.linalg.solve(Ereal[np.ix_(sel, sel)], Areal[np.ix_(sel, sel)]))
        full = np.zeros((nb * d, m.size), dtype=complex)
        full[sel] = v
        mus.append(m)
        vecs.append(full)
    return np.concatenate(mus), np.concatenate(vecs, axis=1)


@blas_limited
def hill_stability(system, speed: float, omega: float, coefficients: np.ndarray,
                   hill_harmonics: int | None = None, autonomous: bool = False,
                   n_time: int | None = None) -> FloquetResult:
    """Floquet stability of the periodic solution q(t) = coefficients (2H + 1, n) (real basis).

    Parameters
    ----------
    system : the coupled system the solution belongs to
    speed : airspeed, m/s
    omega : the fundamental angular frequency, rad/s
    coefficients : [Q_0; a_1; b_1; ...] as in :mod:`.harmonic_balance`
    hill_harmonics : H_s (default: the solution's H + 1).  At H_s = H, mu = 1 is an
        eigenvalue exactly where the HB Jacobian is singular (the Hill problem at mu = 1 is
        the linearized HB problem), so stability changes at the located folds; but at
        alpha0 = 0, where perturbations split into odd and even harmonics, the even ones
        then stop at H - 1 and gave spurious |mu| > 1 on the resonant branch.  H + 1 keeps
        both classes to H; larger H_s moved |mu| by up to 1e-3 near folds without a
        consistent trend (the orbit itself is truncated at H).
    autonomous : drop the trivial multiplier (closest to 1) of a limit cycle
    n_time : time samples per period for the harmonics of the tangent stiffness (None:
        max(64, 8 max(H_s, H) + 8))
    """
    X = np.asarray(coefficients, dtype=float)
    Hn = (X.shape[0] - 1) // 2
    Hs = Hn + 1 if hill_harmonics is None else int(hill_harmonics)
    n = system.n_modes
    E0, A0, dt = _matrices(system, speed)
    d = E0.shape[0]
    nk = 2 * Hs + 1
    # harmonics J_m, |m| <= 2 Hs, of the tangent stiffness along the orbit
    M = max(64, 8 * max(Hs, Hn) + 8) if n_time is None else n_time
    q = real_basis(Hn, M)[0] @ X
    nonlinear = bool(system.nonlinear)
    if nonlinear:
        Jt = system.structure.cubic.jacobian(q)  # (M, n, n)
    # Real (cos/sin) form of the Hill problem: unknowns [P_0; C_1; S_1; ...] per state, with
    # P(theta) = P_0 + sum_k C_k cos k theta + S_k sin k theta; the shift by one step rotates
    # (C_k, S_k) by k omega dt.  Real arithmetic makes the eigensolve about four times cheaper.
    Ereal = np.zeros((nk * d, nk * d))
    Areal = np.zeros((nk * d, nk * d))
    Ereal[:d, :d] = E0
    Areal[:d, :d] = A0
    for k in range(1, Hs + 1):
        ck, sk = np.cos(k * omega * dt), np.sin(k * omega * dt)
        i = (2 * k - 1) * d
        # x'(theta) = P(theta + omega dt): (C_k, S_k) -> (ck C_k + sk S_k, -sk C_k + ck S_k)
        Ereal[i:i + d, i:i + d] = ck * E0
        Ereal[i:i + d, i + d:i + 2 * d] = sk * E0
        Ereal[i + d:i + 2 * d, i:i + d] = -sk * E0
        Ereal[i + d:i + 2 * d, i + d:i + 2 * d] = ck * E0
        Areal[i:i + d, i:i + d] = A0
        Areal[i + d:i + 2 * d, i + d:i + 2 * d] = A0
    if nonlinear:
        # J(theta) P(theta) in the real basis: the AFT matrix of the tangent stiffness
        W = real_basis(Hs, M)[2].reshape(M, nk * nk)
        C = (W.T @ Jt.reshape(M, n * n)).reshape(nk, nk, n, n)  # [r, s] blocks of J
        # E side: (J P)(theta + omega dt), the product shifted by one step: Rot @ C
        Rot = np.zeros((nk, nk))
        Rot[0, 0] = 1.0
        for k in range(1, Hs + 1):
            ck, sk = np.cos(k * omega * dt), np.sin(k * omega * dt)
            i = 2 * k - 1
            Rot[i:i + 2, i:i + 2] = [[ck, sk], [-sk, ck]]
        CR = np.einsum("rs,stij->rtij", Rot, C)
        for r in range(nk):
            rq = slice(r * d + d - n, (r + 1) * d)
            for c in range(nk):
                cq = slice(c * d + d - n, (c + 1) * d)
                Ereal[rq, cq] += 0.5 * CR[r, c]
                Areal[rq, cq] -= 0.5 * C[r, c]
    mu, vec = _eig_by_parity(Ereal, Areal, d, Hs)
    # centrality: signed mean harmonic of the structural part, from the complex harmonics
    # P_(+-k) = (C_k -+ i S_k) / 2 of each eigenvector
    V = vec.reshape(nk, d, -1)[:, d - n:, :]
    pw = np.empty((nk, V.shape[2]))
    pw[Hs] = (np.abs(V[0]) ** 2).sum(axis=0)
    for k in range(1, Hs + 1):
        Ck, Sk = V[2 * k - 1], V[2 * k]
        pw[Hs + k] = (np.abs(Ck - 1j * Sk) ** 2).sum(axis=0) / 4
        pw[Hs - k] = (np.abs(Ck + 1j * Sk) ** 2).sum(axis=0) / 4
    pw /= np.maximum(pw.sum(axis=0, keepdims=True), 1e-300)
    centre = np.abs((np.arange(-Hs, Hs + 1)[:, None] * pw).sum(axis=0))
    keep = np.argsort(centre, kind="stable")[:d]
    kept = mu[keep]
    mags = np.abs(kept)
    ok = np.isfinite(mags)
    if autonomous and ok.any():
        trivial = int(np.argmin(np.where(ok, np.abs(kept - 1.0), np.inf)))
        ok[trivial] = False
    max_abs = float(mags[ok].max()) if ok.any() else float("nan")
    period_steps = 2 * np.pi / (omega * dt)
    return FloquetResult(multipliers=kept, max_abs=max_abs,
                         per_period=float(max_abs ** period_steps), stable=bool(max_abs < 1.0),
                         hill_harmonics=Hs)


@blas_limited  # set here, in the caller's thread, before the worker threads start
def stability_along(evaluate, n_points: int, breaks=(), stride: int = 10,
                    workers: int | None = None):
    """Stability of every point of a branch from Hill's method at a subset of them.

    The branch is cut into segments at the folds (``breaks``: a fold lies between
    points i and i + 1; a saddle-node changes stability there).  In each segment
    ``evaluate(i) -> FloquetResult`` runs at both ends and at every ``stride``-th
    point; where two neighbouring evaluations disagree (a bifurcation that is not a
    fold) the change is bisected down to adjacent points; every other point takes the
    verdict of the evaluated points around it, which agree.  ``stride = 1`` evaluates
    all.  Returns (stable (n,), max_abs (n,), evaluated (n,) bool); ``max_abs`` is NaN
    where not evaluated.

    The evaluations at the ends and strides are independent, and so are the bisections
    of different changes: each round evaluates the midpoints of every open change at
    once.  They run on ``workers`` threads (default: the CPUs this process may use, at
    most 4; the eigensolver releases the GIL).  Every change is bisected through the same
    points as one at a time, so the result does not depend on the number of workers.
    """
    stable = np.zeros(n_points, dtype=bool)
    mags = np.full(n_points, np.nan)
    done = np.zeros(n_points, dtype=bool)
    cuts = sorted({int(b) for b in breaks if 0 <= b < n_points - 1})
    starts = [0] + [b + 1 for b in cuts]
    ends = [b for b in cuts] + [n_points - 1]
    step = max(1, int(stride))
    segments = [sorted(set(range(s0, e0 + 1, step)) | {e0}) for s0, e0 in zip(starts, ends)]
    n_workers = min(4, usable_cpus()) if workers is None else max(1, int(workers))
    pool = ThreadPoolExecutor(max_workers=n_workers) if n_workers > 1 else None

    def run(indices):
        todo = sorted({i for i in indices if not done[i]})
        results = pool.map(evaluate, todo) if pool is not None and len(todo) > 1 else \
            map(evaluate, todo)
        for i, r in zip(todo, results):
            stable[i], mags[i], done[i] = r.stable, r.max_abs, True

    try:
        run([i for marks in segments for i in marks])
        changes = []
        for marks in segments:
            for lo, hi in zip(marks[:-1], marks[1:]):
                if stable[lo] == stable[hi]:
                    stable[lo + 1:hi] = stable[lo]
                elif hi - lo > 1:
                    changes.append((lo, hi))
        while changes:  # bisect every change of verdict, one midpoint each per round
            run([(lo + hi) // 2 for lo, hi in changes])
            still = []
            for lo, hi in changes:
                mid = (lo + hi) // 2
                if stable[mid] == stable[lo]:
                    stable[lo + 1:mid] = stable[lo]
                    lo = mid
                else:
                    stable[mid + 1:hi] = stable[hi]
                    hi = mid
                if hi - lo > 1:
                    still.append((lo, hi))
            changes = still
    finally:  # on an error or Ctrl-C, do not wait for the queued evaluations
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return stable, mags, done
