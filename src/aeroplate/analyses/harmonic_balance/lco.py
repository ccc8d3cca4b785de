"""The autonomous LCO branch: from the Neimark-Sacker point, continued in airspeed; and the
periodic state of a curve point for the time march."""

from __future__ import annotations


import numpy as np

from ...errors import CaseError
from ...results import labelled as _labelled
from .operators import GustHarmonics, discrete_operators
from .problems import _coordinate_scale, lco_problem, newton, tip_statistics
from .results import LcoBranch, _frozen
from ...runtime import blas_limited
# ----------------------------------------------------------------------------- LCO branch

@blas_limited
def neimark_sacker_point(system, alpha0_deg: float, speed_start: float, speed_stop: float,
                         step: float = 0.5, tol: float = 1e-4):
    """Flutter onset: the first airspeed where the largest |z| of the step linearized about
    the static equilibrium (``system.transition_matrix(U, eq.q)``) crosses 1.

    Scans [speed_start, speed_stop] in ``step`` m/s, then bisects to ``tol`` m/s.
    Returns (speed, omega (rad/s), q-part of the critical eigenvector (n,) complex,
    static equilibrium) or None when the system stays stable.
    """
    def crit(U):
        eq = system.static(U, alpha0_deg)
        z, V = np.linalg.eig(system.transition_matrix(U, eq.q))
        i = int(np.argmax(np.abs(z) - 1e-12 * (z.imag < 0)))
        return abs(z[i]) - 1.0, z[i], V[-system.n_modes:, i], eq

    speeds = np.arange(speed_start, speed_stop + 1e-9, step)
    prev = None
    for U in speeds:
        g = crit(U)
        if g[0] >= 0:
            if prev is None:
                raise CaseError(f"the system is already unstable at speed_start = {U} m/s; "
                                "start the LCO search below the flutter onset")
            lo, hi = prev, U
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                if crit(mid)[0] >= 0:
                    hi = mid
                else:
                    lo = mid
            _, z, phi, eq = crit(hi)
            dt = system.blocks(hi).dt
            return float(hi), float(abs(np.angle(z)) / dt), phi if np.angle(z) >= 0 else \
                phi.conj(), eq
        prev = U
    return None


@blas_limited
def lco_branch_hb(system, alpha0_deg: float, speed_stop: float, speed_start: float = 5.0,
                  n_harmonics: int = 5, start_amplitude_over_thickness: float = 0.05,
                  max_amplitude_over_thickness: float = 20.0, stability: bool = True,
                  stability_stride: int = 4, settings=None,
                  stability_method: str = "monodromy") -> LcoBranch:
    """Limit-cycle branch in airspeed by HB, switched on at the flutter onset.

    The onset (Neimark-Sacker point of the discrete-time step, ``neimark_sacker_point``)
    gives the airspeed, frequency and eigenvector; the branch is entered at a small tip
    amplitude (``start_amplitude_over_thickness``, RMS over h) by solving the HB
    equations with the amplitude fixed and the airspeed free, then continued in
    airspeed (pseudo-arclength, unknowns: harmonics and frequency) to ``speed_stop`` or
    until the amplitude exceeds ``max_amplitude_over_thickness``.

    ``stability_method``: "monodromy" or "hill", as for :func:`.frequency_response_hb`
    (the trivial multiplier of the autonomous orbit is left out of the verdict).

    Returns an LcoBranch (empty of points when there is no onset below speed_stop).
    """
    from ..continuation import ContinuationSettings, continue_branch, tangent
    from ..floquet import periodic_stability, stability_along

    if stability_method not in ("monodromy", "hill"):
        raise CaseError(f"stability_method must be 'monodromy' or 'hill'; got "
                        f"{stability_method!r}")
    found = neimark_sacker_point(system, alpha0_deg, speed_start, speed_stop)
    H = int(n_harmonics)
    n = system.n_modes
    h = system.structure.thickness
    empty = np.zeros(0)
    if found is None:
        return _labelled(system, LcoBranch("hb", H, float(alpha0_deg), float("nan"),
                                           float("nan"), _frozen(empty), _frozen(empty), _frozen(empty), _frozen(empty),
                         _frozen(empty.astype(bool)),
                         _frozen(empty), _frozen(np.zeros((0, 2 * H + 1, n))), (),
                         f"no flutter onset in [{speed_start}, {speed_stop}] m/s"))
    Uc, wc, phi, eq = found
    problem = lco_problem(system, alpha0_deg, H)
    tip = problem.tip
    xs = _coordinate_scale(system)
    phi = phi * np.conj(tip @ phi) / abs(tip @ phi)  # tip motion real: phase condition holds
    amp = start_amplitude_over_thickness * h * np.sqrt(2)  # first-harmonic amplitude of the tip
    X = np.zeros((2 * H + 1, n))
    X[0] = eq.q
    X[1] = amp * phi.real / (tip @ phi).real
    X[2] = -amp * phi.imag / (tip @ phi).real
    # amplitude fixed, airspeed free
    Nn = X.size

    def fixed_amplitude(zv):
        y, U = zv[:-1], zv[-1]
        r, J, dU = problem.jacobian(np.append(y[:Nn] * xs, y[Nn] * 2 * np.pi), U)
        Jy = J.copy()
        Jy[:, :Nn] *= xs
        Jy[:, Nn] *= 2 * np.pi
        rr = np.append(r, (tip @ y[n:2 * n] * xs - amp) / h)
        JJ = np.zeros((Nn + 2, Nn + 2))
        JJ[:Nn + 1, :Nn + 1] = Jy
        JJ[:Nn + 1, -1] = dU
        JJ[-1, n:2 * n] = tip * xs / h
        return rr, JJ

    z0 = np.concatenate([X.ravel() / xs, [wc / (2 * np.pi), Uc]])
    z1, _ = newton(fixed_amplitude, z0, what="LCO branch switching")

    def jac(y, U):
        r, J, dU = problem.jacobian(np.append(y[:Nn] * xs, y[Nn] * 2 * np.pi), U)
        J = J.copy()
        J[:, :Nn] *= xs
        J[:, Nn] *= 2 * np.pi
        return r, J, dU

    settings = ContinuationSettings(ds=0.2, ds_max=1.0) if settings is None else settings
    r, Jy, dU = jac(z1[:-1], z1[-1])
    t = tangent(Jy, dU, None)
    if tip @ t[n:2 * n] < 0:  # follow growing amplitude
        t = -t
    lim = (min(speed_start, Uc) * 0.5, speed_stop)
    branch = continue_branch(jac, z1[:-1], float(z1[-1]), speed_stop, settings, direction=t,
                             p_limits=lim,
                             x_limit=lambda y: (tip @ y[n:2 * n] * xs / h
                                                > max_amplitude_over_thickness * np.sqrt(2)))
    Y = np.array([p.x for p in branch.points])
    U = np.array([p.p for p in branch.points])
    Xs = (Y[:, :Nn] * xs).reshape(len(Y), 2 * H + 1, n)
    freq = Y[:, Nn]
    stats = np.array([tip_statistics(x, tip) for x in Xs])
    stable = np.ones(len(Xs), dtype=bool)
    mult = np.full(len(Xs), np.nan)
    if stability:
        stable, mult, _ = stability_along(
            lambda i: periodic_stability(system, U[i], 2 * np.pi * freq[i], Xs[i],
                                         method=stability_method, autonomous=True),
            len(Xs), [fd.index for fd in branch.folds], stability_stride)
    folds = tuple((float(fd.p), tip_statistics((fd.x[:Nn] * xs).reshape(-1, n), tip)[1] / h)
                  for fd in branch.folds)
    return _labelled(system, LcoBranch("hb", H, float(alpha0_deg), Uc, wc / (2 * np.pi), _frozen(U),
                     _frozen(stats[:, 1] / h), _frozen(stats[:, 0]), _frozen(freq),
                     _frozen(stable), _frozen(mult), _frozen(Xs), folds, branch.message,
                     bool(stability), stability_method=stability_method))


def periodic_state(system, speed: float, alpha0_deg: float, frequency_hz: float,
                   coefficients: np.ndarray, gust: GustHarmonics | None = None,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State (q, v, a) of the periodic solution at t = 0 (gust phase zero), to start a march on it.

    V_k = D_k Q_k and A_k = (z_k I - Pa)^-1 (z_k Gn + Gc)(Ev V_k + Eq Q_k + W_k), summed at t = 0.
    """
    X = np.asarray(coefficients, dtype=float)
    Hn = (X.shape[0] - 1) // 2
    ops = discrete_operators(system, speed)
    aero = system.aero
    Gc = aero.Gc if aero.Gc is not None else np.zeros_like(aero.Gn)
    omega = 2 * np.pi * float(frequency_hz)
    gust = GustHarmonics(0.0) if gust is None else gust
    W = gust.coefficients(omega, speed, ops.collocation_x, alpha0_deg, Hn)
    Q = np.empty((Hn + 1, X.shape[1]), dtype=complex)
    Q[0] = X[0]
    Q[1:] = 0.5 * (X[1::2] - 1j * X[2::2])
    q, v, a = np.zeros(X.shape[1]), np.zeros(X.shape[1]), np.zeros(aero.n_states)
    dt = ops.dt
    for k in range(Hn + 1):
        z = np.exp(1j * k * omega * dt)
        D = (2.0 / dt) * (z - 1.0) / (z + 1.0)
        w = ops.Ev @ (D * Q[k]) + ops.Eq @ Q[k] + W[k]
        A = np.linalg.solve(z * np.eye(aero.n_states) - aero.Pa, z * (aero.Gn @ w) + Gc @ w)
        f = 1.0 if k == 0 else 2.0
        q += f * Q[k].real
        v += f * (D * Q[k]).real
        a += f * A.real
    return q, v, a
