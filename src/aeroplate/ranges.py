"""Where a result leaves what the package verifies, said in the result (``warnings``).

Each check names the quantity, its value, the verified range and the page that states it:

- the tip deflection: the von Karman path is verified to 1.7 h (Levy's clamped plate,
  docs/limits.md section 6); beyond, moderate-rotation theory itself is stretched;
- the Mach number U / a (a = 340.3 m/s, sea level): the lattice is incompressible; at
  M > 0.2 the Prandtl-Glauert factor 1 / sqrt(1 - M^2) exceeds 1.02 (docs/limits.md
  section 7);
- a frequency against the time step: only omega dt < 1, i.e. f < U / (2 pi dx), is
  resolved (docs/limits.md section 5);
- a run whose steady-window rule did not hold: its statistics are not a steady response;
- a speed beyond the linear static divergence speed, where the equilibrium at alpha0 != 0
  is held by the von Karman stiffening alone.
"""

from __future__ import annotations

import math

__all__ = ["VERIFIED_DEFLECTION_OVER_THICKNESS", "SPEED_OF_SOUND_M_S", "MACH_LIMIT",
           "deflection", "mach", "resolution", "unsettled"]

VERIFIED_DEFLECTION_OVER_THICKNESS = 1.7
SPEED_OF_SOUND_M_S = 340.3
MACH_LIMIT = 0.2


def deflection(tip_over_thickness: float, what: str = "the tip deflection") -> list[str]:
    """A warning when |tip| / h exceeds the verified 1.7 h."""
    v = abs(float(tip_over_thickness))
    if not math.isfinite(v) or v <= VERIFIED_DEFLECTION_OVER_THICKNESS:
        return []
    return [f"{what} is {v:.3g} h, beyond the {VERIFIED_DEFLECTION_OVER_THICKNESS:g} h to which "
            f"the von Karman model is verified (docs/limits.md section 6): moderate-rotation "
            f"plate theory is stretched there"]


def mach(speed: float, corrected_mach: float = 0.0) -> list[str]:
    """A warning when U / a exceeds 0.2 and the lattice is incompressible; none when the
    case applies its own Mach number's correction (``corrected_mach`` > 0, ``air.mach``)."""
    m = float(speed) / SPEED_OF_SOUND_M_S
    if m <= MACH_LIMIT or corrected_mach > 0:
        return []
    return [f"Mach {m:.2f} (U = {float(speed):g} m/s at sea level) is above {MACH_LIMIT:g}: the "
            f"lattice is incompressible and under-predicts the loads by about "
            f"{100 * (1 / math.sqrt(1 - m * m) - 1):.0f} % (Prandtl-Glauert; docs/limits.md "
            f"section 7)"]


def resolution(frequency_hz: float, speed: float, dt: float, what: str) -> list[str]:
    """A warning when omega dt >= 1 (the time step dt = dx / U does not resolve it)."""
    w = 2 * math.pi * float(frequency_hz) * float(dt)
    if w < 1.0:
        return []
    return [f"{what} {float(frequency_hz):g} Hz has omega dt = {w:.2f} >= 1 at U = "
            f"{float(speed):g} m/s: the time step resolves only f < {1 / (2 * math.pi * dt):.4g}"
            f" Hz (docs/limits.md section 5)"]


def unsettled(settled: bool, what: str = "the run") -> list[str]:
    """A warning when the steady-window rule did not hold."""
    if settled:
        return []
    return [f"{what} did not settle (the window RMS still changed by more than 0.5 %): its "
            f"statistics are not those of a steady response; march longer"]
