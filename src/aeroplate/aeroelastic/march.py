"""Nonlinear time marching of the coupled system (docs/model.md section 6.3).

From the static equilibrium (not an impulsive start), each step solves

    H q' + F_N(q') / 2 = Rq q + Rv v + Ra a - F_N(q) / 2 + f       (Newton, implicit F_N)
    v' = 2 (q' - q) / dt - v
    a' = Pa a + Gn w' + Gc w,   w = Ev v + Eq q + w_alpha + w_gust,

with the matrices of :mod:`aeroplate.aeroelastic.linearization`.  They are
gathered once per run in :class:`~aeroplate.aeroelastic.operators.StepOperators`,
and the same tuple feeds the compiled loop
(:func:`aeroplate.aeroelastic.operators.compiled_march`, numba) and the plain-numpy test
oracle (:func:`numpy_oracle_march`), which the tests hold equal.  A run that leaves the
finite numbers or runs away stops with
:class:`~aeroplate.errors.DivergenceError`; Newton exceeding its iterations
raises :class:`~aeroplate.errors.ConvergenceError`; both carry the partial
:class:`MarchResult`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import incidence_normalwash, n_steps as count_steps
from ..inputs import alpha0_deg as checked_alpha0
from ..errors import CaseError, ConvergenceError, DivergenceError
from .blocks import speed_blocks
from .operators import StepOperators, compiled_march, step_operators

STATUS_MESSAGES = ("completed", "Newton failed", "non-finite state", "runaway")


@dataclass(frozen=True)
class MarchState:
    """State of the coupled system: modal q (n,), q' (n,) and the aerodynamic state."""

    q: np.ndarray
    v: np.ndarray
    aero: np.ndarray


@dataclass(frozen=True)
class MarchResult:
    """Time history of a nonlinear march (integer steps t_k = k dt).

    Attributes
    ----------
    speed : m/s
    alpha0_deg : deg
    dt : s
    q, v : (n_steps + 1, n) modal displacement and velocity
    tip_shape : (n,) mode values at the tip sensor
    thickness : h, m
    static : the equilibrium the run started from
    newton_iterations : (n_steps,) per step
    aero : description of the aerodynamics
    final_aero_state : aerodynamic state at the last step computed
    completed, message : False when the run stopped early (the arrays hold what was
        computed until then)
    """

    speed: float
    alpha0_deg: float
    dt: float
    q: np.ndarray
    v: np.ndarray
    tip_shape: np.ndarray
    thickness: float
    static: object
    newton_iterations: np.ndarray
    aero: str
    final_aero_state: np.ndarray
    completed: bool
    message: str

    @property
    def final_state(self) -> MarchState:
        """The state at the last step, to continue from."""
        return MarchState(self.q[-1].copy(), self.v[-1].copy(), self.final_aero_state.copy())

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.q.shape[0]) * self.dt

    @property
    def tip_deflection(self) -> np.ndarray:
        return self.q @ self.tip_shape

    @property
    def tip_velocity(self) -> np.ndarray:
        return self.v @ self.tip_shape


def numpy_oracle_march(q0, v0, a0, n_steps, ops: StepOperators, wg, has_gust, cubic, tol,
                       max_iter, tip, runaway):
    """The test oracle: the time loop in plain numpy, written from the equations above and
    not from the compiled step (``march(..., compiled=False)`` runs it).

    It earns its keep as the independent computation the compiled march
    (:mod:`aeroplate.aeroelastic.kernel`, whose arithmetic is reorganized for speed) is
    held equal to, to round-off (``tests/test_aeroelastic.py``, ``tests/test_batch.py``).

    Returns (Q, V, iterations, status, last step index, final aerodynamic state)
    with the kernel's status codes (0 completed, 1 Newton failed, 2 non-finite,
    3 runaway).
    """
    n = q0.shape[0]
    Q = np.empty((n_steps + 1, n))
    V = np.empty((n_steps + 1, n))
    iters = np.zeros(n_steps, dtype=np.int32)
    Q[0], V[0] = q0, v0
    q, v, a = q0.copy(), v0.copy(), a0.copy()
    H = ops.H
    fq = cubic.force(q) if cubic is not None else None
    for k in range(n_steps):
        rhs = ops.Rq @ q + ops.Rv @ v + ops.Ra @ a + ops.f_const
        if has_gust:
            rhs = rhs + ops.Qn @ wg[k + 1] + ops.Qc @ wg[k]
        if cubic is not None:
            rhs = rhs - 0.5 * fq
            qn = ops.Hinv @ (rhs - 0.5 * fq)  # predictor: F_N(q') ~ F_N(q)
            scale = max(np.linalg.norm(rhs), np.linalg.norm(H @ qn), 1e-300)
            fnew = cubic.force(qn)
            r = H @ qn + 0.5 * fnew - rhs
            rn = np.linalg.norm(r)
            converged = False
            for it in range(max_iter):
                # the residual floor is set by the largest term of the equation
                if rn / max(scale, 0.5 * np.linalg.norm(fnew)) < tol:
                    converged = True
                    break
                dq = np.linalg.solve(H + 0.5 * cubic.jacobian(qn), r)
                iters[k] = it + 1
                lam = 1.0  # damped Newton: halve the step until the residual decreases
                for _ in range(12):
                    qt = qn - lam * dq
                    ft = cubic.force(qt)
                    rt = H @ qt + 0.5 * ft - rhs
                    rtn = np.linalg.norm(rt)
                    if rtn < rn or lam < 1e-3:
                        break
                    lam *= 0.5
                qn, fnew, r, rn = qt, ft, rt, rtn
            if not converged:
                return Q, V, iters, 1, k, a
            fq = fnew
        else:
            qn = ops.Hinv @ rhs
        vn = (2.0 / ops.dt) * (qn - q) - v
        a = (ops.Pa @ a + ops.A_vn @ vn + ops.A_qn @ qn + ops.A_vc @ v + ops.A_qc @ q
             + ops.a_const + ((ops.Gn @ wg[k + 1] + ops.Gc @ wg[k]) if has_gust else 0.0))
        q, v = qn, vn
        Q[k + 1], V[k + 1] = q, v
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return Q, V, iters, 2, k + 1, a
        if abs(tip @ q) > runaway:
            return Q, V, iters, 3, k + 1, a
    return Q, V, iters, 0, n_steps, a


def real_part(value, name: str):
    """``value`` itself, or its real part if it is complex with a zero imaginary part;
    CaseError naming ``name`` if the imaginary part is not zero (numpy would discard it
    with only a warning)."""
    if not np.iscomplexobj(value):
        return value
    if np.any(np.imag(value) != 0):
        raise CaseError(f"{name} must be real; got complex values with a non-zero "
                        f"imaginary part")
    return np.real(value)


def gust_array(gust_normalwash, n_steps: int, n_wing: int,
               name: str = "gust normal-wash") -> np.ndarray:
    """The gust normal-wash at the integer steps as an (n_steps + 1, n_wing) array.

    Refused (CaseError naming ``name``) unless it has that shape and finite values: a NaN
    in the input would otherwise surface only as a Newton failure or a non-finite state.
    """
    try:
        if callable(gust_normalwash):
            rows = []
            for k in range(n_steps + 1):
                try:
                    rows.append(gust_normalwash(k))
                except Exception as err:  # the callable's own error: say which gust, where
                    if not isinstance(err, (TypeError, ValueError)):
                        err.add_note(f"raised by {name} at step index {k} of 0-{n_steps}")
                    raise
            raw = rows
        else:
            raw = gust_normalwash
        arr = np.asarray(real_part(raw, name), dtype=float)
    except CaseError:
        raise
    except (TypeError, ValueError) as err:
        raise CaseError(f"{name} must be an ({n_steps + 1}, {n_wing}) array of numbers or a "
                        f"callable(step index) -> ({n_wing},); got "
                        f"{type(gust_normalwash).__name__} ({err})") from None
    if arr.shape != (n_steps + 1, n_wing):
        raise CaseError(f"{name} must have shape ({n_steps + 1}, {n_wing}); "
                        f"got {arr.shape}")
    bad = np.empty((0, 2)) if np.isfinite(arr).all() else np.argwhere(~np.isfinite(arr))
    if bad.size:
        k, j = (int(x) for x in bad[0])
        raise CaseError(f"{name} must be finite; got {arr[k, j]} at step {k}, collocation "
                        f"point {j} ({len(bad)} non-finite value(s))")
    return arr


def both_starts(state, perturbation, prefix: str) -> None:
    """Refuse a ``perturbation`` given with a ``state``: the run starts from the state, and
    the perturbation (of the static equilibrium) would be dropped without a word."""
    if state is not None and perturbation is not None:
        raise CaseError(f"{prefix}perturbation applies to a start from the static equilibrium; "
                        f"with {prefix}state the run starts from that state: add the "
                        f"perturbation to state.q instead, or give only one of them")


def start_state(system, speed: float, alpha0_deg: float, steps: int, initial=None,
                perturbation=None, state: MarchState | None = None,
                wg: np.ndarray | None = None):
    """The equilibrium and the state (q, v, a) at t = 0, exactly as ``march`` starts.

    Shared by :func:`march` and the batched march
    (:func:`aeroplate.aeroelastic.batch.march_batch`), which must be bit-identical to it:
    from ``state`` if given, else from the static equilibrium plus ``perturbation`` with
    v = 0 and the aerodynamic state of the equilibrium's circulation.
    """
    alpha0_deg = checked_alpha0(alpha0_deg)
    both_starts(state, perturbation, "")
    if state is not None and not isinstance(state, MarchState):
        raise CaseError(f"state must be a MarchState (a run's final_state); got "
                        f"{type(state).__name__}")
    eq = initial if initial is not None else system.static(speed, alpha0_deg)
    b = speed_blocks(system, speed)
    a_s = system.aero
    n = system.n_modes
    nw = system.lattice.n_wing
    w_alpha = incidence_normalwash(alpha0_deg, nw)
    wg0 = np.zeros(nw) if wg is None else wg[0]
    if state is not None:
        q, v, a = (np.array(real_part(x, f"state.{k}"), dtype=float)
                   for k, x in (("q", state.q), ("v", state.v), ("aero", state.aero)))
        if a.shape != (a_s.n_states,) or q.shape != (n,) or v.shape != (n,):
            raise CaseError(f"state does not fit this system: aero state {a.shape}, "
                            f"expected ({a_s.n_states},); q {q.shape} and v {v.shape}, "
                            f"expected ({n},)")
    else:
        if perturbation is not None and np.shape(perturbation) != (n,):
            raise CaseError(f"perturbation must have shape ({n},); got {np.shape(perturbation)}")
        q = eq.q + (0 if perturbation is None else
                    np.asarray(real_part(perturbation, "perturbation"), dtype=float))
        v = np.zeros(n)
        w_eq = b.Eq @ eq.q + w_alpha
        a = a_s.initial_state(system.static_map, w_eq, b.Ev @ v + b.Eq @ q + w_alpha + wg0)
    return eq, q, v, a


def march(system, speed: float, alpha0_deg: float, duration: float, initial=None,
          perturbation: np.ndarray | None = None, state: MarchState | None = None,
          gust_normalwash=None, tol: float = 1e-10, max_iter: int = 25,
          runaway_over_thickness: float = 1e3, compiled: bool = True) -> MarchResult:
    """March a CoupledSystem from its static equilibrium (or a given state).

    Parameters
    ----------
    system : the coupled system (``model.system("rom")`` or ``"full"``)
    speed : airspeed, m/s
    alpha0_deg : angle of attack, deg
    duration : s
    initial : the static equilibrium to start from (computed if None)
    perturbation : (n,) added to the static modal coordinates at t = 0 (not with ``state``)
    state : start from this state (e.g. the end of a previous run at the same speed
        and incidence) instead of the static equilibrium
    gust_normalwash : (n_steps + 1, n_wing) array, or callable(step index) -> (n_wing,),
        of w_gust at the integer steps; None for no gust
    tol : Newton tolerance on the relative residual of the q' equation
    max_iter : Newton iterations allowed per step
    runaway_over_thickness : |tip deflection| / h beyond which the run stops
    compiled : the compiled loop (numba); False runs the numpy test oracle

    Raises
    ------
    DivergenceError
        For non-finite or runaway states, carrying the partial MarchResult.
    ConvergenceError
        When Newton exceeds max_iter, also with the partial result.
    """
    b = speed_blocks(system, speed)
    s = system.structure
    a_s = system.aero
    dt = b.dt
    steps = count_steps(duration, dt)
    nw = system.lattice.n_wing
    tip = np.ascontiguousarray(system.tip_shape)
    wg = None if gust_normalwash is None else gust_array(gust_normalwash, steps, nw)
    eq, q, v, a = start_state(system, speed, alpha0_deg, steps, initial, perturbation, state, wg)
    runaway = float(runaway_over_thickness * s.thickness)
    if compiled:  # the compiled loop; the full order advances its lattice by its own step
        Q, V, iters, status, k, a_end = compiled_march(
            system, speed, alpha0_deg, q, v, a, int(steps), wg, float(tol), int(max_iter),
            tip, runaway)
    else:
        ops = step_operators(system, speed, alpha0_deg)
        wg_arr = np.zeros((1, nw)) if wg is None else np.ascontiguousarray(wg)
        Q, V, iters, status, k, a_end = numpy_oracle_march(
            q, v, a, steps, ops, wg_arr, wg is not None,
            s.cubic if system.nonlinear else None, tol, max_iter, tip, runaway)
    result = MarchResult(speed=float(speed), alpha0_deg=float(alpha0_deg), dt=dt,
                         q=Q[:k + 1], v=V[:k + 1], tip_shape=tip, thickness=s.thickness,
                         static=eq, newton_iterations=iters[:k], aero=a_s.describe(),
                         final_aero_state=a_end, completed=status == 0,
                         message=STATUS_MESSAGES[status])
    if status in (1, 2, 3):
        raise march_error(status, k, dt, result.tip_deflection[-1] / s.thickness, tol,
                          max_iter, runaway_over_thickness, result)
    return result


def march_error(status: int, k: int, dt: float, tip_over_thickness: float, tol: float,
                max_iter: int, runaway_over_thickness: float, partial):
    """The exception of a march that stopped with ``status`` (1, 2 or 3) at step index k.

    dt in s; ``tip_over_thickness``: the tip deflection at step k over h (status 3);
    ``partial``: the MarchResult computed until then, or None.  One text for
    :func:`march` and the batched march's ``error(i)`` (whose JSON form carries it).
    """
    t = k * dt
    if status == 1:
        return ConvergenceError(f"implicit step {k + 1} did not converge in {max_iter} Newton "
                                f"iterations (tolerance {tol:.0e})", last_iterate=partial)
    if status == 2:
        return DivergenceError(f"non-finite state at step {k} (t = {t:.4f} s)", partial=partial)
    return DivergenceError(
        f"runaway response: tip deflection {tip_over_thickness:.3g} h "
        f"at step {k} (t = {t:.4f} s), beyond {runaway_over_thickness:g} h", partial=partial)
