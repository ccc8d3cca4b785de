"""Static aeroelastic equilibrium (docs/model.md section 6.1).

At (U, alpha0) the steady lattice adds a stiffness and a load to the plate:

    (diag(omega^2) - K_aero) q + F_N(q) = Q_alpha alpha0,

solved by the package's one static Newton solver
(:func:`aeroplate.structure.statics.newton_static`), continued in alpha0 from
the undeflected plate or from a nearby solution.  The static correction of the
ROM is exact in steady flow, so ROM and full order share this equilibrium.
Beyond static divergence the stiffness loses definiteness: that is an error
naming the state, never a silent answer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError
from ..inputs import alpha0_deg as checked_alpha0
from ..structure.statics import newton_static
from .blocks import speed_blocks


@dataclass(frozen=True)
class StaticEquilibrium:
    """Static aeroelastic equilibrium.

    Attributes
    ----------
    speed : U, m/s
    alpha0_deg : steady angle of attack, deg
    q : (n,) modal coordinates (m kg^0.5)
    tip_deflection : m, at the tip sensor; tip_deflection_over_thickness
    relative_residual, iterations : Newton convergence
    nonlinear : whether the von Karman terms were on
    """

    speed: float
    alpha0_deg: float
    q: np.ndarray
    tip_deflection: float
    tip_deflection_over_thickness: float
    relative_residual: float
    iterations: int
    nonlinear: bool
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """The JSON form (SI units; keys of ``aeroplate static --json``)."""
        return {"speed_m_s": self.speed, "alpha0_deg": self.alpha0_deg,
                "tip_deflection_m": self.tip_deflection,
                "tip_deflection_over_thickness": self.tip_deflection_over_thickness,
                "modal_coordinates": [float(v) for v in self.q], "nonlinear": self.nonlinear,
                "relative_residual": self.relative_residual, "newton_iterations": self.iterations,
                "warnings": list(self.warnings)}


def static_equilibrium(system, speed: float, alpha0_deg: float, q0: np.ndarray | None = None,
                       steps: int = 8, tol: float = 1e-11, max_iter: int = 40,
                       ) -> StaticEquilibrium:
    """Static equilibrium of a CoupledSystem at (U m/s, alpha0 deg), from q0 if given.

    Raises ConvergenceError (with the last iterate and residual) when a step fails or
    the aeroelastic stiffness is lost (static divergence).
    """
    alpha0_deg = checked_alpha0(alpha0_deg)
    b = speed_blocks(system, speed)
    s = system.structure
    K = np.diag(s.omega**2) - b.Kaero
    where = f"at U = {speed} m/s, alpha0 = {alpha0_deg} deg"
    cubic = s.cubic if system.nonlinear else None
    sol = newton_static(K, cubic, b.Qalpha * np.radians(float(alpha0_deg)), q0=q0,
                        load_steps=steps, tol=tol, max_iter=max_iter, where=where)
    tangent = K if cubic is None else K + cubic.jacobian(sol.q)
    # One criterion of static divergence at every incidence: the linear aeroelastic stiffness
    # K - Kaero losing definiteness.  At alpha0 = 0 the flat equilibrium is then unstable (and
    # refused); at alpha0 != 0 the von Karman stiffening may hold a stable equilibrium, which
    # is returned with a warning that names the same criterion.
    beyond = bool(np.min(np.linalg.eigvals(K).real) <= 0)
    if np.min(np.linalg.eigvals(tangent).real) <= 0:
        raise ConvergenceError(f"the equilibrium {where} is statically unstable: beyond static "
                               "divergence (the linear aeroelastic stiffness K - Kaero has lost "
                               "definiteness" + (", and the von Karman stiffening does not "
                                                 "restore it" if cubic is not None and beyond
                                                 else "") + ")",
                               last_iterate=sol.q, residual=sol.relative_residual)
    w_tip = float(system.tip_shape @ sol.q)
    from .. import ranges
    notes = ranges.deflection(w_tip / s.thickness, "the static tip deflection") + \
        ranges.mach(speed, system.lattice.mach)
    if beyond:
        notes.append(f"U = {speed:g} m/s is beyond the static divergence speed (the linear "
                     f"aeroelastic stiffness K - Kaero has lost definiteness): this equilibrium "
                     f"at alpha0 = {alpha0_deg:g} deg is held by the von Karman stiffening alone "
                     f"(at alpha0 = 0 the flat plate is refused here)")
    return StaticEquilibrium(speed=float(speed), alpha0_deg=float(alpha0_deg), q=sol.q,
                             tip_deflection=w_tip,
                             tip_deflection_over_thickness=w_tip / s.thickness,
                             relative_residual=sol.relative_residual, iterations=sol.iterations,
                             nonlinear=bool(system.nonlinear), warnings=tuple(notes))


def continued_static(system, speed: float, alpha0_deg: float,
                     q_previous: np.ndarray | None = None) -> StaticEquilibrium:
    """Static equilibrium continued from a nearby solution (a scan in airspeed).

    Newton starts from ``q_previous`` (the last speed's equilibrium) with the full load;
    if that fails it starts again from the undeflected plate with the load stepped.
    Raises ConvergenceError when both fail (the equilibrium is lost: divergence).
    """
    if q_previous is not None:
        try:
            return static_equilibrium(system, speed, alpha0_deg, q0=q_previous)
        except ConvergenceError:
            pass
    return static_equilibrium(system, speed, alpha0_deg)
