"""Response to continuous turbulence: linear PSD analysis and nonlinear Monte Carlo.

Linearized system
-----------------
About the static equilibrium at (U, alpha0), the coupled step linearizes to

    x' = Phi x + Bn u' + Bc u,     x = [a; v; q - q_s],

with u the gust normal-wash at the collocation points (u = -w_g / U,
``system.transition_matrix`` and ``system.gust_input_matrices``).  For a frozen
gust of apex velocity w_g(t) the collocation point at x sees w_g(t - x / U), so
a harmonic apex gust W e^{i 2 pi f t} drives u = b(f) W e^{i 2 pi f t} with

    b_j(f) = -(1 / U) exp(-i 2 pi f x_j / U).

Outputs at the half step are y = O0 x + O1 x' + D0 u + D1 u' (the loads of
the trapezoidal step live at t + dt/2), so with z = exp(i 2 pi f dt)

    H_y(f) = [(O0 + z O1)(z I - Phi)^-1 (z Bn + Bc) + (D0 + z D1)] b(f)

per m/s of apex gust velocity.

Loads
-----
Element forces of the lattice (positive along z, the side positive lift
deflects the plate to), F = rho U^2 c dy (L2 Gamma' + L1 Gamma), with
Gamma = Xa a + Sa w for the ROM (the state itself for the full order) and
w = Ev v + Eq q + w_alpha + u.  Inertia forces -rho_m h w_tt, with
w = sum_k q_k W_k and the mid-step acceleration (v' - v) / dt, give

    root shear            V = sum_i F_i     - sum_k q_k'' rho_m h int W_k dA
    root bending moment   M = sum_i F_i y_i - sum_k q_k'' rho_m h int y W_k dA

about the root axis y = 0 (y_i the strip mid-span of the element's load point);
the integrals are assembled on the FE mesh with a degree-4 rule (exact for
the Morley P2 shapes times y).

Spectra and truncation
----------------------
sigma_y^2 = int_0^{f_N} |H_y|^2 Phi_w df, N0 = sqrt(int f^2 |H_y|^2 Phi_w df / sigma_y^2)
(Rice's mean zero up-crossing rate), f_N = 1 / (2 dt) the Nyquist frequency of
the discrete system: the gust content above f_N is neither represented by the
lattice's time step nor present in the synthesized gusts
(:mod:`aeroplate.gusts.turbulence`), and its share of the gust variance is reported.
The integral uses the trapezoidal rule on the union of a logarithmic grid, a
uniform grid, and, around every pole z_j of Phi, points f_j + b_j tan(theta)
for uniform theta (b_j = -ln|z_j| / (2 pi dt), the half-power half-width), on
which a resonance peak is integrated as accurately as a smooth function.

Monte Carlo
-----------
N realizations (seeds seed .. seed + N - 1) are marched from the static
equilibrium.  After a transient (default 5 / (zeta_1 omega_1), five time constants
of the structural damping, which decays every mode at least that fast; the
aerodynamic damping only shortens it), each realization gives the mean square
of the tip deflection about the static equilibrium and its peak |w - w_s|.  The
ensemble mean square is the mean over the realizations, with a 95 % Student-t
interval over the N independent realizations; the RMS and its interval are the
square roots (a monotone map).  Peaks: the mean of the per-realization peaks
with its t interval.

Control variate: the response mean square of a realization is strongly correlated
with the mean square of its gust over the same window (0.999 for the linear tip
deflection at UAV scales, where slow gusts dominate both), and the gust's
expectation is known exactly (the in-band variance of the synthesis).  The
controlled estimate x_i - beta (c_i - E c), beta fitted over the realizations, is
reported beside the plain one with its own t interval (N - 2 degrees of freedom);
at equal cost its interval is up to 30 times narrower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from ..results import describes
from .._arrays import readonly as _readonly
from .. import inputs
from ..errors import AeroplateError, CaseError
from ..results import labelled as _labelled, provenance
from ..gusts.turbulence import SPECTRA, gust_psd, turbulence_gust, variance_below
from .simulation import check_transient
from ..runtime import blas_limited

OUTPUTS = ("tip_deflection_m", "tip_velocity_m_s", "root_shear_n", "root_bending_moment_n_m")
"""Output names of the PSD analysis: m, m/s, N, N m."""


# ----------------------------------------------------------------------------- helpers

def _positive(name: str, value, unit: str = "") -> float:
    """A finite positive number (the package's check, :mod:`aeroplate.inputs`)."""
    return inputs.positive(value, name, unit.strip(), maximum=math.inf)


def _finite(name: str, value, unit: str = "") -> float:
    """A finite number (the package's check, :mod:`aeroplate.inputs`)."""
    return inputs.finite(value, name, unit.strip())


def march(system, speed, alpha0_deg, duration, initial=None, gust_normalwash=None):
    """``system.march`` from the static equilibrium with a gust normal-wash history."""
    return system.march(speed, alpha0_deg, duration, initial=initial,
                        gust_normalwash=gust_normalwash)


_INTEGRAL_CACHE: dict = {}




def inertia_integrals(structure, thickness=None) -> tuple[np.ndarray, np.ndarray]:
    """(int m W_k dA, int m y W_k dA) per mode on the FE mesh (kg^0.5, kg^0.5 m), m = rho_m h
    the plate's mass per area: h uniform, or ``thickness(x, y)`` (m) where it varies over
    the planform (a geometry's ``thickness_at``; the cache knows it by equality).

    Assembled as load vectors of the bending basis with a degree-4 rule, exact for
    the Morley (P2) shapes times y on a uniform plate.
    """
    import skfem

    from ..structure import fe

    key = (id(structure), thickness)
    hit = _INTEGRAL_CACHE.get(key)
    if hit is not None and hit[0] is structure:
        return hit[1], hit[2]
    mesh = skfem.MeshTri(np.ascontiguousarray(structure.mesh_points, dtype=float),
                         np.ascontiguousarray(structure.mesh_triangles))
    basis = skfem.CellBasis(mesh, fe.bending_element(structure.element), intorder=4)

    def m(w):
        h = structure.thickness if thickness is None else thickness(w.x[0], w.x[1])
        return structure.density * h

    @skfem.LinearForm
    def area(v, w):
        return m(w) * v

    @skfem.LinearForm
    def first_moment(v, w):
        return m(w) * w.x[1] * v

    modes = np.asarray(structure.modes)
    m0 = area.assemble(basis) @ modes
    m1 = first_moment.assemble(basis) @ modes
    if len(_INTEGRAL_CACHE) > 8:
        _INTEGRAL_CACHE.clear()
    _INTEGRAL_CACHE[key] = (structure, m0, m1)
    return m0, m1


@dataclass(frozen=True, eq=False)
class LoadRows:
    """Row vectors of the root loads: sum_i F_i = s (l2 . Gamma' + l1 . Gamma), same for F_i y_i."""

    shear_l1: np.ndarray
    shear_l2: np.ndarray
    moment_l1: np.ndarray
    moment_l2: np.ndarray
    mass: np.ndarray
    mass_moment: np.ndarray


def load_rows(system, speed: float) -> LoadRows:
    lat = system.lattice
    s = lat.load_scale(speed, system.case.air.density)
    ones = np.ones(lat.n_wing)
    y = np.asarray(lat.layout.y_mid, dtype=float)
    g = system.case.geometry
    m0, m1 = inertia_integrals(system.structure, g.thickness_at if g.thickness_table else None)
    return LoadRows(s * ones @ lat.L1, s * ones @ lat.L2, s * y @ lat.L1, s * y @ lat.L2, m0, m1)


def _gamma_maps(system):
    """Gamma = Xa a + Sa w: (Xa, Sa), with Xa = I, Sa = 0 for the full order."""
    return np.asarray(system.aero.Xa), np.asarray(system.aero.Sa)


# ----------------------------------------------------------------------------- linearization

@dataclass(frozen=True, eq=False)
class LinearizedSystem:
    """The gust-driven linear step about a static equilibrium, with its output rows.

    x' = Phi x + Bn u' + Bc u,  y = O0 x + O1 x' + D0 u + D1 u' (at the half step).

    Attributes
    ----------
    speed (m/s), alpha0_deg, dt (s)
    static : the StaticEquilibrium linearized about
    Phi, Bn, Bc : step matrices, x = [a; v; q - q_s]
    collocation_x : (n_wing,) m, chordwise position of each gust input
    outputs : {name: (O0, O1, D0, D1)} for the names of ``OUTPUTS``
    static_outputs : {name: value at the equilibrium} (N, N m for the loads)
    """

    speed: float
    alpha0_deg: float
    dt: float
    static: object
    Phi: np.ndarray
    Bn: np.ndarray
    Bc: np.ndarray
    collocation_x: np.ndarray
    outputs: dict
    static_outputs: dict

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]

    @property
    def nyquist_hz(self) -> float:
        return 0.5 / self.dt

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.Phi)

    def gust_input(self, frequency) -> np.ndarray:
        """b(f): (n_f, n_wing) normal-wash per m/s of apex gust, frozen and convected."""
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
        return -np.exp(-2j * np.pi * f[:, None] * self.collocation_x[None, :] / self.speed) \
            / self.speed

    def frequency_response(self, frequency, names=OUTPUTS) -> dict:
        """H_y(f) per m/s of apex gust velocity for each output name: {name: (n_f,) complex}."""
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
        z = np.exp(2j * np.pi * f * self.dt)
        lam, V = np.linalg.eig(self.Phi)
        cond = np.linalg.cond(V)
        out = {k: np.empty(f.size, dtype=complex) for k in names}
        if cond < 1e8:
            Vi = np.linalg.inv(V)
            Pn, Pc = Vi @ self.Bn, Vi @ self.Bc
            rows = {k: (self.outputs[k][0] @ V, self.outputs[k][1] @ V) for k in names}
            for sl in _chunks(f.size, 4096):
                b = self.gust_input(f[sl])  # (m, n_wing)
                zz = z[sl]
                g = (zz[:, None] * (b @ Pn.T) + b @ Pc.T) / (zz[:, None] - lam[None, :])
                for k in names:
                    O0, O1, D0, D1 = self.outputs[k]
                    r0, r1 = rows[k]
                    out[k][sl] = g @ r0 + zz * (g @ r1) + b @ D0 + zz * (b @ D1)
            return out
        n = self.n_states  # ill-conditioned eigenvectors: solve per frequency
        for i in range(f.size):
            b = self.gust_input(f[i])[0]
            X = np.linalg.solve(z[i] * np.eye(n) - self.Phi, (z[i] * self.Bn + self.Bc) @ b)
            for k in names:
                O0, O1, D0, D1 = self.outputs[k]
                out[k][i] = (O0 + z[i] * O1) @ X + (D0 + z[i] * D1) @ b
        return out

    def impulse_response(self, n_steps: int, name: str = "tip_deflection_m") -> np.ndarray:
        """Markov parameters h_j (n_steps + 2, n_wing), y^{k+1/2} = sum_{j>=-1} h_j . u_{k-j}.

        Row 0 is h_{-1} (the direct term on u at t + dt), row j + 1 is h_j.  Built from
        x_k = Bn u_k + sum_{j>=1} Phi^{j-1} (Phi Bn + Bc) u_{k-j}, independent of the march.
        """
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise CaseError(f"n_steps must be a positive integer; got {n_steps!r}")
        O0, O1, D0, D1 = self.outputs[name]
        G = self.Phi @ self.Bn + self.Bc
        # M_0 = Bn, M_j = Phi^{j-1} G: rows p0 = O0 Phi^{j-1}, p1 = O1 Phi^{j-1}
        h = np.zeros((n_steps + 2, self.Bn.shape[1]))
        h[0] = O1 @ self.Bn + D1
        p0, p1 = O0.copy(), O1.copy()
        h[1] = O0 @ self.Bn + p1 @ G + D0  # j = 0: O0 M_0 + O1 M_1
        for j in range(1, n_steps + 1):
            # h_j = O0 M_j + O1 M_{j+1} = p0 G + (p1 Phi) G, with p = O Phi^{j-1}
            p1 = p1 @ self.Phi
            h[j + 1] = p0 @ G + p1 @ G
            p0 = p0 @ self.Phi
        return h


def _chunks(n: int, size: int):
    for i in range(0, n, size):
        yield slice(i, min(n, i + size))


def linearize(system, speed: float, alpha0_deg: float, static=None) -> LinearizedSystem:
    """The linearized gust step of ``system`` about its static equilibrium at (U, alpha0).

    For a system built with ``nonlinear=False`` this is the linear system itself; for the
    nonlinear one it is the tangent system (stiffness of F_N at the deflected plate).
    """
    U = _positive("speed", speed, " m/s")
    a0 = _finite("alpha0_deg", alpha0_deg, " deg")
    eq = system.static(U, a0) if static is None else static
    b = system.blocks(U)
    dt = b.dt
    Phi = system.transition_matrix(U, eq.q)
    Bn, Bc = system.gust_input_matrices(U, eq.q)
    n, na = system.n_modes, system.aero.n_states
    nx = na + 2 * n
    tip = np.asarray(system.tip_shape)
    rows = load_rows(system, U)
    Xa, Sa = _gamma_maps(system)
    # Gamma deviation = [Xa, Sa Ev, Sa Eq] x + Sa u
    Gx = np.hstack([Xa, Sa @ b.Ev, Sa @ b.Eq])
    zero = np.zeros(nx)
    nw = system.lattice.n_wing
    zu = np.zeros(nw)
    outputs = {"tip_deflection_m": (np.concatenate([np.zeros(na + n), tip]), zero, zu, zu),
               "tip_velocity_m_s": (np.concatenate([np.zeros(na), tip, np.zeros(n)]), zero,
                                    zu, zu)}
    for name, l1, l2, mm in (("root_shear_n", rows.shear_l1, rows.shear_l2, rows.mass),
                             ("root_bending_moment_n_m", rows.moment_l1, rows.moment_l2,
                              rows.mass_moment)):
        inert = np.zeros(nx)
        inert[na:na + n] = mm / dt  # the mid-step acceleration (v' - v) / dt
        outputs[name] = (l1 @ Gx + inert, l2 @ Gx - inert, l1 @ Sa, l2 @ Sa)
    outputs = {k: tuple(_readonly(r) for r in rows_) for k, rows_ in outputs.items()}
    # static loads: Gamma_s = S w_eq, the steady lattice solution
    S = system.static_map
    w_eq = b.Eq @ eq.q - np.radians(a0) * np.ones(nw)
    G_s = S @ w_eq
    static_outputs = {"tip_deflection_m": float(tip @ eq.q), "tip_velocity_m_s": 0.0,
                      "root_shear_n": float((rows.shear_l1 + rows.shear_l2) @ G_s),
                      "root_bending_moment_n_m": float((rows.moment_l1 + rows.moment_l2) @ G_s)}
    return LinearizedSystem(U, a0, dt, eq, _readonly(Phi), _readonly(Bn), _readonly(Bc),
                            _readonly(np.asarray(system.lattice.layout.collocation_x,
                                                 dtype=float)),
                            outputs, static_outputs)


# ----------------------------------------------------------------------------- time-domain loads

def time_domain_outputs(system, speed: float, alpha0_deg: float, run, gust_normalwash=None,
                        ) -> dict:
    """Tip deflection/velocity at the steps and root shear/moment at the half steps of a march.

    The aerodynamic state history is rebuilt from the march's q, v and the gust by the
    same recursion the march uses (a' = Pa a + Gn w' + Gc w, from the equilibrium
    vortices), so the loads are those the march applied.

    Returns
    -------
    {name: array}: ``tip_deflection_m``, ``tip_velocity_m_s`` (n_steps + 1,),
    ``root_shear_n``, ``root_bending_moment_n_m`` (n_steps,) at t_k + dt / 2.
    """
    U = float(speed)
    b = system.blocks(U)
    dt = b.dt
    q, v = np.asarray(run.q), np.asarray(run.v)
    nk = q.shape[0]
    nw = system.lattice.n_wing
    w_alpha = -np.radians(float(alpha0_deg)) * np.ones(nw)
    wg = np.zeros((nk, nw)) if gust_normalwash is None else np.asarray(gust_normalwash)[:nk]
    w = v @ b.Ev.T + q @ b.Eq.T + w_alpha + wg
    a_s = system.aero
    eq = run.static
    w_eq = b.Eq @ eq.q + w_alpha
    Xa, Sa = _gamma_maps(system)
    Pa = np.asarray(a_s.Pa)
    Gn = np.asarray(a_s.Gn)
    Gc = np.asarray(a_s.Gc)
    a = np.asarray(a_s.initial_state(system.static_map, w_eq, w[0]), dtype=float)
    drive = w[1:] @ Gn.T + w[:-1] @ Gc.T
    A = np.empty((nk, a.size))
    A[0] = a
    for k in range(nk - 1):
        a = Pa @ a + drive[k]
        A[k + 1] = a
    rows = load_rows(system, U)
    out = {"tip_deflection_m": run.tip_deflection, "tip_velocity_m_s": run.tip_velocity}
    qdd = (v[1:] - v[:-1]) / dt
    for name, l1, l2, mm in (("root_shear_n", rows.shear_l1, rows.shear_l2, rows.mass),
                             ("root_bending_moment_n_m", rows.moment_l1, rows.moment_l2,
                              rows.mass_moment)):
        e = A @ (l1 @ Xa) + w @ (l1 @ Sa)  # l1 . Gamma_k
        f = A @ (l2 @ Xa) + w @ (l2 @ Sa)
        out[name] = e[:-1] + f[1:] - qdd @ mm
    return out


# ----------------------------------------------------------------------------- PSD analysis

def frequency_grid(lin: LinearizedSystem, n_uniform: int = 8000, n_log: int = 3000,
                   n_pole: int = 192) -> np.ndarray:
    """Frequencies (Hz) on [0, f_N]: log + uniform grid and tan-spaced points at every pole."""
    fN = lin.nyquist_hz
    parts = [np.linspace(0.0, fN, n_uniform), np.geomspace(fN * 1e-7, fN, n_log)]
    lam = lin.eigenvalues()
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, n_pole + 2)[1:-1]
    for z in lam:
        if z.imag < 0 or abs(z) == 0:
            continue
        fj = abs(np.angle(z)) / (2 * np.pi * lin.dt)
        bw = max(-np.log(abs(z)), 1e-12) / (2 * np.pi * lin.dt)
        parts.append(fj + bw * np.tan(theta))
    f = np.concatenate(parts)
    return np.unique(f[(f >= 0) & (f <= fN)])


@dataclass(frozen=True)
class SpectralStatistics:
    """RMS (about the static equilibrium) and N0 of one output from the PSD integral."""

    rms: float
    n0_hz: float
    static: float

    def to_dict(self) -> dict:
        return {"rms": float(self.rms), "n0_hz": float(self.n0_hz), "static": float(self.static)}


@dataclass(frozen=True, eq=False)
class LinearRandomResponse:
    """Linear PSD answer: per-output RMS and Rice's N0 for a vertical-gust spectrum.

    Attributes
    ----------
    outputs : {name: SpectralStatistics} for ``OUTPUTS`` (m, m/s, N, N m)
    thickness : plate thickness h, m
    frequency : (n_f,) Hz
    gust_psd : (n_f,) (m/s)^2/Hz
    tip_psd : (n_f,) m^2/Hz
    nyquist_hz : upper limit of the integral
    gust_variance_resolved : share of sigma^2 below it
    max_abs_eigenvalue : stability margin of the linearized step (< 1)
    """

    outputs: dict
    thickness: float
    frequency: np.ndarray = field(repr=False)
    gust_psd: np.ndarray = field(repr=False)
    tip_psd: np.ndarray = field(repr=False)
    nyquist_hz: float = 0.0
    gust_variance_resolved: float = 1.0
    max_abs_eigenvalue: float = 0.0

    @property
    def rms_deflection_over_thickness(self) -> float:
        return self.outputs["tip_deflection_m"].rms / self.thickness

    @property
    def n0_hz(self) -> float:
        return self.outputs["tip_deflection_m"].n0_hz

    @describes()
    def to_xarray(self):
        """Dataset of the gust PSD and the tip-deflection PSD against frequency."""
        import xarray as xr
        ds = xr.Dataset({"gust_psd": ("frequency", self.gust_psd, {"units": "m2 s-2 Hz-1"}),
                         "tip_deflection_psd": ("frequency", self.tip_psd,
                                                {"units": "m2 Hz-1"})},
                        coords={"frequency": ("frequency", self.frequency, {"units": "Hz"})})
        for k, v in self.outputs.items():
            ds.attrs[f"rms_{k}"] = float(v.rms)
            ds.attrs[f"n0_hz_{k}"] = float(v.n0_hz)
        return ds

    def to_dict(self) -> dict:
        return {"rms_deflection_over_thickness": float(self.rms_deflection_over_thickness),
                "n0_hz": float(self.n0_hz),
                "outputs": {k: v.to_dict() for k, v in self.outputs.items()},
                "nyquist_hz": float(self.nyquist_hz),
                "gust_variance_resolved": float(self.gust_variance_resolved),
                "max_abs_eigenvalue": float(self.max_abs_eigenvalue)}


class UnstableLinearization(AeroplateError, ValueError):
    """The linearized system is unstable: no stationary random response exists."""


@blas_limited
def psd_response(system, speed: float, alpha0_deg: float, spectrum: str, scale_m: float,
                 sigma_m_s: float, lin: LinearizedSystem | None = None,
                 frequencies=None) -> LinearRandomResponse:
    """RMS and N0 of every output for a frozen vertical-gust spectrum (module docstring).

    ``lin`` reuses a linearization; ``frequencies`` (Hz, increasing, within [0, f_N])
    replaces the integration grid of :func:`frequency_grid`.

    Raises UnstableLinearization (a ValueError) when the linearized step has |z| >= 1:
    beyond a flutter boundary there is no stationary response to integrate.
    """
    if spectrum not in SPECTRA:
        raise CaseError(f"spectrum must be one of {', '.join(SPECTRA)}; got {spectrum!r}")
    _positive("scale_m", scale_m, " m")
    _positive("sigma_m_s", sigma_m_s, " m/s")
    lin = linearize(system, speed, alpha0_deg) if lin is None else lin
    lam = lin.eigenvalues()
    k = int(np.argmax(np.abs(lam)))
    if abs(lam[k]) >= 1.0:
        f = abs(np.angle(lam[k])) / (2 * np.pi * lin.dt)
        raise UnstableLinearization(
            f"the linearized system at U = {lin.speed:g} m/s, alpha0 = {lin.alpha0_deg:g} deg is "
            f"unstable (largest |z| = {abs(lam[k]):.6f} at {f:.1f} Hz): no stationary random "
            "response exists; choose a speed below the flutter boundary (see the flutter scan)")
    if frequencies is None:
        f = frequency_grid(lin)
    else:
        f = np.asarray(frequencies, dtype=float)
        if f.ndim != 1 or f.size < 2 or np.any(np.diff(f) <= 0) or f[0] < 0 \
                or f[-1] > lin.nyquist_hz * (1 + 1e-12):
            raise CaseError("frequencies must be an increasing grid of at least two values in "
                            f"[0, {lin.nyquist_hz:g}] Hz")
    H = lin.frequency_response(f)
    P = gust_psd(spectrum, f, lin.speed, scale_m, sigma_m_s)
    outs = {}
    for name in OUTPUTS:
        S = np.abs(H[name]) ** 2 * P
        var = float(np.trapezoid(S, f))
        m2 = float(np.trapezoid(f**2 * S, f))
        outs[name] = SpectralStatistics(math.sqrt(var), math.sqrt(m2 / var) if var > 0 else 0.0,
                                        lin.static_outputs[name])
    resolved = variance_below(spectrum, lin.nyquist_hz, lin.speed, scale_m, sigma_m_s) \
        / float(sigma_m_s) ** 2
    return LinearRandomResponse(outs, system.structure.thickness, _readonly(f), _readonly(P),
                                _readonly(np.abs(H["tip_deflection_m"]) ** 2 * P),
                                lin.nyquist_hz, resolved, float(abs(lam[k])))


# ----------------------------------------------------------------------------- Monte Carlo

def mean_square_interval(mean_squares, confidence: float = 0.95) -> tuple[float, tuple]:
    """RMS from per-realization mean squares and its Student-t interval (sqrt of the bounds).

    Returns (rms, (low, high)); the interval is (nan, nan) for a single realization.
    """
    x = np.asarray(mean_squares, dtype=float)
    mu = float(x.mean())
    if x.size < 2:
        return math.sqrt(mu), (float("nan"), float("nan"))
    half = float(stats.t.ppf(0.5 + confidence / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return math.sqrt(mu), (math.sqrt(max(mu - half, 0.0)), math.sqrt(mu + half))


def mean_interval(values, confidence: float = 0.95) -> tuple[float, tuple]:
    x = np.asarray(values, dtype=float)
    mu = float(x.mean())
    if x.size < 2:
        return mu, (float("nan"), float("nan"))
    half = float(stats.t.ppf(0.5 + confidence / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return mu, (mu - half, mu + half)


def control_variate_interval(values, controls, expected_control: float,
                             confidence: float = 0.95) -> tuple[float, tuple, float]:
    """Mean of ``values`` corrected by a control of known expectation, with its t interval.

    x_i' = x_i - beta (c_i - E c), beta = cov(x, c) / var(c) from the sample; the interval
    uses the residual variance with N - 2 degrees of freedom.  Returns (mean, (low, high),
    correlation of x and c); the interval is (nan, nan) below three realizations.
    """
    x = np.asarray(values, dtype=float)
    c = np.asarray(controls, dtype=float)
    if x.size < 3 or np.var(c) == 0:
        return float(x.mean()), (float("nan"), float("nan")), float("nan")
    C = np.cov(x, c)
    beta = C[0, 1] / C[1, 1]
    r = float(C[0, 1] / math.sqrt(C[0, 0] * C[1, 1])) if C[0, 0] > 0 else float("nan")
    adj = x - beta * (c - expected_control)
    mu = float(adj.mean())
    s2 = float(np.sum((adj - mu) ** 2) / (x.size - 2))
    half = float(stats.t.ppf(0.5 + confidence / 2, x.size - 2) * math.sqrt(s2 / x.size))
    return mu, (mu - half, mu + half), r


def _plain(x):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


@dataclass(frozen=True, eq=False)
class MonteCarloStatistics:
    """Ensemble statistics of N realizations (about the static equilibrium of the system).

    Attributes
    ----------
    rms_deflection_over_thickness, ci95 : tip RMS / h and its 95 % interval
    peak_deflection_over_thickness, peak_ci95 : mean of the per-realization max |w - w_s| / h
    mean_shift_over_thickness : mean of (w - w_s) / h (a nonlinear drift of the mean)
    rms_root_bending_moment_n_m, rms_root_shear_n, rms_tip_velocity_m_s : ensemble RMS
    rms_deflection_over_thickness_cv, ci95_cv, control_correlation : the same RMS with the
        apex gust's mean square over the window as a control variate (its expectation, the
        synthesized in-band variance, is known); None when the gusts carry no series
    mean_squares : (N,) per-realization mean square of w - w_s, m^2
    gust_mean_squares : (N,) per-realization mean square of the apex gust, (m/s)^2
    peaks : (N,) per-realization max |w - w_s|, m
    transient_s, window_s : discarded start and analysed length per realization
    """

    rms_deflection_over_thickness: float
    ci95: tuple
    peak_deflection_over_thickness: float
    peak_ci95: tuple
    mean_shift_over_thickness: float
    rms_tip_velocity_m_s: float
    rms_root_shear_n: float
    rms_root_bending_moment_n_m: float
    mean_squares: np.ndarray = field(repr=False)
    peaks: np.ndarray = field(repr=False)
    rms_deflection_over_thickness_cv: float | None = None
    ci95_cv: tuple | None = None
    control_correlation: float | None = None
    gust_mean_squares: np.ndarray | None = field(default=None, repr=False)
    transient_s: float = 0.0
    window_s: float = 0.0
    realizations: int = 0

    def to_dict(self) -> dict:
        return {"rms_deflection_over_thickness": float(self.rms_deflection_over_thickness),
                "ci95": [_plain(c) for c in self.ci95],
                "peak_deflection_over_thickness": float(self.peak_deflection_over_thickness),
                "peak_ci95": [_plain(c) for c in self.peak_ci95],
                "mean_shift_over_thickness": float(self.mean_shift_over_thickness),
                "rms_tip_velocity_m_s": float(self.rms_tip_velocity_m_s),
                "rms_root_shear_n": float(self.rms_root_shear_n),
                "rms_root_bending_moment_n_m": float(self.rms_root_bending_moment_n_m),
                "rms_deflection_over_thickness_cv": _plain(self.rms_deflection_over_thickness_cv),
                "ci95_cv": None if self.ci95_cv is None else [_plain(c) for c in self.ci95_cv],
                "control_correlation": _plain(self.control_correlation),
                "transient_s": float(self.transient_s), "window_s": float(self.window_s),
                "realizations": int(self.realizations)}


def default_transient_s(system) -> float:
    """5 / (zeta_1 omega_1): five time constants of the structural damping, s."""
    C = np.asarray(system.structure.damping_matrix)
    rate = 0.5 * float(np.min(np.diag(C)))
    return 5.0 / rate if rate > 0 else 5.0


def transient_for(system, transient_s, duration: float) -> float:
    """The transient (s) a run of ``duration`` s discards: ``transient_s`` as given
    (checked by :func:`aeroplate.analyses.simulation.check_transient`), or the default
    :func:`default_transient_s`, which the duration must exceed."""
    if transient_s is not None:
        check_transient(transient_s, duration)
        return float(transient_s)
    tr = default_transient_s(system)
    if not tr < duration:
        raise CaseError(f"duration {duration:g} s is shorter than the default transient "
                        f"5 / (zeta_1 omega_1) = {tr:.3g} s that each run discards; give a "
                        f"duration longer than {tr:.3g} s (--duration), or, from Python, a "
                        "shorter transient_s")
    return tr


@blas_limited
def monte_carlo(system, speed: float, alpha0_deg: float, gusts, duration: float,
                transient_s: float | None = None, static=None) -> MonteCarloStatistics:
    """March every gust of ``gusts`` from the static equilibrium and collect the statistics."""
    U = _positive("speed", speed, " m/s")
    T = _positive("duration", duration, " s")
    gusts = list(gusts)
    if not gusts:
        raise CaseError("monte_carlo needs at least one gust realization; got none")
    tr = transient_for(system, transient_s, T)
    eq = system.static(U, alpha0_deg) if static is None else static
    dt = system.blocks(U).dt
    n_steps = int(round(T / dt))
    t = np.arange(n_steps + 1) * dt
    start = int(round(tr / dt))
    x = np.asarray(system.lattice.layout.collocation_x, dtype=float)
    h = system.structure.thickness
    ms, pk, mean, vel, shear, moment, ctrl = [], [], [], [], [], [], []
    expected = [getattr(getattr(g, "series", None), "expected_variance", None) for g in gusts]
    with_control = all(e is not None for e in expected) and len(set(expected)) == 1
    for g in gusts:
        wg = g.normalwash(x, t, U)
        run = march(system, U, alpha0_deg, T, initial=eq, gust_normalwash=wg)
        out = time_domain_outputs(system, U, alpha0_deg, run, wg)
        dw = out["tip_deflection_m"][start:] - eq.tip_deflection
        ms.append(float(np.mean(dw**2)))
        pk.append(float(np.max(np.abs(dw))))
        mean.append(float(np.mean(dw)))
        vel.append(float(np.mean(out["tip_velocity_m_s"][start:] ** 2)))
        shear.append(out["root_shear_n"][start:])
        moment.append(out["root_bending_moment_n_m"][start:])
        if with_control:
            ctrl.append(float(np.mean(g.velocity(t[start:], U) ** 2)))
    # loads about their static values: the steady lattice load at the equilibrium
    s0, m0 = static_root_loads(system, U, alpha0_deg, eq)
    rms, ci = mean_square_interval(ms)
    pmean, pci = mean_interval(pk)
    cv = {}
    if with_control:
        m_cv, ci_cv, r = control_variate_interval(ms, ctrl, expected[0])

        def root(v):
            return math.sqrt(max(v, 0.0)) / h if np.isfinite(v) else float("nan")

        cv = dict(rms_deflection_over_thickness_cv=root(m_cv),
                  ci95_cv=(root(ci_cv[0]), root(ci_cv[1])), control_correlation=r,
                  gust_mean_squares=_readonly(ctrl))
    return MonteCarloStatistics(
        rms / h, (ci[0] / h, ci[1] / h), pmean / h, (pci[0] / h, pci[1] / h),
        float(np.mean(mean)) / h, math.sqrt(float(np.mean(vel))),
        math.sqrt(float(np.mean([np.mean((s - s0) ** 2) for s in shear]))),
        math.sqrt(float(np.mean([np.mean((s - m0) ** 2) for s in moment]))),
        _readonly(ms), _readonly(pk), transient_s=tr, window_s=T - start * dt,
        realizations=len(gusts), **cv)


def static_root_loads(system, speed, alpha0_deg, eq) -> tuple[float, float]:
    """(root shear N, root bending moment N m) of the steady lattice at an equilibrium."""
    b = system.blocks(speed)
    rows = load_rows(system, speed)
    w_eq = b.Eq @ eq.q - np.radians(float(alpha0_deg)) * np.ones(system.lattice.n_wing)
    G = system.static_map @ w_eq
    return (float((rows.shear_l1 + rows.shear_l2) @ G),
            float((rows.moment_l1 + rows.moment_l2) @ G))


# ----------------------------------------------------------------------------- the analysis

@dataclass(frozen=True, eq=False)
class TurbulenceResponse:
    """Linear PSD answer beside linear and nonlinear Monte Carlo for one turbulence case.

    Attributes
    ----------
    linear : PSD answer of the linear system (the check target of ``linear_monte_carlo``)
    tangent : PSD answer of the nonlinear system linearized about its deflected equilibrium
        (None if that linearization is unstable)
    nonlinear, linear_monte_carlo : MonteCarloStatistics of the same realizations
    sigma_target_m_s, sigma_in_band_m_s, sigma_measured_m_s, sigma_measured_run_m_s :
        the gust check: target sigma_w, its share below the Nyquist frequency, the RMS of the
        synthesized records, and the RMS of the apex gust over the analysed windows
    settings : speed, alpha0, spectrum, scale, seeds, duration, dt
    """

    linear: LinearRandomResponse
    tangent: LinearRandomResponse | None
    nonlinear: MonteCarloStatistics
    linear_monte_carlo: MonteCarloStatistics
    sigma_target_m_s: float
    sigma_in_band_m_s: float
    sigma_measured_m_s: float
    sigma_measured_run_m_s: float
    settings: dict
    labels: object = None  # ModelLabels of the system that produced it
    case: object = None  # the case of that system

    @describes()
    def to_xarray(self):
        """Dataset: the linear PSDs against frequency, per-realization statistics, settings."""
        ds = self.linear.to_xarray()
        h = self.linear.thickness
        for name, mc in (("nonlinear", self.nonlinear), ("linear_mc", self.linear_monte_carlo)):
            ds[f"{name}_rms_over_thickness"] = ("realization", np.sqrt(mc.mean_squares) / h)
            ds[f"{name}_peak_over_thickness"] = ("realization", mc.peaks / h)
        ds = ds.assign_coords(realization=np.arange(self.nonlinear.realizations)
                              + int(self.settings.get("seed", 0)))
        ds.attrs.update({k: (v if isinstance(v, (int, float, str)) else str(v))
                         for k, v in self.settings.items()})
        if self.case is not None:  # the case TOML and the package version
            ds.attrs.update(provenance(self.case, self.labels))
        return ds

    def to_dict(self) -> dict:
        """The JSON form, with the labels of the model that produced it."""
        out = self._plain_dict()
        return out | ({} if self.labels is None else self.labels.to_dict())

    def _plain_dict(self) -> dict:
        nl, lm = self.nonlinear.to_dict(), self.linear_monte_carlo.to_dict()
        return {
            "linear": {"rms_deflection_over_thickness": self.linear.rms_deflection_over_thickness,
                       "n0_hz": self.linear.n0_hz, **{k: v for k, v in self.linear.to_dict().items()
                                                      if k not in ("rms_deflection_over_thickness",
                                                                   "n0_hz")}},
            "nonlinear": nl,
            "linear_monte_carlo": lm,
            "gust_check": {"sigma_target_m_s": float(self.sigma_target_m_s),
                           "sigma_measured_m_s": float(self.sigma_measured_m_s),
                           "sigma_in_band_m_s": float(self.sigma_in_band_m_s),
                           "sigma_measured_run_m_s": float(self.sigma_measured_run_m_s)},
            "tangent_linear": None if self.tangent is None else self.tangent.to_dict(),
            "settings": dict(self.settings),
        }


@blas_limited
def turbulence_response(system_nonlinear, system_linear, speed: float, alpha0_deg: float,
                        spectrum: str, scale_m: float, sigma_m_s: float, realizations: int,
                        duration: float, seed: int = 0,
                        transient_s: float | None = None) -> TurbulenceResponse:
    """Tip response to continuous vertical turbulence: linear PSD, linear and nonlinear MC.

    Parameters
    ----------
    system_nonlinear, system_linear : the coupled system with and without the von Karman
        terms (same lattice and aerodynamic reduction)
    speed, alpha0_deg : airspeed (m/s) and incidence (deg)
    spectrum : ``"von-karman"`` or ``"dryden"``
    scale_m : the turbulence scale L, m
    sigma_m_s : the RMS vertical gust velocity sigma_w, m/s
    realizations : N >= 1 (seeds seed .. seed + N - 1)
    seed : the first realization's seed
    duration : length of each realization, s (including the transient)
    transient_s : discarded start, s (default :func:`default_transient_s`)
    """
    U = _positive("speed", speed, " m/s")
    a0 = _finite("alpha0_deg", alpha0_deg, " deg")
    if spectrum not in SPECTRA:
        raise CaseError(f"spectrum must be one of {', '.join(SPECTRA)}; got {spectrum!r}")
    L = _positive("scale_m", scale_m, " m")
    sig = _positive("sigma_m_s", sigma_m_s, " m/s")
    if isinstance(realizations, bool) or not isinstance(realizations, (int, np.integer)) \
            or realizations < 1:
        raise CaseError(f"realizations must be a positive integer; got {realizations!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CaseError(f"seed must be a non-negative integer; got {seed!r}")
    T = _positive("duration", duration, " s")
    if system_linear.nonlinear:
        raise CaseError("system_linear must be built with nonlinear=False")
    if system_linear.aero.n_states != system_nonlinear.aero.n_states:
        raise CaseError("system_linear and system_nonlinear must share the aerodynamic model; "
                        f"got {system_linear.aero.describe()} and "
                        f"{system_nonlinear.aero.describe()}")
    tr = transient_for(system_nonlinear, transient_s, T)
    dt = system_nonlinear.blocks(U).dt
    chord = float(system_nonlinear.lattice.chord)
    linear = psd_response(system_linear, U, a0, spectrum, L, sig)
    try:
        tangent = psd_response(system_nonlinear, U, a0, spectrum, L, sig)
    except UnstableLinearization:
        tangent = None
    gusts = [turbulence_gust(spectrum, L, sig, seed + i, T, U, dt, chord_m=chord)
             for i in range(int(realizations))]
    nonlinear = monte_carlo(system_nonlinear, U, a0, gusts, T, tr)
    lin_mc = monte_carlo(system_linear, U, a0, gusts, T, tr)
    rec = np.concatenate([g.series.values_m_s for g in gusts])
    n_steps = int(round(T / dt))
    t = np.arange(int(round(tr / dt)), n_steps + 1) * dt
    run = np.concatenate([g.velocity(t, U) for g in gusts])
    return _labelled(system_nonlinear, TurbulenceResponse(
        linear, tangent, nonlinear, lin_mc, sig, math.sqrt(linear.gust_variance_resolved) * sig,
        float(np.sqrt(np.mean(rec**2))), float(np.sqrt(np.mean(run**2))),
        {"speed_m_s": U, "alpha0_deg": a0, "spectrum": spectrum, "scale_m": L,
         "sigma_m_s": sig, "realizations": int(realizations), "seed": int(seed),
         "duration_s": T, "transient_s": tr, "dt_s": dt,
         "aero": system_nonlinear.aero.describe()}))
