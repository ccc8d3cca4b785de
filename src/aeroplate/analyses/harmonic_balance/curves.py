"""Forced periodic curves by continuation in the gust frequency, with their harmonic count
and stability (the public API of the forced response)."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from ...errors import CaseError
from ...results import labelled as _labelled
from .operators import GustHarmonics
from .problems import (ForcedProblem, _coordinate_scale, _tip, forced_problem, resize,
                       solve_forced, tip_statistics)
from .results import HarmonicConvergence, PeriodicCurve, _frozen
from ...runtime import blas_limited, stage
from ..continuation import ContinuationSettings

#: The continuation's default step control for a forced curve (scaled variables: tip
#: deflection over h, frequency in Hz).
DEFAULT_SETTINGS = ContinuationSettings(ds=0.1, ds_max=0.3, max_steps=2000, max_folds=20)

# ----------------------------------------------------------------------------- forced curve



def _top_energy(X: np.ndarray, tip: np.ndarray) -> float:
    c = X[1:] @ tip
    e = (c.reshape(-1, 2) ** 2).sum(axis=1)
    tot = e.sum()
    return float(e[-2:].sum() / tot) if tot > 0 else 0.0


def _scaled_jacobian(problem: ForcedProblem, xs: float):
    """(R, R_x, R_f) of the forced problem in the continuation's variables (x / xs, f Hz)."""
    def jac(u, f):
        r, J, dr = problem.jacobian(u * xs, 2 * np.pi * f)
        return r, J * xs, dr * 2 * np.pi
    return jac


def _start(job, problem: ForcedProblem, f: float) -> np.ndarray:
    """The periodic solution at the curve's first frequency f (Hz): Newton from the
    linear solution, or, when that fails (a large response), the gust amplitudes raised
    to theirs in four steps, each solve starting from the last."""
    import dataclasses

    from ...errors import ConvergenceError

    omega = 2 * np.pi * f
    try:
        return solve_forced(problem, omega)[0]
    except ConvergenceError as direct:
        x = None
        g = job.gust
        for share in (0.25, 0.5, 0.75, 1.0):
            scaled = dataclasses.replace(g, amplitude_deg=share * g.amplitude_deg,
                                         second_amplitude_deg=share * g.second_amplitude_deg)
            p = forced_problem(job.system, job.speed, job.alpha0_deg, scaled,
                               problem.n_harmonics, job.n_time)
            try:
                x = solve_forced(p, omega, x)[0]
            except ConvergenceError:
                raise ConvergenceError(
                    f"the curve's first point at {f:g} Hz could not be solved ({direct}; "
                    f"also with the gust raised in steps, at {share:g} of its amplitude): "
                    "try another start frequency or the march (--method march)") from None
        return x


def _forced_branch(job, problem: ForcedProblem, settings, xs: float, progress=None):
    from ..continuation import continue_branch

    f_start, f_stop = float(job.f_start), float(job.f_stop)
    x0 = _start(job, problem, f_start)
    return continue_branch(_scaled_jacobian(problem, xs), x0 / xs, f_start, f_stop, settings,
                           progress=progress)


def _padded(y: np.ndarray, n: int, n_harmonics: int) -> np.ndarray:
    """[x; f] with x padded (zeros) to ``n_harmonics`` harmonics."""
    return np.append(resize(y[:-1], n, n_harmonics), y[-1])


def _raise_harmonics(job, H: int, point, xs: float, to: int | None = None):
    """The point ``point`` (a BranchPoint of the H curve) solved with ``to`` harmonics
    (default H + 2): (x (unscaled), f Hz, scaled tangent).

    First by the corrector across the H curve's tangent (frequency free, regular at the
    folds where the curve's peak often lies), then, if that fails, by Newton at the
    point's fixed frequency.  Raises ConvergenceError when both fail."""
    from ...errors import ConvergenceError
    from ..continuation import ContinuationSettings, correct, tangent

    n = job.system.n_modes
    to = H + 2 if to is None else int(to)
    problem = forced_problem(job.system, job.speed, job.alpha0_deg, job.gust, to, job.n_time)
    jac = _scaled_jacobian(problem, xs)
    y_ref = _padded(np.append(point.x, point.p), n, to)
    t_ref = _padded(point.tangent, n, to)
    t_ref /= np.linalg.norm(t_ref)
    try:
        y, t = correct(jac, y_ref, t_ref, ContinuationSettings(max_newton=30))
        return y[:-1] * xs, float(y[-1]), t
    except ConvergenceError as first:
        try:
            x, _ = solve_forced(problem, 2 * np.pi * point.p, resize(point.x * xs, n, to))
        except ConvergenceError:
            raise first from None
        _, Jx, Jp = jac(x / xs, point.p)
        return x, float(point.p), tangent(Jx, Jp, t_ref)


def _check_harmonics(job, H: int, point, xs: float, tip: np.ndarray):
    """Compare the H solution at ``point`` with H + 2: (rms_change, top_energy_fraction,
    the H + 2 point as a BranchPoint in the scaled variables)."""
    from ..continuation import BranchPoint

    n = job.system.n_modes
    x = point.x * xs
    x2, f2, t2 = _raise_harmonics(job, H, point, xs)
    r1 = tip_statistics(x.reshape(-1, n), tip)[1]
    r2 = tip_statistics(x2.reshape(-1, n), tip)[1]
    change = abs(r2 / r1 - 1) if r1 > 0 else 0.0
    return change, _top_energy(x.reshape(-1, n), tip), BranchPoint(x2 / xs, f2, t2, 0)


@blas_limited
def frequency_response_hb(system, speed: float, alpha0_deg: float, f_start: float,
                          f_stop: float, amplitude_deg: float = 0.75,
                          second_amplitude_deg: float = 0.0, phase_deg: float = 0.0,
                          n_harmonics: int | None = None, rms_tol: float = 1e-3,
                          energy_tol: float = 1e-4, max_harmonics: int = 15,
                          stability: bool = True, stability_stride: int = 10, settings=None,
                          n_time: int | None = None, progress=None,
                          stability_method: str = "monodromy") -> PeriodicCurve:
    """Periodic tip response vs gust frequency by harmonic balance and pseudo-arclength
    continuation, with the stability of every point.

    Parameters
    ----------
    system : a CoupledSystem (``model.system("rom")`` or ``"full"``, nonlinear or not)
    speed : airspeed, m/s
    alpha0_deg : incidence, deg
    f_start : gust frequency the curve starts from, Hz
    f_stop : gust frequency it ends at, Hz (f_start > f_stop continues downwards)
    amplitude_deg : gust amplitude A1 of a ``TwoHarmonic`` gust, deg
    second_amplitude_deg : its second amplitude A2, deg (A2 = 0: a ``Harmonic`` gust)
    phase_deg : the phase phi12 of the second harmonic, deg
    n_harmonics : fixed H; None chooses it by the criterion (module docstring), raised
        from 5 in steps of two up to ``max_harmonics``
    rms_tol : the criterion's relative change of the tip RMS between H and H + 2
    energy_tol : the criterion's share of the energy in the two highest harmonics
    max_harmonics : the largest H the criterion may raise to
    stability : label every point stable or not by its Floquet multipliers
        (:mod:`.floquet`, by ``stability_method``; ROM sizes only: a CaseError names the
        size for the full-order lattice), evaluated at the ends of every fold-free segment
        and every ``stability_stride``-th point, a change of verdict inside a segment
        bisected to adjacent points (``floquet.stability_along``); False leaves ``stable``
        all True and ``max_multiplier`` NaN
    stability_stride : the multipliers at every this many points of a segment
    settings : :class:`.continuation.ContinuationSettings` in the scaled variables
        (tip deflection over h, frequency in Hz); default ``DEFAULT_SETTINGS``: ds = 0.1,
        ds_max = 0.3, up to 2000 steps and 20 folds (the 2-25 Hz curve at 30 m/s, 1 deg,
        with its six folds, needs 403 steps)
    n_time : time samples per period of the cubic force (None: max(32, 4H + 4), free of
        aliasing; at least 4H + 2)
    progress : callable(step, max_steps, label), called every 25 continuation steps
        (the CLI's progress line); None: silent
    stability_method : "monodromy" (the product of the step Jacobians over whole periods,
        :func:`.floquet.monodromy_stability`: not truncated in harmonics, and 20-50 times
        cheaper at H = 13) or "hill" (Hill's method at H_s = H + 1,
        :func:`.floquet.hill_stability`: the method of earlier versions)

    Returns
    -------
    PeriodicCurve
        ``completed`` False (``status`` "stopped") when the continuation stopped short of
        f_stop: the curve then holds the points it reached and ``message`` says where, why
        and what to try.  When the corrector fails short of f_stop and H is free, the curve
        is continued again with H + 2 (up to ``max_harmonics``) and the further-reaching
        run is kept.  A harmonic check that cannot be solved (the H + 2 solve at the peak,
        corrected across the curve's tangent and then at fixed frequency) does not discard
        the curve: it is kept, with ``convergence.converged`` False and the reason in
        ``warnings``.

    Examples
    --------
    >>> curve = frequency_response_hb(model.system("rom"), 20.0, 0.0, 4.0, 16.0)  # doctest: +SKIP
    >>> curve.to_dict()["peak_frequency_hz"]  # doctest: +SKIP
    """
    job = _CurveJob(system, speed, alpha0_deg, f_start, f_stop, amplitude_deg,
                    second_amplitude_deg, phase_deg, n_harmonics, rms_tol, energy_tol,
                    max_harmonics, bool(stability), stability_stride, settings, n_time, progress,
                    stability_method)
    branch = _curve_branch(job)
    return _curve(job, branch, _curve_stability(job, branch) if job.stability else None)


@blas_limited
def frequency_responses_hb(system, conditions, f_start: float, f_stop: float,
                           **options) -> list:
    """Several harmonic-balance curves, each continued while the last one's stability runs.

    The continuation of a curve is interpreter-bound and runs on this thread; the
    stability's linear algebra releases the interpreter lock, so the stability of each
    curve runs on a background thread (with its own ``floquet.stability_along`` workers)
    while the next curve is continued.  Each curve is computed exactly as by
    :func:`frequency_response_hb` alone (the same calls on the same inputs).

    Parameters
    ----------
    system : a CoupledSystem, as for :func:`frequency_response_hb`
    conditions : iterable of (speed m/s, alpha0 deg)
    f_start : as for :func:`frequency_response_hb`, Hz
    f_stop : as for :func:`frequency_response_hb`, Hz
    options : the other keywords of :func:`frequency_response_hb`, for every curve

    Returns
    -------
    list, in the order of ``conditions``, of a PeriodicCurve or, for a curve that
    failed, the :class:`aeroplate.errors.AeroplateError` it raised (the others go on)
    """
    import contextvars
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from ...errors import AeroplateError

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
                with stage(f"harmonic-balance curve at {U:g} m/s, {a:g} deg"):
                    branch = _curve_branch(job)
            except AeroplateError as exc:
                pending.append((None, exc, None))
                continue
            # in a copy of this thread's context: the stability's stage line is reported
            pending.append((job, branch, background.submit(
                contextvars.copy_context().run, _curve_stability, job, branch, stop)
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
    progress: object = None
    stability_method: str = "monodromy"

    def __post_init__(self):
        for name in ("speed", "f_start", "f_stop"):
            v = getattr(self, name)
            if not (isinstance(v, numbers.Real) and np.isfinite(v) and v > 0):
                raise CaseError(f"{name} must be a positive number; got {v!r}")
            object.__setattr__(self, name, float(v))
        from ...gusts import Harmonic
        from ...inputs import alpha0_deg as checked_alpha0
        from ..simulation import check_resolved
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
        if self.stability_method not in ("monodromy", "hill"):
            raise CaseError(f"stability_method must be 'monodromy' or 'hill'; got "
                            f"{self.stability_method!r}")
        state = system.aero.n_states + 2 * system.n_modes
        if self.stability_method == "hill":
            size, limit, what = (2 * (H or 5) + 3) * state, 2000, "a Hill eigenproblem"
        else:
            size, limit, what = state, 200, "products of step maps"
        if self.stability and size > limit:
            raise CaseError(f"stability=True needs {what} of size {size} for this system "
                            f"({system.aero.n_states} aerodynamic states; at most {limit}): "
                            "use the ROM, or stability=False for the full-order curve")
        if self.settings is None:
            object.__setattr__(self, "settings", DEFAULT_SETTINGS)
        elif not isinstance(self.settings, ContinuationSettings):
            raise CaseError(f"settings must be a ContinuationSettings; got {self.settings!r}")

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
    completed: bool        # the curve reached f_stop
    message: str           # "completed", or where and why it stopped, and what to try
    steps: int             # continuation steps over every H tried
    warnings: tuple = ()   # where the curve leaves what the method verifies


def _progress_callback(job, H: int):
    """The continuation's progress as ``job.progress(step, max_steps, label)``, every 25
    steps (None without a progress callback)."""
    if job.progress is None:
        return None
    n = job.settings.max_steps

    def report(step, f, n_folds):
        if step % 25 == 0:
            job.progress(step, n, f"H = {H}: {f:.3f} Hz, {n_folds} fold"
                                  f"{'' if n_folds == 1 else 's'}")
    return report


def _reach(branch, f_start: float, f_stop: float) -> float:
    """How far a branch got towards f_stop, as a fraction of the range."""
    p = np.array([pt.p for pt in branch.points])
    return float(np.max((p - f_start) / (f_stop - f_start)))


def _continued(job, H: int, xs: float):
    """The curve at H harmonics; when its corrector fails short of f_stop and H may still
    rise, the curve again with H + 2 (the further-reaching one is kept): (H, branch, steps
    of every run)."""
    f0, f1 = float(job.f_start), float(job.f_stop)
    steps = 0
    best = None
    while True:
        problem = forced_problem(job.system, job.speed, job.alpha0_deg, job.gust, H,
                                 job.n_time)
        with stage(f"continuation with H = {H}"):
            branch = _forced_branch(job, problem, job.settings, xs, _progress_callback(job, H))
        steps += branch.steps
        if best is None or _reach(branch, f0, f1) > _reach(best[1], f0, f1):
            best = (H, branch)
        stalled = (not branch.completed and branch.message.startswith("the corrector failed")
                   and job.system.nonlinear)
        if not stalled or job.n_harmonics is not None or H + 2 > job.max_harmonics:
            return best[0], best[1], steps
        H += 2


def _curve_branch(job: _CurveJob) -> _CurveBranch:
    """Continue the curve, raising H at its peak until the criterion holds."""
    from ...errors import ConvergenceError

    system = job.system
    tip = _tip(system)
    xs = _coordinate_scale(system)
    n = system.n_modes
    H = 5 if job.n_harmonics is None else int(job.n_harmonics)
    history = []
    whole = None  # (H, branch) of a curve that covered the range before H was raised
    spent = [0]  # continuation steps of the harmonic checks near the peak
    curves: dict = {}  # H -> (H, branch, steps) of every curve continued
    while True:
        if H not in curves:
            curves[H] = _continued(job, H, xs)
        H, branch, _ = curves[H]
        notes = []  # of this H's check only
        points = branch.points
        xsol = np.array([p.x * xs for p in points])
        freq = np.array([p.p for p in points])
        rms = np.array([tip_statistics(x.reshape(-1, n), tip)[1] for x in xsol])
        ipk = int(np.argmax(rms))
        verified = True
        if not system.nonlinear:
            change, top = 0.0, _top_energy(xsol[ipk].reshape(-1, n), tip)
            history.append((H, change, top))
            break
        # raise H at the peak point until the criterion holds
        Hc, pc = H, points[ipk]
        change, top = np.nan, _top_energy(xsol[ipk].reshape(-1, n), tip)
        while True:
            try:
                change, top, p2 = _check_harmonics(job, Hc, pc, xs, tip)
            except ConvergenceError as exc:
                # the H + 2 solve at the point failed: compare with the H + 2 curve's peak
                # instead, continued through the peak from below it, and failing that,
                # with the whole H + 2 curve's (its continuation reaches the peak from the
                # start)
                with stage(f"harmonic check with H = {Hc + 2} near the peak"):
                    checked = _check_by_segment(job, H, points, rms, ipk, Hc, pc, xs, tip,
                                                spent)
                # the whole H + 2 curve only when the H curve covered the range (or the
                # H + 2 curve is at hand): one that stopped short (the fold or step limit)
                # is not continued again from its start at more harmonics, which could
                # also have given a curve at H + 2 that covers the range
                whole_curve = branch.completed or Hc + 2 in curves
                if checked is None and whole_curve:
                    checked = _check_by_curve(job, Hc, pc, xs, tip, curves)
                if checked is None:
                    verified = False
                    where = ("near the peak or over the range" if whole_curve else
                             f"near the peak (nor was it continued over the range: the "
                             f"curve with H = {H} stopped short)")
                    notes.append(f"harmonic convergence not verified at {pc.p:.4g} Hz: the "
                                 f"solve with H = {Hc + 2} did not converge ({exc}), nor did "
                                 f"the curve with H = {Hc + 2} {where}")
                    break
                change, top, p2 = checked
            history.append((Hc, change, top))
            ok = change < job.rms_tol and top < job.energy_tol
            if ok or job.n_harmonics is not None or Hc + 2 > job.max_harmonics:
                break
            pc, Hc = p2, Hc + 2
        if Hc == H:
            break
        if branch.completed:
            whole = (H, branch)
        H = Hc  # rerun the curve once with the converged H
    steps = sum(k for _, _, k in curves.values()) + spent[0]
    converged = bool(verified and change < job.rms_tol and top < job.energy_tol)
    conv = HarmonicConvergence(H, float(freq[ipk]), float(change), float(top), job.rms_tol,
                               job.energy_tol, converged, tuple(history))
    if verified and not converged and system.nonlinear:
        notes.append(f"the harmonic criterion does not hold with H = {H} at "
                     f"{freq[ipk]:.4g} Hz (RMS change {change:.2g} against {job.rms_tol:g}, "
                     f"top-harmonic energy {top:.2g} against {job.energy_tol:g})" +
                     ("" if job.n_harmonics is not None else
                      f"; max_harmonics = {job.max_harmonics} reached"))
    if branch.completed:
        message = "completed"
    else:
        reached = float(freq[-1])
        message = (f"the continuation with H = {H} stopped at {reached:.4g} Hz of "
                   f"{float(job.f_stop):g} Hz after {steps} steps: {branch.message}; "
                   f"try {_advice(branch.message)}")
        if whole is not None:
            message += (f" (with H = {whole[0]} the curve covered the range, but the "
                        "harmonic criterion failed at its peak: n_harmonics = "
                        f"{whole[0]}, --harmonics {whole[0]}, computes it)")
    return _CurveBranch(H, xsol.reshape(len(xsol), 2 * H + 1, n), freq, rms, ipk, conv, branch,
                        bool(branch.completed), message, steps, tuple(notes))


#: the local check's window: it starts where the curve, walked back from its peak, is
#: below this share of the peak's RMS, and ends where the raised curve falls below this
#: share of its own largest RMS so far, or leaves the window's frequencies
SEGMENT_SHARE = 0.8
#: the local check's continuation steps at most
SEGMENT_STEPS = 300


def _check_by_segment(job, curve_h: int, points, rms: np.ndarray, ipk: int, rung_h: int,
                      point, xs: float, tip: np.ndarray, spent: list):
    """The harmonic check of ``point`` (``rung_h`` harmonics, at the peak) against the curve
    with rung_h + 2 harmonics near the peak only.

    That curve is started from the point of the ``curve_h`` curve (``points``, its tip
    RMS ``rms``, peak ``ipk``) where the RMS, walked back from the peak, first falls below
    SEGMENT_SHARE of the peak's (away from the fold at the tip, where the solve is
    regular), at f_a, and continued past its own peak, between the job's f_start and
    f_stop: until its RMS falls below SEGMENT_SHARE of its largest so far, or its
    frequency passes the peak's f_p by max(|f_p - f_a|, 0.5 Hz) (or reaches f_stop), in at
    most SEGMENT_STEPS steps (or the job's max_steps if fewer).  Its steps are added to
    ``spent[0]``.  Returns (rms_change of the largest RMS on the way against the RMS at
    ``point``, top-energy fraction at ``point``, that largest point as a BranchPoint), or
    None when the peak is the curve's first point or nothing lies below it, the start
    cannot be solved, the continuation stops otherwise, or the largest RMS is the
    segment's first point or its last (unless that one is f_stop): no peak inside it."""
    import dataclasses

    from ...errors import ConvergenceError
    from ..continuation import BranchPoint, continue_branch

    n = job.system.n_modes
    below = np.flatnonzero(rms[:ipk + 1] < SEGMENT_SHARE * rms[ipk])
    if not below.size:  # the peak is the curve's start: no rise to start the segment on
        return None
    i0 = int(below[-1])
    f_a, f_p = points[i0].p, points[ipk].p
    sign = 1.0 if job.f_stop > job.f_start else -1.0
    f_end = f_p + sign * max(abs(f_p - f_a), 0.5)
    try:
        x0, f0, t0 = _raise_harmonics(job, curve_h, points[i0], xs, to=rung_h + 2)
    except ConvergenceError:
        return None
    problem = forced_problem(job.system, job.speed, job.alpha0_deg, job.gust, rung_h + 2,
                             job.n_time)
    state = {"top": 0.0, "f": f0, "ended": False}

    def at(step, f, n_folds):  # the continuation reports f before it asks end_of_window
        state["f"] = f

    def end_of_window(y):
        r = tip_statistics((y * xs).reshape(-1, n), tip)[1]
        state["top"] = max(state["top"], r)
        state["ended"] = r < SEGMENT_SHARE * state["top"] or (state["f"] - f_end) * sign > 0
        return state["ended"]

    settings = dataclasses.replace(job.settings,
                                   max_steps=min(job.settings.max_steps, SEGMENT_STEPS))
    segment = continue_branch(_scaled_jacobian(problem, xs), x0 / xs, f0, job.f_stop,
                              settings, direction=t0, x_limit=end_of_window, progress=at,
                              p_limits=(min(job.f_start, job.f_stop),
                                        max(job.f_start, job.f_stop)))
    spent[0] += segment.steps
    if not (segment.completed or state["ended"]):
        return None
    rms2 = [tip_statistics((p.x * xs).reshape(-1, n), tip)[1] for p in segment.points]
    i2 = int(np.argmax(rms2))
    if i2 == 0 or (i2 == len(rms2) - 1 and not segment.completed):
        return None  # no peak inside the segment
    r1 = tip_statistics((point.x * xs).reshape(-1, n), tip)[1]
    change = abs(rms2[i2] / r1 - 1) if r1 > 0 else 0.0
    p2 = segment.points[i2]
    return (change, _top_energy((point.x * xs).reshape(-1, n), tip),
            BranchPoint(p2.x, p2.p, p2.tangent, 0))


def _check_by_curve(job, H: int, point, xs: float, tip: np.ndarray, curves: dict):
    """The harmonic check against the whole curve with H + 2 harmonics (continued, and kept
    in ``curves``): (rms_change of its peak RMS against the RMS at ``point``, top-energy
    fraction at ``point``, its peak point), or None when that curve stops short."""
    n = job.system.n_modes
    if H + 2 not in curves:
        curves[H + 2] = _continued(job, H + 2, xs)
    H2, branch, _ = curves[H + 2]
    if H2 != H + 2 or not branch.completed:
        return None
    rms2 = [tip_statistics((p.x * xs).reshape(-1, n), tip)[1] for p in branch.points]
    i2 = int(np.argmax(rms2))
    x = point.x * xs
    r1 = tip_statistics(x.reshape(-1, n), tip)[1]
    change = abs(rms2[i2] / r1 - 1) if r1 > 0 else 0.0
    return change, _top_energy(x.reshape(-1, n), tip), branch.points[i2]


def _advice(reason: str) -> str:
    """What to try after the continuation stopped for ``reason``."""
    if reason.startswith("reached the step limit"):
        return "more steps (max_steps, --max-steps) or a larger step (--step)"
    if "fold limit" in reason:
        return ("the march (--method march): a curve that folds back this often is rarely "
                "one periodic response; or a higher fold limit (--max-folds)")
    return ("more harmonics (n_harmonics, --harmonics), a smaller step (--step), or the "
            "march (--method march)")


def _curve_stability(job: _CurveJob, curve: _CurveBranch,
                     stop=None) -> tuple[np.ndarray, np.ndarray]:
    """(stable, max_multiplier) of every point by the job's stability method
    (floquet.stability_along); once the event ``stop`` is set, no further point is
    evaluated (raises _Stopped)."""
    from ..floquet import periodic_stability, stability_along

    X, freq = curve.X, curve.freq

    def evaluate(i):
        if stop is not None and stop.is_set():
            raise _Stopped
        return periodic_stability(job.system, job.speed, 2 * np.pi * freq[i], X[i],
                                  method=job.stability_method)

    with stage(f"stability ({job.stability_method}) of {len(X)} points"):
        stable, mult, _ = stability_along(evaluate, len(X),
                                          [fd.index for fd in curve.branch.folds],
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
        convergence=curve.convergence, message=curve.message,
        stability_computed=stability is not None, completed=curve.completed,
        steps=curve.steps, warnings=curve.warnings, stability_method=job.stability_method))
