"""Everything one compiled step needs, and the compiled single-case march.

:class:`StepOperators` gathers the matrices of the step (docs/model.md section 6.3) once
per run; the same tuple feeds the compiled loop and its numpy reference
(:func:`aeroplate.aeroelastic.march.reference_march`).  For the full-order lattice the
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
    wake_influence : (n_wing, n_wake) K_wk; first_wake_influence : (n_wing, n_strips) K_w0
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


def _no_lattice(nw: int):
    z = np.zeros((1, 1))
    return (z, z, z, np.zeros(nw, dtype=np.int64), 1, 1, 0.0)


def _lattice_args(step: LatticeStep):
    return (step.wing_inverse, step.wake_influence, step.first_wake_influence, step.strip,
            step.n_strips, step.wake_rows, step.beta)


IN_PLACE_STEPS = 20_000
"""A march shorter than this runs in the calling thread (about 0.12 s for a ROM and 0.3-0.4 s
for the full order, the longest a Ctrl-C then waits); a longer one runs where Ctrl-C stops
it at once (:func:`~aeroplate.aeroelastic.interruptible.interruptible`), which costs about
0.15 ms a call."""


def compiled_march(system, speed: float, alpha0_deg: float, q0, v0, a0, n_steps: int,
                   wg: np.ndarray | None, tol: float, max_iter: int, tip: np.ndarray,
                   runaway: float, aero_step: str = "auto"):
    """One case through the batched loop, in march_kernel's form (for ``march``).

    A drop-in for the ``march_kernel(...)`` call of
    :func:`aeroplate.aeroelastic.march.march`: from the start state (q0, v0, a0) it
    returns (Q, V, iterations, status, last step index, final aerodynamic state).
    ``wg`` is the (n_steps + 1, n_wing) gust normal-wash or None.  With ``aero_step``
    "dense" (the default for a ROM) applies the aerodynamic state-space as matrices, as
    march_kernel does (equal to it to round-off: the force products are reorganized,
    docs/batched-march.md); "structured" (the default for the full-order lattice)
    advances the lattice by its own step, equal to the dense march to round-off.
    """
    from .interruptible import interruptible
    from .kernel import jacobian_pairs, march_case_kernel

    if aero_step not in AERO_STEPS:
        raise CaseError(f"aero_step must be one of {', '.join(map(repr, AERO_STEPS))}; "
                        f"got {aero_step!r}")
    full_order = isinstance(system.aero, FullOrderAero)
    if aero_step == "structured" and not full_order:
        raise CaseError(f"aero_step 'structured' needs the full-order lattice; got "
                        f"{system.aero.describe()}")
    structured = full_order and aero_step != "dense"
    ops = step_operators(system, speed, alpha0_deg)
    b = speed_blocks(system, speed)
    n, nw = system.n_modes, system.lattice.n_wing
    cubic = system.structure.cubic
    if structured:
        z, zw = np.zeros((1, n)), np.zeros((1, nw))
        dense = (np.zeros((1, 1)), z, z, z, z, np.zeros(1))
        Gn, Gc = zw, zw
        lat = _lattice_args(lattice_step(system.lattice))
    else:
        dense = (ops.Pa, ops.A_vn, ops.A_qn, ops.A_vc, ops.A_qc, ops.a_const)
        Gn, Gc = ops.Gn, ops.Gc
        lat = _no_lattice(nw)
    wg_arr = np.zeros((1, nw)) if wg is None else np.ascontiguousarray(wg, dtype=float)
    c = np.ascontiguousarray
    abort = np.zeros(1, dtype=np.int64)
    args = (c(q0, dtype=float), c(v0, dtype=float), c(a0, dtype=float), int(n_steps), ops.dt,
            ops.H, ops.Hinv, ops.Rq, ops.Rv, ops.Ra, *dense, ops.f_const, ops.Qn, ops.Qc, Gn,
            Gc, wg_arr, wg is not None, bool(system.nonlinear), c(cubic.cubic_index),
            c(cubic.coefficients), c(cubic.quadratic_index),
            jacobian_pairs(cubic.jacobian_coefficients), float(tol), int(max_iter), c(tip),
            float(runaway), structured, c(b.Ev), c(b.Eq), incidence_normalwash(alpha0_deg, nw),
            *lat, abort)
    if int(n_steps) < IN_PLACE_STEPS:
        return march_case_kernel(*args)
    # a long march on the helper thread, which Ctrl-C stops at once (no turn to take: a
    # single march may run beside others)
    return interruptible(abort, march_case_kernel, *args, lock=None)
