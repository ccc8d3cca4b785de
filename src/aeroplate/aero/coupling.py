"""Coupling of the lattice to the plate modes: normal-wash and generalized forces.

Normal-wash (docs/model.md section 3.3), the velocity the vortices must induce normal to
the plate, divided by U, with z = sum_k q_k W_k positive on the suction side
of positive lift:

    w = (1/U) dz/dt + dz/dx - alpha0 - w_g / U,     w = E theta + w_alpha + w_gust,

theta = {q', q}, E = [W(colloc) / U, W_x(colloc)].  Positive alpha0 or w_g
gives positive lift; a plate bent nose-down (dz/dx > 0) loses lift.

Generalized forces Q_k = sum_i F_i W_k(load point i), F the element forces of
the lattice, so that  Q^{t+1/2} = -(C2 Gamma^{t+1} + C1 Gamma^t).

Mode values are needed at points ahead of the leading edge when the cut
elements are kept whole (their quarter-chord load point lies outside the
plate): there the shape is extrapolated linearly from the leading edge at the
same span station, W(x) = W(x_le) + W_x(x_le) (x - x_le).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import NORMALWASH_PER_RADIAN, incidence_normalwash
from ..errors import CaseError
from ..geometry import Planform
from .._arrays import readonly as _readonly
from .vlm import VortexLattice, _positive_speed


@dataclass(frozen=True, eq=False)
class AeroelasticCoupling:
    """Mode shapes at the lattice points (arrays (n_wing, n_modes)).

    Attributes
    ----------
    collocation_value : W at the collocation points, m kg^-0.5
    collocation_slope : dW/dx at the collocation points, kg^-0.5
    load_value : W at the load points, m kg^-0.5
    extrapolated : (n_wing,) bool, load points ahead of the leading edge
    """

    collocation_value: np.ndarray
    collocation_slope: np.ndarray
    load_value: np.ndarray
    extrapolated: np.ndarray

    def normalwash_matrix(self, speed: float) -> np.ndarray:
        """E (n_wing, 2 n_modes) with w = E {q', q}: [W / U, W_x]."""
        U = _positive_speed(speed)
        return np.hstack([self.collocation_value / U, self.collocation_slope])

    def modal_normalwash(self, q: np.ndarray, q_dot: np.ndarray, speed: float) -> np.ndarray:
        """w / U at the collocation points for prescribed modal motion (rows: time steps).

        q, q_dot : (n_steps + 1, n_modes) modal displacement and velocity histories.
        Add :func:`steady_normalwash` for an incidence; feed the result to
        :func:`aeroplate.aero.vlm.march` with ``load_shapes=self.load_value``.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        q_dot = np.atleast_2d(np.asarray(q_dot, dtype=float))
        if q.shape != q_dot.shape or q.shape[-1] != self.collocation_value.shape[1]:
            raise CaseError(f"q and q_dot must both have shape (n_steps + 1, "
                            f"{self.collocation_value.shape[1]}); got {q.shape}, {q_dot.shape}")
        return q_dot @ self.collocation_value.T / _positive_speed(speed) + \
            q @ self.collocation_slope.T

    def force_matrices(self, lattice: VortexLattice, speed: float, air_density: float,
                       ) -> tuple[np.ndarray, np.ndarray]:
        """C1, C2 (n_modes, N) with Q^{t+1/2} = -(C2 Gamma^{t+1} + C1 Gamma^t), N kg^-0.5."""
        s = lattice.load_scale(speed, air_density)
        WT = self.load_value.T
        return -s * WT @ lattice.L1, -s * WT @ lattice.L2


def shapes_on_lattice_points(structure, planform: Planform,
                             points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """W, W_x at points (2, n), extrapolated linearly ahead of the leading edge.

    ``structure`` is anything with ``shapes(points (2, n))`` returning the mode values and
    x-slopes there (``.value``, ``.dx``: (n, n_modes)), e.g. a
    :class:`~aeroplate.structure.StructuralModel`: the lattice layer does not import the
    structure layer (docs/architecture.md).
    """
    x, y = np.asarray(points, dtype=float)
    x_le = planform.leading_edge_x(y)
    outside = x < x_le
    xe = np.where(outside, x_le, x)
    sh = structure.shapes(np.vstack([xe, y]))
    value = sh.value + sh.dx * (x - xe)[:, None]
    return value, sh.dx, outside


def coupling(structure, lattice: VortexLattice, planform: Planform) -> AeroelasticCoupling:
    """Evaluate the modes at the collocation and load points of a lattice (``structure``:
    anything with ``shapes(points)``, as :func:`shapes_on_lattice_points` takes)."""
    L = lattice.layout
    cv, cs, _ = shapes_on_lattice_points(structure, planform, L.collocation_points)
    lv, _, outside = shapes_on_lattice_points(structure, planform,
                                              L.load_points(lattice.load_point))
    return AeroelasticCoupling(_readonly(cv), _readonly(cs), _readonly(lv), _readonly(outside))


def steady_normalwash(lattice: VortexLattice, alpha0_deg: float) -> np.ndarray:
    """w_alpha = -alpha0 on every wing element (alpha0 in degrees)."""
    return incidence_normalwash(alpha0_deg, lattice.n_wing)


def gust_normalwash(gust_velocity: np.ndarray, speed: float) -> np.ndarray:
    """w_gust = -w_g / U for the gust velocity w_g (m/s) at the collocation points."""
    return NORMALWASH_PER_RADIAN * np.asarray(gust_velocity, dtype=float) / _positive_speed(speed)
