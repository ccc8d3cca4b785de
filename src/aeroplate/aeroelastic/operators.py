"""Everything one compiled step needs, assembled once, and the compiled single-case march.

:class:`StepOperators` gathers the matrices of the step (docs/model.md section 6.3) once
per run; :func:`compiled_inputs` stacks the operators of one case or many into the
compiled march's structured inputs (one assembly for the single and the batched march),
and the same operators feed the numpy test oracle
(:func:`aeroplate.aeroelastic.march.numpy_oracle_march`).  For the full-order lattice the
compiled loop advances the vortices by the lattice's own structured step (the wake a
shift register, a solve on the wing rows only, :class:`LatticeStep`) instead of the
dense 645 x 645 propagator: equal to round-off, about seven times faster.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg as sla

from .._arrays import readonly
from ..aero.vlm import propagator
from ..conventions import incidence_normalwash
from ..errors import CaseError
from .blocks import speed_blocks
from .linearization import step_matrices
from .statespace import FullOrderAero

AERO_STEPS = ("auto", "dense", "structured")


class StepOperators(NamedTuple):
    """Everything one step needs, for the compiled loop and its numpy reference alike.

    ``A_*`` are the aerodynamic update's terms Gn Ev, Gn Eq, Gc Ev, Gc Eq; the
    constants carry the steady incidence: a_const = (Gn + Gc) w_alpha and
    f_const = (Qn + Qc) w_alpha.
    """

    dt: float
    H: np.ndarray
    Hinv: np.ndarray
    Rq: np.ndarray
    Rv: np.ndarray
    Ra: np.ndarray
    Pa: np.ndarray
    A_vn: np.ndarray
    A_qn: np.ndarray
    A_vc: np.ndarray
    A_qc: np.ndarray
    a_const: np.ndarray
    f_const: np.ndarray
    Qn: np.ndarray
    Qc: np.ndarray
    Gn: np.ndarray
    Gc: np.ndarray


def step_operators(system, speed: float, alpha0_deg: float) -> StepOperators:
    """The step tuple of a CoupledSystem at (U, alpha0)."""
    b = speed_blocks(system, speed)
    a = system.aero
    H, Rq, Rv, Ra = step_matrices(system, speed)
    lu = sla.lu_factor(H)
    w_alpha = incidence_normalwash(alpha0_deg, system.lattice.n_wing)
    c = np.ascontiguousarray
    return StepOperators(
        float(b.dt), c(H), c(sla.lu_solve(lu, np.eye(H.shape[0]))), c(Rq), c(Rv), c(Ra),
        c(a.Pa), c(a.Gn @ b.Ev), c(a.Gn @ b.Eq), c(a.Gc @ b.Ev), c(a.Gc @ b.Eq),
        c((a.Gn + a.Gc) @ w_alpha), c((b.Qn + b.Qc) @ w_alpha), c(b.Qn), c(b.Qc), c(a.Gn),
        c(a.Gc))


@dataclass(frozen=True, eq=False)
class LatticeStep:
    """The structured full-order lattice step (see :class:`aeroplate.aero.vlm.Propagator`).

    Attributes
    ----------
    wing_inverse : (n_wing, n_wing) inverse of the reduced wing matrix K_ww - K_w0 S
    wake_influence : (n_wing, n_wake) K_wk
    first_wake_influence : (n_wing, n_strips) K_w0
    strip : (n_wing,) strip index of each wing element
    n_strips, wake_rows, beta : wake layout and far-wake relaxation
    """

    wing_inverse: np.ndarray
    wake_influence: np.ndarray
    first_wake_influence: np.ndarray
    strip: np.ndarray
    n_strips: int
    wake_rows: int
    beta: float


@functools.lru_cache(maxsize=8)
def lattice_step(lattice) -> LatticeStep:
    """The structured step of a VortexLattice, memoized per lattice."""
    p = propagator(lattice)
    L = lattice.layout
    return LatticeStep(p.wing_inverse, p.wake_influence, p.first_wake_influence,
                       readonly(np.asarray(L.strip, dtype=np.int64)), int(L.n_strips),
                       int(L.wake_rows), float(p.beta))


def compiled_inputs(systems, ops: list[StepOperators], starts, steps, gusts, speeds, alphas,
                    *, tol: float, max_iter: int, runaway, structured: bool,
                    full_history: bool, blocks=None):
    """The three structured inputs of the compiled march for a list of cases.

    ``systems`` one CoupledSystem per case (they share structure, lattice and aerodynamic
    state-space: only ``nonlinear`` may differ), ``ops`` their StepOperators, ``starts``
    their (q, v, a), ``steps`` their step counts, ``gusts`` their (n_steps + 1, n_wing)
    normal-wash or None, ``speeds`` (m/s) and ``alphas`` (deg) their airspeeds and
    incidences, ``runaway`` their runaway tip deflections (m); ``blocks`` their SpeedBlocks
    when the caller has them (a study of more speeds than the blocks' memo holds would
    build them twice).  Returns (CaseArrays, SharedArrays, Outputs) of
    :mod:`aeroplate.aeroelastic.kernel`, the outputs NaN until written: the one assembly
    of the single march (a batch of one) and the batched march.
    """
    from .kernel import CaseArrays, Outputs, SharedArrays, jacobian_pairs

    ref = systems[0]
    n, na, nw = ref.n_modes, ref.aero.n_states, ref.lattice.n_wing
    nc = len(ops)
    c = np.ascontiguousarray

    def rows(arrays):  # stacked on a case axis (one case: a view, no copy)
        return c(arrays[0][None]) if len(arrays) == 1 else c(np.stack(arrays))

    def stack(name, dense=True):
        if structured and not dense:
            return np.zeros((nc, 1, n))
        return rows([getattr(o, name) for o in ops])

    if blocks is None:
        blocks = [speed_blocks(sy, u) for sy, u in zip(systems, speeds)]  # memoized
    wg_start = np.zeros(nc, dtype=np.int64)
    gust_rows, at = [np.zeros((1, nw))], 1
    for i, g in enumerate(gusts):
        if g is not None:
            wg_start[i] = at
            gust_rows.append(g)
            at += g.shape[0]
    steps = np.asarray(steps, dtype=np.int64)
    m = int(steps.max())
    cases = CaseArrays(
        q0=rows([np.asarray(x[0], dtype=float) for x in starts]),
        v0=rows([np.asarray(x[1], dtype=float) for x in starts]),
        a0=rows([np.asarray(x[2], dtype=float) for x in starts]), n_steps=steps,
        dt=np.array([o.dt for o in ops]), H=stack("H"), Hinv=stack("Hinv"), Rq=stack("Rq"),
        Rv=stack("Rv"), Ra=stack("Ra"), A_vn=stack("A_vn", False), A_qn=stack("A_qn", False),
        A_vc=stack("A_vc", False), A_qc=stack("A_qc", False),
        a_const=np.zeros((nc, na)) if structured else stack("a_const"),
        f_const=stack("f_const"), Qn=stack("Qn"), Qc=stack("Qc"), wg_start=wg_start,
        has_gust=np.array([g is not None for g in gusts]),
        nonlinear=np.array([bool(sy.nonlinear) for sy in systems]),
        runaway=np.asarray(runaway, dtype=float),
        Ev=rows([b.Ev for b in blocks]), Eq=rows([b.Eq for b in blocks]),
        w_alpha=rows([incidence_normalwash(a, nw) for a in alphas]))
    cubic = ref.structure.cubic
    if structured:
        step = lattice_step(ref.lattice)
        Pa, Gn, Gc = np.zeros((1, 1)), np.zeros((1, nw)), np.zeros((1, nw))
        lat = (step.wing_inverse, step.wake_influence, step.first_wake_influence, step.strip,
               step.n_strips, step.wake_rows, step.beta)
    else:
        Pa, Gn, Gc = ops[0].Pa, ops[0].Gn, ops[0].Gc
        z = np.zeros((1, 1))
        lat = (z, z, z, np.zeros(nw, dtype=np.int64), 1, 1, 0.0)
    shared = SharedArrays(
        Pa=Pa, Gn=Gn, Gc=Gc, idx3=c(cubic.cubic_index),
        wg=gust_rows[0] if len(gust_rows) == 1 else c(np.concatenate(gust_rows)),
        Nc=c(cubic.coefficients), idx2=c(cubic.quadratic_index),
        JcP=jacobian_pairs(cubic.jacobian_coefficients), tol=float(tol), max_iter=int(max_iter),
        tip=c(ref.tip_shape), structured=bool(structured), Winv=lat[0], Kwk=lat[1],
        first=lat[2], strip=lat[3], ns=int(lat[4]), nr=int(lat[5]), beta=float(lat[6]),
        full_history=bool(full_history))
    nan = np.nan
    Q = np.full((nc, m + 1, n) if full_history else (nc, 1, n), nan)
    TW = np.full((nc, 1) if full_history else (nc, m + 1), nan)
    out = Outputs(Q=Q, V=np.full_like(Q, nan), TW=TW, TV=np.full_like(TW, nan),
                  iters=np.zeros((nc, max(m, 1)), dtype=np.int32), q_end=np.empty((nc, n)),
                  v_end=np.empty((nc, n)), a_end=np.empty((nc, na)),
                  status=np.zeros(nc, dtype=np.int64), last=np.zeros(nc, dtype=np.int64))
    return cases, shared, out


IN_PLACE_STEPS = 20_000
"""A march shorter than this runs in the calling thread (about 0.12 s for a ROM and 0.3-0.4 s
for the full order, the longest a Ctrl-C then waits); a longer one runs where Ctrl-C stops
it at once (:func:`~aeroplate.aeroelastic.interruptible.interruptible`), which costs about
0.15 ms a call."""


def compiled_march(system, speed: float, alpha0_deg: float, q0, v0, a0, n_steps: int,
                   wg: np.ndarray | None, tol: float, max_iter: int, tip: np.ndarray,
                   runaway: float, aero_step: str = "auto"):
    """One case through the compiled march (a batch of one), for ``march``.

    From the start state (q0, v0, a0) it returns (Q, V, iterations, status, last step
    index, final aerodynamic state).  ``wg`` is the (n_steps + 1, n_wing) gust normal-wash
    or None; ``tip`` is the system's tip shape (the runaway test's).  With ``aero_step`` "dense" (the
    default for a ROM) the aerodynamic state-space is applied as matrices; "structured"
    (the default for the full-order lattice) advances the lattice by its own step, equal
    to the dense march to round-off.
    """
    from .interruptible import interruptible
    from .kernel import march_cases

    if aero_step not in AERO_STEPS:
        raise CaseError(f"aero_step must be one of {', '.join(map(repr, AERO_STEPS))}; "
                        f"got {aero_step!r}")
    full_order = isinstance(system.aero, FullOrderAero)
    if aero_step == "structured" and not full_order:
        raise CaseError(f"aero_step 'structured' needs the full-order lattice; got "
                        f"{system.aero.describe()}")
    structured = full_order and aero_step != "dense"
    cases, shared, out = compiled_inputs(
        [system], [step_operators(system, speed, alpha0_deg)], [(q0, v0, a0)], [int(n_steps)],
        [None if wg is None else np.ascontiguousarray(wg, dtype=float)], [float(speed)],
        [float(alpha0_deg)], tol=tol, max_iter=max_iter, runaway=[float(runaway)],
        structured=structured, full_history=True)
    abort = np.zeros(1, dtype=np.int64)
    args = (np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), cases, shared, out, abort)
    if int(n_steps) < IN_PLACE_STEPS:
        march_cases(*args)
    else:  # a long march on the helper thread, which Ctrl-C stops at once (no turn to take:
        interruptible(abort, march_cases, *args, lock=None)  # a single march may run beside
    k = int(out.last[0])                                     # others)
    return (out.Q[0], out.V[0], out.iters[0, :int(n_steps)], int(out.status[0]), k,
            out.a_end[0])
