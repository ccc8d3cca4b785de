"""Stability of periodic solutions of the discrete-time coupled system: the monodromy of
the step map, and Hill's method.

A gust period is in general not a whole number of time steps, so there is no
sampled one-period map to take eigenvalues of.  Two ways round it:

- :func:`monodromy_stability` (the default of the harmonic-balance curves) multiplies
  the linearized step maps over N steps where N dt is p whole periods to within a
  small phase (N chosen from the rational approximations of T / dt); the eigenvalues
  of the product are Lambda^N up to an error bounded by that phase.  Nothing is
  truncated but the orbit itself; the cost is N small solves and products.
- :func:`hill_stability` seeks the perturbation in Floquet form with H_s harmonics and
  solves one dense eigenproblem; its truncation error is the larger of the two.

In Hill's method the perturbation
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
from .fourier import basis_at, real_basis

__all__ = ["FloquetResult", "hill_stability", "monodromy_steps", "monodromy_stability",
           "periodic_stability", "stability_along"]


@dataclass(frozen=True)
class FloquetResult:
    """Floquet analysis of one periodic solution.

    Attributes
    ----------
    multipliers : (d,) kept per-step growth factors mu (complex)
    max_abs : largest |mu| (excluding the trivial phase multiplier of an LCO)
    per_period : max_abs ** (T / dt), the largest |Floquet multiplier| over one period
    stable : max_abs < 1
    hill_harmonics : H_s used in the Hill matrix (0 for the monodromy)
    method : "hill" or "monodromy"
    steps : time steps in the monodromy product (0 for Hill's method)
    """

    multipliers: np.ndarray
    max_abs: float
    per_period: float
    stable: bool
    hill_harmonics: int
    method: str = "hill"
    steps: int = 0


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


def _largest(mu: np.ndarray, autonomous: bool) -> float:
    """The largest finite |mu|, leaving out the trivial multiplier (closest to 1) of an
    autonomous orbit; NaN when there is none."""
    mags = np.abs(mu)
    ok = np.isfinite(mags)
    if autonomous and ok.any():
        ok[int(np.argmin(np.where(ok, np.abs(mu - 1.0), np.inf)))] = False
    return float(mags[ok].max()) if ok.any() else float("nan")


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
    max_abs = _largest(kept, autonomous)
    period_steps = 2 * np.pi / (omega * dt)
    return FloquetResult(multipliers=kept, max_abs=max_abs,
                         per_period=float(max_abs ** period_steps), stable=bool(max_abs < 1.0),
                         hill_harmonics=Hs)


def monodromy_steps(steps_per_period: float, tol: float = 1e-5,
                    max_steps: int = 50000) -> tuple[int, float]:
    """(N, delta): the number of steps whose product stands for whole periods, and its phase miss.

    A period is ``steps_per_period`` = T / dt steps, in general not a whole number.  Of
    N_p = round(p T / dt), p = 1, 2, ..., the first with |delta_p| / N_p <= ``tol``
    (the bound on the relative error it brings to |mu|, per unit of the Floquet vectors'
    phase derivative; see :func:`monodromy_stability`), else the one with the least such
    error among N_p <= ``max_steps``.  delta = 2 pi (N dt / T - p) is the orbit's phase
    left over (rad).
    """
    x = 1.0 / float(steps_per_period)  # periods per step
    p_max = max(1, int(max(max_steps, np.ceil(steps_per_period)) * x))
    p = np.arange(1, p_max + 1)
    N = np.maximum(1, np.round(p / x)).astype(np.int64)
    delta = 2 * np.pi * (N * x - p)
    err = np.abs(delta) / N
    ok = np.flatnonzero(err <= tol)
    i = int(ok[0]) if ok.size else int(np.argmin(err))
    return int(N[i]), float(delta[i])


def _step_parts(system, speed: float):
    """The parts of the linearized step that do not depend on the orbit:
    (top, lift, R0, K0, dt), for :func:`_step_maps`.

    E is block upper triangular, [[T, e], [0, K]] with the structural block
    K(theta) = H + J(q(theta)) / 2 last, and only K and A's last block row depend on
    theta: q' = K_(j+1)^-1 R_j x (R_j that row, with Rq - J_j / 2), then the rest
    from T^-1 (A_top x - e q').  top = T^-1 A_top (k, d), lift = [-T^-1 e; I] (d, n),
    R0 = A's last block row, K0 = H.
    """
    E0, A0, dt = _matrices(system, speed)
    k = E0.shape[0] - system.n_modes
    Ti = np.linalg.inv(E0[:k, :k])
    lift = np.vstack([-Ti @ E0[:k, k:], np.eye(system.n_modes)])
    return Ti @ A0[:k], lift, A0[k:], E0[k:, k:], dt


def _step_maps(system, parts, omega: float, X: np.ndarray, stop: int,
               start: int = 0) -> np.ndarray:
    """(stop - start, d, d): the linearized step maps M_j = E(theta_(j+1))^-1 A(theta_j),
    start <= j < stop, from :func:`_step_parts`: one solve of size n per step instead of d."""
    top, lift, R0, K0, dt = parts
    n, d = R0.shape
    k = d - n
    count = stop - start
    Hn = (X.shape[0] - 1) // 2
    if system.nonlinear:
        theta = omega * dt * np.arange(start, stop + 1)
        J = system.structure.cubic.jacobian(basis_at(Hn, theta) @ X)
    else:
        J = np.zeros((count + 1, n, n))
    R = np.broadcast_to(R0, (count, n, d)).copy()
    R[:, :, k:] -= 0.5 * J[:-1]
    S = np.linalg.solve(K0 + 0.5 * J[1:], R)  # (count, n, d)
    # lift @ S for every step as one product: (d, n) @ (n, count d)
    M = (lift @ S.transpose(1, 0, 2).reshape(n, count * d)).reshape(d, count, d)
    M = M.transpose(1, 0, 2).copy()
    M[:, :k] += top
    return M


def _chain(M: np.ndarray) -> tuple[np.ndarray, float]:
    """(P, log_s) with M[-1] ... M[1] M[0] = exp(log_s) P and max |P| = 1 (P = 0 when the
    product vanishes).

    The product is formed pairwise, log2(len(M)) rounds of batched products, each product
    rescaled to max |.| = 1 with its scale kept as a logarithm, so that it neither
    overflows nor underflows (the same product as one factor at a time, to round-off).
    A product with a non-finite entry is all NaN (log_s NaN).
    """
    M = np.asarray(M, dtype=float)
    if not np.all(np.isfinite(M)):
        return np.full(M.shape[1:], np.nan), float("nan")
    logs = np.zeros(len(M))
    while len(M) > 1:
        m = len(M) - len(M) % 2  # the pairs; an odd last factor waits for the next round
        Q = M[1:m:2] @ M[0:m:2]  # later @ earlier
        s = np.abs(Q).max(axis=(1, 2))
        if not np.all(np.isfinite(s)):
            return np.full(M.shape[1:], np.nan), float("nan")
        if np.any(s == 0):
            return np.zeros(M.shape[1:]), 0.0
        Q /= s[:, None, None]
        logs = np.concatenate([logs[1:m:2] + logs[0:m:2] + np.log(s), logs[m:]])
        M = np.concatenate([Q, M[m:]])
    s = float(np.abs(M[0]).max())
    if s == 0.0:
        return np.zeros(M.shape[1:]), 0.0
    return M[0] / s, float(logs[0] + np.log(s))


class _Monodromy:
    """The product Phi_N = M_(N-1) ... M_0 of one orbit's step maps, extended on demand: a
    longer product reuses the shorter one (its first N factors are the same maps), and
    the maps are formed in blocks of at most ``block`` steps."""

    def __init__(self, system, parts, omega: float, X: np.ndarray, block: int | None = None):
        self.args = (system, parts, float(omega), X)
        d = parts[1].shape[0]
        # a block's maps, and the copies the product makes of them, about 32 MB each
        self.block = int(block) if block is not None else min(2048, max(16, 4_000_000 // d**2))
        self.P, self.log_s, self.N = np.eye(d), 0.0, 0

    def multipliers(self, N: int) -> np.ndarray:
        """Per-step growth factors mu = eig(Phi_N)^(1/N) (principal branch); N must not be
        less than an earlier call's.  All NaN when a map is not finite (an orbit with NaN
        coefficients): such a point is then not labelled stable."""
        if N < self.N:
            raise ValueError(f"the product has {self.N} steps; cannot shorten it to {N}")
        while self.N < N:
            stop = min(N, self.N + self.block)
            Q, log_q = _chain(_step_maps(*self.args, stop, self.N))
            P = Q @ self.P
            s = float(np.abs(P).max())
            if not np.isfinite(s):
                return np.full(P.shape[0], np.nan, dtype=complex)
            if s == 0.0:
                return np.zeros(P.shape[0], dtype=complex)
            self.P, self.log_s, self.N = P / s, self.log_s + log_q + np.log(s), stop
        lam = np.linalg.eigvals(self.P).astype(complex)
        mu = np.zeros(lam.size, dtype=complex)
        nonzero = lam != 0
        mu[nonzero] = np.exp((np.log(lam[nonzero]) + self.log_s) / N)
        return mu


@blas_limited
def monodromy_stability(system, speed: float, omega: float, coefficients: np.ndarray,
                        autonomous: bool = False, tol: float = 1e-5,
                        max_steps: int = 50000) -> FloquetResult:
    """Floquet stability of the periodic solution q(t) from the product of the step Jacobians.

    The linearized step about the orbit, E(theta_(j+1)) dx_(j+1) = A(theta_j) dx_j
    (:func:`hill_stability`'s E and A, with J = dF_N/dq at q(theta_j), theta_j = omega j dt),
    multiplied over N steps: Phi_N = M_(N-1) ... M_0, M_j = E(theta_(j+1))^-1 A(theta_j).
    When N dt is p whole periods, Phi_N = P(theta_0) Lambda^N P(theta_0)^-1 in the Floquet
    form dx_j = P(theta_j) Lambda^j c, and |mu| = |eig(Phi_N)|^(1/N) exactly: the
    monodromy of the discrete-time map.  A period is in general not a whole number of
    steps; N is chosen (:func:`monodromy_steps`) so that the phase left over, delta, is
    small: then Phi_N = P(theta_0 + delta) Lambda^N P(theta_0)^-1 and the relative error of
    |mu| is about |delta| / N times the phase derivative of the Floquet vectors.  Measured
    on the reference curves against N for |delta| / N = 1e-8, the error of max |mu| was
    up to 15 times that bound (``tol``, 1e-5 by default).  Where |max |mu| - 1| < 30
    ``tol`` (a verdict the error could turn) the product is extended to the N of ``tol`` /
    10, then / 100 (the longer product's first factors are the shorter one's: only the
    further steps are formed).

    Unlike Hill's method the perturbation is not truncated in harmonics (only the orbit
    is, at its H): on the reference curves it agrees with Hill's method at H_s = 3 H to
    the error above, where Hill's method at H_s = H + 1 is off by up to 3e-3
    (``tests/test_harmonic_balance.py``).  The cost is N solves of size n and N products
    of size d (a few tens; formed pairwise in batches, :func:`_chain`): N is about 1000
    at ``tol`` = 1e-5, against one dense eigenproblem of size d (2 H_s + 1) for Hill's
    method.

    Only the multipliers the product resolves are meaningful: those whose |mu|^N is above
    about 1e-13 of the largest; the others are reported (they are all smaller than the
    resolved ones) but their magnitudes are bounds.  ``multipliers`` holds per-step
    growth factors mu = eig(Phi_N)^(1/N) (principal branch: the phase is known modulo
    2 pi / N), largest first.  ``autonomous`` drops the trivial multiplier (closest to 1)
    of a limit cycle.  A linear system's step does not depend on the orbit: its
    multipliers are the eigenvalues of the one step map, exactly.
    """
    X = np.asarray(coefficients, dtype=float)
    parts = _step_parts(system, speed)
    steps_per_period = 2 * np.pi / (float(omega) * parts[-1])
    product = _Monodromy(system, parts, omega, X)
    for level in range(3):
        t = tol / 10 ** level
        N, _ = monodromy_steps(steps_per_period, t, max_steps) if system.nonlinear else (1, 0.0)
        mu = product.multipliers(N)
        max_abs = _largest(mu, autonomous)
        if not system.nonlinear or not abs(max_abs - 1.0) < 30 * t:
            break
    order = np.argsort(-np.abs(mu), kind="stable")
    return FloquetResult(multipliers=mu[order], max_abs=max_abs,
                         per_period=float(max_abs ** steps_per_period),
                         stable=bool(max_abs < 1.0), hill_harmonics=0, method="monodromy",
                         steps=N)


def periodic_stability(system, speed: float, omega: float, coefficients: np.ndarray,
                       method: str = "monodromy", autonomous: bool = False) -> FloquetResult:
    """Stability of a periodic solution by ``method``: "monodromy" (the default) or "hill"."""
    if method == "monodromy":
        return monodromy_stability(system, speed, omega, coefficients, autonomous=autonomous)
    if method == "hill":
        return hill_stability(system, speed, omega, coefficients, autonomous=autonomous)
    raise ValueError(f"stability method must be 'monodromy' or 'hill', got {method!r}")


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
