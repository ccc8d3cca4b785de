"""Discrete-time vortex lattice: influence, the step equations, loads (docs/model.md section 3.2-3.4).

Unknowns, non-dimensional: Gamma = [wing vortices; wake vortices] / (U c), the
strengths of the discrete spanwise vortices (bound vortex of each wing element,
shed vortex of each wake element).  Every discrete vortex carries the two
streamwise legs that continuity demands, running downstream to infinity (a
horseshoe); a strip's legs then carry the running sum of the vortices
upstream, which is the chain of vortex rings of docs/model.md section 3.1 closed at
infinity.  The steady solution is therefore the classical vortex lattice,
independent of the wake length and of the far-wake relaxation.

Step equations  A Gamma^{t+1} + B Gamma^t = T w^{t+1},  w = normal-wash / U:

- wing rows: induced normal velocity / U at the collocation points = w;
- Kelvin rows (per strip): the first wake vortex is minus the change of the
  strip's bound circulation, gamma_w0^{t+1} = -(Gb^{t+1} - Gb^t);
- convection rows: gamma_w,r^{t+1} = gamma_w,r-1^t;
- far wake: the last vortex accumulates, gamma_L^{t+1} = gamma_L-1^t + beta gamma_L^t.

A, B and T are independent of the airspeed.  Loads on the wing elements at
the half step (steady Kutta-Joukowski plus unsteady potential-jump part):

    F_i = rho U^2 c dy [ (G_i^{t+1} + G_i^t) / 2 + (chord_i / dx)(Phi_i^{t+1} - Phi_i^t) ]

with Phi the running sum of bound circulation from the leading edge (up to
and including the element, or half of its own).  F = rho U^2 c dy (L2 Gamma^{t+1}
+ L1 Gamma^t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..case import Lattice as LatticeSettings
from .. import inputs
from ..conventions import NORMALWASH_PER_RADIAN, richardson
from ..errors import CaseError
from ..geometry import Planform
from .._arrays import readonly as _readonly
from .lattice import LatticeLayout, layout
from ..runtime import blas_limited

FOUR_PI = 4.0 * np.pi


def horseshoe_normalwash(px, py, xv, y1, y2) -> np.ndarray:
    """Normal velocity at in-plane points induced by unit horseshoes (w per unit Gamma).

    Horseshoe: a bound segment from (xv, y1) to (xv, y2) (along +y for y2 > y1) with
    legs from +infinity to (xv, y1) and from (xv, y2) to +infinity.  A positive
    strength along +y gives lift (Kutta-Joukowski, rho U x Gamma) and downwash
    behind it.  Points broadcast against vortices; lengths in any unit L, result in 1/L.
    """
    s = px - xv
    a1, a2 = py - y1, py - y2
    r1, r2 = np.hypot(s, a1), np.hypot(s, a2)
    bound = -(a1 / r1 - a2 / r2) / s
    legs = (1.0 + s / r2) / a2 - (1.0 + s / r1) / a1
    return (bound + legs) / FOUR_PI


def prandtl_glauert_factor(mach: float) -> float:
    """beta = sqrt(1 - M^2) of the Prandtl-Glauert (Goethert) transformation."""
    m = float(mach)
    if not 0.0 <= m < 1.0:
        raise CaseError(f"air.mach must be within [0, 1) for the subsonic lattice; got {mach!r}")
    return math.sqrt(1.0 - m * m)


def influence(layout_: LatticeLayout, chord: float, wall_image: bool,
              mach: float = 0.0) -> np.ndarray:
    """Normal-wash / U at the collocation points per unit Gamma / (U c), (n_wing, n_unknowns).

    At a Mach number M > 0 the influence is that of the lattice stretched streamwise by
    1 / beta, beta = sqrt(1 - M^2): the Prandtl-Glauert (Goethert) rule of linearized
    subsonic flow, exact for steady loads and a quasi-steady approximation for unsteady
    ones (docs/model.md, compressibility).
    """
    L = layout_
    stretch = 1.0 / prandtl_glauert_factor(mach)
    e = L.strip_edges / chord
    px = (L.collocation_x * stretch / chord)[:, None]
    py = (L.y_mid / chord)[:, None]
    xv = np.concatenate([L.vortex_x, L.wake_vortex_x]) * stretch / chord
    sv = np.concatenate([L.strip, np.repeat(np.arange(L.n_strips), L.wake_rows)])
    y1, y2 = e[sv][None, :], e[sv + 1][None, :]
    K = horseshoe_normalwash(px, py, xv[None, :], y1, y2)
    if wall_image:
        # Mirror in the wall y = 0: by symmetry its normal-wash at (x, y) is the
        # original's at (x, -y).
        K = K + horseshoe_normalwash(px, -py, xv[None, :], y1, y2)
    return K


@dataclass(frozen=True, eq=False)
class VortexLattice:
    """The discrete-time lattice of a planform: matrices independent of airspeed.

    Attributes
    ----------
    layout : the element geometry
    chord : root chord c, m (the length scale of Gamma)
    A, B : (N, N) step matrices; T : (N, n_wing) maps wing normal-wash to the wing rows
    L1, L2 : (n_wing, N) element loads / (rho U^2 c dy) from Gamma^t and Gamma^{t+1}
    running_sum : (n_wing, n_wing) potential jump Phi = running_sum @ Gamma_wing
    wake_relaxation : beta
    wall_image, load_point, potential_jump : the settings used
    mach : free-stream Mach number of the Prandtl-Glauert stretch (0: incompressible)
    """

    layout: LatticeLayout
    chord: float
    A: np.ndarray
    B: np.ndarray
    T: np.ndarray
    L1: np.ndarray
    L2: np.ndarray
    running_sum: np.ndarray
    wake_relaxation: float
    wall_image: bool
    load_point: str
    potential_jump: str
    mach: float = 0.0

    @property
    def n_wing(self) -> int:
        return self.layout.n_wing

    @property
    def n_unknowns(self) -> int:
        return self.layout.n_unknowns

    def time_step(self, speed: float) -> float:
        """dt = dx / U (s)."""
        return self.layout.dx / _positive_speed(speed)

    def load_scale(self, speed: float, air_density: float) -> float:
        """Element force per unit load coefficient: rho U^2 c dy (N)."""
        return air_density * speed**2 * self.chord * self.layout.dy


def _positive_speed(speed: float) -> float:
    """The airspeed checked once for the whole package (:func:`aeroplate.inputs.speed`),
    to the bound of a compressible case (the analyses' entries check a case's own bound)."""
    return inputs.speed(speed, maximum=inputs.COMPRESSIBLE_MAX_SPEED)


@blas_limited
def build_lattice(planform: Planform, settings: LatticeSettings,
                  mach: float = 0.0) -> VortexLattice:
    """Assemble A, B, T and the load matrices of docs/model.md section 3.2-3.4 for a planform.

    ``settings`` is a case's lattice (its load point given by the case's model choices when
    the case does not set it); a Lattice made outside a case must name its load point.
    ``mach``: the free-stream Mach number of the compressibility correction
    (:func:`influence`).
    """
    if settings.load_point is None:
        raise CaseError("lattice.load_point must be 'quarter-chord' or 'centre' for a lattice "
                        "built outside a case (in a case, its [model] choices give it); got "
                        "None")
    L = layout(planform, settings)
    c = planform.root_chord
    nw, ns, nr = L.n_wing, L.n_strips, L.wake_rows
    N = L.n_unknowns
    A = np.zeros((N, N))
    B = np.zeros((N, N))
    A[:nw] = influence(L, c, settings.wall_image, mach)

    def wake(j: int, r: int) -> int:
        return nw + j * nr + r

    for j in range(ns):
        members = np.flatnonzero(L.strip == j)
        row = wake(j, 0)
        A[row, row] = 1.0
        A[row, members] = 1.0
        B[row, members] = -1.0
        for r in range(1, nr):
            row = wake(j, r)
            A[row, row] = 1.0
            B[row, wake(j, r - 1)] = -1.0
        B[wake(j, nr - 1), wake(j, nr - 1)] -= settings.wake_relaxation
    T = np.zeros((N, nw))
    T[:nw] = np.eye(nw)

    S = np.zeros((nw, nw))
    for j in range(ns):
        members = np.flatnonzero(L.strip == j)
        for k, i in enumerate(members):
            S[i, members[:k + 1]] = 1.0
            if settings.potential_jump == "half-own":
                S[i, i] = 0.5
    R = np.diag(L.chord / L.dx)
    L2 = np.zeros((nw, N))
    L1 = np.zeros((nw, N))
    L2[:, :nw] = 0.5 * np.eye(nw) + R @ S
    L1[:, :nw] = 0.5 * np.eye(nw) - R @ S
    return VortexLattice(
        layout=L, chord=c, A=_readonly(A), B=_readonly(B), T=_readonly(T), L1=_readonly(L1),
        L2=_readonly(L2), running_sum=_readonly(S), wake_relaxation=settings.wake_relaxation,
        wall_image=settings.wall_image, load_point=settings.load_point,
        potential_jump=settings.potential_jump, mach=float(mach))


# ----------------------------------------------------------------------------- solutions

def steady_circulation(lattice: VortexLattice, normalwash: np.ndarray) -> np.ndarray:
    """Steady state Gamma = (A + B)^-1 T w for a constant wing normal-wash w (n_wing,)."""
    return np.linalg.solve(lattice.A + lattice.B, lattice.T @ np.asarray(normalwash, dtype=float))


@dataclass(frozen=True)
class SteadyAerodynamics:
    """Steady loads of the rigid flat planform at an angle of attack.

    Attributes
    ----------
    alpha0_deg : angle of attack, deg
    lift_coefficient : C_L = L / (q S), S the planform area of the half wing
    lift_slope_per_rad : dC_L / d alpha
    center_of_pressure_x : m from the apex
    center_of_pressure_x_over_c
    pitching_moment_coefficient_apex : about the apex, nose-up positive, / (q S c)
    element_pressure_coefficient : (n_wing,) Delta C_p on the elements at alpha0
    reference_area : S, m^2
    """

    alpha0_deg: float
    lift_coefficient: float
    lift_slope_per_rad: float
    center_of_pressure_x: float
    center_of_pressure_x_over_c: float
    pitching_moment_coefficient_apex: float
    element_pressure_coefficient: np.ndarray
    reference_area: float


@blas_limited
def steady_aerodynamics(lattice: VortexLattice, planform: Planform,
                        alpha0_deg: float) -> SteadyAerodynamics:
    """Lift, centre of pressure and pressure jump of the rigid plate at alpha0 (deg).

    Normal-wash of a flat plate at incidence: w = -alpha0 (docs/model.md section 3.3).
    """
    alpha = np.radians(float(alpha0_deg))
    L = lattice.layout
    G = steady_circulation(lattice, NORMALWASH_PER_RADIAN * np.ones(L.n_wing))  # per radian
    force = (lattice.L1 + lattice.L2) @ G  # / (rho U^2 c dy); steady: Phi terms cancel
    q_area = 0.5 * planform.area  # q S / (rho U^2) with q = rho U^2 / 2
    scale = lattice.chord * L.dy
    lift_slope = float(force.sum() * scale / q_area)
    x_load = lattice.layout.load_points(lattice.load_point)[0]
    x_cp = float((force * x_load).sum() / force.sum())
    cp = force * scale / (0.5 * L.area)  # Delta p / q per radian
    return SteadyAerodynamics(
        alpha0_deg=float(alpha0_deg), lift_coefficient=lift_slope * alpha,
        lift_slope_per_rad=lift_slope, center_of_pressure_x=x_cp,
        center_of_pressure_x_over_c=x_cp / planform.root_chord,
        pitching_moment_coefficient_apex=-lift_slope * alpha * x_cp / planform.root_chord,
        element_pressure_coefficient=_readonly(cp * alpha), reference_area=planform.area)


def wake_transfer(lattice: VortexLattice, z: complex) -> np.ndarray:
    """Wake response to harmonic bound circulation: gamma_wake = W(z) Gb, (n_wake, n_strips).

    From the Kelvin, convection and far-wake rows at Gamma^t = Gamma z^t:
    gamma_0 = -(1 - 1/z) Gb, gamma_r = gamma_0 z^-r, gamma_L = gamma_L-1 / (z - beta).
    """
    L = lattice.layout
    nr = L.wake_rows
    col = -(1.0 - 1.0 / z) * z ** (-np.arange(nr, dtype=float))
    col[-1] = col[-2] / (z - lattice.wake_relaxation) if nr > 1 else col[-1]
    W = np.zeros((L.n_strips * nr, L.n_strips), dtype=complex)
    for j in range(L.n_strips):
        W[j * nr:(j + 1) * nr, j] = col
    return W


def frequency_response(lattice: VortexLattice, normalwash: np.ndarray, omega_dt,
                       ) -> np.ndarray:
    """Element loads / (rho U^2 c dy) for a harmonic normal-wash w e^{i omega t}.

    Exact for the discrete-time system: with z = e^{i omega dt} the steady-state
    harmonic solution of (z A + B) Gamma = z T w, loads F = (z L2 + L1) Gamma at
    the half steps, referred to their own time (factor e^{-i omega dt / 2}), so that
    F / w compares with a continuous-time transfer function.  The wake rows are
    eliminated analytically (``wake_transfer``); only a wing-sized system is solved.
    Returns (n_frequencies, n_wing) complex.
    """
    L = lattice.layout
    nw = L.n_wing
    w = np.asarray(normalwash, dtype=complex)
    Kww, Kwk = lattice.A[:nw, :nw], lattice.A[:nw, nw:]
    S = np.zeros((L.n_strips, nw))
    S[L.strip, np.arange(nw)] = 1.0
    out = []
    for wdt in np.atleast_1d(np.asarray(omega_dt, dtype=float)):
        z = np.exp(1j * wdt)
        Wz = wake_transfer(lattice, z)
        g = np.linalg.solve(Kww + Kwk @ (Wz @ S), w)
        gamma = np.concatenate([g, Wz @ (S @ g)])
        out.append((z * lattice.L2 + lattice.L1) @ gamma * np.exp(-0.5j * wdt))
    return np.array(out)


@dataclass(frozen=True, eq=False)
class Propagator:
    """Precomputed one-step update of the lattice, Gamma^{t+1} = P Gamma^t + G w^{t+1}.

    ``step`` exploits the structure: the wake is a shift register, so only the
    wing vortices need a solve, with a precomputed inverse of the reduced
    wing matrix (n_wing x n_wing).
    """

    lattice: VortexLattice
    wing_inverse: np.ndarray       # (n_wing, n_wing)
    wake_influence: np.ndarray     # (n_wing, n_wake) influence of the wake on the wing rows
    first_wake_influence: np.ndarray  # (n_wing, n_strips)
    strip_sum: np.ndarray          # (n_strips, n_wing)
    beta: float

    def step(self, gamma: np.ndarray, w_next: np.ndarray, out: np.ndarray | None = None,
             ) -> np.ndarray:
        """Advance Gamma (N,) one step under the wing normal-wash w^{t+1} (n_wing,)."""
        L = self.lattice.layout
        nw, ns, nr = L.n_wing, L.n_strips, L.wake_rows
        g_w = gamma[:nw]
        wake = gamma[nw:].reshape(ns, nr)
        new = np.empty_like(gamma) if out is None else out
        new_wake = new[nw:].reshape(ns, nr)
        new_wake[:, 1:] = wake[:, :-1]
        new_wake[:, -1] += self.beta * wake[:, -1]
        new_wake[:, 0] = 0.0
        bound_old = self.strip_sum @ g_w
        # wing rows: K_ww g' + K_wk wake' = w', wake'_0 = Gb - Gb'
        rhs = w_next - self.wake_influence @ new[nw:] - self.first_wake_influence @ bound_old
        g_new = self.wing_inverse @ rhs
        new[:nw] = g_new
        new_wake[:, 0] = bound_old - self.strip_sum @ g_new
        return new


def propagator(lattice: VortexLattice) -> Propagator:
    L = lattice.layout
    nw, ns, nr = L.n_wing, L.n_strips, L.wake_rows
    K = lattice.A[:nw]
    Kww, Kwk = K[:, :nw], K[:, nw:]
    first = Kwk[:, np.arange(ns) * nr]
    strip_sum = np.zeros((ns, nw))
    strip_sum[L.strip, np.arange(nw)] = 1.0
    reduced = Kww - first @ strip_sum
    return Propagator(lattice, _readonly(sla.inv(reduced)), _readonly(np.ascontiguousarray(Kwk)),
                      _readonly(first), _readonly(strip_sum), lattice.wake_relaxation)


def dense_propagator(lattice: VortexLattice) -> tuple[np.ndarray, np.ndarray]:
    """Explicit (P, G) with Gamma^{t+1} = P Gamma^t + G w^{t+1}: P = -A^-1 B, G = A^-1 T."""
    lu = sla.lu_factor(lattice.A)
    return -sla.lu_solve(lu, lattice.B), sla.lu_solve(lu, lattice.T)


@dataclass(frozen=True)
class AeroHistory:
    """Result of a full-order aerodynamic march.

    Attributes
    ----------
    time : (n_steps + 1,) s, the integer steps
    gamma : (n_steps + 1, N) Gamma / (U c) at the integer steps
    element_loads : (n_steps, n_wing) N, at the half steps t + dt/2
    lift : (n_steps,) N, half-wing lift at the half steps
    generalized_forces : (n_steps, n_modes) or None
    """

    time: np.ndarray
    gamma: np.ndarray
    element_loads: np.ndarray
    lift: np.ndarray
    generalized_forces: np.ndarray | None

    @property
    def half_step_time(self) -> np.ndarray:
        return 0.5 * (self.time[1:] + self.time[:-1])


def march(lattice: VortexLattice, normalwash: np.ndarray, speed: float, air_density: float,
          gamma0: np.ndarray | None = None, load_shapes: np.ndarray | None = None,
          ) -> AeroHistory:
    """March the lattice through a prescribed normal-wash history.

    Parameters
    ----------
    lattice : the vortex lattice (:func:`aeroplate.aero.lattice.build_lattice`)
    normalwash : (n_steps + 1, n_wing) w / U at the integer steps; row 0 is the state
        the march starts from (used only when gamma0 is None: Gamma starts at rest).
    speed : U, m/s
    air_density : rho, kg/m^3
    gamma0 : (N,) initial Gamma / (U c); None starts from zero (impulsive start)
    load_shapes : (n_wing, n_modes) mode values at the load points, for the
        generalized forces Q_k = sum_i F_i W_k(load point i)
    """
    w = np.asarray(normalwash, dtype=float)
    if w.ndim != 2 or w.shape[1] != lattice.n_wing:
        raise CaseError(f"normalwash must have shape (n_steps + 1, {lattice.n_wing}); "
                        f"got {w.shape}")
    prop = propagator(lattice)
    n = w.shape[0] - 1
    G = np.zeros((n + 1, lattice.n_unknowns))
    if gamma0 is not None:
        G[0] = gamma0
    for t in range(n):
        prop.step(G[t], w[t + 1], out=G[t + 1])
    scale = lattice.load_scale(speed, air_density)
    F = scale * (G[1:] @ lattice.L2.T + G[:-1] @ lattice.L1.T)
    Q = None if load_shapes is None else F @ load_shapes
    return AeroHistory(time=np.arange(n + 1) * lattice.time_step(speed), gamma=G,
                       element_loads=F, lift=F.sum(axis=1), generalized_forces=Q)


@dataclass(frozen=True)
class LiftConvergence:
    """Steady lift slope and centre of pressure on refined lattices and their limit.

    Attributes
    ----------
    chordwise_elements : km of each lattice (km, 2 km, 4 km; kn refined alike)
    lift_slope_per_rad, center_of_pressure_x_over_c : per lattice
    observed_order : from the three lift slopes
    converged_lift_slope_per_rad, converged_center_of_pressure_x_over_c : Richardson limits
    """

    chordwise_elements: tuple[int, ...]
    lift_slope_per_rad: tuple[float, ...]
    center_of_pressure_x_over_c: tuple[float, ...]
    observed_order: float
    converged_lift_slope_per_rad: float
    converged_center_of_pressure_x_over_c: float


@blas_limited
def lift_convergence(planform: Planform, settings: LatticeSettings,
                     mach: float = 0.0) -> LiftConvergence:
    """Steady lift slope at km, 2 km, 4 km (kn and the wake rows scaled alike)."""
    from dataclasses import replace
    slopes, xcp, kms = [], [], []
    for f in (1, 2, 4):
        s = replace(settings, chordwise_elements=settings.chordwise_elements * f,
                    spanwise_elements=settings.spanwise_elements * f,
                    total_rows=settings.chordwise_elements * f + 2)
        res = steady_aerodynamics(build_lattice(planform, s, mach), planform, 1.0)
        kms.append(s.chordwise_elements)
        slopes.append(res.lift_slope_per_rad)
        xcp.append(res.center_of_pressure_x_over_c)
    limit, order = richardson(*slopes)
    xlimit = richardson(*xcp)[0] if np.isfinite(order) else xcp[-1]
    return LiftConvergence(tuple(kms), tuple(slopes), tuple(xcp), order, limit, xlimit)
