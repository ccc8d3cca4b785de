"""Many nonlinear marches of one coupled system in one compiled call (docs/batched-march.md).

A parameter study runs the same plate and aerodynamic state-space at many
airspeeds, incidences, gusts and initial states.  :func:`march_batch` gathers the
per-case :class:`~aeroplate.aeroelastic.operators.StepOperators` (different speeds give
different operators; they are stacked along a case axis), starts every case
exactly as :func:`~aeroplate.aeroelastic.march.march` does, and advances all of
them in :func:`aeroplate.aeroelastic.kernel.march_batch_kernel`, whose worker
threads take the cases one at a time, longest first.  Each case performs the
single-case kernel's floating-point operations in the same order, so its history is
bit-identical to ``system.march(...)`` of the same case.

A case that fails (Newton not converging, a non-finite state, a runaway) stops
alone; its status and partial history are in the :class:`BatchMarch` result and
the other cases complete.

For the full-order lattice the aerodynamic update can use the lattice's own
structure (the wake is a shift register, only the wing vortices are solved
for, :class:`aeroplate.aero.vlm.Propagator`) instead of the dense 645 x 645
propagator; that equals the dense march to round-off, not bit for bit.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

from ..results import describes
from .. import inputs
from .._arrays import readonly
from ..conventions import n_steps as count_steps
from ..errors import CaseError, ConvergenceError
from .blocks import speed_blocks
from .interruptible import compile_here, interruptible as _interruptible
from .march import STATUS_MESSAGES as MARCH_MESSAGES, MarchResult, MarchState, both_starts, \
    gust_array, march_error, real_part, start_state
from .operators import AERO_STEPS, compiled_inputs, step_operators
from .statespace import FullOrderAero
from ..runtime import blas_limited

NO_STATIC = 5
"""Status of a batch case that was not marched: no static equilibrium to start from."""
STATUS_MESSAGES = MARCH_MESSAGES + ("interrupted", "no static equilibrium")
"""Per status code: the march's four, 4 (a Ctrl-C, never in a result) and NO_STATIC."""
RESULT_STATUSES = (0, 1, 2, 3, NO_STATIC)
"""The status codes a :class:`BatchMarch` holds (not 4: an interrupted batch returns none)."""

HISTORIES = ("full", "tip")


@dataclass(frozen=True, eq=False)
class BatchCase:
    """One case of a batched march: the arguments of ``system.march`` for it.

    Attributes
    ----------
    speed : airspeed U, m/s
    alpha0_deg : angle of attack, deg
    duration : s (the number of steps, round(duration / dt), may differ between cases)
    perturbation : (n,) added to the static modal coordinates at t = 0, or None
    state : a :class:`MarchState` to start from instead of the static equilibrium, or None
    initial : the static equilibrium to start from (computed, and shared between cases
        of equal speed and incidence, if None)
    gust_normalwash : (n_steps + 1, n_wing) array or callable(step index) -> (n_wing,) of
        w_gust at the integer steps, or None for no gust
    """

    speed: float
    alpha0_deg: float
    duration: float
    perturbation: np.ndarray | None = None
    state: MarchState | None = None
    initial: object = None
    gust_normalwash: object = None


CASE_FIELDS = tuple(f.name for f in fields(BatchCase))


REQUIRED_FIELDS = ("speed", "alpha0_deg", "duration")


def as_case(case, name: str = "a batch case") -> BatchCase:
    """A :class:`BatchCase` from itself or a mapping of its fields (unknown keys are errors)."""
    if isinstance(case, BatchCase):
        return case
    if isinstance(case, Mapping):
        unknown = sorted(set(case) - set(CASE_FIELDS))
        if unknown:
            raise CaseError(f"unknown batch case field(s) {', '.join(map(repr, unknown))} in "
                            f"{name}; expected some of {', '.join(CASE_FIELDS)}")
        missing = [f for f in REQUIRED_FIELDS if f not in case]
        if missing:
            raise CaseError(f"{name} lacks the field(s) {', '.join(map(repr, missing))}; "
                            f"{', '.join(REQUIRED_FIELDS)} are required")
        return BatchCase(**case)
    raise CaseError(f"{name} must be a BatchCase or a mapping of its fields; "
                    f"got {type(case).__name__}")


def _modal_vector(value, name: str, n: int) -> np.ndarray:
    """``value`` as a finite (n,) float array, or CaseError naming ``name``."""
    try:
        arr = np.asarray(real_part(value, name), dtype=float)
    except CaseError:
        raise
    except (TypeError, ValueError):
        raise CaseError(f"{name} must be a finite array of shape ({n},); got "
                        f"{type(value).__name__}") from None
    if arr.shape != (n,):
        raise CaseError(f"{name} must have shape ({n},); got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        j = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise CaseError(f"{name} must be finite; got {arr[j]} at index {j}")
    return arr


def _check_case(i: int, c: BatchCase, system) -> tuple[BatchCase, int]:
    """Case i with its numbers checked, each refusal naming ``cases[i].<field>``, the value
    received and what was expected; and its number of steps."""
    name = f"cases[{i}]"
    speed = inputs.speed(c.speed, f"{name}.speed")
    inputs.alpha0_deg(c.alpha0_deg, f"{name}.alpha0_deg")
    expected = "a finite positive duration in s"
    duration = inputs._real(c.duration, f"{name}.duration", expected)
    if duration <= 0:
        raise CaseError(f"{name}.duration must be {expected}; got {inputs._shown(c.duration)}")
    steps = count_steps(duration, system.lattice.time_step(speed), f"{name}.duration")
    n = system.n_modes
    both_starts(c.state, c.perturbation, f"{name}.")
    if c.perturbation is not None:
        _modal_vector(c.perturbation, f"{name}.perturbation", n)
    if c.state is not None:
        if not isinstance(c.state, MarchState):
            raise CaseError(f"{name}.state must be a MarchState (a run's final_state); got "
                            f"{type(c.state).__name__}")
        _modal_vector(c.state.q, f"{name}.state.q", n)
        _modal_vector(c.state.v, f"{name}.state.v", n)
        _modal_vector(c.state.aero, f"{name}.state.aero", system.aero.n_states)
    if c.initial is not None:
        if not hasattr(c.initial, "q"):
            raise CaseError(f"{name}.initial must be a static equilibrium (system.static(U, "
                            f"alpha0)); got {type(c.initial).__name__}")
        _modal_vector(c.initial.q, f"{name}.initial.q", n)
    return c, steps


def _checked_options(tol, max_iter, runaway_over_thickness, workers):
    tol = inputs.positive(tol, "tol", maximum=1.0)
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) \
            or max_iter < 1:
        raise CaseError(f"max_iter must be a whole number of Newton iterations >= 1; "
                        f"got {inputs._shown(max_iter)}")
    runaway = inputs.positive(runaway_over_thickness, "runaway_over_thickness",
                                  maximum=1e12)
    if workers is not None and (isinstance(workers, bool)
                                or not isinstance(workers, (int, np.integer)) or workers < 1):
        raise CaseError(f"workers must be None or a whole number >= 1; "
                        f"got {inputs._shown(workers)}")
    return tol, int(max_iter), runaway, workers


@dataclass(frozen=True, eq=False)
class BatchMarch:
    """Histories of a batched march, padded to the longest case.

    Attributes
    ----------
    cases : the cases, in order
    speed, alpha0_deg, dt : (n_cases,) m/s, deg, s
    n_steps : (n_cases,) steps requested
    steps_done : (n_cases,) last step index computed
        (0 for a case not marched, whose step 0 is NaN too)
    status : (n_cases,) 0 completed, 1 Newton failed, 2 non-finite state, 3 runaway,
        5 not marched: no static equilibrium to start from (``error(i)`` says why)
    q, v : (n_cases, max_steps + 1, n) modal histories (NaN beyond steps_done), or None
        when only the tip was stored (``history="tip"``)
    tip_deflection, tip_velocity : (n_cases, max_steps + 1) at the tip sensor, m and m/s
        (NaN beyond steps_done)
    final_q, final_v : (n_cases, n); final_aero : (n_cases, n_states) last state computed
    newton_iterations : (n_cases, max_steps) per step
    statics : the equilibrium each case started from (None for a case without one)
    tip_shape : (n,)
    thickness : h, m
    aero : description
    aero_step : "dense" or
        "structured"; tol, max_iter, runaway_over_thickness : the settings used
    static_errors : per case, the ConvergenceError of a static solve that failed, or None
    """

    cases: tuple
    speed: np.ndarray
    alpha0_deg: np.ndarray
    dt: np.ndarray
    n_steps: np.ndarray
    steps_done: np.ndarray
    status: np.ndarray
    q: np.ndarray | None
    v: np.ndarray | None
    tip_deflection: np.ndarray
    tip_velocity: np.ndarray
    final_q: np.ndarray
    final_v: np.ndarray
    final_aero: np.ndarray
    newton_iterations: np.ndarray
    statics: tuple
    tip_shape: np.ndarray
    thickness: float
    aero: str
    aero_step: str
    tol: float
    max_iter: int
    runaway_over_thickness: float
    static_errors: tuple = ()

    @property
    def n_cases(self) -> int:
        return len(self.cases)

    @property
    def completed(self) -> np.ndarray:
        """(n_cases,) whether each case ran its full duration."""
        return self.status == 0

    @property
    def messages(self) -> tuple[str, ...]:
        return tuple(STATUS_MESSAGES[s] for s in self.status)

    def time(self, i: int) -> np.ndarray:
        """Times (s) of the steps computed for case i."""
        return np.arange(self.steps_done[i] + 1) * self.dt[i]

    def final_state(self, i: int) -> MarchState:
        """The last state of case i, to continue from."""
        return MarchState(self.final_q[i].copy(), self.final_v[i].copy(),
                          self.final_aero[i].copy())

    def result(self, i: int) -> MarchResult:
        """Case i as the :class:`MarchResult` ``system.march`` returns (or carries when it fails).

        Needs the full history (``history="full"``).  A case that was not marched (no static
        equilibrium, status 5) has no result: its error is raised.
        """
        if int(self.status[i]) == NO_STATIC:
            raise self.error(i)
        if self.q is None:
            raise CaseError("result(i) needs the modal histories; this batch stored only the "
                            "tip (history='tip'); use tip_deflection, final_state(i)")
        k = int(self.steps_done[i])
        s = int(self.status[i])
        return MarchResult(speed=float(self.speed[i]), alpha0_deg=float(self.alpha0_deg[i]),
                           dt=float(self.dt[i]), q=self.q[i, :k + 1], v=self.v[i, :k + 1],
                           tip_shape=self.tip_shape, thickness=self.thickness,
                           static=self.statics[i], newton_iterations=self.newton_iterations[i, :k],
                           aero=self.aero, final_aero_state=self.final_aero[i],
                           completed=s == 0, message=STATUS_MESSAGES[s])

    def results(self) -> list[MarchResult]:
        """:meth:`result` of every case; raises the error of the first case that was not
        marched (status 5): take ``result(i)`` of the others, or ``error(i)`` of each."""
        return [self.result(i) for i in range(self.n_cases)]

    def error(self, i: int) -> Exception | None:
        """The exception ``system.march`` raises for case i (with the partial result), or None."""
        s = int(self.status[i])
        if s == 0:
            return None
        if s == NO_STATIC:
            return self.static_errors[i]
        k = int(self.steps_done[i])
        part = self.result(i) if self.q is not None else None
        return march_error(s, k, float(self.dt[i]), self.tip_deflection[i, k] / self.thickness,
                           self.tol, self.max_iter, self.runaway_over_thickness, part)

    @describes(status=("1", "0 completed, 1 Newton failed, 2 non-finite state, 3 runaway, 5 not marched (no static equilibrium)"))
    def to_xarray(self):
        """Tip histories over (case, step), with each case's speed, incidence, dt, status
        and numbers of steps requested and computed.

        Times differ between cases (dt = dx / U): the time of step k of case i is
        k * dt[i]; steps beyond ``steps_done`` are NaN.
        """
        import xarray as xr
        return xr.Dataset(
            {"tip_deflection": (("case", "step"), self.tip_deflection, {"units": "m"}),
             "tip_velocity": (("case", "step"), self.tip_velocity, {"units": "m/s"}),
             "status": ("case", self.status,
                        {"flag_values": np.array(RESULT_STATUSES, dtype=self.status.dtype),
                         "flag_meanings": " ".join(STATUS_MESSAGES[c].replace(" ", "_")
                                                   for c in RESULT_STATUSES)}),
             "n_steps": ("case", self.n_steps, {"long_name": "steps requested"}),
             "steps_done": ("case", self.steps_done,
                            {"long_name": "last step computed"}),
             "final_q": (("case", "mode"), self.final_q, {"units": "m kg^1/2"})},
            coords={"case": np.arange(self.n_cases),
                    "step": np.arange(self.tip_deflection.shape[1]),
                    "mode": np.arange(1, self.final_q.shape[1] + 1),
                    "speed": ("case", self.speed, {"units": "m/s"}),
                    "alpha0_deg": ("case", self.alpha0_deg, {"units": "deg"}),
                    "dt": ("case", self.dt, {"units": "s"})},
            attrs={"aero": self.aero, "aero_step": self.aero_step,
                   "status_codes": "0 completed, 1 Newton failed, 2 non-finite state, "
                                   "3 runaway, 5 no static equilibrium (not marched)"})

    def to_dict(self) -> dict:
        """The JSON form: one summary per case (SI units); a failed case's ``error`` is the
        message of the exception ``system.march`` raises for it (None if it completed).

        Valid JSON (no NaN or infinity): the final tip deflection (m) of a case whose state
        became non-finite is None, and its largest tip deflection (m) is that of the finite
        steps before.
        """
        out = []
        for i in range(self.n_cases):
            k = int(self.steps_done[i])
            w = self.tip_deflection[i, :k + 1]
            finite = np.abs(w[np.isfinite(w)])
            out.append({"speed_m_s": float(self.speed[i]),
                        "alpha0_deg": float(self.alpha0_deg[i]), "dt_s": float(self.dt[i]),
                        "n_steps": int(self.n_steps[i]), "steps_done": k,
                        "completed": bool(self.status[i] == 0),
                        "message": STATUS_MESSAGES[int(self.status[i])],
                        # what failed, where: the text of the exception march would raise
                        "error": None if self.status[i] == 0 else str(self.error(i)),
                        # None for a case not marched (no static equilibrium, NaN)
                        "final_tip_deflection_m": float(w[-1]) if np.isfinite(w[-1])
                        else None,
                        "max_abs_tip_deflection_m": float(np.max(finite)) if finite.size
                        else None})
        return {"aero": self.aero, "aero_step": self.aero_step, "cases": out}


def _check_systems(system_or_systems, n_cases: int) -> list:
    from .system import CoupledSystem
    if isinstance(system_or_systems, CoupledSystem):
        return [system_or_systems] * n_cases
    if isinstance(system_or_systems, (str, bytes, Mapping)) or not isinstance(
            system_or_systems, Iterable):
        raise CaseError(f"systems must be one CoupledSystem or a sequence of one per case "
                        f"({n_cases}); got {type(system_or_systems).__name__}")
    systems = list(system_or_systems)
    if len(systems) != n_cases:
        raise CaseError(f"systems must be one CoupledSystem or one per case ({n_cases}); "
                        f"got {len(systems)}")
    ref = systems[0]
    for i, s in enumerate(systems):
        if not isinstance(s, CoupledSystem):
            raise CaseError(f"systems[{i}] must be a CoupledSystem; got {type(s).__name__}")
        if not (s.structure is ref.structure and s.aero is ref.aero and s.lattice is ref.lattice
                and s.coupling is ref.coupling):
            raise CaseError(f"systems[{i}] is not the same coupled system as systems[0]: a batch "
                            "shares one structure, lattice and aerodynamic state-space (only "
                            "'nonlinear' may differ); got another model or aero choice")
    return systems


def _order(cost: np.ndarray) -> np.ndarray:
    """The cases longest first (stable): the order in which the threads take them."""
    return np.argsort(-cost, kind="stable").astype(np.int64)


def _physical_memory() -> int | None:
    """The machine's physical memory in bytes, or None where the system does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def _check_memory(steps: np.ndarray, gust: np.ndarray, n: int, nw: int, na: int,
                  full_history: bool, structured: bool) -> None:
    """Refuse a batch larger than the machine's memory before building or allocating it.

    The histories are padded to the longest case: (n_cases, max_steps + 1) per stored
    quantity, q and v of n modes with ``history="full"``, the tip deflection and velocity
    otherwise, and the Newton iteration counts; a gust case holds its (n_steps + 1, n_wing)
    normal-wash twice (its array and the batch's concatenation).  Every case also holds its
    stacked step operators (n x n, n x n_states, n_states x n unless ``structured``,
    n x n_wing and n_wing x n blocks; 46 kB for the default ROM), whatever its length.
    """
    rows = int(steps.size) * (int(steps.max()) + 1)
    need = rows * ((2 * n * 8) if full_history else 16) + rows * 4
    need += int(np.sum((steps[gust] + 1).astype(float))) * nw * 8 * 2
    per_case = 8 * (4 * n * n + n * na + (4 * n if structured else 4 * na * n) + 4 * na
                    + 5 * n + 4 * n * nw + nw)
    need += int(steps.size) * per_case
    have = _physical_memory()
    if have is None:
        return
    if need > have:
        i = int(np.argmax(steps))
        raise CaseError(
            f"the histories, gusts and step operators of this batch need "
            f"{need / 2**30:.3g} GiB, more than this machine's {have / 2**30:.3g} GiB: "
            f"{steps.size} case(s) of {per_case / 1e3:.3g} kB of operators each, padded to "
            f"the longest, cases[{i}] ({int(steps[i])} steps)"
            + ("; history='tip' stores 16 bytes per case-step instead of " + str(16 * n)
               if full_history else "")
            + "; march fewer or shorter cases per call")


@blas_limited
def march_batch(system_or_systems, cases: Sequence, *, tol: float = 1e-10,
                max_iter: int = 25, runaway_over_thickness: float = 1e3,
                history: str = "full", aero_step: str = "auto",
                workers: int | None = None) -> BatchMarch:
    """March many cases of one coupled system together, in one compiled call.

    Parameters
    ----------
    system_or_systems : a CoupledSystem, or one per case sharing its structure, lattice
        and aerodynamic state-space (e.g. ``model.system("rom")`` and
        ``model.system("rom", nonlinear=False)``: only ``nonlinear`` may differ)
    cases : :class:`BatchCase` objects (or mappings of their fields)
    tol : Newton tolerance, as in :func:`aeroplate.aeroelastic.march.march`
    max_iter : Newton iterations allowed per step, as there
    runaway_over_thickness : |tip deflection| / h beyond which a case stops, as there
    history : "full" stores q and v of every step (``result(i)`` gives each case's
        MarchResult); "tip" stores only the tip deflection and velocity and the final state
    aero_step : "dense" applies the aerodynamic state-space as matrices (bit-identical
        to ``system.march``); "structured" advances a full-order lattice by its wake
        shift and wing solve (equal to the dense step to round-off, much faster);
        "auto" is "structured" for the full order and "dense" for a ROM
    workers : number of worker threads, at most (and by default) numba's thread count in
        the calling thread (``numba.set_num_threads``)

    Returns
    -------
    BatchMarch
        Per-case histories and status codes; a failed case does not stop the others, nor
        does a case without a static equilibrium to start from (status 5, not marched).

    Examples
    --------
    >>> import aeroplate
    >>> from aeroplate.aeroelastic.batch import BatchCase, march_batch
    >>> system = aeroplate.build().system("rom")
    >>> runs = march_batch(system, [BatchCase(20.0, 1.0, 0.05), BatchCase(25.0, 0.5, 0.05)])
    >>> bool(runs.completed.all())
    True
    """
    import numba

    if isinstance(cases, (BatchCase, Mapping, str, bytes)) or not isinstance(cases, Iterable):
        raise CaseError(f"cases must be a sequence of BatchCase (or mappings of their fields); "
                        f"got {type(cases).__name__}"
                        + (" (put a single case in a list)" if isinstance(cases, BatchCase)
                           else ""))
    cases = tuple(as_case(c, f"cases[{i}]") for i, c in enumerate(cases))
    if not cases:
        raise CaseError("cases must hold at least one case; got none")
    tol, max_iter, runaway_over_thickness, workers = _checked_options(
        tol, max_iter, runaway_over_thickness, workers)
    if history not in HISTORIES:
        raise CaseError(f"history must be one of {', '.join(map(repr, HISTORIES))}; "
                        f"got {history!r}")
    if aero_step not in AERO_STEPS:
        raise CaseError(f"aero_step must be one of {', '.join(map(repr, AERO_STEPS))}; "
                        f"got {aero_step!r}")
    systems = _check_systems(system_or_systems, len(cases))
    ref = systems[0]
    full_order = isinstance(ref.aero, FullOrderAero)
    if aero_step == "structured" and not full_order:
        raise CaseError(f"aero_step 'structured' needs the full-order lattice; got "
                        f"{ref.aero.describe()}")
    structured = full_order and aero_step != "dense"
    s = ref.structure
    n, na, nw = ref.n_modes, ref.aero.n_states, ref.lattice.n_wing
    nc = len(cases)

    checked = [_check_case(i, c, system) for i, (system, c) in enumerate(zip(systems, cases))]
    _check_memory(np.array([k for _, k in checked], dtype=np.int64),
                  np.array([c.gust_normalwash is not None for c, _ in checked]), n, nw, na,
                  history == "full", structured)
    # every gust (an array's shape and values, a callable's return) is checked with the
    # other fields, before the first static solve
    wgs = [None if c.gust_normalwash is None else gust_array(
        c.gust_normalwash, k, nw, f"cases[{i}].gust_normalwash")
        for i, (c, k) in enumerate(checked)]
    statics, ops, starts, steps, gusts, blocks = [], [], [], [], [], []
    requested = np.array([k for _, k in checked], dtype=np.int64)
    static_errors = [None] * nc
    eq_memo, ops_memo = {}, {}
    for i, (system, (c, k), wg) in enumerate(zip(systems, checked, wgs)):
        initial = c.initial
        if initial is None:
            key = (bool(system.nonlinear), float(c.speed), float(c.alpha0_deg))
            if key not in eq_memo:
                try:
                    eq_memo[key] = system.static(c.speed, c.alpha0_deg)
                except ConvergenceError as err:  # this case is not marched; the others are
                    eq_memo[key] = err
            initial = eq_memo[key]
        if isinstance(initial, ConvergenceError):
            static_errors[i] = ConvergenceError(
                f"cases[{i}] (U = {float(c.speed):g} m/s, alpha0 = {float(c.alpha0_deg):g} "
                f"deg) was not marched: no static equilibrium to start from: {initial}",
                last_iterate=initial.last_iterate, residual=initial.residual)
            static_errors[i].__cause__ = initial  # the static solve's own error
            # a zero-step placeholder for the kernel; its outputs are set to NaN below
            eq, q, v, a, k, wg = None, np.zeros(n), np.zeros(n), np.zeros(na), 0, None
        else:
            eq, q, v, a = start_state(system, c.speed, c.alpha0_deg, k, initial,
                                      c.perturbation, c.state, wg)
        okey = (float(c.speed), float(c.alpha0_deg))
        if okey not in ops_memo:
            ops_memo[okey] = step_operators(system, c.speed, c.alpha0_deg)
        statics.append(eq)
        blocks.append(speed_blocks(system, c.speed))  # memoized: start_state just used them
        ops.append(ops_memo[okey])
        starts.append((q, v, a))
        steps.append(k)
        gusts.append(wg)

    steps = np.array(steps, dtype=np.int64)
    m = int(steps.max())
    full_history = history == "full"
    nan = np.nan
    tip = np.ascontiguousarray(ref.tip_shape)
    runaway = np.full(nc, float(runaway_over_thickness * s.thickness))
    cases_in, shared, out = compiled_inputs(
        systems, ops, starts, steps, gusts, [float(c.speed) for c in cases],
        [float(c.alpha0_deg) for c in cases], tol=tol, max_iter=max_iter, runaway=runaway,
        structured=structured, full_history=full_history, blocks=blocks)
    cost = steps * np.where(cases_in.nonlinear, 4.0, 1.0)
    # the caller's thread count (numba.set_num_threads is per thread; the kernel runs on
    # the helper thread, which keeps numba's default)
    threads = numba.get_num_threads()
    n_workers = min(threads, nc, threads if workers is None else workers)
    abort = np.zeros(1, dtype=np.int64)
    taken = np.zeros(1, dtype=np.int64)  # the cases' shared counter
    from .kernel import march_batch_kernel, march_cases
    args = (_order(cost), taken, cases_in, shared, out, abort)
    compile_here(march_cases, args)  # in this thread, where a Ctrl-C stops it at once
    _interruptible(abort, march_batch_kernel, n_workers, *args)
    Q, V, TW, TV, iters = out.Q, out.V, out.TW, out.TV, out.iters
    q_end, v_end, a_end, status, last = out.q_end, out.v_end, out.a_end, out.status, out.last
    unmarched = np.array([e is not None for e in static_errors])
    if unmarched.any():
        status[unmarched], last[unmarched] = NO_STATIC, 0
        for arr in (Q, V, TW, TV, q_end, v_end, a_end):
            arr[unmarched] = nan
    if full_history:  # NaN beyond the last step computed, as Q and V
        TW, TV = Q @ tip, V @ tip
    return BatchMarch(
        cases=cases, speed=readonly([float(c.speed) for c in cases]),
        alpha0_deg=readonly([float(c.alpha0_deg) for c in cases]),
        dt=readonly([o.dt for o in ops]), n_steps=readonly(requested), steps_done=readonly(last),
        status=readonly(status), q=readonly(Q) if full_history else None,
        v=readonly(V) if full_history else None, tip_deflection=readonly(TW),
        tip_velocity=readonly(TV), final_q=readonly(q_end), final_v=readonly(v_end),
        final_aero=readonly(a_end), newton_iterations=readonly(iters[:, :m]),
        statics=tuple(statics), tip_shape=tip, thickness=float(s.thickness),
        aero=ref.aero.describe(), aero_step="structured" if structured else "dense",
        tol=tol, max_iter=max_iter,
        runaway_over_thickness=float(runaway_over_thickness),
        static_errors=tuple(static_errors))


