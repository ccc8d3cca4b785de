"""Response studies: RMS vs gust frequency (stepping up or down), vs airspeed, and sweeps.

Each returns a frozen typed result with ``to_dict()`` (the JSON form) and
``to_xarray()`` (the NetCDF form, whose attributes hold the case TOML, the
settings and the package version, so that a file can be reproduced).  In a
frequency stepping each run starts from the end state of the previous one, so
that jumps and hysteresis of the nonlinear response show.  A run that fails
stops the study and keeps everything computed before it (``stopped`` says where
and why).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..results import describes
from ..aeroelastic import CoupledSystem
from .diagnosis import LeastDampedBranch, least_damped_branch
from .simulation import simulate
from .. import inputs
from ..errors import AeroplateError, CaseError, Outcome
from ..gusts import Harmonic, NoGust, Sweep
from ..results import ModelLabels, model_labels, provenance
from ..signals import amplitude_spectrum, dominant_frequency
from ..runtime import blas_limited

DIRECTIONS = ("up", "down")
PHASES = ("continuous", "restart")
"""How a stepping starts each frequency: continuing the gust phase where the previous run
ended (a real gust generator) or restarting it at zero (each run a fresh sin(2 pi f s))."""


def _progress(callback, i, n, label):
    if callback is not None:
        callback(i, n, label)


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a).ravel()]


def _hz_list(values, most: int = 8) -> str:
    """'6.5, 6, 5.5 Hz', the first ``most`` of them and how many more.

    >>> _hz_list([6.5, 6.0, 5.5])
    '6.5, 6, 5.5 Hz'
    >>> _hz_list(range(10), most=3)
    '0, 1, 2 Hz and 7 more'
    """
    values = list(values)
    text = ", ".join(f"{v:g}" for v in values[:most]) + " Hz"
    return text + (f" and {len(values) - most} more" if len(values) > most else "")


class _Stopped(Outcome):
    """The failure contract (:mod:`aeroplate.errors`) of a study whose ``stopped`` field is
    empty or says where and why it stopped: the values after that point are NaN."""

    @property
    def status(self) -> str:
        """"completed", or "stopped" when a run failed before the last frequency (speed)."""
        return "stopped" if self.stopped else "completed"

    @property
    def message(self) -> str:
        return self.stopped or "completed"

    @property
    def completed(self) -> bool:
        """Every frequency (speed) was reached (else the peak is that of what was
        computed)."""
        return not self.stopped


@dataclass(frozen=True)
class FrequencyResponse(_Stopped):
    """Tip response against gust frequency at fixed (U, alpha0), in the order stepped.

    Attributes
    ----------
    frequency : (n,) Hz
    rms_deflection_over_thickness : (n,) tip w_rms / h
    rms_velocity : (n,) m/s
    mean_deflection : (n,) m
    dominant_frequency : (n,) Hz
    settled : (n,) whether each run's steady-window rule held
    peak_frequency_hz : frequency of the largest RMS of the settled runs (NaN when none
        settled; when the stepping stopped, of the range it covered, see ``completed``):
        a run that did not settle is listed in :attr:`unsettled_hz`, never a peak
    stopped : empty, or where and why the stepping stopped (NaN after that point)
    phase : "continuous" or "restart" (:data:`PHASES`)
    final_state : the state at the end of the last run (to continue the stepping from)
    stopped_hz : the frequency whose run failed or could not start (None: the stepping
        completed)
    linearization : when a run did not settle or the stepping stopped, the least-damped
        branch of the linearization at (U, alpha0)
        (:class:`~aeroplate.analyses.diagnosis.LeastDampedBranch`): why, and what to try
    """

    speed: float
    alpha0_deg: float
    direction: str
    amplitude_deg: float
    run_duration: float
    frequency: np.ndarray
    rms_deflection_over_thickness: np.ndarray
    rms_velocity: np.ndarray
    mean_deflection: np.ndarray
    dominant_frequency: np.ndarray
    settled: np.ndarray
    peak_frequency_hz: float
    stopped: str
    labels: ModelLabels
    case: object
    phase: str = "continuous"
    final_state: object = None
    stopped_hz: float | None = None
    linearization: LeastDampedBranch | None = None

    @property
    def computed_hz(self) -> tuple[float, float] | None:
        """The first and the last frequency computed, in stepping order (None: none was)."""
        done = np.flatnonzero(np.isfinite(self.rms_deflection_over_thickness))
        if done.size == 0:
            return None
        return float(self.frequency[done[0]]), float(self.frequency[done[-1]])

    @property
    def peak_rms_over_thickness(self) -> float:
        """The largest tip RMS / h of the settled runs (NaN when none settled)."""
        ok = np.isfinite(self.rms_deflection_over_thickness) & self.settled
        return float(np.max(self.rms_deflection_over_thickness[ok])) if ok.any() else math.nan

    @property
    def unsettled_hz(self) -> tuple[float, ...]:
        """The frequencies computed whose run did not settle, in stepping order."""
        bad = np.isfinite(self.rms_deflection_over_thickness) & ~self.settled
        return tuple(float(f) for f in self.frequency[bad])

    @property
    def growth_from_hz(self) -> float | None:
        """Where the runs that led to the stop stopped settling: the first frequency of the
        unbroken row of unsettled runs just before :attr:`stopped_hz` (None: the stepping
        did not stop at a run, or the run before it settled)."""
        if self.stopped_hz is None:
            return None
        done = np.flatnonzero(np.isfinite(self.rms_deflection_over_thickness))
        first = None
        for i in done[::-1]:
            if self.settled[i]:
                break
            first = float(self.frequency[i])
        return first

    @property
    def summary(self) -> str:
        """What a reader needs: the settled peak, the runs that did not settle, where and why
        the stepping stopped, and what to try."""
        parts = []
        if np.isfinite(self.peak_frequency_hz):
            span = "" if self.completed or self.computed_hz is None else \
                " of the frequencies computed ({:g} to {:g} Hz)".format(*self.computed_hz)
            parts.append(f"peak tip RMS {self.peak_rms_over_thickness:.4f} h at "
                         f"{self.peak_frequency_hz:g} Hz{span} (settled runs only)")
        else:
            parts.append("no run settled: no peak")
        bad = self.unsettled_hz
        if bad:
            n = int(np.sum(np.isfinite(self.rms_deflection_over_thickness)))
            parts.append(f"{len(bad)} of {n} runs did not settle ({_hz_list(bad)})")
        if self.stopped:
            grew = self.growth_from_hz
            parts.append("the stepping " + self.stopped +
                         ("" if grew is None else f", after the runs from {grew:g} Hz on did "
                          f"not settle"))
        if self.linearization is not None:
            lin = self.linearization
            parts.append(lin.describe() + "; try " + lin.advice())
        return "; ".join(parts)

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate frequency-response --json``)."""
        computed = self.computed_hz
        return {"frequency_hz": _floats(self.frequency),
                "rms_deflection_over_thickness": _floats(self.rms_deflection_over_thickness),
                "rms_velocity_m_s": _floats(self.rms_velocity),
                "settled": [bool(v) for v in self.settled],
                "peak_frequency_hz": self.peak_frequency_hz,
                "peak_rms_deflection_over_thickness": self.peak_rms_over_thickness,
                "unsettled_hz": list(self.unsettled_hz), "direction": self.direction,
                "phase": self.phase, "stopped": self.stopped, "status": self.status,
                "completed": self.completed,
                "stopped_hz": self.stopped_hz, "growth_from_hz": self.growth_from_hz,
                "computed_hz": None if computed is None else list(computed),
                "linearization": None if self.linearization is None else
                self.linearization.to_dict(),
                "summary": self.summary, **self.labels.to_dict(),
                "warnings": list(self.labels.warnings) + self.warnings}

    @property
    def warnings(self) -> list[str]:
        """Where the stepping leaves what the package verifies: the largest settled RMS
        beyond the verified deflections, gust frequencies the time step does not resolve,
        the runs that did not settle (:mod:`aeroplate.ranges`)."""
        from .. import ranges
        out = ranges.deflection(np.sqrt(2) * self.peak_rms_over_thickness,
                                "the largest settled tip amplitude (sqrt 2 RMS)") \
            if np.isfinite(self.peak_rms_over_thickness) else []
        out += ranges.mach(self.speed, self.case.air.mach)
        if self.unsettled_hz:
            out.append(f"{len(self.unsettled_hz)} run(s) did not settle "
                       f"({_hz_list(self.unsettled_hz)}): listed in unsettled_hz, not peaks")
        return out

    @describes()
    def to_xarray(self):
        import xarray as xr
        return xr.Dataset(
            {"rms_deflection_over_thickness": ("step", self.rms_deflection_over_thickness),
             "rms_velocity": ("step", self.rms_velocity, {"units": "m/s"}),
             "mean_deflection": ("step", self.mean_deflection, {"units": "m"}),
             "dominant_frequency": ("step", self.dominant_frequency, {"units": "Hz"}),
             "settled": ("step", self.settled.astype(float))},
            coords={"frequency": ("step", self.frequency, {"units": "Hz"})},
            attrs=provenance(self.case, self.labels, speed_m_s=self.speed,
                             alpha0_deg=self.alpha0_deg, direction=self.direction,
                             gust_amplitude_deg=self.amplitude_deg,
                             run_duration_s=self.run_duration, phase=self.phase,
                             peak_frequency_hz=self.peak_frequency_hz,
                             peak_rms_deflection_over_thickness=self.peak_rms_over_thickness,
                             stopped=self.stopped, summary=self.summary))


@blas_limited
def frequency_response(system: CoupledSystem, speed: float, alpha0_deg: float,
                       frequencies, direction: str = "up", amplitude_deg: float = 0.75,
                       duration: float = 3.0, first_duration: float | None = None,
                       progress: Callable | None = None,
                       phase: str = "continuous") -> FrequencyResponse:
    """Tip RMS vs gust frequency at fixed (U, alpha0), stepping up or down.

    Every run lasts ``duration`` s (the first ``first_duration``, default twice as
    long) and starts from the previous run's end state; the RMS is taken over
    the steady window of each run.  f = 0 gives the static deflection (RMS 0).
    With ``phase="continuous"`` each run's gust starts at the phase where the previous
    one ended (2 pi f T later), so the excitation never jumps; ``"restart"`` starts every
    run at phase zero (a jump of up to 360 deg between steps).
    """
    # refused under this function's own names (frequency_responses names conditions[0])
    speed, alpha0_deg = inputs.speed(speed), inputs.alpha0_deg(alpha0_deg)
    if direction not in DIRECTIONS:
        raise CaseError(f"direction must be 'up' or 'down'; got {direction!r}")
    return frequency_responses(system, [(speed, alpha0_deg, direction)], frequencies,
                               amplitude_deg, duration, first_duration, progress, phase,
                               batched=False)[0]


def _batch_outcome(batch, k: int):
    """(run, None) or (None, the error the run alone raises) of case k of a batched march.

    A case not marched for want of a static equilibrium has no result (``result(k)`` raises
    it); its error is the static solve's own, as the single march raises it.
    """
    from ..aeroelastic.batch import NO_STATIC
    error = batch.error(k)
    if error is None:
        return batch.result(k), None
    if int(batch.status[k]) == NO_STATIC and error.__cause__ is not None:
        return None, error.__cause__
    return None, error


@blas_limited
def frequency_responses(system: CoupledSystem, conditions, frequencies,
                        amplitude_deg: float = 0.75, duration: float = 3.0,
                        first_duration: float | None = None, progress: Callable | None = None,
                        phase: str = "continuous", batched: bool = True,
                        ) -> list[FrequencyResponse]:
    """Several frequency steppings, ``conditions = [(U, alpha0_deg, direction), ...]``.

    The steppings are independent chains; with ``batched`` their runs of each step go
    through one batched march over both cores
    (:func:`aeroplate.aeroelastic.batch.march_batch`), each run bit-identical to the run
    :func:`frequency_response` makes alone.  A chain whose run fails stops there and keeps
    what it computed; the others go on.
    """
    from ..aeroelastic.batch import BatchCase, march_batch
    from .simulation import check_resolved, gust_input, simulation_result

    if phase not in PHASES:
        raise CaseError(f"phase must be one of {', '.join(PHASES)}; got {phase!r}")
    from ..inputs import grid  # a Range, "a:b:c" or a list of frequencies, as everywhere
    f_sorted = np.sort(grid(frequencies, "frequencies"))
    if f_sorted.size == 0 or np.any(f_sorted < 0):
        raise CaseError(f"frequencies must be a non-empty list of values >= 0 Hz; "
                        f"got {f_sorted}")
    chains = []
    conditions = list(conditions)
    if not conditions:
        raise CaseError("conditions must hold at least one (U, alpha0_deg, direction); got none")
    for j, condition in enumerate(conditions):
        try:
            speed, alpha0_deg, direction = condition
        except (TypeError, ValueError):
            raise CaseError(f"conditions[{j}] must be (U m/s, alpha0 deg, 'up' or 'down'); "
                            f"got {condition!r}") from None
        if direction not in DIRECTIONS:
            raise CaseError(f"conditions[{j}] direction must be 'up' or 'down'; got "
                            f"{direction!r}")
        speed = inputs.speed(speed, f"conditions[{j}] U")  # before its dt is asked for
        alpha0_deg = inputs.alpha0_deg(alpha0_deg, f"conditions[{j}] alpha0_deg")
        # every frequency must be resolvable at this speed: refused up front, rather than
        # a stepping down that stops at its first (highest) frequency
        check_resolved(Harmonic(frequency=float(f_sorted[-1])), float(speed),
                       system.blocks(float(speed)).dt)
        f = f_sorted if direction == "up" else f_sorted[::-1]
        chains.append({"speed": float(speed), "alpha0_deg": float(alpha0_deg),
                       "direction": direction, "f": f, "state": None, "stopped": "",
                       "stopped_hz": None,
                       "phase_deg": 0.0, "onset": 0.0,  # the first front reaches the apex at 0
                       "out": {k: np.full(f.size, np.nan) for k in
                               ("rms", "vel", "mean", "dom", "settled")}})
    h = system.structure.thickness
    first = 2 * duration if first_duration is None else first_duration
    n = f_sorted.size
    for i in range(n):
        runs = []  # (chain, gust, duration, t, wg) of the active chains
        for c in chains:
            if c["stopped"]:
                continue
            fi = c["f"][i]
            gust = Harmonic(amplitude_deg=amplitude_deg, frequency=fi, phase_deg=c["phase_deg"],
                            onset=c["onset"]) if fi > 0 else NoGust()
            T = first if c["state"] is None else duration
            try:
                g, t, wg = gust_input(system, c["speed"], gust, T)
            except AeroplateError as exc:
                c["stopped"], c["stopped_hz"] = f"stopped at {fi:g} Hz: {exc}", float(fi)
                continue
            runs.append((c, g, T, t, wg))
        if not runs:
            break
        # named once a run at it is to be marched (not after every chain has stopped)
        _progress(progress, i, n, f"{chains[0]['f'][i]:g} Hz")
        if batched and len(runs) > 1:
            batch = march_batch(system, [BatchCase(c["speed"], c["alpha0_deg"], T,
                                                   state=c["state"], gust_normalwash=wg)
                                         for c, _, T, _, wg in runs])
            outcomes = [_batch_outcome(batch, k) for k in range(len(runs))]
        else:
            outcomes = []
            for c, _, T, _, wg in runs:
                try:
                    outcomes.append((system.march(c["speed"], c["alpha0_deg"], T,
                                                  state=c["state"], gust_normalwash=wg), None))
                except AeroplateError as exc:
                    outcomes.append((None, exc))
        for (c, g, T, t, _), (run, error) in zip(runs, outcomes):
            fi = c["f"][i]
            if error is not None:  # keep what was computed
                c["stopped"], c["stopped_hz"] = f"stopped at {fi:g} Hz: {error}", float(fi)
                continue
            try:  # e.g. a run too short for its statistics: this chain stops, not the study
                r = simulation_result(system, c["speed"], c["alpha0_deg"], g, T, t, run)
            except AeroplateError as exc:
                c["stopped"], c["stopped_hz"] = f"stopped at {fi:g} Hz: {exc}", float(fi)
                continue
            c["state"] = r.final_state
            if phase == "continuous" and fi > 0:
                # the next run continues the gust where the apex saw it last, already over
                # the whole plate (no front): the excitation never jumps between steps
                c["phase_deg"] = float((c["phase_deg"] + 360.0 * fi * r.time[-1]) % 360.0)
                c["onset"] = -np.inf
            o = c["out"]
            o["rms"][i] = r.tip.rms_deflection_m / h
            o["vel"][i] = r.tip.rms_velocity_m_s
            o["mean"][i] = r.tip.mean_deflection_m
            o["dom"][i] = r.tip.dominant_frequency_hz if fi > 0 else 0.0
            o["settled"][i] = float(r.settled)
    _progress(progress, n, n, "done")
    results, branches = [], {}
    for c in chains:
        o, f = c["out"], c["f"]
        ok = np.isfinite(o["rms"]) & (o["settled"] == 1.0)  # a peak is a settled run's
        peak = float(f[ok][np.argmax(o["rms"][ok])]) if ok.any() else float("nan")
        lin = None
        if c["stopped"] or np.any(np.isfinite(o["rms"]) & (o["settled"] != 1.0)):
            key = (c["speed"], c["alpha0_deg"])  # one linearization per (U, alpha0)
            if key not in branches:
                branches[key] = least_damped_branch(system, *key)
            lin = branches[key]
        results.append(FrequencyResponse(
            c["speed"], c["alpha0_deg"], c["direction"], float(amplitude_deg), float(duration),
            f, o["rms"], o["vel"], o["mean"], o["dom"], o["settled"] == 1.0, peak,
            c["stopped"], model_labels(system), system.case, phase, c["state"],
            c["stopped_hz"], lin))
    return results


@dataclass(frozen=True)
class SpeedResponse(_Stopped):
    """Tip response against airspeed at a fixed gust frequency (each run from its static state).

    Attributes
    ----------
    speed : (n,) m/s; rms_deflection_over_thickness, rms_velocity (m/s),
    mean_deflection (m), dominant_frequency (Hz): (n,) each
    settled : (n,) whether each run's steady-window rule held (a maximum is read from the
        settled runs only, :meth:`settled_max`)
    """

    gust_frequency: float
    alpha0_deg: float
    amplitude_deg: float
    run_duration: float
    speed: np.ndarray
    rms_deflection_over_thickness: np.ndarray
    rms_velocity: np.ndarray
    mean_deflection: np.ndarray
    dominant_frequency: np.ndarray
    stopped: str
    labels: ModelLabels
    case: object
    settled: np.ndarray | None = None

    def settled_max(self, variable: str = "rms_deflection_over_thickness",
                    ) -> tuple[float, float]:
        """(speed m/s, value) of the largest ``variable`` over the settled runs (NaN, NaN
        when none settled)."""
        y = np.asarray(getattr(self, variable), dtype=float)
        ok = np.isfinite(y) & self.settled_mask()
        if not ok.any():
            return math.nan, math.nan
        k = int(np.flatnonzero(ok)[np.argmax(y[ok])])
        return float(self.speed[k]), float(y[k])

    def settled_mask(self) -> np.ndarray:
        """(n,) bool: the runs that settled (all, for a scan made without the flags)."""
        return np.ones(self.speed.size, bool) if self.settled is None else \
            np.asarray(self.settled, bool)

    @property
    def unsettled_speeds(self) -> tuple[float, ...]:
        """The speeds computed whose run did not settle (m/s)."""
        bad = np.isfinite(self.rms_deflection_over_thickness) & ~self.settled_mask()
        return tuple(float(u) for u in self.speed[bad])

    def to_dict(self) -> dict:
        return {"gust_frequency_hz": self.gust_frequency, "alpha0_deg": self.alpha0_deg,
                "speed_m_s": _floats(self.speed),
                "rms_deflection_over_thickness": _floats(self.rms_deflection_over_thickness),
                "rms_velocity_m_s": _floats(self.rms_velocity),
                "settled": [bool(v) for v in self.settled_mask()],
                "unsettled_speeds_m_s": list(self.unsettled_speeds), "stopped": self.stopped,
                **self.labels.to_dict()}

    @describes()
    def to_xarray(self):
        import xarray as xr
        return xr.Dataset(
            {"rms_deflection_over_thickness": ("speed", self.rms_deflection_over_thickness),
             "rms_velocity": ("speed", self.rms_velocity, {"units": "m/s"}),
             "mean_deflection": ("speed", self.mean_deflection, {"units": "m"}),
             "dominant_frequency": ("speed", self.dominant_frequency, {"units": "Hz"}),
             "settled": ("speed", self.settled_mask().astype(float))},
            coords={"speed": ("speed", self.speed, {"units": "m/s"})},
            attrs=provenance(self.case, self.labels, gust_frequency_hz=self.gust_frequency,
                             alpha0_deg=self.alpha0_deg, gust_amplitude_deg=self.amplitude_deg,
                             run_duration_s=self.run_duration, stopped=self.stopped))


@blas_limited
def response_vs_speed(system: CoupledSystem, frequency: float, alpha0_deg: float, speeds,
                      amplitude_deg: float = 0.75, duration: float = 3.0,
                      progress: Callable | None = None) -> SpeedResponse:
    """Tip RMS and velocity RMS vs airspeed at a fixed gust frequency.

    Every speed starts from its static equilibrium (the runs are independent and go
    through the batched march); the first speed whose run fails stops the scan: it
    and the speeds above it are NaN, and ``stopped`` says why.
    """
    return responses_vs_speed(system, [(frequency, alpha0_deg)], speeds, amplitude_deg,
                              duration, progress)[0]


@blas_limited
def responses_vs_speed(system: CoupledSystem, conditions, speeds, amplitude_deg: float = 0.75,
                       duration: float = 3.0, progress: Callable | None = None,
                       ) -> list[SpeedResponse]:
    """Several speed scans, ``conditions = [(gust frequency Hz, alpha0_deg), ...]``, as
    :func:`response_vs_speed` each, all their runs through the batched march in chunks
    (:func:`aeroplate.analyses.simulation.simulate_batch`; each run bit-identical to
    ``simulate`` of it alone)."""
    from .simulation import simulate_batch

    from ..inputs import grid
    U = np.sort(grid(speeds, "speeds", positive=True))
    conditions = [(float(f), float(a)) for f, a in conditions]
    h = system.structure.thickness
    runs = [(u, a, Harmonic(amplitude_deg=amplitude_deg, frequency=f), duration)
            for f, a in conditions for u in U]
    _progress(progress, 0, len(runs), f"{len(runs)} runs")

    def stats(_, r):  # what a scan keeps of a run (its histories are freed chunk by chunk)
        return (r.tip.rms_deflection_m / h, r.tip.rms_velocity_m_s, r.tip.mean_deflection_m,
                r.tip.dominant_frequency_hz, r.settled)

    done = iter(simulate_batch(system, runs, keep=stats, progress=lambda i, n: _progress(
        progress, i, n, f"{i} of {n} runs")))
    out = []
    for f, a in conditions:
        rms, vel, mean, dom = (np.full(U.size, np.nan) for _ in range(4))
        settled = np.zeros(U.size, dtype=bool)
        stopped = ""
        for i, u in enumerate(U):
            r = next(done)
            if stopped:
                continue
            if isinstance(r, AeroplateError):
                stopped = f"stopped at {u:g} m/s: {r}"
                continue
            rms[i], vel[i], mean[i], dom[i], settled[i] = r
        out.append(SpeedResponse(f, a, float(amplitude_deg), float(duration), U, rms, vel, mean,
                                 dom, stopped, model_labels(system), system.case, settled))
    _progress(progress, len(runs), len(runs), "done")
    return out


@dataclass(frozen=True)
class SweepResponse:
    """Response to a gust sweep: tip histories, gust angle, FFT and the dominant frequency.

    Attributes
    ----------
    time : (n,) s; tip_deflection (m), tip_velocity (m/s), gust_angle_deg,
    instantaneous_frequency (Hz): (n,) each
    fft_frequency : (m,) Hz
    velocity_fft_amplitude : (m,) m/s
    dominant_frequency_hz : the FFT peak of the tip velocity above 1 Hz
    """

    speed: float
    alpha0_deg: float
    sweep: Sweep
    time: np.ndarray
    tip_deflection: np.ndarray
    tip_velocity: np.ndarray
    gust_angle_deg: np.ndarray
    instantaneous_frequency: np.ndarray
    fft_frequency: np.ndarray
    velocity_fft_amplitude: np.ndarray
    dominant_frequency_hz: float
    labels: ModelLabels
    case: object

    @property
    def rms_tip_velocity(self) -> float:
        v = self.tip_velocity
        return float(np.sqrt(np.mean((v - v.mean()) ** 2)))

    def to_dict(self) -> dict:
        return {"speed_m_s": self.speed, "alpha0_deg": self.alpha0_deg, "sweep": repr(self.sweep),
                "dominant_frequency_hz": self.dominant_frequency_hz,
                "mean_tip_deflection_m": float(self.tip_deflection.mean()),
                "rms_tip_velocity_m_s": self.rms_tip_velocity, **self.labels.to_dict()}

    @describes()
    def to_xarray(self):
        import xarray as xr
        return xr.Dataset(
            {"tip_deflection": ("time", self.tip_deflection, {"units": "m"}),
             "tip_velocity": ("time", self.tip_velocity, {"units": "m/s"}),
             "gust_angle_deg": ("time", self.gust_angle_deg),
             "instantaneous_frequency": ("time", self.instantaneous_frequency, {"units": "Hz"}),
             "velocity_fft_amplitude": ("fft_frequency", self.velocity_fft_amplitude,
                                        {"units": "m/s"})},
            coords={"time": ("time", self.time, {"units": "s"}),
                    "fft_frequency": ("fft_frequency", self.fft_frequency, {"units": "Hz"})},
            attrs=provenance(self.case, self.labels, speed_m_s=self.speed,
                             alpha0_deg=self.alpha0_deg, sweep=repr(self.sweep),
                             dominant_frequency_hz=self.dominant_frequency_hz,
                             mean_tip_deflection_m=float(self.tip_deflection.mean()),
                             rms_tip_velocity_m_s=self.rms_tip_velocity))


@blas_limited
def sweep_response(system: CoupledSystem, speed: float, alpha0_deg: float, sweep: Sweep,
                   duration: float | None = None, max_frequency_hz: float = 60.0,
                   ) -> SweepResponse:
    """Response to a gust sweep over its duration (plus its onset), from the static state."""
    T = sweep.duration + sweep.onset if duration is None else duration
    return _sweep_result(system, speed, alpha0_deg, sweep,
                         simulate(system, speed, alpha0_deg, sweep, T, transient_s=0.0),
                         max_frequency_hz)


@blas_limited
def sweep_responses(system: CoupledSystem, conditions, max_frequency_hz: float = 60.0) -> list:
    """Several sweep responses, ``conditions = [(U, alpha0_deg, sweep), ...]``, through the
    batched march; per condition its :class:`SweepResponse` (equal to
    :func:`sweep_response` of it) or the :class:`~aeroplate.errors.AeroplateError` of its
    run."""
    from .simulation import simulate_batch

    conditions = [(float(u), float(a), sw) for u, a, sw in conditions]
    def response(i, r):  # the SweepResponse of run i (its march histories freed chunk by chunk)
        u, a, sw = conditions[i]
        return _sweep_result(system, u, a, sw, r, max_frequency_hz)

    return simulate_batch(system, [(u, a, sw, sw.duration + sw.onset) for u, a, sw in conditions],
                          transient_s=0.0, keep=response)


def velocity_spectrum_peak(v, dt: float, max_frequency_hz: float = 60.0):
    """The sweep rule of F9/F10: the amplitude spectrum of the tip velocity ``v`` up to
    ``max_frequency_hz`` and the frequency of its largest peak at or above 1 Hz (the
    dominant frequency of the whole record when no bin lies there): (f, A, peak Hz)."""
    f, A = amplitude_spectrum(v, dt)
    keep = f <= max_frequency_hz
    fmask, Ak = f[keep], A[keep]
    lo = fmask >= 1.0
    dom = float(fmask[lo][np.argmax(Ak[lo])]) if lo.any() else dominant_frequency(v, dt)
    return fmask, Ak, dom


def _sweep_result(system, speed, alpha0_deg, sweep, r, max_frequency_hz) -> SweepResponse:
    w, v = r.sensors["tip"]
    fmask, Ak, dom = velocity_spectrum_peak(v, r.dt, max_frequency_hz)
    return SweepResponse(float(speed), float(alpha0_deg), sweep, r.time, w, v, r.gust_angle_deg,
                         sweep.instantaneous_frequency(r.time), fmask, Ak, dom,
                         model_labels(system), system.case)
