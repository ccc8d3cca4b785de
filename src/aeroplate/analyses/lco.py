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

from ..results import describes
from ..aeroelastic import CoupledSystem, MarchResult
from ..errors import ConvergenceError, DivergenceError, Outcome
from ..results import ModelLabels, model_labels, provenance
from ..signals import dominant_frequency, rms_about_mean
from ..runtime import blas_limited
from .diagnosis import LeastDampedBranch, least_damped_branch

SETTLED_GROWTH = 0.02
"""|growth - 1| below which the free response counts as settled on a limit cycle."""


@dataclass(frozen=True)
class LimitCycle(Outcome):
    """Tip response of a free (no gust) run.

    The statistics describe the last half of what was computed; only a settled run's are a
    limit-cycle amplitude (:attr:`lco_rms_over_thickness`, :attr:`status`).

    Attributes
    ----------
    speed : m/s
    alpha0_deg : deg
    duration : requested simulated time, s
    mean_tip_deflection : m, over the last half
    rms_tip_deflection : m, about that mean; rms_tip_deflection_over_thickness
    peak_to_peak_tip_deflection : m
    frequency_hz : dominant frequency of the tip deflection
    growth : RMS(last quarter) / RMS(third quarter)
    completed, message : whether the march reached the end, and why not
    march : the full (or partial) time history
    linearization : for a run that did not settle, the least-damped branch of the
        linearization at (U, alpha0) (:mod:`aeroplate.analyses.diagnosis`): why, and what
        to try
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
    linearization: LeastDampedBranch | None = None

    @property
    def status(self) -> str:
        """"settled" (a limit cycle), "decaying", "growing" (a completed run whose RMS
        still changes by 2 % or more) or "stopped" (the march stopped early: the failure
        contract of :mod:`aeroplate.errors`, ``raise_for_status()`` raises it)."""
        if not self.completed:
            return "stopped"
        if self.settled:
            return "settled"
        return "decaying" if self.growth < 1 else "growing"

    @property
    def lco_rms_over_thickness(self) -> float | None:
        """The limit cycle's tip RMS / h: a settled run's, else None (no limit cycle)."""
        return self.rms_tip_deflection_over_thickness if self.settled else None

    def summary(self) -> str:
        """One line: the limit cycle, or why there is none and what to try."""
        stats = (f"tip RMS {self.rms_tip_deflection_over_thickness:.4f} h at "
                 f"{self.frequency_hz:.2f} Hz")
        if self.settled:
            return f"limit cycle: {stats} (growth {self.growth:.3f}, settled)"
        how = {"decaying": f"decays (growth {self.growth:.3f})",
               "growing": f"still grows (growth {self.growth:.3f})",
               "stopped": f"grew x{self.growth:.3g} and stopped early at t = "
                          f"{self.simulated_s:.4g} s of {self.duration:g} s: {self.message}"}
        text = (f"no limit cycle: the run {how[self.status]}; over the last half "
                f"{stats}, not a limit-cycle amplitude")
        if self.linearization is not None:
            text += f"; {self.linearization.describe()}; try {self.linearization.advice()}"
        return text

    @property
    def simulated_s(self) -> float:
        """The time of the last step, s: for a completed run ``duration`` rounded to whole
        steps, for a stopped one where it stopped."""
        return float(self.march.time[-1])

    @property
    def settled(self) -> bool:
        """A completed run whose RMS neither grows nor decays (|growth - 1| < 2 %)."""
        return bool(self.completed and abs(self.growth - 1) < SETTLED_GROWTH)

    @describes()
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
               "settled": self.settled, "status": self.status,
               "lco_rms_over_thickness": self.lco_rms_over_thickness,
               "completed": self.completed, "message": self.message,
               "simulated_s": self.simulated_s,
               "dt_s": self.march.dt, "n_steps": int(self.march.q.shape[0] - 1),
               "linearization": None if self.linearization is None else
               self.linearization.to_dict(), "summary": self.summary()}
        out |= {} if self.labels is None else self.labels.to_dict()
        from .. import ranges
        out["warnings"] = list(out.get("warnings", [])) + ranges.deflection(
            self.peak_to_peak_tip_deflection / 2 / self.march.thickness,
            "the tip amplitude (half the peak-to-peak)") if self.settled else \
            list(out.get("warnings", []))
        return out


def tip_perturbation(system: CoupledSystem, over_thickness: float = 0.05) -> np.ndarray:
    """Modal perturbation raising the tip by ``over_thickness`` h, shared by modes 1-3."""
    s = system.structure
    tip = system.tip_shape
    n = min(3, s.n_modes)
    pert = np.zeros(s.n_modes)
    pert[:n] = over_thickness * s.thickness / (n * tip[:n])
    return pert


@blas_limited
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
    growth = float(r4 / r3) if r3 > 0 else float("nan")
    settled = bool(run.completed) and abs(growth - 1) < SETTLED_GROWTH
    return LimitCycle(speed=float(speed), alpha0_deg=float(alpha0_deg), duration=float(duration),
                      mean_tip_deflection=float(half.mean()), rms_tip_deflection=rms,
                      rms_tip_deflection_over_thickness=rms / h,
                      peak_to_peak_tip_deflection=float(np.ptp(half)),
                      frequency_hz=dominant_frequency(half, run.dt) if half.size >= 4 else 0.0,
                      growth=growth, completed=bool(run.completed), message=message,
                      march=run, labels=model_labels(system), case=system.case,
                      linearization=None if settled else
                      least_damped_branch(system, speed, alpha0_deg))
