"""Flutter branches: every aeroelastic eigenvalue followed in airspeed, artifacts named.

About the static equilibrium q_s(U, alpha0) the coupled step is linear,
x' = Phi(U) x with x = [aero state; v; q].  An eigenvalue z (one per conjugate
pair, Im z >= 0) has the frequency |arg z| / (2 pi dt) and the damping ratio
-ln|z| / sqrt(ln|z|^2 + arg z^2); it is unstable for |z| >= 1.

Tracking (docs/flutter-branches.md).  At the lowest speed the tracked set is
the n_modes eigenvalues that continue the structural eigenvalues (those of the
[v; q] block of Phi, matched by modal assurance), and any other eigenvalue that
reaches |z| > ``TRACK_RADIUS`` at some speed starts a branch there (the far-wake
relaxation cluster sits at |z| = beta = 0.995 for every U, is degenerate and
never crosses; it is left out by that radius).  From one speed to the next each
branch is matched to one eigenvalue by solving an assignment problem
(``scipy.optimize.linear_sum_assignment``) on the cost

    (1 - MAC) + 0.5 min(|z - z_pred| / scale, 4),

MAC the modal assurance of the energy-weighted structural part [v; omega q] of
the eigenvectors and z_pred the eigenvalue predicted by linear extrapolation
of s = ln z / dt from the previous two speeds.  A match is ambiguous when its
MAC is below ``AMBIGUOUS_MAC`` or a second candidate costs less than
``AMBIGUOUS_MARGIN`` more; for branches near the unit circle (|z| > 0.97) the
step is then halved (a speed inserted) down to 1/16 of the grid step.  Onsets
and recoveries are located by bisection on the branch itself.

Artifacts (docs/flutter-branches.md).  Each onset is judged on (a) resolution:
omega_k dt = omega_k dx / U of its dominant modes (the trapezoidal step
resolves a mode only for omega dt well below 1, f < U / (2 pi dx)); (b) the
load point: the same lattice with the loads moved between the quarter-chord and
the element centre, where a physical boundary moves by a few percent and the
reference-grid artifact disappears; (c) optionally a lattice twice as fine.
Points against the onset (unresolved 1; a boundary that disappears 2, that moves
by more than 30 % 1) decide the verdict (see :func:`_verdict`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import CaseError, ConvergenceError
from ..runtime import blas_limited

TRACK_RADIUS = 0.999        # an untracked eigenvalue beyond this |z| starts a branch
REFINE_RADIUS = 0.97        # ambiguity is resolved (speeds inserted) only for |z| above this
AMBIGUOUS_MAC = 0.6         # a best match below this MAC is ambiguous
AMBIGUOUS_MARGIN = 0.15     # ... and so is a runner-up within this cost of the best
MAX_HALVINGS = 4            # the grid step is halved at most this often (1/16)
DOMINANT_SHARE = 0.15       # a mode with at least this modal-energy share is dominant
LOAD_POINT_SHIFT = 0.30     # a boundary moving by more than this is load-point sensitive
REFINED_SHIFT = 0.30        # ... and on the lattice twice as fine
SEARCH_RATIO = 1.12         # the checks follow the branch in steps of 12 % in U ...
SEARCH_SPAN = 3.0           # ... over U_c / 3 ... 3 U_c


# -- system access (public API only) ------------------------------------------------------

def aero_kind(system) -> str:
    """``"rom"`` or ``"full"``: the aerodynamic order of a system (a ROM has a rule)."""
    kind = getattr(system.aero, "kind", None)  # test doubles may state it
    return kind if kind is not None else ("rom" if hasattr(system.aero, "rule") else "full")


def variant_system(system, case, build: Callable):
    """The same kind of system (aero order, ROM rule and R_a, nonlinearity) for another case.

    ``build(case)`` returns the model of a case (:func:`aeroplate.model.build`, memoized
    by the caller so that a scan over several alpha0 builds each variant once).
    """
    a, kind = system.aero, aero_kind(system)
    kwargs = {} if kind == "full" else {"rule": a.rule, "n_aero_modes": int(a.n_modes)}
    return build(case).system(kind, nonlinear=bool(system.nonlinear), **kwargs)


def refined_case(case, factor: int = 2):
    """The case on a lattice ``factor`` times as fine (km, kn and kmm scaled alike)."""
    st = case.lattice
    return dataclasses.replace(case, lattice=dataclasses.replace(
        st, chordwise_elements=factor * st.chordwise_elements,
        spanwise_elements=factor * st.spanwise_elements, total_rows=factor * st.total_rows))


def other_load_point_case(case):
    """The case with the loads moved between the quarter-chord and the element centre."""
    other = "centre" if case.lattice.load_point == "quarter-chord" else "quarter-chord"
    return dataclasses.replace(case, lattice=dataclasses.replace(case.lattice, load_point=other))


# -- one speed ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Spectrum:
    """Eigenvalues of the linearized step at one speed, one per conjugate pair.

    Attributes
    ----------
    speed : m/s
    dt : time step, s
    q_static : (n,) the equilibrium linearized about
    z : (k,) eigenvalues with Im z >= 0
    shape : (2 n, k) energy-weighted structural parts [v; omega q], unit columns
    participation : (k, n) modal energy shares omega_i^2 |q_i|^2 + |v_i|^2 (rows sum to 1)
    """

    speed: float
    dt: float
    q_static: np.ndarray
    z: np.ndarray
    shape: np.ndarray
    participation: np.ndarray


def _arnoldi_count(system) -> int:
    # structural pairs, the far-wake cluster (one per strip) and a margin of other modes
    return 2 * system.n_modes + int(system.lattice.layout.n_strips) + 16


def spectrum(system, speed: float, q_static: np.ndarray, solver: str = "auto") -> Spectrum:
    """Eigen-decomposition of Phi(U) about q_static, reduced to one eigenvalue per pair.

    Parameters
    ----------
    system : the coupled system
    speed : airspeed, m/s
    q_static : (n,) modal coordinates of the static equilibrium linearized about
    solver : ``"dense"`` (LAPACK, every eigenvalue), ``"arnoldi"`` (the largest-|z|
        eigenvalues by implicitly restarted Arnoldi on Phi, for the full order) or
        ``"auto"`` (dense for the ROM, Arnoldi for the full order)
    """
    Phi = system.transition_matrix(speed, q_static)
    if solver == "auto":
        solver = "arnoldi" if aero_kind(system) == "full" else "dense"
    if solver == "dense":
        z, X = np.linalg.eig(Phi)
    elif solver == "arnoldi":
        from scipy.sparse.linalg import ArpackNoConvergence, eigs
        k = min(_arnoldi_count(system), Phi.shape[0] - 2)
        try:
            # a fixed start vector (ARPACK's default is random): the same scan twice gives
            # the same eigenvalues
            v0 = np.random.default_rng(0).uniform(0.5, 1.5, Phi.shape[0])
            z, X = eigs(Phi, k=k, which="LM", tol=1e-10, v0=v0)
        except ArpackNoConvergence:  # rare; the dense solve is exact, only slower
            z, X = np.linalg.eig(Phi)
    else:
        raise CaseError(f"solver must be 'auto', 'dense' or 'arnoldi'; got {solver!r}")
    keep = z.imag >= 0.0
    z, X = z[keep], X[:, keep]
    m, n = system.aero.n_states, system.n_modes
    omega = np.asarray(system.structure.omega)
    v, q = X[m:m + n], X[m + n:]
    Y = np.vstack([v, omega[:, None] * q])
    norm = np.linalg.norm(Y, axis=0)
    Y = Y / np.maximum(norm, 1e-300)
    e = (np.abs(omega[:, None] * q) ** 2 + np.abs(v) ** 2).T
    part = e / np.maximum(e.sum(axis=1, keepdims=True), 1e-300)
    return Spectrum(float(speed), float(system.blocks(speed).dt), np.asarray(q_static), z, Y,
                    part)


def _mac(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Modal assurance between the unit columns of A and of B."""
    return np.abs(A.conj().T @ B) ** 2


def _predict(zs: list[complex], dts: list[float], us: list[float], u: float, dt: float):
    """Eigenvalue at u from the last two points, linear in s = ln z / dt."""
    if len(zs) == 1:
        return zs[-1] ** (dt / dts[-1])  # same continuous-time s
    s1, s0 = np.log(zs[-1]) / dts[-1], np.log(zs[-2]) / dts[-2]
    s = s1 + (s1 - s0) * (u - us[-1]) / (us[-1] - us[-2])
    return complex(np.exp(s * dt))


def dominant_modes(participation: np.ndarray) -> tuple[int, ...]:
    """Natural modes (1-based, largest first) with at least 15 % of the modal energy."""
    p = np.asarray(participation)
    return tuple(int(i) + 1 for i in np.argsort(-p) if p[i] >= DOMINANT_SHARE)


# -- tracking -----------------------------------------------------------------------------

@dataclass
class _Track:
    speeds: list = field(default_factory=list)
    z: list = field(default_factory=list)
    dt: list = field(default_factory=list)
    shape: list = field(default_factory=list)
    part: list = field(default_factory=list)
    q: list = field(default_factory=list)
    ambiguous: list = field(default_factory=list)
    born: bool = False

    def add(self, sp: Spectrum, j: int, ambiguous: bool = False):
        self.speeds.append(sp.speed)
        self.z.append(complex(sp.z[j]))
        self.dt.append(sp.dt)
        self.shape.append(sp.shape[:, j].copy())
        self.part.append(sp.participation[j].copy())
        self.q.append(sp.q_static)
        self.ambiguous.append(bool(ambiguous))


def _cost(tracks: list[_Track], sp: Spectrum) -> tuple[np.ndarray, np.ndarray]:
    """Assignment cost (tracks x candidates) and the MAC matrix."""
    if not tracks:
        return np.zeros((0, sp.z.size)), np.zeros((0, sp.z.size))
    Y = np.column_stack([t.shape[-1] for t in tracks])
    M = _mac(Y, sp.shape)
    zp = np.array([_predict(t.z[-2:], t.dt[-2:], t.speeds[-2:], sp.speed, sp.dt)
                   for t in tracks])
    step = np.array([abs(t.z[-1] - t.z[-2]) if len(t.z) > 1 else 0.0 for t in tracks])
    scale = np.maximum(step, 0.02)[:, None]
    C = (1.0 - M) + 0.5 * np.minimum(np.abs(sp.z[None, :] - zp[:, None]) / scale, 4.0)
    return C, M


def _assign(tracks: list[_Track], sp: Spectrum):
    """Match tracks to candidates; returns (columns, ambiguous flags)."""
    from scipy.optimize import linear_sum_assignment  # here: slow to import, not always needed
    C, M = _cost(tracks, sp)
    rows, cols = linear_sum_assignment(C)
    col = np.full(len(tracks), -1)
    col[rows] = cols
    amb = col < 0
    if C.shape[1] < 2:
        return col, amb
    runner_up = np.partition(C, 1, axis=1)[:, :2]  # the two lowest costs per track
    r_last = np.array([abs(t.z[-1]) for t in tracks])
    for i, j in enumerate(col):
        if j < 0:
            continue
        other = runner_up[i, 1] if C[i, j] <= runner_up[i, 0] else runner_up[i, 0]
        near = max(r_last[i], abs(sp.z[j])) > REFINE_RADIUS
        amb[i] = near and (M[i, j] < AMBIGUOUS_MAC or other - C[i, j] < AMBIGUOUS_MARGIN)
    return col, amb


def _seed(system, sp: Spectrum, q_static) -> list[int]:
    """Candidates continuing the structural eigenvalues (those of the [v; q] block)."""
    m, n = system.aero.n_states, system.n_modes
    Phi = system.transition_matrix(sp.speed, q_static)
    zs, Xs = np.linalg.eig(Phi[m:, m:])
    order = np.argsort(-zs.imag)[:n]  # the n with Im z > 0 (pairs of an underdamped plate)
    zs, Xs = zs[order], Xs[:, order]
    omega = np.asarray(system.structure.omega)
    Y = np.vstack([Xs[:n], omega[:, None] * Xs[n:]])
    Y /= np.maximum(np.linalg.norm(Y, axis=0), 1e-300)
    C = (1.0 - _mac(Y, sp.shape)) + np.abs(zs[:, None] - sp.z[None, :])
    from scipy.optimize import linear_sum_assignment
    rows, cols = linear_sum_assignment(C)
    return [int(c) for c in cols[np.argsort(rows)]]


class _Static:
    """The static equilibrium continued in U (q0 = previous q)."""

    def __init__(self, system, alpha0_deg):
        self.system, self.alpha0_deg = system, float(alpha0_deg)

    def __call__(self, speed, q0):
        try:
            return self.system.static(speed, self.alpha0_deg, q0=q0).q
        except ConvergenceError:
            if q0 is None:
                raise
            return self.system.static(speed, self.alpha0_deg).q


def _track(system, alpha0_deg, speeds, solver, progress):
    static = _Static(system, alpha0_deg)
    tracks: list[_Track] = []
    grid: list[float] = []
    lost: tuple[float, str] | None = None
    try:
        q = static(speeds[0], None)
    except ConvergenceError as err:
        return tracks, grid, (float(speeds[0]), str(err))
    sp = spectrum(system, speeds[0], q, solver)
    for j in _seed(system, sp, q):
        t = _Track()
        t.add(sp, j)
        tracks.append(t)
    grid.append(sp.speed)
    _births(tracks, sp)
    prev = sp
    for k, u in enumerate(speeds[1:], 1):
        if progress is not None:
            progress(f"alpha0 = {alpha0_deg:g} deg: tracking {u:.2f} m/s ({k + 1}/{len(speeds)})")
        try:
            prev = _advance(system, static, tracks, grid, prev, float(u), solver, 0)
        except ConvergenceError as err:
            lost = (float(u), str(err))
            break
    return tracks, grid, lost


def _advance(system, static, tracks, grid, prev: Spectrum, u: float, solver, depth,
             sp: Spectrum | None = None) -> Spectrum:
    """Step the tracks from prev to u, halving the step where the matching is ambiguous."""
    if sp is None:
        sp = spectrum(system, u, static(u, prev.q_static), solver)
    col, amb = _assign(tracks, sp)
    if amb.any() and depth < MAX_HALVINGS:
        mid = spectrum(system, 0.5 * (prev.speed + u),
                       static(0.5 * (prev.speed + u), prev.q_static), solver)
        mid = _advance(system, static, tracks, grid, prev, mid.speed, solver, depth + 1, mid)
        return _advance(system, static, tracks, grid, mid, u, solver, depth + 1, sp)
    for i, t in enumerate(tracks):
        if col[i] >= 0:
            t.add(sp, int(col[i]), bool(amb[i]))
    grid.append(sp.speed)
    _births(tracks, sp, used=set(int(c) for c in col if c >= 0))
    return sp


def _births(tracks, sp: Spectrum, used=()):
    """Start a branch at any untracked eigenvalue beyond TRACK_RADIUS."""
    for j in np.flatnonzero(np.abs(sp.z) > TRACK_RADIUS):
        if int(j) in used or (not used and any(np.allclose(t.z[-1], sp.z[j]) for t in tracks)):
            continue
        t = _Track(born=True)
        t.add(sp, int(j))
        tracks.append(t)


# -- crossings ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Crossing:
    """A |z| = 1 crossing on one branch: onset (stable -> unstable with U) or recovery."""

    kind: str
    speed: float
    frequency_hz: float
    dominant_modes: tuple[int, ...]
    participation: np.ndarray
    omega_dt: tuple[float, ...]  # omega_k dt of the dominant modes at the crossing


def _pick(sp: Spectrum, shape, z_guess, scale) -> int:
    cost = (1.0 - _mac(shape[:, None], sp.shape)[0]) + \
        0.5 * np.minimum(np.abs(sp.z - z_guess) / scale, 4.0)
    return int(np.argmin(cost))


def _bisect(system, static, solver, lo, hi, tol):
    """Bisect one branch between two tracked points (speed, z, dt, shape, part, q)."""
    u_lo, z_lo, dt_lo, y_lo, p_lo, q_lo = lo
    u_hi, z_hi, dt_hi, y_hi, p_hi, q_hi = hi
    scale = max(abs(z_hi - z_lo), 0.01)
    while u_hi - u_lo > tol:
        u = 0.5 * (u_lo + u_hi)
        sp = spectrum(system, u, static(u, q_lo), solver)
        s_lo, s_hi = np.log(z_lo) / dt_lo, np.log(z_hi) / dt_hi
        guess = np.exp((s_lo + (s_hi - s_lo) * (u - u_lo) / (u_hi - u_lo)) * sp.dt)
        j = _pick(sp, y_lo, guess, scale)
        point = (u, complex(sp.z[j]), sp.dt, sp.shape[:, j], sp.participation[j], sp.q_static)
        if (abs(sp.z[j]) >= 1.0) == (abs(z_lo) >= 1.0):
            u_lo, z_lo, dt_lo, y_lo, p_lo, q_lo = point
        else:
            u_hi, z_hi, dt_hi, y_hi, p_hi, q_hi = point
        scale = max(abs(z_hi - z_lo), 1e-4)
    r_lo, r_hi = abs(z_lo), abs(z_hi)
    w = (1.0 - r_lo) / (r_hi - r_lo) if r_hi != r_lo else 1.0
    speed = u_lo + w * (u_hi - u_lo)
    f = (1 - w) * _freq(z_lo, dt_lo) + w * _freq(z_hi, dt_hi)
    part = p_hi if r_hi >= 1.0 else p_lo
    return speed, f, part


def _freq(z, dt) -> float:
    return float(abs(np.angle(z)) / (2 * np.pi * dt))


def _damping(z) -> float:
    lnr, ang = np.log(abs(z)), abs(np.angle(z))
    return float(-lnr / np.hypot(lnr, ang)) if abs(z) > 0 else 1.0


def _crossings(system, static, solver, t: _Track, tol) -> list[Crossing]:
    out = []
    omega, dx = np.asarray(system.structure.omega), float(system.lattice.layout.dx)
    for k in range(len(t.speeds) - 1):
        a, b = abs(t.z[k]) >= 1.0, abs(t.z[k + 1]) >= 1.0
        if a == b:
            continue
        lo = (t.speeds[k], t.z[k], t.dt[k], t.shape[k], t.part[k], t.q[k])
        hi = (t.speeds[k + 1], t.z[k + 1], t.dt[k + 1], t.shape[k + 1], t.part[k + 1],
              t.q[k + 1])
        speed, f, part = _bisect(system, static, solver, lo, hi, tol)
        dom = dominant_modes(part)
        out.append(Crossing("onset" if b else "recovery", float(speed), float(f), dom,
                            np.asarray(part), tuple(float(omega[i - 1] * dx / speed)
                                                    for i in dom)))
    return out


# -- artifacts ----------------------------------------------------------------------------

@dataclass(frozen=True)
class BoundaryCheck:
    """The matching boundary on another system (load point switched, or refined lattice).

    speed is None when the branch stays stable over the searched window (the boundary
    has disappeared); ``beyond`` says the branch was unstable over the whole window.
    """

    label: str
    speed: float | None
    max_abs_eigenvalue: float
    window: tuple[float, float]
    beyond: bool = False

    def shift(self, reference: float) -> float | None:
        return None if self.speed is None else (self.speed - reference) / reference

    def robust(self, reference: float, tolerance: float) -> bool:
        s = self.shift(reference)
        return s is not None and abs(s) <= tolerance

    def describe(self, reference: float) -> str:
        lo, hi = self.window
        if self.speed is None and not self.beyond:
            return (f"{self.label}: no such boundary within {lo:.1f}-{hi:.1f} m/s "
                    f"(max |z| = {self.max_abs_eigenvalue:.4f}), the boundary disappears")
        if self.speed is None:
            return f"{self.label}: unstable over the whole window {lo:.1f}-{hi:.1f} m/s"
        return (f"{self.label}: boundary at {self.speed:.2f} m/s "
                f"({100 * self.shift(reference):+.1f} %)")


def check_boundary(other, alpha0_deg: float, crossing: Crossing, shape, z, dt, q_static,
                   label: str, solver: str = "auto", tol: float = 0.05,
                   memo: dict | None = None) -> BoundaryCheck:
    """Find the same branch's boundary (same kind) on another system near a crossing speed.

    At the crossing speed U_c the branch is recognised among the other system's
    eigenvalues by the MAC of its structural part with the reference eigenvector
    and by the closeness of its continuous-time eigenvalue s = ln z / dt.  From
    there it is followed by continuity over the speeds SEARCH_RATIO^k (integer k, a
    fixed geometric ladder so that the checks of several onsets share their spectra
    through ``memo``), alternately up and down, over U_c / SEARCH_SPAN ... U_c
    SEARCH_SPAN; the first sign change of |z| - 1 of the same kind is bisected (to
    ``tol`` m/s).
    """
    memo = {} if memo is None else memo
    static = _Static(other, alpha0_deg)
    u0 = crossing.speed
    s_ref = np.log(z) / dt
    try:
        q0 = static(u0, q_static)
    except ConvergenceError:
        return BoundaryCheck(label, None, float("nan"), (u0, u0))
    sp = spectrum(other, u0, q0, solver)
    guess = np.exp(s_ref * sp.dt)
    j = _pick(sp, shape, guess, max(0.02, 0.05 * abs(guess)))
    start = (u0, complex(sp.z[j]), sp.dt, sp.shape[:, j], sp.participation[j], q0)
    sides = {"up": [start], "down": [start]}
    alive = {"up": True, "down": True}
    onset = crossing.kind == "onset"
    n_steps = int(np.ceil(np.log(SEARCH_SPAN) / np.log(SEARCH_RATIO)))
    rung = np.log(u0) / np.log(SEARCH_RATIO)
    first = {"up": int(np.floor(rung)) + 1, "down": int(np.ceil(rung)) - 1}
    found = None
    for k in range(n_steps):
        for side in ("up", "down"):
            if not alive[side] or found is not None:
                continue
            pts = sides[side]
            n = first[side] + (k if side == "up" else -k)
            u = float(SEARCH_RATIO**n)
            prev = pts[-1]
            if u not in memo:
                try:
                    q = static(u, prev[5])
                except (ConvergenceError, CaseError):  # equilibrium lost, or beyond the
                    alive[side] = False                # airspeeds the model accepts
                    continue
                memo[u] = spectrum(other, u, q, solver)
            sp = memo[u]
            q = sp.q_static
            zs = [p[1] for p in pts[-2:]]
            guess = _predict(zs, [p[2] for p in pts[-2:]], [p[0] for p in pts[-2:]], u, sp.dt)
            step = abs(zs[-1] - zs[0]) if len(zs) > 1 else 0.0
            j = _pick(sp, prev[3], guess, max(step, 0.02))
            new = (u, complex(sp.z[j]), sp.dt, sp.shape[:, j], sp.participation[j], q)
            pts.append(new)
            lo, hi = (prev, new) if side == "up" else (new, prev)
            if (abs(lo[1]) >= 1.0) != (abs(hi[1]) >= 1.0) and (abs(hi[1]) >= 1.0) == onset:
                found, _, _ = _bisect(other, static, solver, lo, hi, tol)
    pts = sides["down"][::-1] + sides["up"][1:]
    rmax = max(abs(p[1]) for p in pts)
    win = (float(pts[0][0]), float(pts[-1][0]))
    beyond = found is None and all(abs(p[1]) >= 1.0 for p in pts)
    return BoundaryCheck(label, found, float(rmax), win, beyond)


def _verdict(crossing: Crossing, checks: list[BoundaryCheck], frequencies_hz,
             ) -> tuple[bool, str, dict]:
    """Artifact or physical, with the evidence.

    Points against the onset: (a) a dominant mode with omega dt >= 1 scores 1; each
    check (b) load point, (c) refined lattice scores 2 when the boundary disappears
    (no boundary of the same kind within U/3 ... 3U), 1 when it moves by more than
    30 % (or the branch is unstable over the whole window), 0 otherwise.  The onset is
    an artifact from 2 points with (a) and (b), from 3 with (a), (b) and (c).
    """
    u = crossing.speed
    unresolved = [(m, w) for m, w in zip(crossing.dominant_modes, crossing.omega_dt) if w >= 1.0]
    res_txt = ", ".join(f"mode {m} ({frequencies_hz[m - 1]:.1f} Hz) omega dt = {w:.2f}"
                        for m, w in zip(crossing.dominant_modes, crossing.omega_dt))
    if unresolved:
        texts = [f"(a) resolution: {res_txt} at {u:.2f} m/s, NOT resolved (needs omega dt < 1)"]
    else:
        texts = [f"(a) resolution: {res_txt} at {u:.2f} m/s, resolved"]
    points = 1 if unresolved else 0
    for c in checks:
        tolerance = LOAD_POINT_SHIFT if c.label.startswith("(b)") else REFINED_SHIFT
        if c.speed is None and not c.beyond:
            points += 2
            texts.append(c.describe(u))
        elif c.robust(u, tolerance):
            texts.append(c.describe(u) + f", within {100 * tolerance:.0f} %")
        else:
            points += 1
            texts.append(c.describe(u) + f", sensitive (beyond {100 * tolerance:.0f} %)")
    need = 2 if len(checks) <= 1 else 3
    artifact = points >= need
    verdict = "artifact" if artifact else "physical"
    evidence = {"speed_m_s": float(u), "artifact": bool(artifact), "points": int(points),
                "points_needed": int(need),
                "omega_dt": [float(w) for w in crossing.omega_dt],
                "checks": [{"label": c.label, "speed_m_s": c.speed,
                            "relative_shift": c.shift(u), "window_m_s": list(c.window),
                            "max_abs_eigenvalue": (c.max_abs_eigenvalue
                                                   if np.isfinite(c.max_abs_eigenvalue) else None),
                            "unstable_over_window": bool(c.beyond)} for c in checks]}
    return artifact, f"{verdict} ({points} of {1 + 2 * len(checks)} points against, " \
        f"artifact from {need}): " + "; ".join(texts), evidence


# -- results ------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Branch:
    """One tracked eigenvalue over airspeed.

    Attributes
    ----------
    id : index within its scan
    speeds : (k,) m/s where it was tracked (the grid plus inserted speeds)
    eigenvalues : (k,) z (Im z >= 0)
    dt : (k,) s
    participation : (k, n_modes) modal energy shares
    crossings : its onsets and recoveries, in order of speed
    onset_artifact : per onset, the verdict (True: discretization artifact)
    onset_evidence : per onset (when classified), the evidence as numbers (JSON-ready)
    artifact, artifact_reason : the branch verdict (an artifact when every onset is one;
        a branch without onsets is not an artifact) and the evidence
    kind : ``"structural"`` (continues an in-vacuo mode) or ``"aerodynamic"`` (started
        where an eigenvalue reached |z| > TRACK_RADIUS)
    ambiguous : (k,) the match at that speed stayed ambiguous after refinement
    """

    id: int
    speeds: np.ndarray
    eigenvalues: np.ndarray
    dt: np.ndarray
    participation: np.ndarray
    crossings: tuple[Crossing, ...]
    onset_artifact: tuple[bool, ...]
    onset_evidence: tuple[dict, ...]
    artifact: bool
    artifact_reason: str
    kind: str
    ambiguous: np.ndarray

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.abs(np.angle(self.eigenvalues)) / (2 * np.pi * self.dt)

    @property
    def damping_ratio(self) -> np.ndarray:
        return np.array([_damping(z) for z in self.eigenvalues])

    @property
    def abs_eigenvalue(self) -> np.ndarray:
        return np.abs(self.eigenvalues)

    @property
    def onsets(self) -> tuple[Crossing, ...]:
        return tuple(c for c in self.crossings if c.kind == "onset")

    @property
    def recoveries(self) -> tuple[Crossing, ...]:
        return tuple(c for c in self.crossings if c.kind == "recovery")

    @property
    def dominant_modes(self) -> tuple[int, ...]:
        """At the first onset, else at the lowest speed."""
        if self.onsets:
            return self.onsets[0].dominant_modes
        return dominant_modes(self.participation[0])

    def dominant_modes_changes(self) -> list[dict]:
        """Where the dominant modes change along the branch: [{speed_m_s, dominant_modes}]."""
        out, last = [], None
        for u, p in zip(self.speeds, self.participation):
            d = dominant_modes(p)
            if d != last:
                out.append({"speed_m_s": float(u), "dominant_modes": list(d)})
                last = d
        return out

    def to_dict(self) -> dict:
        return {
            "id": int(self.id),
            "dominant_modes": list(self.dominant_modes),
            "speeds_m_s": [float(u) for u in self.speeds],
            "frequency_hz": [float(f) for f in self.frequency_hz],
            "damping_ratio": [float(g) for g in self.damping_ratio],
            "abs_eigenvalue": [float(r) for r in self.abs_eigenvalue],
            "onsets_m_s": [c.speed for c in self.onsets],
            "recoveries_m_s": [c.speed for c in self.recoveries],
            "artifact": bool(self.artifact),
            "artifact_reason": self.artifact_reason,
            "kind": self.kind,
            "onset_frequencies_hz": [c.frequency_hz for c in self.onsets],
            "recovery_frequencies_hz": [c.frequency_hz for c in self.recoveries],
            "onset_dominant_modes": [list(c.dominant_modes) for c in self.onsets],
            "onset_artifact": [bool(x) for x in self.onset_artifact],
            "onset_evidence": list(self.onset_evidence),
            "dominant_modes_changes": self.dominant_modes_changes(),
            "ambiguous_speeds_m_s": [float(u) for u, a in zip(self.speeds, self.ambiguous) if a],
        }


@dataclass(frozen=True)
class UnstableAtLowest:
    """A branch already unstable (|z| >= 1) at the lowest speed of its scan: its onset lies
    below the grid, so no crossing locates it and it is neither located nor judged.

    Attributes
    ----------
    branch_id : index of the branch in its scan
    speed_m_s : the scan's lowest speed, m/s
    abs_eigenvalue : |z| there (>= 1)
    frequency_hz : its frequency there, Hz
    dominant_modes : natural modes (1-based) leading it there
    omega_dt : omega_k dt of those modes there (>= 1: not resolved by the time step)
    """

    branch_id: int
    speed_m_s: float
    abs_eigenvalue: float
    frequency_hz: float
    dominant_modes: tuple[int, ...]
    omega_dt: tuple[float, ...]

    @property
    def time_step_resolves_dominant_modes(self) -> bool:
        return all(w < 1.0 for w in self.omega_dt)

    def to_dict(self) -> dict:
        return {"branch_id": self.branch_id, "speed_m_s": self.speed_m_s,
                "abs_eigenvalue": self.abs_eigenvalue, "frequency_hz": self.frequency_hz,
                "dominant_modes": list(self.dominant_modes),
                "time_step_resolves_dominant_modes": self.time_step_resolves_dominant_modes}


@dataclass(frozen=True, eq=False)
class BranchScan:
    """All tracked branches at one alpha0.

    Attributes
    ----------
    alpha0_deg : deg
    speeds : (k,) every speed evaluated by the tracking (grid and inserted), m/s
    branches : the branches
    first_physical_onset : lowest onset judged physical, {speed_m_s, frequency_hz,
        dominant_modes}, or None; it is not the lowest onset when a branch is unstable at
        the lowest speed already (:attr:`unstable_at_lowest_speed`)
    static_lost_from : m/s where the static equilibrium was lost (the scan stops), or None
    static_lost_message : why
    aero : description of the aerodynamic model
    classified : whether the onsets were judged
    unstable_at_lowest_speed : the branches with |z| >= 1 at the lowest speed, most unstable
        first: the system is unstable there, whatever the onsets above say
    """

    alpha0_deg: float
    speeds: np.ndarray
    branches: tuple[Branch, ...]
    first_physical_onset: dict | None
    static_lost_from: float | None
    static_lost_message: str
    aero: str
    classified: bool
    unstable_at_lowest_speed: tuple[UnstableAtLowest, ...] = ()

    def to_dict(self) -> dict:
        return {
            "alpha0_deg": float(self.alpha0_deg),
            "aero": self.aero,
            "speeds_m_s": [float(u) for u in self.speeds],
            "branches": [b.to_dict() for b in self.branches],
            "first_physical_onset": self.first_physical_onset,
            "unstable_at_lowest_speed": [u.to_dict() for u in self.unstable_at_lowest_speed],
            "static_lost_from_m_s": self.static_lost_from,
            "static_lost_message": self.static_lost_message,
            "classified": self.classified,
        }

    def unstable_branches(self) -> tuple[Branch, ...]:
        return tuple(b for b in self.branches if b.crossings or b.abs_eigenvalue.max() >= 1.0)


@blas_limited
def track_branches(system, alpha0_deg: float, speeds, *, classify: bool = True,
                   refine: bool = False, build: Callable | None = None,
                   progress: Callable[[str], None] | None = None,
                   tol: float = 0.01, solver: str = "auto") -> BranchScan:
    """Follow every aeroelastic eigenvalue over an ascending speed grid at one alpha0.

    Parameters
    ----------
    system : the coupled system (ROM or full order)
    alpha0_deg : angle of attack, deg
    speeds : ascending airspeeds, m/s (at least 2)
    classify : judge every onset as physical or artifact: resolution omega dt and the
        load point switched between quarter-chord and element centre (a second lattice
        is built, a few seconds once per case and cached on disk for the structure)
    refine : also re-evaluate the onsets on a lattice twice as fine (slower)
        Without ``classify`` no onset is judged and ``first_physical_onset`` is None.
    build : ``build(case) -> Model`` for the variants the classification needs (the
        other load point, the refined lattice); required when ``classify`` is True.
        :meth:`aeroplate.Model.flutter` passes a memoized :func:`aeroplate.model.build`.
    progress : called with a label as the tracking goes
    tol : speed tolerance of the bisections, m/s
    solver : see :func:`spectrum`

    Returns
    -------
    BranchScan

    Examples
    --------
    >>> import aeroplate
    >>> from aeroplate.analyses.branches import track_branches
    >>> system = aeroplate.build(aeroplate.Case.default()).system("rom")
    >>> scan = track_branches(system, 0.0, [18.0, 19.0, 20.0, 21.0], classify=False)
    >>> [round(u, 1) for b in scan.branches for u in b.to_dict()["onsets_m_s"]]
    [20.2]
    """
    u = np.asarray(speeds, dtype=float)
    if u.ndim != 1 or u.size < 2 or not np.all(np.isfinite(u)) or np.any(u <= 0):
        raise CaseError(f"speeds must be at least 2 positive airspeeds in m/s; got {speeds!r}")
    if np.any(np.diff(u) <= 0):
        raise CaseError(f"speeds must be strictly ascending; got {u.tolist()}")
    if not tol > 0:
        raise CaseError(f"tol must be a positive speed tolerance in m/s; got {tol!r}")
    tracks, grid, lost = _track(system, alpha0_deg, u, solver, progress)
    static = _Static(system, alpha0_deg)
    freqs = np.asarray(system.structure.frequencies_hz)
    others = []
    if classify and any(_has_onset(t) for t in tracks):
        if build is None:
            raise CaseError("track_branches(classify=True) needs build(case) -> Model to make "
                            "the variant lattices; pass aeroplate.build or classify=False")
        case = system.case
        others.append(("(b) load point " + other_load_point_case(case).lattice.load_point,
                       variant_system(system, other_load_point_case(case), build)))
        if refine:
            others.append(("(c) lattice twice as fine",
                           variant_system(system, refined_case(case), build)))
    memos = [{} for _ in others]  # spectra of the other systems, shared by the checks
    branches = []
    for i, t in enumerate(tracks):
        if progress is not None:
            progress(f"alpha0 = {alpha0_deg:g} deg: boundaries of branch {i}")
        cr = _crossings(system, static, solver, t, tol)
        verdicts, reasons, evidence = [], [], []
        for c in cr:
            if c.kind != "onset":
                continue
            if not classify:
                verdicts.append(False)
                continue
            k = int(np.argmin(np.abs(np.asarray(t.speeds) - c.speed)))
            checks = [check_boundary(sys2, alpha0_deg, c, t.shape[k], t.z[k], t.dt[k], t.q[k],
                                     label, solver, memo=memo)
                      for (label, sys2), memo in zip(others, memos)]
            art, why, ev = _verdict(c, checks, freqs)
            verdicts.append(art)
            evidence.append(ev)
            reasons.append(f"onset {c.speed:.2f} m/s: {why}")
        if not cr and abs(t.z[0]) >= 1.0 and t.speeds[0] == grid[0]:
            artifact, reason = False, (f"unstable over the whole grid, from its lowest speed "
                                       f"{t.speeds[0]:.2f} m/s (|z| = {abs(t.z[0]):.6f}): its "
                                       "onset lies below the grid; start the grid lower to "
                                       "locate and judge it")
        elif not cr:
            artifact, reason = False, "never crosses |z| = 1 on the grid"
        elif not classify:
            artifact, reason = False, "not classified"
        elif not verdicts:
            artifact, reason = False, (f"unstable from the lowest speed {t.speeds[0]:.2f} m/s, "
                                       "only recoveries on the grid: start the grid lower to "
                                       "locate and judge its onset")
        else:
            artifact, reason = all(verdicts), " | ".join(reasons)
        branches.append(Branch(
            id=i, speeds=_ro(t.speeds), eigenvalues=_ro(np.array(t.z)), dt=_ro(t.dt),
            participation=_ro(np.array(t.part)), crossings=tuple(cr),
            onset_artifact=tuple(verdicts), onset_evidence=tuple(evidence),
            artifact=bool(artifact), artifact_reason=reason,
            kind="aerodynamic" if t.born else "structural", ambiguous=_ro(t.ambiguous)))
    first = None
    for b in branches:
        for c, art in zip(b.onsets, b.onset_artifact):
            if not art and (first is None or c.speed < first["speed_m_s"]):
                first = {"speed_m_s": c.speed, "frequency_hz": c.frequency_hz,
                         "dominant_modes": list(c.dominant_modes), "branch_id": b.id}
    if first is not None and not classify:
        first = None
    omega = np.asarray(system.structure.omega)
    low = []
    for b in branches:
        if b.speeds[0] == grid[0] and b.abs_eigenvalue[0] >= 1.0:
            dom = dominant_modes(b.participation[0])
            low.append(UnstableAtLowest(b.id, float(grid[0]), float(b.abs_eigenvalue[0]),
                                        float(b.frequency_hz[0]), dom,
                                        tuple(float(omega[i - 1] * b.dt[0]) for i in dom)))
    return BranchScan(alpha0_deg=float(alpha0_deg), speeds=_ro(grid), branches=tuple(branches),
                      first_physical_onset=first,
                      static_lost_from=None if lost is None else lost[0],
                      static_lost_message="" if lost is None else lost[1],
                      aero=system.aero.describe(), classified=bool(classify),
                      unstable_at_lowest_speed=tuple(sorted(low,
                                                            key=lambda x: -x.abs_eigenvalue)))


def _has_onset(t: _Track) -> bool:
    r = np.abs(np.array(t.z))
    return bool(np.any((r[:-1] < 1.0) & (r[1:] >= 1.0)))


def _ro(x) -> np.ndarray:
    a = np.array(x)
    a.flags.writeable = False
    return a
