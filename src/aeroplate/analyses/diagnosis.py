"""Why a run did not settle: the least-damped branch of the linearization at its speed.

A march at fixed (U, alpha0) starts from, and is forced about, the static equilibrium
there.  When the step linearized about that equilibrium has an eigenvalue outside the unit
circle, a disturbance of that branch grows from round-off at its rate sigma = ln|z| / dt
whatever the gust, until the nonlinearity bounds it or Newton's method fails: the runs of
a long frequency stepping then stop settling, and the step at which Newton fails depends
on round-off (``docs/reproducibility.md``).  :func:`least_damped_branch` names that branch
so that a summary can say why, and what to try.

A branch whose dominant modes have omega dt >= 1 is not resolved by the time step dt =
dx / U: that is the signature of the lattice's high-mode artifact (``docs/limits.md``
sections 1 and 5), flagged ``known_artifact``.  The full classification of a branch
(load point switched, refined lattice) is the flutter scan's (``docs/flutter-branches.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AeroplateError
from ..runtime import blas_limited

__all__ = ["LeastDampedBranch", "least_damped_branch"]

STUDY_CASE_HINT = "--case examples/cases/study-configuration.toml"


@dataclass(frozen=True)
class LeastDampedBranch:
    """The least-damped eigenvalue of the step linearized about the static state at (U, alpha0).

    Attributes
    ----------
    speed : m/s
    alpha0_deg : deg
    stable : every eigenvalue inside the unit circle
    frequency_hz : its frequency, Hz
    damping_ratio : its equivalent continuous-time damping ratio (negative: growing)
    growth_rate_per_s : ln|z| / dt, 1/s (positive: a disturbance grows as exp(sigma t))
    dominant_modes : natural modes (1-based) with at least 15 % of its energy
    omega_dt : 2 pi f dt of its frequency
    resolved : omega dt < 1
    static_lost : empty, or why there is no static equilibrium (then nothing else holds)
    """

    speed: float
    alpha0_deg: float
    stable: bool
    frequency_hz: float
    damping_ratio: float
    growth_rate_per_s: float
    dominant_modes: tuple[int, ...]
    omega_dt: float
    resolved: bool
    static_lost: str = ""

    @property
    def known_artifact(self) -> bool:
        """Unstable and not resolved by the time step: the lattice's high-mode artifact."""
        return not self.static_lost and not self.stable and not self.resolved

    def describe(self) -> str:
        """One sentence: the branch, and whether it grows."""
        where = f"U = {self.speed:g} m/s, alpha0 = {self.alpha0_deg:g} deg"
        if self.static_lost:
            return f"there is no static equilibrium at {where}: {self.static_lost}"
        modes = ", ".join(map(str, self.dominant_modes)) or "none above 15 %"
        branch = (f"modes {modes} at {self.frequency_hz:.1f} Hz (damping ratio "
                  f"{self.damping_ratio:.2g}, growth rate {self.growth_rate_per_s:.3g} /s)")
        if self.stable:
            return f"the linearization at {where} is stable; its least-damped branch is {branch}"
        text = f"the linearization at {where} is unstable: {branch}"
        if self.known_artifact:
            text += (f", not resolved by the time step (omega dt = {self.omega_dt:.2f} >= 1): "
                     f"the lattice's high-mode artifact (docs/limits.md)")
        else:
            text += (f", resolved by the time step (omega dt = {self.omega_dt:.2f}): a flutter "
                     f"of the model, physical unless the flutter scan classifies its branch as "
                     f"a lattice artifact")
        return text

    def advice(self) -> str:
        """What to try."""
        if self.static_lost:
            return "a lower speed or incidence (the static solve's message says which limit)"
        if self.known_artifact:
            return (f"the study configuration's lattice and ROM choices ({STUDY_CASE_HINT}), "
                    f"which remove the artifact, or harmonic balance (--method hb), whose "
                    f"periodic solutions do not carry it")
        if not self.stable:
            return (f"`aeroplate flutter --alpha0-deg {self.alpha0_deg:g}` to classify the "
                    f"branch (physical or artifact) and find its onset, `aeroplate lco-map` "
                    f"from the onset up to see where it settles on a limit cycle, or a lower "
                    f"speed")
        return "longer runs (--run-duration), or harmonic balance (--method hb)"

    def to_dict(self) -> dict:
        return {"speed_m_s": self.speed, "alpha0_deg": self.alpha0_deg, "stable": self.stable,
                "frequency_hz": self.frequency_hz, "damping_ratio": self.damping_ratio,
                "growth_rate_per_s": self.growth_rate_per_s,
                "dominant_modes": list(self.dominant_modes), "omega_dt": self.omega_dt,
                "resolved": self.resolved, "known_artifact": self.known_artifact,
                "static_lost": self.static_lost, "description": self.describe(),
                "advice": self.advice()}


@blas_limited
def least_damped_branch(system, speed: float, alpha0_deg: float) -> LeastDampedBranch:
    """The least-damped branch of the linearization about the static state at (U, alpha0)."""
    from .flutter import stability
    try:
        p = stability(system, speed, alpha0_deg)
    except AeroplateError as exc:
        nan = float("nan")
        return LeastDampedBranch(float(speed), float(alpha0_deg), False, nan, nan, nan, (),
                                 nan, False, static_lost=str(exc))
    z = p.eigenvalues[int(np.argmax(np.abs(p.eigenvalues)))]
    omega_dt = float(abs(np.angle(z)))
    return LeastDampedBranch(
        speed=float(speed), alpha0_deg=float(alpha0_deg), stable=p.stable,
        frequency_hz=p.critical_frequency_hz, damping_ratio=p.critical_damping_ratio,
        growth_rate_per_s=float(np.log(abs(z)) / p.dt), dominant_modes=p.dominant_modes,
        omega_dt=omega_dt, resolved=omega_dt < 1.0)
