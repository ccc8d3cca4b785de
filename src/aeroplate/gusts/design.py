"""Discrete design gusts: the 1-cosine profile and the CS-25.341 / FAR 25.341 design velocity.

Profile (CS-25.341(a)(2), FAR 25.341(a)(2)), with s' the distance penetrated into
the gust and H the gust gradient (the distance to the peak velocity):

    w_g(s') = (U_ds / 2) (1 - cos(pi s' / H))   for 0 <= s' <= 2H, zero otherwise.

Frozen and convected: the gust front passes the apex at ``onset`` and a point
at chordwise x at onset + x / U, so s' = U (s - onset) with s = t - x / U, and
the gust angle is alpha_g = w_g / U (the package's small-angle normal-wash).

Design gust velocity (CS-25.341(a)(4), FAR 25.341(a)(4)):

    U_ds = U_ref F_g (H / 107 m)^(1/6)      (H / 350 ft in the FAR's units)

with H over 9 m .. 107 m (30 ft .. 350 ft), "a sufficient number of gust
gradient distances ... to find the critical response" (25.341(a)(3)), and the
reference gust velocity U_ref in EAS at the design cruise speed V_C
(25.341(a)(5)(i)): 17.07 m/s (56 ft/s) at sea level, reduced linearly to
13.41 m/s (44 ft/s) at 4572 m (15 000 ft), then linearly to 6.36 m/s
(20.86 ft/s) at 18 288 m (60 000 ft).  At the dive speed V_D the reference
velocity is half these values (25.341(a)(5)(ii)).  F_g is the flight profile
alleviation factor of 25.341(a)(6): at sea level F_g = (F_gz + F_gm) / 2 with
F_gz = 1 - Z_mo / 76 200 m and F_gm = sqrt(R_2 tan(pi R_1 / 4)),
R_1 = MLW / MTOW, R_2 = MZFW / MTOW, rising linearly to 1 at the maximum
operating altitude Z_mo (:func:`flight_profile_alleviation`).

EAS and TAS: U_ref is an equivalent airspeed.  With ``air_density`` given the
design velocity is returned as a true gust velocity, U_ds sqrt(rho_0 / rho),
rho_0 = 1.225 kg/m^3.

The standard is written for transport aeroplanes; applied to a small plate wing
at low airspeed its gust angles U_ds / U are large (17 m/s at 20 m/s is 40 deg),
far beyond the small-angle attached-flow model.  :class:`GustEnvelope` reports
the peak gust angle so that such a case is visible; give ``velocity_m_s``
directly for a gust of the size the user's operation meets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import inputs
from ..errors import CaseError
from .deterministic import Gust

DESIGNS = ("cs25", "far25")
GRADIENT_RANGE_M = (9.0, 107.0)
"""The standard's range of gust gradients H, m (30 ft .. 350 ft)."""
REFERENCE_GRADIENT_M = 107.0
REFERENCE_ALTITUDES_M = (0.0, 4572.0, 18288.0)
REFERENCE_VELOCITIES_M_S = (17.07, 13.41, 6.36)
"""U_ref (m/s EAS) at V_C at the altitudes above (CS-25.341(a)(5)(i))."""
SEA_LEVEL_DENSITY = 1.225


def _number(name: str, value, unit: str = "") -> float:
    """A finite number (the package's check, :mod:`aeroplate.inputs`)."""
    return inputs.finite(value, name, unit.strip())


def _positive(name: str, value, unit: str = "") -> float:
    """A finite positive number (the package's check, :mod:`aeroplate.inputs`)."""
    return inputs.positive(value, name, unit.strip(), maximum=math.inf)


def _design(design) -> str:
    if design not in DESIGNS:
        raise CaseError(f"design must be one of {', '.join(DESIGNS)}; got {design!r}")
    return design


def reference_gust_velocity(altitude_m: float, dive_speed: bool = False) -> float:
    """U_ref (m/s EAS) at altitude (m), CS-25.341(a)(5): V_C values, halved at V_D.

    Examples
    --------
    >>> reference_gust_velocity(0.0), reference_gust_velocity(4572.0)
    (17.07, 13.41)
    """
    h = _number("altitude_m", altitude_m, " m")
    lo, hi = REFERENCE_ALTITUDES_M[0], REFERENCE_ALTITUDES_M[-1]
    if not lo <= h <= hi:
        raise CaseError(f"altitude_m must be within [{lo:g}, {hi:g}] m, the range "
                        f"CS-25.341(a)(5) tabulates; got {altitude_m!r}")
    u = float(np.interp(h, REFERENCE_ALTITUDES_M, REFERENCE_VELOCITIES_M_S))
    return 0.5 * u if dive_speed else u


def flight_profile_alleviation(altitude_m: float, max_operating_altitude_m: float,
                               landing_to_takeoff_weight: float,
                               zero_fuel_to_takeoff_weight: float) -> float:
    """F_g of CS-25.341(a)(6) at altitude: sea-level value rising linearly to 1 at Z_mo.

    Parameters
    ----------
    altitude_m : altitude, m (0 .. Z_mo)
    max_operating_altitude_m : Z_mo, m
    landing_to_takeoff_weight : R_1 = MLW / MTOW, in (0, 1]
    zero_fuel_to_takeoff_weight : R_2 = MZFW / MTOW, in (0, 1]
    """
    h = _number("altitude_m", altitude_m, " m")
    z = _positive("max_operating_altitude_m", max_operating_altitude_m, " m")
    if not 0 <= h <= z:
        raise CaseError(f"altitude_m must be within [0, max_operating_altitude_m = {z:g}] m; "
                        f"got {altitude_m!r}")
    r1 = _positive("landing_to_takeoff_weight", landing_to_takeoff_weight)
    r2 = _positive("zero_fuel_to_takeoff_weight", zero_fuel_to_takeoff_weight)
    for name, r in (("landing_to_takeoff_weight", r1), ("zero_fuel_to_takeoff_weight", r2)):
        if r > 1:
            raise CaseError(f"{name} must be a weight ratio in (0, 1]; got {r!r}")
    fgz = 1.0 - z / 76200.0
    fgm = math.sqrt(r2 * math.tan(math.pi * r1 / 4.0))
    f0 = 0.5 * (fgz + fgm)
    return f0 + (1.0 - f0) * h / z


def design_gust_velocity(gradient_m, altitude_m: float, fg: float, design: str = "cs25",
                         dive_speed: bool = False, air_density: float | None = None):
    """U_ds = U_ref F_g (H / 107 m)^(1/6), m/s (EAS; TAS when ``air_density`` is given).

    Parameters
    ----------
    gradient_m : gust gradient H, m, within 9 .. 107 m (scalar or array)
    altitude_m : m, 0 .. 18 288 m
    fg : flight profile alleviation factor F_g, in (0, 1]
    design : ``"cs25"`` or ``"far25"`` (the same requirement)
    dive_speed : the V_D values (half the V_C ones)
    air_density : kg/m^3; converts EAS to TAS by sqrt(1.225 / rho)

    Examples
    --------
    >>> round(design_gust_velocity(107.0, 0.0, 1.0), 2)
    17.07
    """
    _design(design)
    H = np.asarray(gradient_m, dtype=float)
    lo, hi = GRADIENT_RANGE_M
    if not np.all(np.isfinite(H)) or np.any(H < lo) or np.any(H > hi):
        raise CaseError(f"gradient_m must be within [{lo:g}, {hi:g}] m, the range of "
                        f"CS-25.341(a)(3), for the design gust velocity; got {gradient_m!r}")
    f = _positive("fg", fg)
    if f > 1:
        raise CaseError(f"fg (flight profile alleviation factor) must be in (0, 1]; got {fg!r}")
    u = reference_gust_velocity(altitude_m, dive_speed) * f * (H / REFERENCE_GRADIENT_M) ** (1 / 6)
    if air_density is not None:
        u = u * math.sqrt(SEA_LEVEL_DENSITY / _positive("air_density", air_density, " kg/m^3"))
    return float(u) if u.ndim == 0 else u


@dataclass(frozen=True, kw_only=True)
class OneMinusCosine(Gust):
    """w_g = (U_ds / 2)(1 - cos(pi s' / H)) for 0 <= s' = U (s - onset) <= 2 H (module docstring).

    Parameters
    ----------
    gradient_m : H, m (> 0)
    velocity_m_s : U_ds, m/s (negative for a down gust)
    onset : time the gust front reaches the apex, s
    """

    gradient_m: float = 30.0
    velocity_m_s: float = 1.0

    def __post_init__(self):
        _positive("gradient_m", self.gradient_m, " m")
        _number("velocity_m_s", self.velocity_m_s, " m/s")
        _number("onset", self.onset, " s")

    def velocity(self, s, speed: float) -> np.ndarray:
        """w_g (m/s) at retarded times s (s) for airspeed U (m/s)."""
        U = _positive("speed", speed, " m/s")
        sp = U * (np.asarray(s, dtype=float) - self.onset)
        H = float(self.gradient_m)
        inside = (sp >= 0) & (sp <= 2 * H)
        return np.where(inside, 0.5 * self.velocity_m_s * (1 - np.cos(np.pi * sp / H)), 0.0)

    def _angle(self, s, speed):
        return np.degrees(self.velocity(s, speed) / float(speed))

    def instantaneous_frequency(self, s):
        """0: a single pulse has no period (see ``steady_window_s``)."""
        return np.zeros(np.shape(s))

    def duration_s(self, speed: float) -> float:
        """Time the gust takes to pass a point, 2 H / U (s)."""
        return 2 * self.gradient_m / _positive("speed", speed, " m/s")

    def steady_window_s(self, speed: float) -> float:
        """Window for a steady-state rule: the gust's own length 2 H / U, s."""
        return self.duration_s(speed)

    def peak_angle_deg(self, speed: float) -> float:
        return float(np.degrees(abs(self.velocity_m_s) / _positive("speed", speed, " m/s")))


def one_minus_cosine(gradient_m: float, velocity_m_s: float | None = None,
                     design: str | None = None, altitude_m: float | None = None,
                     fg: float | None = None, speed: float | None = None, onset: float = 0.0,
                     air_density: float | None = None) -> OneMinusCosine:
    """A 1-cosine gust with a given amplitude, or the design velocity of ``design``.

    Give either ``velocity_m_s`` or ``design`` (with ``altitude_m`` and ``fg``).
    ``speed`` (m/s), when given, is checked to be a positive airspeed (the gust
    itself is speed-free: its angle is w_g / U at whatever speed it is flown).
    ``air_density`` (kg/m^3) converts the design EAS to TAS; ``onset`` (s) is the
    time the gust front reaches the apex.

    Examples
    --------
    >>> g = one_minus_cosine(50.0, design="cs25", altitude_m=0.0, fg=1.0)
    >>> round(g.velocity_m_s, 3)
    15.037
    """
    H = _positive("gradient_m", gradient_m, " m")
    if speed is not None:
        _positive("speed", speed, " m/s")
    if (velocity_m_s is None) == (design is None):
        raise CaseError("give exactly one of velocity_m_s (m/s) or design "
                        f"({', '.join(DESIGNS)}); got velocity_m_s={velocity_m_s!r}, "
                        f"design={design!r}")
    if design is not None:
        if altitude_m is None or fg is None:
            raise CaseError(f"design {design!r} needs altitude_m (m) and fg (in (0, 1]); got "
                            f"altitude_m={altitude_m!r}, fg={fg!r}")
        u = design_gust_velocity(H, altitude_m, fg, design, air_density=air_density)
    else:
        if altitude_m is not None or fg is not None or air_density is not None:
            raise CaseError("altitude_m, fg and air_density apply to a design gust only; got "
                            f"altitude_m={altitude_m!r}, fg={fg!r}, air_density={air_density!r} "
                            f"with velocity_m_s={velocity_m_s!r}")
        u = _number("velocity_m_s", velocity_m_s, " m/s")
    return OneMinusCosine(gradient_m=H, velocity_m_s=float(u), onset=_number("onset", onset, " s"))
