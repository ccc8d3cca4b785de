"""Response to discrete 1-cosine gusts: peak loads through one gust, and the tuned-gust envelope.

The gusts themselves are in :mod:`aeroplate.gusts.design`; this marches them through the
coupled system (docs/design-gusts.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..results import describes
from .._arrays import readonly as _readonly
from ..gusts.design import OneMinusCosine, _number, _positive, one_minus_cosine
from ..errors import CaseError
from ..results import labelled as _labelled, provenance
from .random_response import march, static_root_loads, time_domain_outputs
from ..runtime import blas_limited


# ----------------------------------------------------------------------------- envelope

@dataclass(frozen=True, eq=False)
class GustEnvelope:
    """Peak responses to 1-cosine gusts versus the gust gradient H.

    Attributes
    ----------
    gradients_m : (n,) H evaluated (sorted; the tuned-gust refinement point included)
    velocities_m_s : (n,) U_ds of each gust
    peak_deflection_over_thickness : (n,) max |w_tip - w_static| / h
    peak_root_bending_moment_n_m : (n,) max |M - M_static| about the root axis
    peak_root_shear_n : (n,) max |V - V_static|
    static_deflection_over_thickness, static_root_bending_moment_n_m : at the equilibrium
    tuned_gradient_m : H of the largest peak deflection; tuned_* : its peaks
    tuned_bending_gradient_m : H of the largest peak root bending moment
    peak_gust_angle_deg : (n,) U_ds / U in degrees
    settings : speed, alpha0, design settings, durations
    """

    gradients_m: np.ndarray
    velocities_m_s: np.ndarray
    peak_deflection_over_thickness: np.ndarray
    peak_root_bending_moment_n_m: np.ndarray
    peak_root_shear_n: np.ndarray
    peak_gust_angle_deg: np.ndarray
    static_deflection_over_thickness: float
    static_root_bending_moment_n_m: float
    tuned_gradient_m: float
    tuned_bending_gradient_m: float
    settings: dict = field(default_factory=dict)

    labels: object = None  # ModelLabels of the system that produced it
    case: object = None  # the case of that system
    @property
    def tuned_peak_deflection_over_thickness(self) -> float:
        """The tuned gust's peak tip deflection over h, max |w_tip - w_static| / h."""
        return float(np.max(self.peak_deflection_over_thickness))

    @property
    def tuned_peak_root_bending_moment_n_m(self) -> float:
        """The largest peak root bending moment of the gusts run, N m."""
        return float(np.max(self.peak_root_bending_moment_n_m))

    def to_dict(self) -> dict:
        """The JSON form, with the labels of the model that produced it."""
        out = self._plain_dict()
        return out | ({} if self.labels is None else self.labels.to_dict())

    def _plain_dict(self) -> dict:
        return {"gradients_m": [float(x) for x in self.gradients_m],
                "velocities_m_s": [float(x) for x in self.velocities_m_s],
                "peak_deflection_over_thickness": [float(x) for x in
                                                   self.peak_deflection_over_thickness],
                "peak_root_bending_moment_n_m": [float(x) for x in
                                                 self.peak_root_bending_moment_n_m],
                "peak_root_shear_n": [float(x) for x in self.peak_root_shear_n],
                "peak_gust_angle_deg": [float(x) for x in self.peak_gust_angle_deg],
                "static_deflection_over_thickness": float(self.static_deflection_over_thickness),
                "static_root_bending_moment_n_m": float(self.static_root_bending_moment_n_m),
                "tuned_gradient_m": float(self.tuned_gradient_m),
                "tuned_peak_deflection_over_thickness":
                    self.tuned_peak_deflection_over_thickness,
                "tuned_bending_gradient_m": float(self.tuned_bending_gradient_m),
                "tuned_peak_root_bending_moment_n_m": self.tuned_peak_root_bending_moment_n_m,
                "settings": dict(self.settings)}

    @describes()
    def to_xarray(self):
        import xarray as xr
        H = ("gradient_m", self.gradients_m, {"units": "m"})
        ds = xr.Dataset(
            {"velocity_m_s": ("gradient_m", self.velocities_m_s, {"units": "m/s"}),
             "peak_deflection_over_thickness": ("gradient_m",
                                                self.peak_deflection_over_thickness),
             "peak_root_bending_moment_n_m": ("gradient_m", self.peak_root_bending_moment_n_m,
                                              {"units": "N m"}),
             "peak_root_shear_n": ("gradient_m", self.peak_root_shear_n, {"units": "N"})},
            coords={"gradient_m": H})
        # NetCDF attributes: numbers and text (a bool is written as 0 / 1)
        ds.attrs.update({k: (int(v) if isinstance(v, bool) else
                             v if isinstance(v, (int, float, str)) else str(v))
                         for k, v in self.settings.items()})
        ds.attrs["tuned_gradient_m"] = float(self.tuned_gradient_m)
        if self.case is not None:  # the case TOML and the package version
            ds.attrs.update(provenance(self.case, self.labels))
        return ds


def default_gust_duration_s(system, speed: float, gradient_m: float) -> float:
    """(2 H + c) / U + 3 / f_1: the gust passes the chord, then three periods of mode 1."""
    f1 = float(np.min(system.structure.frequencies_hz))
    return (2 * gradient_m + float(system.lattice.chord)) / speed + 3.0 / f1


@blas_limited
def gust_peaks(system, speed: float, alpha0_deg: float, gust: OneMinusCosine,
               duration: float | None = None, static=None) -> dict:
    """Peak |response - static| of the march through one gust: tip / h, root M and V."""
    U = _positive("speed", speed, " m/s")
    T = default_gust_duration_s(system, U, gust.gradient_m) if duration is None \
        else _positive("duration", duration, " s")
    eq = system.static(U, alpha0_deg) if static is None else static
    dt = system.blocks(U).dt
    n = int(round(T / dt))
    t = np.arange(n + 1) * dt
    wg = gust.normalwash(system.lattice.layout.collocation_x, t, U)
    run = march(system, U, alpha0_deg, n * dt, initial=eq, gust_normalwash=wg)
    out = time_domain_outputs(system, U, alpha0_deg, run, wg)
    h = system.structure.thickness
    M, V = out["root_bending_moment_n_m"], out["root_shear_n"]
    V0, M0 = static_root_loads(system, U, alpha0_deg, eq)
    return {"deflection_over_thickness": float(np.max(np.abs(out["tip_deflection_m"]
                                                             - eq.tip_deflection))) / h,
            "root_bending_moment_n_m": float(np.max(np.abs(M - M0))),
            "root_shear_n": float(np.max(np.abs(V - V0))),
            "static_root_bending_moment_n_m": M0, "duration_s": n * dt}


@blas_limited
def gust_envelope(system, speed: float, alpha0_deg: float, gradients_m,
                  velocity_m_s: float | None = None, design: str | None = None,
                  altitude_m: float | None = None, fg: float | None = None,
                  duration: float | None = None, refine: bool = True,
                  max_gust_angle_deg: float = 10.0) -> GustEnvelope:
    """Peak responses to 1-cosine gusts over gust gradients H, and the tuned gust.

    Each gust is marched through the (nonlinear) ``system`` from the static equilibrium
    at (U, alpha0) with its front at the apex at t = 0.  The tuned gradient is the H of
    the largest peak tip deflection; with ``refine`` one more gust is run at the vertex
    of the parabola through the largest grid value and its neighbours (in log H).

    Parameters
    ----------
    system : the coupled system (nonlinear or not)
    speed : airspeed, m/s
    alpha0_deg : incidence, deg
    gradients_m : H values, m (at least one; the design velocity needs 9 .. 107 m)
    velocity_m_s : U_ds for every H, m/s; or ``design`` with ``altitude_m`` and ``fg``
        (U_ds from the standard, converted to TAS at the case's air density)
    design : the standard whose design gust velocity to use (instead of ``velocity_m_s``)
    altitude_m : the altitude of that design velocity, m
    fg : the standard's flight profile alleviation factor, 0 < fg <= 1
    duration : march length per gust, s (default :func:`default_gust_duration_s`)
    max_gust_angle_deg : largest peak gust angle U_ds / U accepted (deg): the lattice is
        linear in the gust angle and the package's small-angle limit is 10 deg
        (docs/cli.md); a CS-25 design gust at a small wing's airspeed exceeds it by far
    refine : run one more gust at the parabolic vertex of the largest peak (in log H)
    """
    U = _positive("speed", speed, " m/s")
    a0 = _number("alpha0_deg", alpha0_deg, " deg")
    H = np.atleast_1d(np.asarray(gradients_m, dtype=float))
    if H.ndim != 1 or H.size < 1 or not np.all(np.isfinite(H)) or np.any(H <= 0):
        raise CaseError(f"gradients_m must be one or more positive gust gradients in m; "
                        f"got {gradients_m!r}")
    H = np.unique(H)
    rho = system.case.air.density

    def make(h):
        return one_minus_cosine(h, velocity_m_s=velocity_m_s, design=design,
                                altitude_m=altitude_m, fg=fg, speed=U,
                                air_density=rho if design is not None else None)

    gusts = [make(h) for h in H]  # validates every input before any march
    limit = _positive("max_gust_angle_deg", max_gust_angle_deg, " deg")
    worst = max(gusts, key=lambda g: abs(g.velocity_m_s))
    if worst.peak_angle_deg(U) > limit:
        raise CaseError(
            f"the gust of gradient {worst.gradient_m:g} m has U_ds = {worst.velocity_m_s:.3g} m/s, "
            f"a peak gust angle U_ds / U = {worst.peak_angle_deg(U):.3g} deg at U = {U:g} m/s, "
            f"beyond max_gust_angle_deg = {limit:g} deg (small-angle model); give a smaller "
            "velocity_m_s, a smaller fg, or a higher speed")
    eq = system.static(U, a0)
    peaks = [gust_peaks(system, U, a0, g, duration, eq) for g in gusts]
    if refine and H.size >= 3:
        d = np.array([p["deflection_over_thickness"] for p in peaks])
        k = int(np.argmax(d))
        if 0 < k < H.size - 1:
            x = np.log(H[k - 1:k + 2])
            c = np.polyfit(x, d[k - 1:k + 2], 2)
            if c[0] < 0:
                h_new = float(np.exp(-c[1] / (2 * c[0])))
                # skip a vertex within 2 % of a grid point: it would repeat that gust
                if H[k - 1] < h_new < H[k + 1] and np.min(np.abs(np.log(H / h_new))) > 0.02:
                    g = make(h_new)
                    gusts.append(g)
                    peaks.append(gust_peaks(system, U, a0, g, duration, eq))
                    H = np.append(H, h_new)
    order = np.argsort(H)
    H = H[order]
    gusts = [gusts[i] for i in order]
    peaks = [peaks[i] for i in order]
    d = np.array([p["deflection_over_thickness"] for p in peaks])
    M = np.array([p["root_bending_moment_n_m"] for p in peaks])
    V = np.array([p["root_shear_n"] for p in peaks])
    h = system.structure.thickness
    return _labelled(system, GustEnvelope(
        gradients_m=_readonly(H), velocities_m_s=_readonly([g.velocity_m_s for g in gusts]),
        peak_deflection_over_thickness=_readonly(d), peak_root_bending_moment_n_m=_readonly(M),
        peak_root_shear_n=_readonly(V),
        peak_gust_angle_deg=_readonly([g.peak_angle_deg(U) for g in gusts]),
        static_deflection_over_thickness=float(eq.tip_deflection) / h,
        static_root_bending_moment_n_m=peaks[0]["static_root_bending_moment_n_m"],
        tuned_gradient_m=float(H[int(np.argmax(d))]),
        tuned_bending_gradient_m=float(H[int(np.argmax(M))]),
        settings={"speed_m_s": U, "alpha0_deg": a0, "design": design, "altitude_m": altitude_m,
                  "fg": fg, "velocity_m_s": velocity_m_s, "nonlinear": bool(system.nonlinear),
                  "aero": system.aero.describe(), "refined": bool(refine),
                  "durations_s": [p["duration_s"] for p in peaks]}))
