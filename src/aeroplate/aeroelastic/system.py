"""The coupled aeroelastic system: a plate, a lattice and an aerodynamic state-space.

A :class:`CoupledSystem` holds the built parts it needs and nothing that
changes: the per-speed blocks are memoized outside it
(:func:`aeroplate.aeroelastic.blocks.speed_blocks`) and its methods are thin
entries to the modules that do the work (statics, linearization, march).  It is
built by :meth:`aeroplate.Model.system`, the one way to make one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..aero.coupling import AeroelasticCoupling
from ..aero.rom import AeroSpectrum, ReducedAerodynamics, reduce, select_modes
from ..aero.vlm import VortexLattice
from ..case import Case
from ..structure import StructuralModel
from . import linearization, march as marching, statics
from .blocks import SpeedBlocks, speed_blocks
from .statespace import AeroStateSpace
from ..runtime import blas_limited

AERO_KINDS = ("rom", "full")


@dataclass(frozen=True, eq=False)
class CoupledSystem:
    """A plate coupled to the lattice through a full-order or reduced aerodynamic state.

    Attributes
    ----------
    case : the case the parts were built from
    structure : modes, cubic stiffness and damping of the plate
    lattice : the airspeed-free lattice matrices
    coupling : mode shapes at the lattice's collocation and load points
    static_map : S = (A + B)^-1 T, steady circulation per unit normal-wash
    aero : the aerodynamic state-space (:mod:`aeroplate.aeroelastic.statespace`)
    sensor_shapes : {sensor name: (n,) mode values there} (read-only)
    nonlinear : whether the von Karman terms are on
    """

    case: Case
    structure: StructuralModel
    lattice: VortexLattice
    coupling: AeroelasticCoupling
    static_map: np.ndarray
    aero: AeroStateSpace
    sensor_shapes: Mapping[str, np.ndarray]
    nonlinear: bool = True

    def __post_init__(self):
        object.__setattr__(self, "sensor_shapes", MappingProxyType(dict(self.sensor_shapes)))

    @property
    def n_modes(self) -> int:
        """The number of bending modes of the structure, n."""
        return self.structure.n_modes

    @property
    def tip_shape(self) -> np.ndarray:
        """Mode values (n,) at the tip sensor (m per unit modal coordinate)."""
        return self.sensor_shapes["tip"]

    @blas_limited
    def blocks(self, speed: float) -> SpeedBlocks:
        """The airspeed-dependent blocks at ``speed`` (m/s)."""
        return speed_blocks(self, speed)

    @blas_limited
    def static(self, speed: float, alpha0_deg: float, q0: np.ndarray | None = None, **kw):
        """Static equilibrium; see :func:`aeroplate.aeroelastic.statics.static_equilibrium`."""
        return statics.static_equilibrium(self, speed, alpha0_deg, q0=q0, **kw)

    @blas_limited
    def step_matrices(self, speed: float, q_static: np.ndarray | None = None):
        """H, Rq, Rv, Ra; see :func:`aeroplate.aeroelastic.linearization.step_matrices`."""
        return linearization.step_matrices(self, speed, q_static)

    @blas_limited
    def transition_matrix(self, speed: float, q_static: np.ndarray | None = None) -> np.ndarray:
        """Phi of x' = Phi x; see :func:`aeroplate.aeroelastic.linearization.transition_matrix`."""
        return linearization.transition_matrix(self, speed, q_static)

    @blas_limited
    def gust_input_matrices(self, speed: float, q_static: np.ndarray | None = None):
        """Bn, Bc; see :func:`aeroplate.aeroelastic.linearization.gust_input_matrices`."""
        return linearization.gust_input_matrices(self, speed, q_static)

    @blas_limited
    def march(self, speed: float, alpha0_deg: float, duration: float, **kw):
        """Nonlinear march; see :func:`aeroplate.aeroelastic.march.march`."""
        return marching.march(self, speed, alpha0_deg, duration, **kw)


def reduced_aerodynamics(spectrum: AeroSpectrum, lattice: VortexLattice,
                         coupling: AeroelasticCoupling, n_aero_modes: int,
                         rule: str) -> ReducedAerodynamics:
    """The R_a retained aerodynamic modes chosen by ``rule`` (docs/model.md section 4)."""
    loads = None
    if rule == "participation":  # steady generalized force per unit Gamma
        loads = coupling.load_value.T @ (lattice.L1 + lattice.L2)
    mask = select_modes(spectrum, lattice, n_aero_modes, rule, loads=loads)
    return reduce(spectrum, mask, rule)
