"""Pseudo-arclength continuation of R(x, p) = 0 with step control and fold location.

A compact driver written for this package rather than a library: of the pure-Python
continuation packages on PyPI, ``pacopy`` (natural and Euler-Newton continuation)
has neither fold location nor a hook for a start point off the trivial branch, and
``pycont-lite`` is matrix-free (Newton-Krylov on finite differences), which throws
away the exact HB Jacobian and costs more than a dense solve at these sizes (a
few hundred unknowns).  The method is Keller's pseudo-arclength continuation
(H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue
problems", 1977; E. L. Allgower and K. Georg, "Introduction to numerical
continuation methods", 2003):

- tangent t = (t_x, t_p), |t| = 1, from [R_x R_p; t_prev^T] t = [0; 1] (orientation kept);
- predictor y_i + ds t_i, corrector Newton on [R(y); t_i . (y - y_i) - ds] = 0, stopped
  one iteration early where its quadratic rate predicts the last step below the tolerance;
  the tangent at the new point reuses the corrector's last factorization;
- step control: ds grows by 1.4 after a corrector of <= 3 iterations, shrinks by
  0.6 after > 6, halves on failure or when successive tangents turn by more than
  ``max_turn`` (rad); bounded by [ds_min, ds_max];
- fold (turning point in p): the parameter component t_p of the tangent changes
  sign between two points; located by the secant method on t_p(s) along the arc
  (s the arclength step from the first of the two points), each trial point
  corrected on the branch, to |t_p| < ``fold_tol``.

Variables are scaled by the caller (x / x_scale, p / p_scale) so that the
arclength mixes comparable magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConvergenceError

__all__ = ["ContinuationSettings", "BranchPoint", "Fold", "Branch", "continue_branch",
           "correct", "tangent"]


@dataclass(frozen=True)
class ContinuationSettings:
    """Step control (in the caller's scaled variables) and stopping.

    ds, ds_min, ds_max : first, smallest and largest arclength step
    max_steps : continuation steps before stopping
    max_turn : largest angle between successive tangents, rad
    tol : corrector tolerance on the relative Newton step
    max_newton : corrector iterations per attempt
    fold_tol : |t_p| at which a fold counts as located
    max_folds : stop after this many located folds (None: no limit); a curve that folds
        back and forth many times is not a frequency response a sweep would follow
    """

    ds: float = 0.05
    ds_min: float = 1e-5
    ds_max: float = 0.25
    max_steps: int = 400
    max_turn: float = 0.3
    tol: float = 1e-9
    max_newton: int = 12
    fold_tol: float = 1e-7
    max_folds: int | None = None


@dataclass(frozen=True)
class BranchPoint:
    """A converged point: x (unknowns), p (parameter), unit tangent, corrector iterations."""

    x: np.ndarray
    p: float
    tangent: np.ndarray
    iterations: int


@dataclass(frozen=True)
class Fold:
    """A located fold (turning point in p) between points ``index`` and ``index + 1``."""

    x: np.ndarray
    p: float
    index: int


@dataclass(frozen=True)
class Branch:
    """Points in continuation order, the folds located on the way, and why it stopped.

    ``completed`` is True when the run ended on ``p_stop``; ``steps`` counts the
    continuation steps taken (each a converged predictor-corrector step)."""

    points: tuple[BranchPoint, ...]
    folds: tuple[Fold, ...]
    message: str
    residual_evaluations: int = 0
    completed: bool = False
    steps: int = 0


def tangent(Jx: np.ndarray, Jp: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit tangent of the solution curve, oriented along ``previous`` (or +p if None)."""
    N = Jx.shape[0]
    A = np.zeros((N + 1, N + 1))
    A[:N, :N], A[:N, N] = Jx, Jp
    if previous is None:
        # solve R_x t_x = -R_p t_p with t_p = 1
        tx = np.linalg.solve(Jx, -Jp)
        t = np.append(tx, 1.0)
    else:
        A[N] = previous
        rhs = np.zeros(N + 1)
        rhs[N] = 1.0
        t = np.linalg.solve(A, rhs)
    t /= np.linalg.norm(t)
    if previous is not None and t @ previous < 0:
        t = -t
    return t


def correct(jacobian: Callable, y_ref: np.ndarray, t_ref: np.ndarray,
            settings: ContinuationSettings = ContinuationSettings()) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """The solution of R(x, p) = 0 nearest ``y_ref`` across the direction ``t_ref``.

    Newton on [R(y); t_ref . (y - y_ref)] = 0 from y_ref: the pseudo-arclength corrector
    with a zero step, regular at a fold (where Newton at fixed p is singular).

    Parameters
    ----------
    jacobian : callable(x, p) -> (R, dR/dx, dR/dp)
    y_ref : (N + 1,) the start point [x; p] (scaled variables)
    t_ref : (N + 1,) the direction the correction is orthogonal to (a curve's tangent)
    settings : tolerance and iteration count (``tol``, ``max_newton``)

    Returns
    -------
    (y, tangent)
        The corrected point [x; p] and the curve's unit tangent there (oriented along
        t_ref).  Raises ConvergenceError when Newton does not converge.
    """
    t_ref = np.asarray(t_ref, dtype=float)
    y, _, _, _, lu = _correct(jacobian, np.asarray(y_ref, dtype=float), t_ref, 0.0,
                              np.asarray(y_ref, dtype=float), settings, [0])
    return y, _tangent_lu(lu, t_ref)


def _correct(jac: Callable, y_ref: np.ndarray, t_ref: np.ndarray, ds: float, y0: np.ndarray,
             s: ContinuationSettings, count: list, early: bool = False):
    """Newton on [R(y); t_ref . (y - y_ref) - ds]; returns (y, iterations, R_x, R_p, lu).

    ``lu`` is the LU factorization of the last bordered matrix [R_x R_p; t_ref], the
    matrix of the tangent system oriented along t_ref (:func:`_tangent_lu`): the tangent
    costs one more triangular solve, not another factorization.  With ``early`` the
    iteration stops one step before the confirming one once Newton's quadratic rate
    predicts that step below a tenth of the tolerance (|dy_k|^3 / |dy_(k-1)|^2, k >= 2);
    the iteration count then includes the step not taken, so the step control is that of
    the confirmed iteration.
    """
    from scipy.linalg.lapack import dgetrf, dgetrs

    y = y0.copy()
    N = y.size - 1
    last = None
    for it in range(1, s.max_newton + 1):
        r, Jx, Jp = jac(y[:N], y[N])
        count[0] += 1
        if not np.all(np.isfinite(r)):
            raise ConvergenceError("continuation corrector: non-finite residual")
        A = np.empty((N + 1, N + 1))
        A[:N, :N], A[:N, N], A[N] = Jx, Jp, t_ref
        rhs = np.append(r, t_ref @ (y - y_ref) - ds)
        lu = dgetrf(A, overwrite_a=True)
        if lu[2] != 0:  # a zero pivot
            raise ConvergenceError("continuation corrector: singular bordered Jacobian")
        dy = dgetrs(lu[0], lu[1], rhs)[0]
        y = y - dy
        size = np.linalg.norm(dy)
        scale = s.tol * max(np.linalg.norm(y), 1.0)
        if size <= scale:
            # the Jacobian of the last iterate (|dy| below tol away) serves for the tangent
            return y, it, Jx, Jp, lu
        if early and last is not None and size < last and size ** 3 <= 0.1 * scale * last ** 2:
            return y, it + 1, Jx, Jp, lu
        last = size
    raise ConvergenceError(f"continuation corrector did not converge in {s.max_newton} "
                           "iterations")


def _tangent_lu(lu, previous: np.ndarray) -> np.ndarray:
    """The unit tangent from the LU (LAPACK getrf: factors, pivots) of
    [R_x R_p; previous], as :func:`tangent`."""
    from scipy.linalg.lapack import dgetrs

    rhs = np.zeros(previous.size)
    rhs[-1] = 1.0
    t = dgetrs(lu[0], lu[1], rhs)[0]
    t /= np.linalg.norm(t)
    return -t if t @ previous < 0 else t


def continue_branch(jacobian: Callable, x0: np.ndarray, p0: float, p_stop: float,
                    settings: ContinuationSettings = ContinuationSettings(),
                    direction: np.ndarray | None = None,
                    p_limits: tuple[float, float] | None = None,
                    x_limit: Callable | None = None,
                    progress: Callable | None = None) -> Branch:
    """Follow the solution curve of R(x, p) = 0 from the solution (x0, p0) towards p_stop.

    Parameters
    ----------
    jacobian : callable(x, p) -> (R, dR/dx, dR/dp)
    x0 : a converged solution (scaled variables)
    p0 : its parameter
    p_stop : the run ends on the first point at or beyond p_stop (landed exactly
        on it by one corrector at fixed p), or when it leaves ``p_limits``
    settings : step sizes, step count and tolerances (:class:`ContinuationSettings`)
    p_limits : (low, high) the parameter may not leave (None: between p0 and p_stop)
    direction : initial tangent (N + 1,) to follow (default: increasing p towards p_stop)
    x_limit : callable(x) -> bool, stop when it returns True (e.g. amplitude too large)
    progress : callable(step, p, n_folds) called after every step (None: silent)

    Returns
    -------
    Branch
        The points in continuation order; a corrector failure below ds_min, the step
        limit or the fold limit ends it with that message and ``completed`` False.
    """
    s = settings
    count = [0]
    lo, hi = (min(p0, p_stop), max(p0, p_stop)) if p_limits is None else p_limits
    sign = 1.0 if p_stop >= p0 else -1.0
    y = np.append(np.asarray(x0, dtype=float), float(p0))
    N = y.size - 1
    r, Jx, Jp = jacobian(y[:N], y[N])
    count[0] += 1
    if direction is None:
        t = tangent(Jx, Jp, None) * sign
    else:
        t = tangent(Jx, Jp, np.asarray(direction, dtype=float))
    points = [BranchPoint(y[:N].copy(), float(y[N]), t, 0)]
    folds: list[Fold] = []
    ds = s.ds
    message = f"reached the step limit ({s.max_steps} steps)"
    for step in range(s.max_steps):
        while True:
            try:
                y_new, it, _, _, lu = _correct(jacobian, y, t, ds, y + ds * t, s, count,
                                               early=True)
                t_new = _tangent_lu(lu, t)
                turn = float(np.arccos(np.clip(t_new @ t, -1.0, 1.0)))
                if turn > s.max_turn and ds > s.ds_min:
                    raise ConvergenceError("turn")
                break
            except ConvergenceError:
                ds *= 0.5
                if ds < s.ds_min:
                    return Branch(tuple(points), tuple(folds),
                                  f"the corrector failed at p = {y[N]:.6g} with steps "
                                  f"down to ds_min = {s.ds_min:g}", count[0], False, step)
        p_new = y_new[N]
        if t[N] * t_new[N] < 0:
            folds.append(_locate_fold(jacobian, y, t, ds, s, count, len(points) - 1))
        beyond = (p_new - p_stop) * sign >= 0 or not (lo - 1e-12 <= p_new <= hi + 1e-12)
        if beyond:
            target = p_stop if (p_new - p_stop) * sign >= 0 else (hi if p_new > hi else lo)
            land = _land(jacobian, y, y_new, target, s, count, t)
            if land is not None:
                points.append(land)
            message = f"reached p = {target:.6g}"
            return Branch(tuple(points), tuple(folds), message, count[0], target == p_stop,
                          step + 1)
        y, t = y_new, t_new
        points.append(BranchPoint(y[:N].copy(), float(y[N]), t, it))
        if progress is not None:
            progress(step + 1, float(y[N]), len(folds))
        if x_limit is not None and x_limit(y[:N]):
            message = "stopped by the amplitude limit"
            return Branch(tuple(points), tuple(folds), message, count[0], False, step + 1)
        if s.max_folds is not None and len(folds) >= s.max_folds:
            message = (f"the curve folded back {len(folds)} times by p = {y[N]:.6g} "
                       f"(the fold limit)")
            return Branch(tuple(points), tuple(folds), message, count[0], False, step + 1)
        if it <= 3:
            ds = min(ds * 1.4, s.ds_max)
        elif it > 6:
            ds = max(ds * 0.6, s.ds_min)
    return Branch(tuple(points), tuple(folds), message, count[0], False, s.max_steps)


def _land(jacobian, y_a, y_b, target, s, count, t_prev) -> BranchPoint | None:
    """The point at p = target between y_a and y_b (corrector at fixed p)."""
    N = y_a.size - 1
    w = (target - y_a[N]) / (y_b[N] - y_a[N]) if y_b[N] != y_a[N] else 1.0
    y = y_a + w * (y_b - y_a)
    y[N] = target
    e = np.zeros(N + 1)
    e[N] = 1.0
    try:
        y, it, Jx, Jp, _ = _correct(jacobian, y, e, 0.0, y, s, count)
    except ConvergenceError:
        return None
    return BranchPoint(y[:N].copy(), float(target), tangent(Jx, Jp, t_prev), it)


def _locate_fold(jacobian, y, t, ds, s, count, index) -> Fold:
    """Secant on the parameter component of the tangent along the arc from (y, t)."""
    N = y.size - 1
    s0, g0 = 0.0, t[N]
    y1, _, _, _, lu = _correct(jacobian, y, t, ds, y + ds * t, s, count)
    s1, g1 = ds, _tangent_lu(lu, t)[N]
    best = (abs(g1), y1)
    for _ in range(20):
        if g1 == g0:
            break
        s2 = s1 - g1 * (s1 - s0) / (g1 - g0)
        if not (min(0.0, ds) - 0.5 * abs(ds) <= s2 <= max(0.0, ds) + 0.5 * abs(ds)):
            s2 = 0.5 * (s0 + s1)  # keep the secant inside the bracket (bisection fallback)
        try:
            y2, _, _, _, lu = _correct(jacobian, y, t, s2, y + s2 * t, s, count)
        except ConvergenceError:
            break
        g2 = _tangent_lu(lu, t)[N]
        if abs(g2) < best[0]:
            best = (abs(g2), y2)
        if abs(g2) < s.fold_tol:
            break
        s0, g0, s1, g1 = s1, g1, s2, g2
    yb = best[1]
    return Fold(yb[:N].copy(), float(yb[N]), index)
