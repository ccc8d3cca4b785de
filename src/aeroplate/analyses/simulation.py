"""Gust-response simulation of the coupled nonlinear system (docs/model.md sections 6.3, 7, 8).

``simulate`` starts from the static equilibrium (or a given state), marches the
ROM (default) or the full-order model under a gust, and returns a typed result
with the time histories at the sensor points, the modal coordinates, and the
summary statistics of the tip: mean, RMS about the mean over the steady part
(window-RMS rule of :func:`aeroplate.signals.steady_start`), normalized by h,
velocity RMS, and the dominant frequency.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..results import describes
from ..aeroelastic import CoupledSystem, MarchResult, MarchState
from ..conventions import n_steps as count_steps
from ..errors import CaseError, Outcome
from ..gusts import Gust, NoGust
from ..results import ModelLabels, model_labels, provenance
from ..signals import dominant_frequency, rms_about_mean, steady_start
from ..runtime import blas_limited


#: Fewest states (the start included) a partial run must hold to be kept: the statistics
#: need four samples of the tip.
MIN_PARTIAL_STEPS = 4


@dataclass(frozen=True)
class SensorStatistics:
    """Statistics of one sensor over the steady window (m, m/s, Hz)."""

    mean_deflection_m: float
    rms_deflection_m: float
    rms_deflection_over_thickness: float
    rms_velocity_m_s: float
    dominant_frequency_hz: float


@dataclass(frozen=True)
class SimulationResult(Outcome):
    """A gust-response run.

    Attributes
    ----------
    time : (n_steps + 1,) s
    q, v : (n_steps + 1, n_modes) modal coordinates and velocities
    sensors : {name: (deflection (m), velocity (m/s))} time histories
    gust_angle_deg : (n_steps + 1,) gust angle at the apex
    steady_from : index where the steady window starts
    settled : the window rule held
    tip : statistics of the tip sensor over the steady window
    march : the underlying MarchResult (final state for continuation)
    settings : what produced it (speed, alpha0, gust, duration, dt)
    labels : the model that produced it
    completed : False for a run that stopped early (``simulate(..., keep_partial=True)``):
        the histories then end where the march stopped, at ``simulated_s``, and the
        statistics are those of what was computed
    message : "completed", or why the march stopped
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    sensors: dict
    gust_angle_deg: np.ndarray
    steady_from: int
    settled: bool
    tip: SensorStatistics
    march: MarchResult
    settings: dict
    labels: ModelLabels
    case: object = None
    completed: bool = True
    message: str = "completed"
    warnings: tuple[str, ...] = ()

    @property
    def status(self) -> str:
        """"completed", or "stopped" when the march stopped early (the failure contract of
        :mod:`aeroplate.errors`: ``raise_for_status()`` raises it)."""
        return "completed" if self.completed else "stopped"

    @property
    def simulated_s(self) -> float:
        """The time of the last step, s: for a completed run the duration rounded to whole
        steps (``n_steps`` dt), for a stopped one where it stopped."""
        return float(self.time[-1])

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0])

    @property
    def n_steps(self) -> int:
        return self.time.size - 1

    @property
    def final_state(self) -> MarchState:
        return self.march.final_state

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate simulate --json``)."""
        t = self.tip
        return {"tip": {"mean_deflection_m": t.mean_deflection_m,
                        "rms_deflection_m": t.rms_deflection_m,
                        "rms_deflection_over_thickness": t.rms_deflection_over_thickness,
                        "rms_velocity_m_s": t.rms_velocity_m_s,
                        "dominant_frequency_hz": t.dominant_frequency_hz},
                "dt_s": self.dt, "n_steps": self.n_steps,
                "steady_from_s": float(self.time[self.steady_from]), "settled": self.settled,
                "status": self.status, "completed": self.completed, "message": self.message,
                "simulated_s": self.simulated_s,
                "gust": self.settings["gust"], **self.labels.to_dict(),
                "warnings": list(self.labels.warnings) + list(self.warnings)}

    @describes()
    def to_xarray(self):
        """An xarray Dataset with the histories and the settings in its attributes."""
        import xarray as xr

        data = {"q": (("time", "mode"), self.q, {"units": "m kg^1/2",
                                                   "long_name": "mass-normalized modal "
                                                                "coordinates"}),
                "q_dot": (("time", "mode"), self.v, {"units": "m kg^1/2 / s"}),
                "gust_angle_deg": ("time", self.gust_angle_deg, {"units": "deg"})}
        for name, (w, wd) in self.sensors.items():
            data[f"{name}_deflection"] = ("time", w, {"units": "m"})
            data[f"{name}_velocity"] = ("time", wd, {"units": "m/s"})
        ds = xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"}),
                                      "mode": np.arange(1, self.q.shape[1] + 1)})
        ds.attrs.update(provenance(self.case, self.labels, **self.settings))
        ds.attrs.update({f"tip_{k}": v for k, v in self.tip.__dict__.items()})
        ds.attrs["steady_from_s"] = float(self.time[self.steady_from])
        ds.attrs["settled"] = int(self.settled)
        ds.attrs["completed"] = int(self.completed)
        ds.attrs["message"] = self.message
        return ds


def gust_window_s(gust: Gust, speed: float | None = None) -> float:
    """Window for the steady-state rule: a whole number of periods of the excitation.

    A gust without a period (a 1-cosine pulse, turbulence) supplies its own window
    through ``steady_window_s(speed)``.
    """
    own = getattr(gust, "steady_window_s", None)
    if own is not None and speed is not None:
        return float(own(speed))
    f = float(np.max(gust.instantaneous_frequency(np.array([gust.onset + 1e-9]))))
    if f <= 0:
        return 0.25
    return max(1, int(np.ceil(0.25 * f))) / f


#: Below this RMS, relative to the larger of the mean deflection and h, the deflection
#: does not oscillate (round-off of a static state): its dominant frequency is reported 0.
QUIET_RMS = 1e-9


def statistics(w, wd, dt: float, start: int, thickness: float) -> SensorStatistics:
    """Mean, RMS about the mean and dominant frequency of a sensor from index ``start``;
    the dominant frequency is 0 for fewer than 4 samples or a deflection that does not
    oscillate (RMS below :data:`QUIET_RMS` of max(|mean|, h): a run without a gust acting
    had reported the frequency of its round-off)."""
    ws, vs = w[start:], wd[start:]
    rms, mean = rms_about_mean(ws), float(ws.mean())
    quiet = ws.size < 4 or rms <= QUIET_RMS * max(abs(mean), thickness)
    return SensorStatistics(mean_deflection_m=mean, rms_deflection_m=rms,
                            rms_deflection_over_thickness=rms / thickness,
                            rms_velocity_m_s=rms_about_mean(vs),
                            dominant_frequency_hz=0.0 if quiet else dominant_frequency(ws, dt))


def check_transient(transient_s, duration) -> None:
    """CaseError unless ``transient_s`` is None or a finite time in [0, duration) s: the
    statistics are taken after it, so it must leave some of the run."""
    if transient_s is None:
        return
    from ..inputs import _real
    duration = _real(duration, "duration", "a finite time in s")  # as n_steps refuses it
    tr = _real(transient_s, "transient_s", f"a finite time in [0, duration = {duration:g}) s")
    if not 0 <= tr < float(duration):
        raise CaseError(f"transient_s must be a finite time in [0, duration = {duration:g}) s "
                        f"(the statistics are taken after it); got {transient_s!r}")


def check_resolved(gust: Gust, speed: float, dt: float) -> None:
    """CaseError when the gust holds a frequency at or above the time step's Nyquist
    frequency 1 / (2 dt): sampled every dt it would alias onto a lower frequency.

    dt = dx / U is the lattice's convection step (docs/model.md section 3), so the limit
    falls with the airspeed.  Below it the response is computed, but only frequencies
    with omega dt < 1 count as resolved (docs/limits.md section 5).
    """
    f = gust.highest_frequency_hz()
    nyquist = 0.5 / dt
    if f >= nyquist:
        raise CaseError(f"the gust's highest frequency, {f:g} Hz, is at or above the Nyquist "
                        f"frequency "
                        f"{nyquist:.4g} Hz of the time step at U = {speed:g} m/s "
                        f"(dt = {dt * 1e3:.4g} ms = dx / U): sampled every step it would alias "
                        f"onto a lower frequency; expected below {nyquist:.4g} Hz (a finer "
                        f"lattice or a higher speed has a shorter step)")


def gust_input(system: CoupledSystem, speed: float, gust: Gust | None, duration: float,
               ) -> tuple[Gust, np.ndarray, np.ndarray | None]:
    """The gust, the step times t and the gust normal-wash (n_steps + 1, n_wing) of a run."""
    gust = NoGust() if gust is None else gust
    if not isinstance(gust, Gust):
        raise CaseError(f"gust must be a gust object of aeroplate.gusts; got {gust!r}")
    dt = system.blocks(speed).dt
    check_resolved(gust, speed, dt)
    peak = getattr(gust, "peak_angle_deg", None)  # a gust whose angle depends on the speed
    if peak is not None:
        from ..inputs import MAX_ALPHA0_DEG
        angle = float(peak(speed))
        if angle > MAX_ALPHA0_DEG:
            raise CaseError(f"the gust's peak angle at U = {speed:g} m/s is {angle:.3g} deg, "
                            f"beyond the small-angle limit {MAX_ALPHA0_DEG:g} deg of the "
                            f"lattice (w_g / U); give a smaller gust velocity or a higher "
                            f"speed")
    t = np.arange(count_steps(duration, dt) + 1) * dt
    x = system.lattice.layout.collocation_x
    wg = None if isinstance(gust, NoGust) else gust.normalwash(x, t, speed)
    return gust, t, wg


def simulation_result(system: CoupledSystem, speed: float, alpha0_deg: float, gust: Gust,
                      duration: float, t: np.ndarray, run: MarchResult,
                      transient_s: float | None = None) -> SimulationResult:
    """The typed result of a completed march: sensor histories, the steady window, statistics."""
    dt = float(run.dt)
    s = system.structure
    sensors = {k: (run.q @ shape, run.v @ shape) for k, shape in system.sensor_shapes.items()}
    w_tip, v_tip = sensors["tip"]
    if transient_s is not None:
        start, settled = max(0, min(int(round(transient_s / dt)), w_tip.size - 4)), True
    else:
        start, settled = steady_start(w_tip, dt, gust_window_s(gust, speed))
    settings = {"speed_m_s": float(speed), "alpha0_deg": float(alpha0_deg),
                "gust": repr(gust), "duration_s": float(duration), "dt_s": dt,
                "nonlinear": bool(system.nonlinear)}
    from .. import ranges
    notes = ranges.deflection(np.nanmax(np.abs(w_tip)) / s.thickness if w_tip.size else 0.0,
                              "the largest tip deflection of the run") + ranges.mach(
                                  speed, system.lattice.mach)
    if gust.highest_frequency_hz() > 0:
        notes += ranges.resolution(gust.highest_frequency_hz(), speed, dt,
                                   "the gust's highest frequency")
    if transient_s is None:
        notes += ranges.unsettled(settled)
    return SimulationResult(time=t, q=run.q, v=run.v, sensors=sensors,
                            gust_angle_deg=gust.angle_deg(t, speed), steady_from=start,
                            settled=settled, tip=statistics(w_tip, v_tip, dt, start, s.thickness),
                            march=run, settings=settings, labels=model_labels(system),
                            case=system.case, warnings=tuple(notes))


@blas_limited
def simulate(system: CoupledSystem, speed: float, alpha0_deg: float,
             gust: Gust | None = None, duration: float = 4.0, state: MarchState | None = None,
             transient_s: float | None = None, keep_partial: bool = False) -> SimulationResult:
    """Gust response of a CoupledSystem at (U, alpha0) from the static equilibrium (or ``state``).

    Parameters
    ----------
    system : the coupled system (``model.system("rom")`` or ``"full"``)
    speed : airspeed, m/s
    alpha0_deg : angle of attack, deg
    gust : a gust of :mod:`aeroplate.gusts` (None: no gust)
    duration : simulated time, s
    state : start from this state (the end of a previous run at the same speed and
        incidence) instead of the static equilibrium
    transient_s : discard this much from the start instead of the window-RMS rule
    keep_partial : when the march stops early (Newton fails, the state runs away), return
        what it computed up to its last finite state (``completed`` and ``settled`` False,
        the reason in ``message``) instead of raising its ConvergenceError or
        DivergenceError; a run that stops within its first MIN_PARTIAL_STEPS states
        still raises (there is nothing to take statistics of)

    Raises
    ------
    ConvergenceError, DivergenceError
        When the march stops early and ``keep_partial`` is False; the partial march is
        the error's ``last_iterate`` / ``partial``.
    """
    from ..errors import ConvergenceError, DivergenceError

    check_transient(transient_s, duration)
    gust, t, wg = gust_input(system, speed, gust, duration)
    try:
        run = system.march(speed, alpha0_deg, duration, state=state, gust_normalwash=wg)
    except (ConvergenceError, DivergenceError) as exc:
        run = getattr(exc, "partial", None) or getattr(exc, "last_iterate", None)
        if not keep_partial or not isinstance(run, MarchResult):
            raise
        # the steps up to the last finite state (a non-finite state ends the march on it)
        finite = np.isfinite(run.q).all(axis=1) & np.isfinite(run.v).all(axis=1)
        k = int(np.argmin(finite)) if not finite.all() else finite.size
        if k < MIN_PARTIAL_STEPS:  # too short to have statistics: the error stands
            raise
        run = dataclasses.replace(run, q=run.q[:k], v=run.v[:k],
                                  newton_iterations=run.newton_iterations[:k - 1])
        result = simulation_result(system, speed, alpha0_deg, gust, duration, t[:k], run,
                                   transient_s)
        return dataclasses.replace(result, completed=False, message=str(exc), settled=False)
    return simulation_result(system, speed, alpha0_deg, gust, duration, t, run, transient_s)


# a run's step operators in a batch (about 47 kB for the default ROM) hold as much memory
# as this many case-steps of gust and history (about 1.2 kB each)
OPERATOR_CASE_STEPS = 40


@blas_limited
def simulate_batch(system: CoupledSystem, runs, transient_s: float | None = None,
                   max_case_steps: int = 100_000, keep=None, progress=None) -> list:
    """Many independent :func:`simulate` runs from their static equilibria, in batched marches.

    Parameters
    ----------
    system : the coupled system every run uses
    runs : [(speed m/s, alpha0 deg, gust or None, duration s), ...]
    transient_s : as in :func:`simulate`, for every run
    max_case_steps : runs go to :func:`aeroplate.aeroelastic.batch.march_batch` in chunks
        of at most this many case-steps (and at least one run): a chunk holds its gust
        normal-wash (n_wing values per step) and full histories, about 1.2 kB per
        case-step, and each run's step operators (about 47 kB for the default ROM), counted
        as :data:`OPERATOR_CASE_STEPS` case-steps for a shorter run, so the default keeps a
        chunk near 120 MB however many runs there are and however short
    keep : ``keep(i, result)`` -> what to return for completed run i instead of its whole
        :class:`SimulationResult` (the histories are then freed chunk by chunk)
    progress : ``progress(runs_done, n_runs)`` after each chunk

    Returns
    -------
    list
        Per run, its :class:`SimulationResult` or ``keep`` of it (the result is
        bit-identical to ``simulate`` of the same run: the batched march performs the
        single march's arithmetic, whatever the chunks), or the
        :class:`~aeroplate.errors.AeroplateError` that ``simulate`` would raise for it; a
        failing run does not stop the others.
    """
    from ..errors import AeroplateError

    from ..inputs import _real, alpha0_deg as checked_alpha0

    runs = list(runs)
    for k, run in enumerate(runs):
        try:
            u, a, g, T = run
        except (TypeError, ValueError):
            raise CaseError(f"runs[{k}] must be (speed m/s, alpha0 deg, gust or None, "
                            f"duration s); got {run!r}") from None
        runs[k] = (u, a, g, T)
    for run in runs:
        try:
            duration = _real(run[3], "duration", "a finite time in s")
        except CaseError:
            continue  # that run's own error, in its entry (below)
        check_transient(transient_s, duration)
    out: list = [None] * len(runs)
    statics: dict = {}

    def steps(run):
        return count_steps(run[3], system.blocks(run[0]).dt)

    chunk, size = [], 0
    for k, run in enumerate(runs):
        try:  # the speed, duration and incidence refused as simulate refuses them
            n = steps(run)
            u, a, g, T = run
            runs[k] = (float(u), float(checked_alpha0(a)), g, float(T))
        except AeroplateError as exc:
            out[k] = exc
            continue
        if chunk and size + max(n, OPERATOR_CASE_STEPS) > max_case_steps:
            _march_chunk(system, runs, chunk, statics, out, transient_s, keep)
            if progress is not None:
                progress(k, len(runs))
            chunk, size = [], 0
        chunk.append(k)
        size += max(n, OPERATOR_CASE_STEPS)
    if chunk:
        _march_chunk(system, runs, chunk, statics, out, transient_s, keep)
    if progress is not None:
        progress(len(runs), len(runs))
    return out


def _march_chunk(system, runs, chunk, statics, out, transient_s, keep) -> None:
    """One batched march of the runs ``chunk`` (indices into ``runs``), results into ``out``."""
    from ..aeroelastic.batch import BatchCase, march_batch
    from ..errors import AeroplateError

    ready = []
    for k in chunk:
        speed, alpha0_deg, gust, duration = runs[k]
        try:
            g, t, wg = gust_input(system, speed, gust, duration)
            key = (speed, alpha0_deg)
            if key not in statics:
                statics[key] = system.static(*key)
        except AeroplateError as exc:
            out[k] = exc
            continue
        ready.append((k, speed, alpha0_deg, g, duration, t, wg))
    if not ready:
        return
    batch = march_batch(system, [BatchCase(u, a, T, initial=statics[(u, a)], gust_normalwash=wg)
                                 for _, u, a, _, T, _, wg in ready])
    for j, (k, u, a, g, T, t, _) in enumerate(ready):
        error = batch.error(j)
        if error is not None:
            out[k] = error
            continue
        try:  # e.g. a run too short for statistics: its error, as simulate raises it
            r = simulation_result(system, u, a, g, T, t, batch.result(j), transient_s)
        except AeroplateError as exc:
            out[k] = exc
            continue
        out[k] = r if keep is None else keep(k, r)
