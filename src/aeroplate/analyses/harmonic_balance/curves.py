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
from ...runtime import blas_limited
# ----------------------------------------------------------------------------- forced curve



def _top_energy(X: np.ndarray, tip: np.ndarray) -> float:
    c = X[1:] @ tip
    e = (c.reshape(-1, 2) ** 2).sum(axis=1)
    tot = e.sum()
    return float(e[-2:].sum() / tot) if tot > 0 else 0.0


def _forced_branch(problem: ForcedProblem, f_start: float, f_stop: float, settings, xs: float):
    from ..continuation import continue_branch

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
        from ..continuation import ContinuationSettings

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
    from ..floquet import hill_stability, stability_along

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
