"""The typed results of harmonic balance: the harmonic-count check, the forced periodic
curve, the LCO branch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import Outcome
from ...results import describes
from ...results import provenance
# ----------------------------------------------------------------------------- results

def _frozen(a) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class HarmonicConvergence:
    """How the number of harmonics H was chosen, at the largest response of the curve.

    Attributes
    ----------
    harmonics : the H used
    frequency_hz : where the check was made (the point of largest tip RMS)
    rms_change : |RMS(H + 2) / RMS(H) - 1| there
    top_energy_fraction : share of the tip-deflection signal energy (sum_k |tip . Q_k|^2,
        k >= 1) in harmonics H - 1 and H
    rms_tol, energy_tol : the criterion; converged : both held
    history : ((H, rms_change, top_energy_fraction), ...) for every H tried
    """

    harmonics: int
    frequency_hz: float
    rms_change: float
    top_energy_fraction: float
    rms_tol: float
    energy_tol: float
    converged: bool
    history: tuple

    def to_dict(self) -> dict:
        """The JSON form (``rms_change`` None where the H + 2 solve did not converge)."""
        return {"harmonics": self.harmonics, "frequency_hz": self.frequency_hz,
                "rms_change": None if np.isnan(self.rms_change) else self.rms_change,
                "top_energy_fraction": self.top_energy_fraction,
                "rms_tol": self.rms_tol, "energy_tol": self.energy_tol,
                "converged": self.converged,
                "history": [{"harmonics": h, "rms_change": r, "top_energy_fraction": e}
                            for h, r, e in self.history]}


@dataclass(frozen=True, eq=False)
class PeriodicCurve(Outcome):
    """Frequency-response curve of the periodic gust response, in continuation order.

    Attributes
    ----------
    method : ``"hb"``
    harmonics : number of harmonics H
    speed (m/s), alpha0_deg, amplitude_deg : the condition
    frequency_hz : (n_points,) gust frequency of each point (a frequency can repeat on
        several branches)
    rms_deflection_over_thickness : (n_points,) tip RMS about the mean over h
    mean_deflection : (n_points,) m, mean tip deflection
    stable : (n_points,) bool, from the Floquet multipliers (:mod:`.floquet`, by
        ``stability_method``); ``to_dict`` gives None for every point when
        ``stability_computed`` is False
    max_multiplier : (n_points,) largest |mu| per step (stable below 1; NaN where not
        evaluated, see ``floquet.stability_along``)
    stability_computed : whether the stability was computed
    stability_method : "monodromy" (the product of the step Jacobians) or "hill"
    coefficients : (n_points, 2H + 1, n) real harmonic coefficients of q
    folds : ((frequency_hz, rms_deflection_over_thickness), ...) located folds
    peak_frequency_hz : frequency of the largest RMS on the curve
    convergence : how H was chosen
    message : "completed", or where and why the continuation stopped and what to try
    completed : the curve reached the end of its frequency range (``status``
        "completed"); False: it holds the points it reached (``status`` "stopped")
    steps : continuation steps taken (over every H tried)
    warnings : where the curve leaves what the method verifies (the harmonic criterion
        not met or not checked)
    """

    method: str
    harmonics: int
    speed: float
    alpha0_deg: float
    amplitude_deg: float
    frequency_hz: np.ndarray
    rms_deflection_over_thickness: np.ndarray
    mean_deflection: np.ndarray
    stable: np.ndarray
    max_multiplier: np.ndarray
    coefficients: np.ndarray
    folds: tuple
    peak_frequency_hz: float
    convergence: HarmonicConvergence
    message: str
    stability_computed: bool = True
    labels: object = None  # ModelLabels of the system that produced it
    case: object = None  # the case of that system
    completed: bool = True
    steps: int = 0
    warnings: tuple = ()
    stability_method: str = "monodromy"

    @property
    def status(self) -> str:
        """"completed", or "stopped" when the continuation stopped short of the range's end
        (the failure contract of :mod:`aeroplate.errors`)."""
        return "completed" if self.completed else "stopped"

    @property
    def harmonics_converged(self) -> bool:
        """Whether the harmonic criterion held (checked) at the curve's peak."""
        return bool(self.convergence.converged)

    @describes()
    def to_xarray(self):
        """The curve as a Dataset over its points in continuation order (NetCDF-ready), with
        the case TOML and the package version attached (when the case is known)."""
        import xarray as xr
        ds = xr.Dataset(
            {"frequency": ("point", self.frequency_hz, {"units": "Hz"}),
             "rms_deflection_over_thickness": ("point", self.rms_deflection_over_thickness),
             "mean_deflection": ("point", self.mean_deflection, {"units": "m"}),
             "stable": ("point", self.stable.astype(int) if self.stability_computed
                        else np.full(self.frequency_hz.shape, -1)),
             "max_multiplier": ("point", self.max_multiplier)},
            attrs={"method": self.method, "harmonics": int(self.harmonics),
                   "speed_m_s": float(self.speed), "alpha0_deg": float(self.alpha0_deg),
                   "gust_amplitude_deg": float(self.amplitude_deg),
                   "peak_frequency_hz": float(self.peak_frequency_hz),
                   "folds_hz": ", ".join(f"{f:.4f}" for f, _ in self.folds),
                   "message": self.message, "completed": int(self.completed),
                   "harmonics_converged": int(self.harmonics_converged),
                   "steps": int(self.steps),
                   "stability_method": self.stability_method if self.stability_computed
                   else "not computed"})
        if self.case is not None:
            ds.attrs.update(provenance(self.case, self.labels))
        if self.warnings:
            ds.attrs["warnings"] = "\n".join(
                [w for w in [ds.attrs.get("warnings")] if w] + list(self.warnings))
        return ds

    def to_dict(self) -> dict:
        """The JSON form, with the labels of the model that produced it (its ``warnings``
        the model's and the curve's)."""
        out = self._plain_dict()
        labels = {} if self.labels is None else self.labels.to_dict()
        warnings = list(labels.get("warnings", ())) + list(self.warnings)
        return out | labels | {"warnings": warnings}

    def _plain_dict(self) -> dict:
        known = self.stability_computed
        return {"method": self.method, "status": self.status, "completed": self.completed,
                "message": self.message, "harmonics": int(self.harmonics),
                "harmonics_converged": self.harmonics_converged, "steps": int(self.steps),
                "stability_method": self.stability_method if known else None,
                "convergence": self.convergence.to_dict(),
                "points": [{"frequency_hz": float(f), "rms_deflection_over_thickness": float(r),
                            "stable": bool(s) if known else None}
                           for f, r, s in zip(self.frequency_hz,
                                              self.rms_deflection_over_thickness, self.stable)],
                "folds": [{"frequency_hz": float(f), "rms_deflection_over_thickness": float(r)}
                          for f, r in self.folds],
                "peak_frequency_hz": float(self.peak_frequency_hz)}


@dataclass(frozen=True, eq=False)
class LcoBranch:
    """Limit-cycle branch in airspeed from the flutter onset (Neimark-Sacker point).

    Attributes
    ----------
    harmonics, alpha0_deg
    onset_speed, onset_frequency_hz : where the linearized eigenvalue crosses |z| = 1
    speed : (n_points,) m/s; rms_deflection_over_thickness, mean_deflection (m),
    frequency_hz, stable, max_multiplier : per point, in continuation order
    coefficients : (n_points, 2H + 1, n)
    folds : ((speed, rms_deflection_over_thickness), ...)
    message : why the continuation stopped
    stability_computed : whether the stability was computed
    stability_method : "monodromy" (the product of the step Jacobians) or "hill"
    """

    method: str
    harmonics: int
    alpha0_deg: float
    onset_speed: float
    onset_frequency_hz: float
    speed: np.ndarray
    rms_deflection_over_thickness: np.ndarray
    mean_deflection: np.ndarray
    frequency_hz: np.ndarray
    stable: np.ndarray
    max_multiplier: np.ndarray
    coefficients: np.ndarray
    folds: tuple
    message: str
    stability_computed: bool = True
    labels: object = None  # ModelLabels of the system that produced it
    case: object = None  # the case of that system
    stability_method: str = "monodromy"

    @describes()
    def to_xarray(self):
        """The branch as a Dataset over its points in continuation order (NetCDF-ready),
        with the case TOML and the package version attached (when the case is known).
        ``stable`` is 1 / 0, or -1 everywhere when the stability was not computed."""
        import xarray as xr
        ds = xr.Dataset(
            {"speed": ("point", self.speed, {"units": "m/s"}),
             "frequency": ("point", self.frequency_hz, {"units": "Hz"}),
             "rms_deflection_over_thickness": ("point", self.rms_deflection_over_thickness),
             "mean_deflection": ("point", self.mean_deflection, {"units": "m"}),
             "stable": ("point", self.stable.astype(int) if self.stability_computed
                        else np.full(self.speed.shape, -1)),
             "max_multiplier": ("point", self.max_multiplier)},
            attrs={"method": self.method, "harmonics": int(self.harmonics),
                   "alpha0_deg": float(self.alpha0_deg),
                   "onset_speed_m_s": float(self.onset_speed),
                   "onset_frequency_hz": float(self.onset_frequency_hz),
                   "folds_m_s": ", ".join(f"{u:.4f}" for u, _ in self.folds),
                   "message": self.message,
                   "stability_method": self.stability_method if self.stability_computed
                   else "not computed"})
        if self.case is not None:
            ds.attrs.update(provenance(self.case, self.labels))
        return ds

    def to_dict(self) -> dict:
        """The JSON form, with the labels of the model that produced it."""
        out = self._plain_dict()
        return out | ({} if self.labels is None else self.labels.to_dict())

    def _plain_dict(self) -> dict:
        known = self.stability_computed
        return {"method": self.method, "harmonics": int(self.harmonics),
                "alpha0_deg": float(self.alpha0_deg),
                "onset_speed_m_s": float(self.onset_speed),
                "onset_frequency_hz": float(self.onset_frequency_hz),
                "stability_method": self.stability_method if known else None,
                "points": [{"speed_m_s": float(u), "rms_deflection_over_thickness": float(r),
                            "frequency_hz": float(f), "stable": bool(s) if known else None}
                           for u, r, f, s in zip(self.speed, self.rms_deflection_over_thickness,
                                                 self.frequency_hz, self.stable)],
                "folds": [{"speed_m_s": float(u), "rms_deflection_over_thickness": float(r)}
                          for u, r in self.folds]}
