"""The airspeed-dependent blocks of the coupled step, rebuilt per speed from airspeed-free parts.

The airspeed enters only through dt = dx / U, the 1/U column of the normal-wash
matrix E and the dynamic pressure in the load matrices C1, C2 (docs/model.md
section 4).  ``speed_blocks`` is a pure function of the system and the speed,
memoized here (outside the frozen data) so that a scan revisiting a speed does
not rebuild it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..conventions import NORMALWASH_PER_RADIAN
from ..inputs import speed as checked_speed, speed_bound


@dataclass(frozen=True, eq=False)
class SpeedBlocks:
    """Everything of the coupled step that depends on the airspeed U.

    Attributes
    ----------
    speed : U, m/s
    dt : the time step dx / U, s
    Ev, Eq : (n_wing, n) normal-wash per modal velocity and per modal displacement
    Qa, Qn, Qc : generalized force per aerodynamic state, per w at t + dt, per w at t
    Kaero : (n, n) steady aerodynamic stiffness, Q = Kaero q + Qalpha alpha0 (per rad)
    Qalpha : (n,) steady generalized force per radian of incidence
    C1, C2 : (n, N) load matrices, Q^{t+1/2} = -(C2 Gamma^{t+1} + C1 Gamma^t)
    """

    speed: float
    dt: float
    Ev: np.ndarray
    Eq: np.ndarray
    Qa: np.ndarray
    Qn: np.ndarray
    Qc: np.ndarray
    Kaero: np.ndarray
    Qalpha: np.ndarray
    C1: np.ndarray
    C2: np.ndarray


@functools.lru_cache(maxsize=512)
def _blocks(system, U: float) -> SpeedBlocks:
    lat, cpl, a = system.lattice, system.coupling, system.aero
    n = system.n_modes
    E = cpl.normalwash_matrix(U)
    Ev, Eq = E[:, :n], E[:, n:]
    C1, C2 = cpl.force_matrices(lat, U, system.case.air.density)
    # Gamma = Xa a + Sa w; Gamma' = Xa (Pa a + Gn w' + Gc w) + Sa w'
    C2X, C1X = C2 @ a.Xa, C1 @ a.Xa
    Qa = -(C2X @ a.Pa + C1X)
    Qn = -(C2X @ a.Gn + C2 @ a.Sa)
    Qc = -(C2X @ a.Gc + C1 @ a.Sa)
    S = system.static_map
    Csum = C1 + C2
    Kaero = -(Csum @ (S @ Eq))
    Qalpha = -(Csum @ (S @ (NORMALWASH_PER_RADIAN * np.ones(lat.n_wing))))
    return SpeedBlocks(U, lat.time_step(U), Ev, Eq, Qa, Qn, Qc, Kaero, Qalpha, C1, C2)


def speed_blocks(system, speed: float) -> SpeedBlocks:
    """The blocks of ``system`` (a CoupledSystem) at airspeed ``speed`` (m/s)."""
    return _blocks(system, checked_speed(speed, maximum=speed_bound(system.lattice.mach)))
