"""Limit-cycle oscillations without gust (docs/model.md section 6.4).

From the static equilibrium, slightly perturbed, the nonlinear coupled system
is marched; beyond the flutter boundary it settles on a limit cycle.  The
amplitude (RMS and peak-to-peak about the mean) and the dominant frequency of
the tip deflection are taken over the last half of the run.  The ratio of the
RMS of the last quarter to the third quarter (``growth``) tells whether it has
settled: within 2 % of 1 is settled (``SETTLED_GROWTH``), below is decaying
(stable), above is growing.

A run that stops early (Newton fails at a very large deflection, or the state
runs away) is reported as data: ``completed`` is False, ``message`` says why,
and the statistics are those of the part that was computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..aeroelastic import CoupledSystem, MarchResult
from ..errors import ConvergenceError, DivergenceError
from ..results import ModelLabels, model_labels, provenance
from ..signals import dominant_frequency, rms_about_mean

SETTLED_GROWTH = 0.02
"""|growth - 1| below which the free response counts as settled on a limit cycle."""


@dataclass(frozen=True)
class LimitCycle:
    """Tip response of a free (no gust) run.

    Attributes
    ----------
    speed : m/s; alpha0_deg : deg; duration : requested simulated time, s
    mean_tip_deflection : m, over the last half
    rms_tip_deflection : m, about that mean; rms_tip_deflection_over_thickness
    peak_to_peak_tip_deflection : m
    frequency_hz : dominant frequency of the tip deflection
    growth : RMS(last quarter) / RMS(third quarter)
    completed, message : whether the march reached the end, and why not
    march : the full (or partial) time history
    """

    speed: float
    alpha0_deg: float
    duration: float
    mean_tip_deflection: float
    rms_tip_deflection: float
    rms_tip_deflection_over_thickness: float
    peak_to_peak_tip_deflection: float
    frequency_hz: float
    growth: float
    completed: bool
    message: str
    march: MarchResult
    labels: ModelLabels | None = None
    case: object = None

    @property
    def simulated_s(self) -> float:
        """The time of the last step, s: for a completed run ``duration`` rounded to whole
        steps, for a stopped one where it stopped."""
        return float(self.march.time[-1])

    @property
    def settled(self) -> bool:
        """A completed run whose RMS neither grows nor decays (|growth - 1| < 2 %)."""
        return bool(self.completed and abs(self.growth - 1) < SETTLED_GROWTH)

    def to_xarray(self):
        """The tip history (m) and the modal coordinates, with the case and version attached."""
        import xarray as xr
        r = self.march
        return xr.Dataset(
            {"tip_deflection": ("time", r.tip_deflection, {"units": "m"}),
             "tip_velocity": ("time", r.tip_velocity, {"units": "m/s"}),
             "q": (("time", "mode"), r.q, {"units": "m kg^1/2"})},
            coords={"time": ("time", r.time, {"units": "s"}),
                    "mode": np.arange(1, r.q.shape[1] + 1)},
            attrs=provenance(self.case, self.labels, **{
                k: v for k, v in self.to_dict().items()
                if isinstance(v, (int, float, str, bool)) and k not in ("aero", "condensation",
                                                                         "condensation_note",
                                                                         "package_version")}))

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate lco --json``)."""
        out = {"speed_m_s": self.speed, "alpha0_deg": self.alpha0_deg,
               "duration_s": self.duration, "rms_tip_deflection_m": self.rms_tip_deflection,
               "rms_tip_deflection_over_thickness": self.rms_tip_deflection_over_thickness,
               "peak_to_peak_tip_deflection_m": self.peak_to_peak_tip_deflection,
               "mean_tip_deflection_m": self.mean_tip_deflection,
               "frequency_hz": self.frequency_hz, "growth_last_quarter": self.growth,
               "settled": self.settled, "completed": self.completed, "message": self.message,
               "simulated_s": self.simulated_s,
               "dt_s": self.march.dt, "n_steps": int(self.march.q.shape[0] - 1)}
        return out | ({} if self.labels is None else self.labels.to_dict())


def tip_perturbation(system: CoupledSystem, over_thickness: float = 0.05) -> np.ndarray:
    """Modal perturbation raising the tip by ``over_thickness`` h, shared by modes 1-3."""
    s = system.structure
    tip = system.tip_shape
    n = min(3, s.n_modes)
    pert = np.zeros(s.n_modes)
    pert[:n] = over_thickness * s.thickness / (n * tip[:n])
    return pert


def limit_cycle(system: CoupledSystem, speed: float, alpha0_deg: float,
                duration: float = 4.0, perturbation_over_thickness: float = 0.05) -> LimitCycle:
    """March from the perturbed static equilibrium and measure the tip oscillation."""
    pert = tip_perturbation(system, perturbation_over_thickness)
    try:
        run = system.march(speed, alpha0_deg, duration, perturbation=pert)
        message = "completed"
    except ConvergenceError as exc:
        if not isinstance(exc.last_iterate, MarchResult):  # the static solve itself failed
            raise
        run, message = exc.last_iterate, str(exc)
    except DivergenceError as exc:
        run, message = exc.partial, str(exc)
    w = run.tip_deflection
    half = w[w.size // 2:]
    q3, q4 = w[w.size // 2: 3 * w.size // 4], w[3 * w.size // 4:]
    r3, r4 = rms_about_mean(q3), rms_about_mean(q4)
    rms = rms_about_mean(half)
    h = system.structure.thickness
    return LimitCycle(speed=float(speed), alpha0_deg=float(alpha0_deg), duration=float(duration),
                      mean_tip_deflection=float(half.mean()), rms_tip_deflection=rms,
                      rms_tip_deflection_over_thickness=rms / h,
                      peak_to_peak_tip_deflection=float(np.ptp(half)),
                      frequency_hz=dominant_frequency(half, run.dt) if half.size >= 4 else 0.0,
                      growth=float(r4 / r3) if r3 > 0 else float("nan"),
                      completed=bool(run.completed), message=message, march=run,
                      labels=model_labels(system), case=system.case)
