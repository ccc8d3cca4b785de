"""Limit-cycle amplitude and frequency versus airspeed, stepping up and down in speed.

Without gust the nonlinear coupled system is marched at each speed of a list,
each speed starting from the previous speed's end state, so that a limit
cycle is followed (continued) in airspeed and hysteresis shows as different
amplitudes going up and down (docs/flutter-branches.md).

- The first speed starts from its static equilibrium with the tip raised by
  ``perturbation_over_thickness`` h, shared equally by modes 1-3 (as
  :func:`aeroplate.lco.limit_cycle`).
- Every later speed starts from the previous end state re-centred on the new
  equilibrium: x_start = x_eq(U_new) + (x_end - x_eq(U_old)) for the modal
  coordinates and the aerodynamic state (the modal velocities are carried
  as they are, the equilibrium being at rest).  With dt = dx / U the wake rows
  keep their place in space, so the aerodynamic state carries over.  After a
  point that decayed (the state is the equilibrium) or diverged, the next
  speed starts from its perturbed static state again.
- The run is marched in windows of ``window_periods`` periods of the response
  (the period from the dominant frequency of a first ``probe_s`` s) and stops
  when the tip RMS about the mean of two successive windows agree within
  ``settle_tol`` (settled on a limit cycle, or near-neutral), when it falls,
  decreasing, below ``floor_over_thickness`` h (decayed: stable), or after
  ``max_duration`` s (not settled).  Amplitude, frequency and dominant modes are
  taken over the last window.
- A march that runs away or fails (DivergenceError, ConvergenceError) is a data
  point with ``status = "diverged"`` and the message; the next speed restarts
  from its perturbed static state.  A lost static equilibrium is a data point
  ``"static lost"``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..results import describes
from ..aeroelastic.statics import continued_static
from .lco import tip_perturbation
from ..errors import CaseError, ConvergenceError, DivergenceError
from ..results import ModelLabels, model_labels, provenance
from ..signals import dominant_frequency, rms_about_mean
from .branches import DOMINANT_SHARE
from ..runtime import blas_limited

DIRECTIONS = ("up", "down", "both")
PROBE_S = 0.3  # s marched first at each speed to estimate the response period


@dataclass(frozen=True)
class LcoPoint:
    """The settled free response at one speed of an LCO map.

    Attributes
    ----------
    alpha0_deg, direction, speed : deg, ``"up"``/``"down"``, m/s
    tip_rms_over_thickness : RMS of the tip deflection about its mean over the last window / h
    tip_peak_to_peak_over_thickness : peak-to-peak over the last window / h
    frequency_hz : dominant frequency of the tip deflection over the last window
    settled : the response settled on a limit cycle (or near-neutral): status "settled";
        a decayed response (no limit cycle) is not settled
    criterion_met : the settling criterion was met, settled or decayed
    dominant_modes : modes (1-based) with at least 15 % of the oscillation's modal energy
    status : ``"settled"``, ``"decayed"``, ``"not settled"``, ``"diverged"`` or ``"static lost"``
    message : for a diverged or lost point, the error message
    growth : RMS(last window) / RMS(window before)
    duration_s : marched at this speed
    mean_tip_over_thickness, static_tip_over_thickness : mean over the last window, static / h
    """

    alpha0_deg: float
    direction: str
    speed: float
    tip_rms_over_thickness: float | None
    tip_peak_to_peak_over_thickness: float | None
    frequency_hz: float | None
    settled: bool
    dominant_modes: tuple[int, ...]
    status: str
    message: str
    growth: float | None
    duration_s: float
    mean_tip_over_thickness: float | None
    static_tip_over_thickness: float | None

    @property
    def criterion_met(self) -> bool:
        """The settling criterion was met: a limit cycle (or near-neutral) or a decay."""
        return self.status in ("settled", "decayed")

    def to_dict(self) -> dict:
        return {"alpha0_deg": self.alpha0_deg, "direction": self.direction,
                "speed_m_s": self.speed,
                "tip_rms_over_thickness": self.tip_rms_over_thickness,
                "tip_peak_to_peak_over_thickness": self.tip_peak_to_peak_over_thickness,
                "frequency_hz": self.frequency_hz, "settled": self.settled,
                "criterion_met": self.criterion_met,
                "dominant_modes": list(self.dominant_modes), "status": self.status,
                "message": self.message, "growth": self.growth, "duration_s": self.duration_s,
                "mean_tip_over_thickness": self.mean_tip_over_thickness,
                "static_tip_over_thickness": self.static_tip_over_thickness}


@dataclass(frozen=True)
class LcoMap:
    """LCO amplitude and frequency versus airspeed at one alpha0 (points in marching order)."""

    alpha0_deg: float
    direction: str
    points: tuple[LcoPoint, ...]
    settle_rule: str
    aero: str
    labels: ModelLabels | None = None
    case: object = None  # the case of the system that produced it

    @describes(frequency=("Hz", "dominant (limit-cycle) frequency of the tip over the last window"), status=("", "settled, decayed, not settled, diverged or static lost"))
    def to_xarray(self):
        """The points as a Dataset over ``point`` (in marching order), with the case TOML
        and the package version attached (when the case is known); a value a point does not
        have (a diverged one) is NaN."""
        import xarray as xr

        def column(name):
            return np.array([np.nan if getattr(p, name) is None else getattr(p, name)
                             for p in self.points], dtype=float)

        ds = xr.Dataset(
            {"tip_rms_over_thickness": ("point", column("tip_rms_over_thickness")),
             "tip_peak_to_peak_over_thickness": ("point",
                                                 column("tip_peak_to_peak_over_thickness")),
             "frequency": ("point", column("frequency_hz"), {"units": "Hz"}),
             "growth": ("point", column("growth")),
             "mean_tip_over_thickness": ("point", column("mean_tip_over_thickness")),
             "static_tip_over_thickness": ("point", column("static_tip_over_thickness")),
             "duration": ("point", column("duration_s"), {"units": "s"}),
             "settled": ("point", np.array([int(p.settled) for p in self.points])),
             "status": ("point", np.array([p.status for p in self.points], dtype=str)),
             "direction": ("point", np.array([p.direction for p in self.points], dtype=str)),
             "dominant_modes": ("point", np.array([",".join(map(str, p.dominant_modes))
                                                   for p in self.points], dtype=str))},
            coords={"speed": ("point", np.array([p.speed for p in self.points], dtype=float),
                              {"units": "m/s"})},
            attrs={"alpha0_deg": float(self.alpha0_deg), "direction": self.direction,
                   "settle_rule": self.settle_rule, "aero": self.aero})
        if self.case is not None:
            ds.attrs.update(provenance(self.case, self.labels))
        return ds

    def branch(self, direction: str) -> tuple[LcoPoint, ...]:
        """The points of one direction ("up" or "down"), in marching order."""
        return tuple(p for p in self.points if p.direction == direction)

    def to_dict(self) -> dict:
        out = {"alpha0_deg": self.alpha0_deg, "direction": self.direction,
               "aero": self.aero, "settle_rule": self.settle_rule,
               "points": [p.to_dict() for p in self.points]}
        return out | ({} if self.labels is None else self.labels.to_dict())


def _equilibrium_aero_state(system, speed, alpha0_deg, eq) -> np.ndarray:
    """The aerodynamic state at rest on the equilibrium (one step from it stays there)."""
    dt = system.blocks(speed).dt
    return np.asarray(system.march(speed, alpha0_deg, dt, initial=eq).final_aero_state)


@blas_limited
def lco_map(system, alpha0_deg: float, speeds, direction: str = "up", *,
            perturbation_over_thickness: float = 0.05, window_periods: float = 10.0,
            settle_tol: float = 0.01, floor_over_thickness: float = 1e-4,
            probe_s: float = PROBE_S, max_duration: float = 8.0,
            runaway_over_thickness: float = 1e3, progress=None) -> LcoMap:
    """March the free response over speeds, each from the previous end state.

    Parameters
    ----------
    system : the coupled nonlinear system
    alpha0_deg : deg
    speeds : airspeeds, m/s: a :class:`~aeroplate.inputs.Range`, its text
        ``"start:stop:step"``, or a list of speeds (:func:`aeroplate.inputs.grid`); sorted
        ascending for "up", descending for "down"; "both" goes up and then down again from
        the top end state
    direction : ``"up"``, ``"down"`` or ``"both"``
    perturbation_over_thickness : tip perturbation of the first point, in h
    window_periods : periods per settling window
    settle_tol : relative agreement of successive window RMS that counts as settled
    floor_over_thickness : RMS below which the response counts as decayed, in h
    probe_s : s marched first to estimate the response frequency
    max_duration : s marched at most at one speed
    runaway_over_thickness : |tip deflection| / h beyond which a march counts as diverged
    progress : called with a label per speed

    Examples
    --------
    >>> import aeroplate
    >>> from aeroplate.analyses.lco_map import lco_map
    >>> system = aeroplate.build(aeroplate.Case.default()).system("rom")
    >>> m = lco_map(system, 0.0, [22.0], max_duration=2.0)
    >>> m.points[0].status in ("settled", "not settled")
    True
    """
    if direction not in DIRECTIONS:
        raise CaseError(f"direction must be one of {', '.join(DIRECTIONS)}; got {direction!r}")
    from ..inputs import grid
    u = grid(speeds, "speeds", positive=True)  # a Range, "a:b:c" or a list of speeds
    for name, val in (("window_periods", window_periods), ("settle_tol", settle_tol),
                      ("floor_over_thickness", floor_over_thickness), ("probe_s", probe_s),
                      ("max_duration", max_duration)):
        if not (np.isfinite(val) and val > 0):
            raise CaseError(f"{name} must be positive; got {val!r}")
    if not max_duration > probe_s:  # the probe only estimates the period: no window after it
        raise CaseError(f"max_duration must exceed probe_s ({probe_s:g} s, marched first to "
                        f"estimate the response period; the settling windows follow it); got "
                        f"max_duration {max_duration!r} s")
    if not window_periods >= 1:  # an RMS over a fraction of a period measures the phase
        raise CaseError(f"window_periods must be at least 1 (a settling window holds whole "
                        f"periods of the response); got {window_periods!r}")
    up = np.unique(u)
    legs = {"up": [("up", up)], "down": [("down", up[::-1])],
            "both": [("up", up), ("down", up[::-1][1:])]}[direction]
    rule = (f"windows of {window_periods:g} response periods; settled when the tip RMS of two "
            f"successive windows agree within {100 * settle_tol:g} %, decayed below "
            f"{floor_over_thickness:g} h, at most {max_duration:g} s per speed")
    points: list[LcoPoint] = []
    carry = None  # (end state, equilibrium q, equilibrium aero state) of the previous speed
    q_prev = None
    pert = tip_perturbation(system, perturbation_over_thickness)
    for leg, leg_speeds in legs:
        for U in leg_speeds:
            if progress is not None:
                progress(f"lco map alpha0 = {alpha0_deg:g} deg, {leg} {U:.2f} m/s")
            p, carry, q_prev = _point(system, float(U), float(alpha0_deg), leg, carry, q_prev,
                                      pert, window_periods, settle_tol, floor_over_thickness,
                                      probe_s, max_duration, runaway_over_thickness)
            points.append(p)
    return LcoMap(float(alpha0_deg), direction, tuple(points), rule, system.aero.describe(),
                  model_labels(system), system.case)


def _point(system, U, alpha0_deg, leg, carry, q_prev, pert, window_periods, settle_tol,
           floor, probe_s, max_duration, runaway):
    h = system.structure.thickness
    try:
        eq = continued_static(system, U, alpha0_deg, q_prev)
    except ConvergenceError as err:
        return (_failed(alpha0_deg, leg, U, "static lost", str(err), 0.0, None), None,
                q_prev)
    a_eq = _equilibrium_aero_state(system, U, alpha0_deg, eq)
    if carry is None:
        state, perturbation = None, pert
    else:
        end, q_old, a_old = carry
        state = dataclasses.replace(end, q=eq.q + (end.q - q_old), v=end.v.copy(),
                                    aero=a_eq + (end.aero - a_old))
        perturbation = None
    static_tip = eq.tip_deflection / h
    runs = []
    t = 0.0
    try:
        run = system.march(U, alpha0_deg, probe_s, initial=eq, perturbation=perturbation,
                           state=state, runaway_over_thickness=runaway)
        runs.append(run)
        t += probe_s
        f = dominant_frequency(run.tip_deflection[run.tip_deflection.size // 3:], run.dt)
        f = f if f > 0 else 1.0 / probe_s
        window = window_periods / f
        rms = []
        status = "not settled"
        while t < max_duration - 1e-12:
            dur = min(window, max_duration - t)
            if int(round(dur / run.dt)) < 1:  # less than half a step left: the time is up
                break
            run = system.march(U, alpha0_deg, dur, initial=eq, state=runs[-1].final_state,
                               runaway_over_thickness=runaway)
            runs.append(run)
            t += dur
            rms.append(rms_about_mean(run.tip_deflection))
            if rms[-1] < floor * h and (len(rms) < 2 or rms[-1] <= rms[-2]):
                status = "decayed"
                break
            if len(rms) >= 2 and abs(rms[-1] / rms[-2] - 1) < settle_tol:
                status = "settled"
                break
    except (DivergenceError, ConvergenceError) as err:
        partial = getattr(err, "partial", None) or getattr(err, "last_iterate", None)
        if partial is not None and hasattr(partial, "q"):
            t += (partial.q.shape[0] - 1) * partial.dt
        return _failed(alpha0_deg, leg, U, "diverged", str(err), t, static_tip), None, eq.q
    last = runs[-1]
    w = last.tip_deflection
    growth = rms[-1] / rms[-2] if len(rms) >= 2 and rms[-2] > 0 else None
    point = LcoPoint(
        alpha0_deg=alpha0_deg, direction=leg, speed=U,
        tip_rms_over_thickness=rms_about_mean(w) / h,
        tip_peak_to_peak_over_thickness=float(np.ptp(w)) / h,
        frequency_hz=dominant_frequency(w, last.dt) if w.size >= 4 else None,
        settled=status == "settled", dominant_modes=_modes(system, last),
        status=status, message="", growth=None if growth is None else float(growth),
        duration_s=float(t), mean_tip_over_thickness=float(w.mean()) / h,
        static_tip_over_thickness=static_tip)
    # a decayed response is the equilibrium: the next speed starts perturbed again
    carry = None if status == "decayed" else (last.final_state, eq.q, a_eq)
    return point, carry, eq.q


def _modes(system, run) -> tuple[int, ...]:
    omega = np.asarray(system.structure.omega)
    e = omega**2 * np.var(run.q, axis=0) + np.var(run.v, axis=0)
    if not e.sum() > 0:
        return ()
    e = e / e.sum()
    return tuple(int(i) + 1 for i in np.argsort(-e) if e[i] >= DOMINANT_SHARE)


def _failed(alpha0_deg, leg, U, status, message, t, static_tip) -> LcoPoint:
    return LcoPoint(alpha0_deg=alpha0_deg, direction=leg, speed=U, tip_rms_over_thickness=None,
                    tip_peak_to_peak_over_thickness=None, frequency_hz=None, settled=False,
                    dominant_modes=(), status=status, message=message, growth=None,
                    duration_s=float(t), mean_tip_over_thickness=None,
                    static_tip_over_thickness=static_tip)
