"""Steady aerodynamics of the rigid plate and its grid limit: the report of ``aeroplate aero``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._version import __version__
from ..case import Case
from ..runtime import blas_limited
from .vlm import LiftConvergence, SteadyAerodynamics, build_lattice, lift_convergence, \
    steady_aerodynamics


@dataclass(frozen=True)
class SteadyReport:
    """Rigid flat-plate lift on the case lattice beside its Richardson grid limit.

    Attributes
    ----------
    case : the case
    steady : loads on the case lattice at alpha0
    convergence : lift slope on km, 2 km, 4 km and the limit
    n_wing_elements, n_wake_elements : size of the case lattice
    """

    case: Case
    steady: SteadyAerodynamics
    convergence: LiftConvergence
    n_wing_elements: int
    n_wake_elements: int

    @property
    def grid_error(self) -> float:
        """Relative error of the case lattice's lift slope against the grid limit."""
        return self.steady.lift_slope_per_rad / self.convergence.converged_lift_slope_per_rad - 1.0

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate aero --json``)."""
        r, conv, st = self.steady, self.convergence, self.case.lattice
        return {
            "alpha0_deg": r.alpha0_deg, "lift_coefficient": r.lift_coefficient,
            "lift_slope_per_rad": r.lift_slope_per_rad,
            "center_of_pressure_x_over_c": r.center_of_pressure_x_over_c,
            "pitching_moment_coefficient_apex": r.pitching_moment_coefficient_apex,
            "n_wing_elements": self.n_wing_elements, "n_wake_elements": self.n_wake_elements,
            "reference_area_m2": r.reference_area,
            "discretization": (f"case lattice km={st.chordwise_elements}, "
                               f"kn={st.spanwise_elements}: not grid-converged"),
            "lattice": {"chordwise_elements": st.chordwise_elements,
                        "spanwise_elements": st.spanwise_elements, "total_rows": st.total_rows,
                        "wake_relaxation": st.wake_relaxation, "wall_image": st.wall_image,
                        "leading_edge": st.leading_edge, "load_point": st.load_point,
                        "potential_jump": st.potential_jump},
            "converged": {
                "discretization": "Richardson limit of km, 2 km, 4 km",
                "chordwise_elements": list(conv.chordwise_elements),
                "lift_slope_per_rad": list(conv.lift_slope_per_rad),
                "observed_order": conv.observed_order,
                "lift_slope_per_rad_limit": conv.converged_lift_slope_per_rad,
                "lift_coefficient_limit": conv.converged_lift_slope_per_rad
                * float(np.radians(r.alpha0_deg)),
                "center_of_pressure_x_over_c_limit": conv.converged_center_of_pressure_x_over_c,
                "grid_error_of_case_lattice": self.grid_error},
            "package_version": __version__}


@blas_limited
def steady_report(case: Case, alpha0_deg: float) -> SteadyReport:
    """Steady loads of the rigid plate at alpha0 (deg) on the case lattice and its limit."""
    pf = case.geometry.planform_shape()
    lat = build_lattice(pf, case.lattice, case.air.mach)
    return SteadyReport(case, steady_aerodynamics(lat, pf, alpha0_deg),
                        lift_convergence(pf, case.lattice, case.air.mach), lat.layout.n_wing,
                        lat.layout.n_wake)
