"""Static aeroelastic equilibrium as a reported result (docs/model.md section 6.1).

The solver is :func:`aeroplate.aeroelastic.statics.static_equilibrium`; this
adds the labels of the model that produced it.  The static correction is exact
in steady flow, so the equilibrium is the same for the ROM and the full order.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..results import describes
from ..aeroelastic import CoupledSystem, StaticEquilibrium
from ..results import ModelLabels, model_labels, provenance
from ..runtime import blas_limited

STEADY_AERO = "steady lattice (static correction: exact for ROM and full order)"


@dataclass(frozen=True)
class StaticReport:
    """A static equilibrium with the labels of its model."""

    equilibrium: StaticEquilibrium
    labels: ModelLabels
    case: object = None

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate static --json``)."""
        return {**self.equilibrium.to_dict(), **self.labels.to_dict(), "aero": STEADY_AERO,
                "warnings": list(self.labels.warnings) + list(self.equilibrium.warnings)}

    @describes()
    def to_xarray(self):
        """The modal coordinates over the mode number, with the case and version attached."""
        import numpy as np
        import xarray as xr
        eq = self.equilibrium
        return xr.Dataset({"q": ("mode", np.asarray(eq.q))},
                          coords={"mode": np.arange(1, eq.q.size + 1)},
                          attrs=provenance(self.case, self.labels, speed_m_s=eq.speed,
                                           alpha0_deg=eq.alpha0_deg,
                                           tip_deflection_m=eq.tip_deflection,
                                           nonlinear=eq.nonlinear))


@blas_limited
def static_report(system: CoupledSystem, speed: float, alpha0_deg: float) -> StaticReport:
    """Static equilibrium at (U m/s, alpha0 deg) with its model labels."""
    return StaticReport(system.static(speed, alpha0_deg), model_labels(system), system.case)
