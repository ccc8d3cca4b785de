"""Stability of the linearized system about the static equilibrium, and flutter boundaries.

About the static equilibrium q_s at (U, alpha0) the coupled step is linear,
x' = Phi x (the reference work's "dynamic perturbation"; tangent stiffness of
F_N at q_s).  The system is stable while every eigenvalue has |z| < 1; an
eigenvalue z has frequency |arg z| / (2 pi dt) and damping ratio
-ln|z| / sqrt(ln|z|^2 + arg z^2).

A boundary is where the largest |z| crosses 1 as U grows: "onset" (becomes
unstable) or "recovery" (becomes stable again), located by bisection.  The
critical eigenvector's structural part gives the modal participation (share of
the modal energy omega_k^2 |q_k|^2 + |v_k|^2).  The time step dt = dx / U
compresses frequencies towards U / (2 dx) and resolves mode k only for f_k well
below U / (pi dx) (docs/limits.md).  A boundary is flagged unresolved when one of its
dominant modes has omega_k dt >= 1 (f_k >= U / (2 pi dx)): such branches move
with the grid and are discretization artifacts until a km study says otherwise.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..results import describes
from ..aeroelastic import CoupledSystem, StaticEquilibrium
from ..aeroelastic.statics import continued_static
from ..conventions import richardson_two_grids
from ..errors import ConvergenceError
from ..results import ModelLabels, labelled as _labelled, model_labels, provenance
from .branches import BranchScan, dominant_modes, track_branches
from ..runtime import blas_limited


@dataclass(frozen=True)
class StabilityPoint:
    """Linear stability at one (U, alpha0).

    Attributes
    ----------
    max_abs_eigenvalue : largest |z|
    critical_frequency_hz : frequency of that eigenvalue
    critical_damping_ratio : its equivalent continuous-time damping ratio
    participation : (n_modes,) modal energy shares of its eigenvector
    dominant_modes : natural modes (1-based) with at least 15 % of the energy
    resolved_frequency_hz : U / (pi dx), below which modes are resolved by dt
    eigenvalues : all z of the linearized step
    all_participation : (n_eigenvalues, n_modes) modal energy shares of every eigenvector
    """

    speed: float
    alpha0_deg: float
    stable: bool
    max_abs_eigenvalue: float
    critical_frequency_hz: float
    critical_damping_ratio: float
    participation: np.ndarray
    dominant_modes: tuple[int, ...]
    resolved_frequency_hz: float
    dominant_modes_resolved: bool
    eigenvalues: np.ndarray
    all_participation: np.ndarray
    static: StaticEquilibrium
    dt: float
    labels: ModelLabels | None = None
    case: object = None

    @describes(frequency=("Hz", "frequency of the eigenvalue"))
    def to_xarray(self):
        """Every eigenvalue of the linearized step with its frequency, damping and modal
        energy shares (the model labels, the case TOML and the version attached when the
        point was computed with its labels, as ``Model.stability`` does)."""
        import xarray as xr
        z = self.eigenvalues
        lnr, ang = np.log(np.abs(z)), np.abs(np.angle(z))
        with np.errstate(invalid="ignore", divide="ignore"):
            zeta = -lnr / np.hypot(lnr, ang)
        if self.case is not None:
            attrs = provenance(self.case, self.labels)
        elif self.labels is not None:
            attrs = {"aero": self.labels.aero, "condensation": self.labels.condensation,
                     "package_version": self.labels.package_version}
        else:
            attrs = {}
        return xr.Dataset(
            {"eigenvalue_real": ("eigenvalue", z.real), "eigenvalue_imag": ("eigenvalue", z.imag),
             "frequency": ("eigenvalue", self.frequencies_hz(), {"units": "Hz"}),
             "damping_ratio": ("eigenvalue", zeta),
             "participation": (("eigenvalue", "mode"), self.all_participation)},
            coords={"mode": np.arange(1, self.all_participation.shape[1] + 1)},
            attrs={"speed_m_s": self.speed, "alpha0_deg": self.alpha0_deg,
                   "stable": int(self.stable), "time_step_s": self.dt, **attrs})

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate stability --json``)."""
        out = {"speed_m_s": self.speed, "alpha0_deg": self.alpha0_deg, "stable": self.stable,
               "max_abs_eigenvalue": self.max_abs_eigenvalue,
               "critical_frequency_hz": self.critical_frequency_hz,
               "critical_damping_ratio": self.critical_damping_ratio,
               "dominant_modes": list(self.dominant_modes),
               "participation": [float(v) for v in self.participation],
               "time_step_resolves_dominant_modes": self.dominant_modes_resolved,
               "time_step_s": self.dt, "resolved_below_hz": 0.5 * self.resolved_frequency_hz,
               "static_tip_deflection_over_thickness": self.static.tip_deflection_over_thickness}
        return out | ({} if self.labels is None else self.labels.to_dict())

    def frequencies_hz(self) -> np.ndarray:
        return np.abs(np.angle(self.eigenvalues)) / (2 * np.pi * self.dt)

    def unstable(self) -> list[int]:
        """Indices of eigenvalues outside the unit circle (one per conjugate pair)."""
        z = self.eigenvalues
        return [int(i) for i in np.flatnonzero((np.abs(z) >= 1.0) & (z.imag >= 0.0))]

    def largest_near(self, frequency_hz: float) -> int:
        """Index of the largest |z| (Im z >= 0) within 15 % (at least 3 Hz) of a frequency."""
        f = self.frequencies_hz()
        window = max(0.15 * frequency_hz, 3.0)
        cand = np.flatnonzero((np.abs(f - frequency_hz) <= window) & (self.eigenvalues.imag >= 0))
        if cand.size == 0:
            return int(np.argmin(np.abs(f - frequency_hz)))
        return int(cand[np.argmax(np.abs(self.eigenvalues[cand]))])


def _participation(system: CoupledSystem, vecs: np.ndarray) -> np.ndarray:
    """Modal energy shares (columns of vecs: eigenvectors), shape (n_vectors, n_modes)."""
    n = system.n_modes
    m = system.aero.n_states
    v, q = vecs[m:m + n], vecs[m + n:]
    e = (np.abs(system.structure.omega[:, None] * q) ** 2 + np.abs(v) ** 2).T
    return e / np.maximum(e.sum(axis=1, keepdims=True), 1e-300)


def _dominant(part: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) + 1 for i in np.argsort(-part) if part[i] >= 0.15)


@blas_limited
def stability(system: CoupledSystem, speed: float, alpha0_deg: float,
              static: StaticEquilibrium | None = None, labelled: bool = False) -> StabilityPoint:
    """Eigenvalues of the step linearized about the static equilibrium at (U, alpha0).

    ``labelled`` attaches the model labels (for a result that is reported alone).
    """
    eq = static if static is not None else system.static(speed, alpha0_deg)
    Phi = system.transition_matrix(speed, eq.q)
    z, V = np.linalg.eig(Phi)
    k = int(np.argmax(np.abs(z)))
    dt = system.blocks(speed).dt
    zk = z[k]
    lnr, ang = np.log(abs(zk)), abs(np.angle(zk))
    parts = _participation(system, V)
    part = parts[k]
    dominant = _dominant(part)
    f_res = speed / (np.pi * system.lattice.layout.dx)
    resolved = _resolved(system, dominant, f_res)
    point = StabilityPoint(
        speed=float(speed), alpha0_deg=float(alpha0_deg), stable=bool(abs(zk) < 1.0),
        max_abs_eigenvalue=float(abs(zk)), critical_frequency_hz=float(ang / (2 * np.pi * dt)),
        critical_damping_ratio=float(-lnr / np.hypot(lnr, ang)) if abs(zk) > 0 else 1.0,
        participation=part, dominant_modes=dominant, resolved_frequency_hz=float(f_res),
        dominant_modes_resolved=resolved, eigenvalues=z, all_participation=parts, static=eq,
        dt=dt)
    return _labelled(system, point) if labelled else point


def _resolved(system: CoupledSystem, dominant: tuple[int, ...], f_res: float) -> bool:
    """All dominant modes have omega dt < 1, i.e. f < U / (2 pi dx) = f_res / 2."""
    return bool(all(system.structure.frequencies_hz[i - 1] < 0.5 * f_res for i in dominant))


@dataclass(frozen=True)
class Boundary:
    """A crossing of |z| = 1 in airspeed at fixed alpha0."""

    alpha0_deg: float
    speed: float
    frequency_hz: float
    kind: str  # "onset" or "recovery"
    dominant_modes: tuple[int, ...]
    participation: np.ndarray
    branch: str  # "modes 1-3", "modes 4-6" or "modes 7+"
    dominant_modes_resolved: bool

    def to_dict(self) -> dict:
        return {"speed_m_s": self.speed, "frequency_hz": self.frequency_hz, "kind": self.kind,
                "dominant_modes": list(self.dominant_modes), "branch": self.branch,
                "participation": [float(v) for v in self.participation],
                "time_step_resolves_dominant_modes": self.dominant_modes_resolved}


@dataclass(frozen=True)
class StabilityScan:
    """max |z| and the critical frequency over a list of speeds at one alpha0."""

    alpha0_deg: float
    speeds: np.ndarray
    max_abs_eigenvalue: np.ndarray
    critical_frequency_hz: np.ndarray
    boundaries: tuple[Boundary, ...]
    failed_from_speed: float | None  # static equilibrium lost (divergence) from here on
    aero: str


def _branch(dominant: tuple[int, ...]) -> str:
    lead = dominant[0] if dominant else 0
    if lead <= 3:
        return "modes 1-3"
    if lead <= 6:
        return "modes 4-6"
    return "modes 7+"


@blas_limited
def flutter_scan(system: CoupledSystem, alpha0_deg: float, speeds,
                 refine_tol: float = 0.01) -> StabilityScan:
    """Scan speeds (ascending, m/s), then locate each |z| = 1 crossing by bisection.

    The static equilibrium is continued in U from one speed to the next.  If it is
    lost (static divergence, no convergence) the scan stops there and says so.
    """
    speeds = np.asarray(sorted(float(u) for u in speeds))
    rho, freq, points = [], [], []
    q_prev = None
    failed = None
    for U in speeds:
        try:
            eq = continued_static(system, U, alpha0_deg, q_prev)
        except ConvergenceError:
            failed = float(U)
            break
        q_prev = eq.q
        p = stability(system, U, alpha0_deg, eq)
        points.append(p)
        rho.append(p.max_abs_eigenvalue)
        freq.append(p.critical_frequency_hz)
    rho_a = np.array(rho)
    out: list[Boundary] = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        fa, fb = a.frequencies_hz(), b.frequencies_hz()
        ua, ub = a.unstable(), b.unstable()
        events = [("onset", fb[j]) for j in ub if not any(_same(fb[j], fa[k]) for k in ua)]
        events += [("recovery", fa[j]) for j in ua if not any(_same(fa[j], fb[k]) for k in ub)]
        unique: list[tuple[str, float]] = []
        for kind, f0 in events:  # two eigenvalues of one branch cross together: count once
            if not any(k == kind and _same(f0, f1) for k, f1 in unique):
                unique.append((kind, f0))
        for kind, f0 in unique:
            out.append(_refine(system, alpha0_deg, a, b, kind, f0, refine_tol))
    out.sort(key=lambda bd: bd.speed)
    return StabilityScan(float(alpha0_deg), speeds[:len(points)], rho_a, np.array(freq),
                         tuple(out), failed, system.aero.describe())


def _same(f1: float, f2: float) -> bool:
    return abs(f1 - f2) <= max(0.15 * max(f1, f2), 3.0)


def _refine(system: CoupledSystem, alpha0_deg: float, lo: StabilityPoint,
            hi: StabilityPoint, kind: str, f0: float, tol: float) -> Boundary:
    """Bisect in U for the branch near frequency f0 crossing |z| = 1."""

    def branch_abs(p: StabilityPoint, f: float) -> tuple[float, int]:
        k = p.largest_near(f)
        return float(abs(p.eigenvalues[k])), k

    f = f0
    r_lo, _ = branch_abs(lo, f)
    r_hi, k_hi = branch_abs(hi, f)
    while hi.speed - lo.speed > tol:
        mid_u = 0.5 * (lo.speed + hi.speed)
        mid = stability(system, mid_u, alpha0_deg,
                        system.static(mid_u, alpha0_deg, q0=lo.static.q))
        r_mid, k_mid = branch_abs(mid, f)
        f = float(mid.frequencies_hz()[k_mid])
        if (r_mid >= 1.0) == (r_lo >= 1.0):
            lo, r_lo = mid, r_mid
        else:
            hi, r_hi, k_hi = mid, r_mid, k_mid
    crit, k = (hi, k_hi) if r_hi >= 1.0 else (lo, branch_abs(lo, f)[1])
    part = crit.all_participation[k]
    dominant = _dominant(part)
    speed = lo.speed + (1.0 - r_lo) * (hi.speed - lo.speed) / (r_hi - r_lo) \
        if r_hi != r_lo else hi.speed
    return Boundary(alpha0_deg=float(alpha0_deg), speed=float(speed),
                    frequency_hz=float(crit.frequencies_hz()[k]), kind=kind,
                    dominant_modes=dominant, participation=part, branch=_branch(dominant),
                    dominant_modes_resolved=_resolved(system, dominant,
                                                      crit.resolved_frequency_hz))


@dataclass(frozen=True)
class GridCheck:
    """A boundary on the case lattice against the same branch on a lattice twice as fine.

    Attributes
    ----------
    boundary : on the case lattice (km)
    fine_speed : the matching boundary's speed on 2 km (None if it is gone there)
    relative_shift : (fine - coarse) / coarse
    grid_converged : shift below the tolerance
    extrapolated_speed : 2 U_fine - U_coarse (first-order Richardson), if matched
    """

    def to_dict(self) -> dict:
        return {"fine_grid_speed_m_s": self.fine_speed, "grid_shift": self.relative_shift,
                "grid_converged": self.grid_converged,
                "extrapolated_speed_m_s": self.extrapolated_speed}

    boundary: Boundary
    fine_speed: float | None
    relative_shift: float | None
    grid_converged: bool
    extrapolated_speed: float | None


@blas_limited
def grid_check(coarse: StabilityScan, fine: StabilityScan, tolerance: float = 0.05,
               ) -> tuple[GridCheck, ...]:
    """Match each coarse boundary to the fine scan (same kind, branch and frequency).

    A boundary absent on the fine grid, or moved by more than ``tolerance``, is a
    discretization artifact until shown otherwise (docs/limits.md).
    """
    out = []
    for b, f in match_boundaries(coarse, fine):
        if f is None:
            out.append(GridCheck(b, None, None, False, None))
            continue
        shift = (f.speed - b.speed) / b.speed
        out.append(GridCheck(b, f.speed, shift, abs(shift) < tolerance,
                             richardson_two_grids(b.speed, f.speed)))
    return tuple(out)


def match_boundaries(reference: StabilityScan, other: StabilityScan,
                     ) -> list[tuple[Boundary, Boundary | None]]:
    """Pair each reference boundary with the nearest one of the same kind, branch and
    frequency (within 15 %) in another scan, or None if it has no counterpart."""
    pairs = []
    for b in reference.boundaries:
        match = [f for f in other.boundaries if f.kind == b.kind and f.branch == b.branch and
                 _same(f.frequency_hz, b.frequency_hz)]
        pairs.append((b, min(match, key=lambda x: abs(x.speed - b.speed)) if match else None))
    return pairs


@dataclass(frozen=True)
class FlutterResult:
    """Flutter scans over airspeed at several angles of attack.

    Attributes
    ----------
    scans : one StabilityScan per alpha0
    speeds : the scanned grid, m/s
    grid_checks : per scan, each boundary against the lattice twice as fine (or None)
    branches : per scan, every tracked eigenvalue branch with its onsets, recoveries and
        artifact verdict (:mod:`aeroplate.analyses.branches`), or None
    labels : the model that produced it
    converged : per scan, each physical onset extrapolated to the grid limit with its
        uncertainty (:mod:`aeroplate.analyses.convergence`), or None
    converged_km : the lattices (km) of that sequence
    """

    scans: tuple[StabilityScan, ...]
    speeds: np.ndarray
    labels: ModelLabels
    grid_checks: tuple[tuple[GridCheck, ...], ...] | None = None
    km: int = 0
    branches: tuple[BranchScan, ...] | None = None
    case: object = None
    converged: tuple | None = None
    converged_km: tuple[int, ...] = ()

    @describes(frequency=("Hz", "frequency of the eigenvalue"))
    def to_xarray(self):
        """The scan as a dataset, with units and long names on every variable and the case
        and version attached: every boundary as a row (alpha0, speed, frequency, kind,
        branch, modes); the largest |z| over (alpha0, speed); and, when the branches were
        tracked, the V-g data of every branch on the scan's speeds (damping ratio,
        frequency, |z|, the leading mode, the artifact verdict)."""
        import xarray as xr
        rows = [(sc.alpha0_deg, b) for sc in self.scans for b in sc.boundaries]
        rho = np.full((len(self.scans), self.speeds.size), np.nan)
        for i, sc in enumerate(self.scans):
            rho[i, :sc.max_abs_eigenvalue.size] = sc.max_abs_eigenvalue

        def col(values, dtype):  # typed also when empty (no boundary at all)
            return np.array(values, dtype=dtype)

        data = {
            "boundary_alpha0_deg": ("boundary", col([r[0] for r in rows], float),
                                    {"units": "deg", "long_name": "steady angle of attack of "
                                     "the boundary"}),
            "boundary_speed": ("boundary", col([r[1].speed for r in rows], float),
                               {"units": "m/s", "long_name": "airspeed of the boundary: an "
                                "eigenvalue crossing |z| = 1"}),
            "boundary_frequency": ("boundary", col([r[1].frequency_hz for r in rows], float),
                                   {"units": "Hz", "long_name": "frequency of the crossing "
                                    "eigenvalue"}),
            "boundary_kind": ("boundary", col([r[1].kind for r in rows], str),
                              {"long_name": "onset (|z| rises through 1) or recovery"}),
            "boundary_branch": ("boundary", col([r[1].branch for r in rows], str),
                                {"long_name": "branch family by the leading natural mode"}),
            "boundary_dominant_modes": ("boundary", col(
                [",".join(map(str, r[1].dominant_modes)) for r in rows], str),
                {"long_name": "natural modes (1-based) with at least 15 % of the energy"}),
            "max_abs_eigenvalue": (("alpha0_deg", "speed"), rho,
                                   {"units": "1", "long_name": "largest |z| of the linearized "
                                    "step (> 1: unstable)"})}
        coords = {"alpha0_deg": ("alpha0_deg", [sc.alpha0_deg for sc in self.scans],
                                 {"units": "deg", "long_name": "steady angle of attack"}),
                  "speed": ("speed", self.speeds, {"units": "m/s", "long_name": "airspeed"})}
        if self.branches is not None:
            data.update(self._vg_variables())
        return xr.Dataset(data, coords=coords, attrs=provenance(self.case, self.labels,
                                                                km=self.km))

    def _vg_variables(self) -> dict:
        """The tracked branches on the scan's speeds: (alpha0, branch, speed) arrays."""
        nb = max((len(b.branches) for b in self.branches), default=0)
        shape = (len(self.branches), nb, self.speeds.size)
        zeta, freq, absz = (np.full(shape, np.nan) for _ in range(3))
        lead = np.full(shape, -1, dtype=np.int16)
        artifact = np.full(shape[:2], -1, dtype=np.int8)
        kind = np.full(shape[:2], "", dtype=object)
        for i, scan in enumerate(self.branches):
            for j, b in enumerate(scan.branches):
                at = {float(u): k for k, u in enumerate(b.speeds)}
                for m, u in enumerate(self.speeds):
                    k = at.get(float(u))
                    if k is None:
                        continue
                    zeta[i, j, m], freq[i, j, m] = b.damping_ratio[k], b.frequency_hz[k]
                    absz[i, j, m] = b.abs_eigenvalue[k]
                    modes = dominant_modes(b.participation[k])
                    lead[i, j, m] = modes[0] if modes else 0
                artifact[i, j] = int(b.artifact)
                kind[i, j] = b.kind
        dims = ("alpha0_deg", "branch", "speed")
        return {
            "branch_damping_ratio": (dims, zeta, {"units": "1", "long_name": "equivalent "
                                                  "damping ratio of the tracked branch "
                                                  "(negative: unstable): V-g"}),
            "branch_frequency": (dims, freq, {"units": "Hz", "long_name": "frequency of the "
                                              "tracked branch: V-f"}),
            "branch_abs_eigenvalue": (dims, absz, {"units": "1", "long_name": "|z| of the "
                                                   "tracked branch"}),
            "branch_lead_mode": (dims, lead, {"units": "1", "long_name": "natural mode "
                                              "(1-based) leading the branch at that speed; "
                                              "-1 not tracked there, 0 none above 15 %"}),
            "branch_artifact": (dims[:2], artifact, {"units": "1", "long_name": "1: the "
                                                     "branch is a discretization artifact, 0 "
                                                     "physical, -1 no such branch"}),
            "branch_kind": (dims[:2], kind.astype(str), {"long_name": "structural (continues "
                                                        "an in-vacuo mode) or aerodynamic"})}

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate flutter --json``)."""
        points = []
        for i, sc in enumerate(self.scans):
            bounds = []
            for j, b in enumerate(sc.boundaries):
                d = b.to_dict()
                if self.grid_checks is not None:
                    d.update(self.grid_checks[i][j].to_dict())
                bounds.append(d)
            point = {"alpha0_deg": sc.alpha0_deg, "boundaries": bounds,
                     "static_lost_from_speed_m_s": sc.failed_from_speed}
            if self.branches is not None:
                tracked = self.branches[i].to_dict()
                point["branches"] = tracked["branches"]
                point["first_physical_onset"] = tracked["first_physical_onset"]
                point["unstable_at_lowest_speed"] = tracked["unstable_at_lowest_speed"]
            if self.converged is not None:
                point["converged"] = [c.to_dict() for c in self.converged[i]]
            points.append(point)
        disc = f"case lattice km={self.km}: boundaries are not grid-converged"
        if self.grid_checks is not None:
            disc += "; grid_shift compares with 2 km"
        if self.converged is not None:
            disc += (f"; 'converged' extrapolates the physical onsets over km = "
                     f"{', '.join(map(str, self.converged_km))} to the grid limit: the numbers "
                     f"to quote")
        return {"points": points, "discretization": disc,
                **({"converged_km": list(self.converged_km)} if self.converged is not None
                   else {}),
                "speeds_m_s": [float(u) for u in self.speeds], **self.labels.to_dict(),
                "note": ("boundaries whose dominant modes are not resolved by the time step "
                         "(omega dt >= 1) move with the grid: treat them as discretization "
                         "artifacts")}


def boundaries_of_branches(scan: BranchScan) -> tuple[Boundary, ...]:
    """Every |z| = 1 crossing of the tracked branches as a Boundary, in order of speed.

    The branches follow each eigenvalue by its mode shape, so a second eigenvalue going
    unstable near the frequency of one that already is (modes 7 and 8 near 90 Hz) has an
    onset of its own, which :func:`flutter_scan`'s matching by frequency misses.
    """
    out = [Boundary(alpha0_deg=float(scan.alpha0_deg), speed=float(c.speed),
                    frequency_hz=float(c.frequency_hz), kind=c.kind,
                    dominant_modes=tuple(c.dominant_modes),
                    participation=np.asarray(c.participation), branch=_branch(c.dominant_modes),
                    dominant_modes_resolved=bool(all(w < 1.0 for w in c.omega_dt)))
           for b in scan.branches for c in b.crossings]
    return tuple(sorted(out, key=lambda bd: bd.speed))


@blas_limited
def flutter_study(system: CoupledSystem, alpha0_deg, speeds, fine_system=None, build=None,
                  track: bool = True, progress=None) -> FlutterResult:
    """Scans at every alpha0 (deg) over ``speeds`` (m/s).

    With ``track`` (the default) the scans' boundaries are the crossings of the tracked
    branches (:func:`boundaries_of_branches`); without, those of :func:`flutter_scan`.
    With ``fine_system`` (the same model on
    :func:`aeroplate.analyses.branches.refined_case`) each boundary is
    matched on the finer lattice.  With ``track`` every eigenvalue branch is followed
    and classified (:func:`aeroplate.analyses.branches.track_branches`, which builds its
    variant lattices with ``build(case) -> Model``); with ``fine_system`` the
    classification includes the refined-lattice check (c).  ``progress(i, n, label)`` is called
    per angle.
    """
    U = np.asarray(speeds, dtype=float)
    from ..inputs import alpha0_deg as checked_alpha0
    alphas = np.array([checked_alpha0(a) for a in np.atleast_1d(np.asarray(alpha0_deg,
                                                                          dtype=object))])
    scans, tracked = [], []
    for i, a in enumerate(alphas):
        if progress is not None:
            progress(i, alphas.size, f"alpha0 = {a:g} deg")
        sc = flutter_scan(system, a, U)
        if track:
            # with a grid check the classification also weighs the onsets on the finer
            # lattice (check (c)); it had ignored the lattice the grid check computed
            tracked.append(track_branches(system, a, U, build=build,
                                          refine=fine_system is not None))
            sc = dataclasses.replace(sc, boundaries=boundaries_of_branches(tracked[-1]))
        scans.append(sc)
    checks = None
    if fine_system is not None:
        fine = []
        for sc in scans:
            f = flutter_scan(fine_system, sc.alpha0_deg, U)
            if track:  # the same kind of boundaries on both lattices
                f = dataclasses.replace(f, boundaries=boundaries_of_branches(
                    track_branches(fine_system, sc.alpha0_deg, U, classify=False)))
            fine.append(f)
        checks = tuple(grid_check(sc, f) for sc, f in zip(scans, fine))
    return FlutterResult(tuple(scans), U, model_labels(system), checks,
                         system.case.lattice.chordwise_elements,
                         tuple(tracked) if track else None, system.case)
