"""Running a sweep: in process, or on dask.distributed, into a resumable zarr store.

:func:`run_sweep` validates the spec (everything, every case variant) and the
store path before anything runs, creates the store (or opens it with
``resume=True``), and computes every point not marked done:

- ``scheduler="synchronous"``: in this process, one point after another;
- ``"local"`` (default) or ``"processes"``: a ``distributed.LocalCluster`` of
  ``workers`` (default 2) worker processes with one thread each and one BLAS
  thread (``OMP_NUM_THREADS=1`` etc. in the workers' environment);
- ``"tcp://host:port"`` (or any dask address): an existing scheduler, e.g. a
  SLURM/PBS cluster started with dask-jobqueue (``docs/sweeps.md``).

One task per point is submitted, in the order of their case variants, and each
worker process builds the model of a case once (:func:`aeroplate.sweeps.analyses.model_for`
is memoized per process; the disk cache of :mod:`aeroplate.cache` is shared).
The client process is the only writer: it receives results as they complete
and writes each point in place (:func:`aeroplate.sweeps.store.write_point`).
A failing point is recorded (status 2 and its message) and the sweep goes on.
"""

from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._interrupts import sigint_ignored
from ..errors import CaseError
from . import store as _store
from .analyses import STATUS_DONE, STATUS_FAILED, evaluate
from .spec import StudySet, load_spec

SCHEDULERS = ("synchronous", "local", "processes")
#: The BLAS/OpenMP thread variables set to 1 in every worker (two processes on two
#: cores each with several BLAS threads would oversubscribe the machine).
WORKER_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS",
                               "NUMBA_NUM_THREADS")}
#: Most tasks in flight at once on a cluster (the rest are submitted as these finish).
MAX_IN_FLIGHT = 512
#: Most local worker processes (each holds its own copy of the model).
MAX_WORKERS = 64
#: Seconds to wait for an existing scheduler to answer.
CONNECT_TIMEOUT_S = 20


@dataclass(frozen=True)
class SweepResult:
    """What a sweep run did.

    Attributes
    ----------
    store : the store path
    n_points : points of the sweep
    done, failed : points marked done / failed in the store after this run
    skipped_done : points already done when the run started (resume)
    computed : points computed by this run
    variables : the output variables in the store (``study/name`` for [studies])
    elapsed_s : wall time of the run, s
    scheduler, workers : how it ran (workers: worker processes of the cluster, None for
        the synchronous scheduler, 0 when nothing was left to compute)
    studies : the study names of a [studies] spec (empty otherwise)
    """

    store: str
    n_points: int
    done: int
    failed: int
    skipped_done: int
    computed: int
    variables: tuple[str, ...]
    elapsed_s: float
    scheduler: str
    workers: int | None
    studies: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"store": self.store, "n_points": self.n_points, "done": self.done,
                "failed": self.failed, "skipped_done": self.skipped_done,
                "computed": self.computed, "variables": list(self.variables),
                "elapsed_s": self.elapsed_s, "scheduler": self.scheduler,
                "workers": self.workers, "studies": list(self.studies)}


def _check_scheduler(scheduler, workers):
    if not isinstance(scheduler, str) or not scheduler:
        raise CaseError(f"--scheduler must be one of {', '.join(SCHEDULERS)} or a scheduler "
                        f"address (tcp://host:port); got {scheduler!r}")
    if scheduler not in SCHEDULERS and "://" not in scheduler:
        raise CaseError(f"--scheduler must be one of {', '.join(SCHEDULERS)} or a scheduler "
                        f"address such as tcp://127.0.0.1:8786; got {scheduler!r}")
    if "://" in scheduler:
        _endpoint(scheduler)
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or \
                not 1 <= workers <= MAX_WORKERS:
            raise CaseError(f"--workers must be an integer within [1, {MAX_WORKERS}]; got "
                            f"{workers!r}")
        if "://" in scheduler:
            raise CaseError("--workers applies to a local cluster; an existing scheduler "
                            f"({scheduler}) has the workers it has")
        if scheduler == "synchronous":
            raise CaseError("--workers applies to a local cluster; --scheduler synchronous "
                            "runs every point in this process")


_TCP_SCHEMES = ("tcp", "tls", "ws", "wss")  # dask's comms over a TCP host:port


def _endpoint(scheduler: str) -> tuple[str, str | None, int | None]:
    """(scheme, host, port) of a scheduler address dask can dial from this process (host
    and port for the TCP-based schemes, else None), checked without connecting: CaseError
    if malformed, or if its scheme cannot reach a scheduler of another process."""
    import importlib.util

    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port
    def malformed(exc):
        return CaseError(f"--scheduler {scheduler!r} is not a scheduler address ({exc}); "
                         "expected an address such as tcp://127.0.0.1:8786")

    try:
        scheme, location = parse_address(scheduler, strict=True)
        registry.get_backend(scheme)
    except (ValueError, TypeError) as exc:
        raise malformed(exc) from None
    if scheme == "inproc":
        raise CaseError(f"--scheduler {scheduler!r}: an inproc:// address is a scheduler "
                        "inside one Python process, which a sweep cannot reach; expected "
                        "an address such as tcp://127.0.0.1:8786")
    if scheme == "ucx" and importlib.util.find_spec("ucp") is None:
        raise CaseError(f"--scheduler {scheduler!r}: ucx:// needs the ucx-py package, "
                        "which is not installed; use the scheduler's tcp:// address")
    if scheme not in _TCP_SCHEMES:
        return scheme, None, None
    try:
        host, port = parse_host_port(location, default_port=8786)
        if not host or not 0 < int(port) < 65536:
            raise ValueError(f"host {host!r}, port {port!r}")
    except (ValueError, TypeError) as exc:
        raise malformed(exc) from None
    return scheme, host, int(port)


def _label(values: dict) -> str:
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in values.items())


class _Progress:
    """Points done / total with an ETA from this run's rate."""

    def __init__(self, callback, n_total, n_already):
        self.callback, self.n, self.done0 = callback, n_total, n_already
        self.count, self.t0 = 0, time.perf_counter()

    def start(self):
        if self.callback is not None:
            self.callback(self.done0, self.n, "starting")

    def note(self, label: str):
        if self.callback is not None:
            self.callback(self.done0 + self.count, self.n, label)

    def step(self, values):
        self.count += 1
        if self.callback is None:
            return
        i = self.done0 + self.count
        rate = (time.perf_counter() - self.t0) / self.count
        eta = rate * (self.n - i)
        self.callback(i, self.n, f"{i}/{self.n} points, ETA {eta:.0f} s ({_label(values)})")


def run_sweep(spec, store, scheduler: str = "local", workers: int | None = None,
              resume: bool = False, progress=None) -> SweepResult:
    """Run a sweep into a zarr store (see the module docstring).

    Parameters
    ----------
    spec : a :class:`~aeroplate.sweeps.spec.SweepSpec`, a path to SPEC.toml, or its text
    store : the store directory (must not exist, unless ``resume``)
    scheduler : ``"local"`` / ``"processes"`` (LocalCluster), ``"synchronous"`` (in
        process), or the address of an existing dask scheduler
    workers : worker processes of the local cluster (default 2)
    resume : complete an existing store of the same sweep: compute every point not
        marked done (pending or failed)
    progress : ``progress(i, n, label)`` after each point (i points of n done)

    Raises
    ------
    CaseError
        On a bad spec, scheduler, worker count or store path, before anything runs.
    """
    t0 = time.perf_counter()
    sweep = load_spec(spec)
    _check_scheduler(scheduler, workers)
    exists = _store.check_path(store, resume)
    multi = isinstance(sweep, StudySet)
    with _store.writer_lock(store):  # one run writes a store at a time
        _store.remove_stale_temporaries(store)  # of a run killed while creating it
        # a resumed store is checked, and the scheduler reached, before anything is
        # created: a refused run or an unreachable scheduler leaves no store behind
        parts = _open_parts(store, sweep, multi) if exists else None
        # no cluster is started for a resumed store with nothing left to compute
        idle = parts is not None and not any(
            np.any(_store.read_status(group) != STATUS_DONE) for _, _, group in parts)
        session = None if scheduler == "synchronous" or idle else _connect(scheduler, workers)
        tornado_log = logging.getLogger("tornado.application")
        tornado_log.addFilter(_sync_cancel_noise)
        try:
            if parts is None:
                (_store.create_set if multi else _store.create)(store, sweep)
                parts = _open_parts(store, sweep, multi)
            return _run(sweep, store, multi, parts, session, scheduler, progress, t0)
        finally:
            if session is not None:
                session.close()
            tornado_log.removeFilter(_sync_cancel_noise)


def _sync_cancel_noise(record: logging.LogRecord) -> bool:
    """False for the one log record of dask's that a Ctrl-C can set off: when the interrupt
    lands in ``distributed.utils.sync`` before its future exists, the cancel callback that
    sync schedules raises NameError ('future' unbound), and tornado logs it with its
    traceback.  The interrupt itself is handled (the command prints 'interrupted'); any
    other record passes."""
    exc = record.exc_info[1] if record.exc_info else None
    return not (isinstance(exc, NameError) and "future" in str(exc)
                and "sync.<locals>.cancel" in record.getMessage())


def _lost_scheduler_heartbeat(record: logging.LogRecord) -> bool:
    """False for a local worker's "Failed to communicate with scheduler during heartbeat"
    (with its traceback).  A local cluster's scheduler lives in the sweep's own process and
    goes only when the sweep closes it: after a Ctrl-C, a worker still busy with a point
    heartbeats once into the closed scheduler and printed that traceback (seen once in the
    Ctrl-C test).  Any other record passes."""
    return not record.getMessage().startswith(
        "Failed to communicate with scheduler during heartbeat")


def _quiet_local_worker_plugin():
    """A worker plugin that installs :func:`_lost_scheduler_heartbeat` on each local
    worker's logger (registered for the local cluster only: the scheduler of an address is
    another process's, whose loss a worker must report)."""
    from distributed import WorkerPlugin

    class QuietLostScheduler(WorkerPlugin):
        name = "aeroplate-lost-scheduler-heartbeat"

        def setup(self, worker):
            logging.getLogger("distributed.worker").addFilter(_lost_scheduler_heartbeat)

    return QuietLostScheduler()


def _open_parts(store, sweep, multi: bool) -> list:
    """[(study name, spec, zarr group)] of the store, checked to be this spec's."""
    if multi:
        _store.open_group(store, sweep)  # checks it is this spec's store
        return [(name, sp, _store.open_group(Path(store) / name, sp))
                for name, sp in sweep.studies]
    return [("", sweep, _store.open_group(store, sweep))]


def _run(sweep, store, multi: bool, parts, session, scheduler: str, progress, t0: float):
    """Compute the points not marked done, writing each as it comes back."""
    skipped, n_tasks, groups, statuses = 0, 0, {}, []
    for name, sp, group in parts:
        status = _store.read_status(group)
        statuses.append(status)
        skipped += int(np.count_nonzero(status == STATUS_DONE))
        n_tasks += int(np.count_nonzero(status != STATUS_DONE))
        groups[name] = (group, sp.kind.outputs(sp.settings_dict()))
    tasks = _pending_tasks(parts, statuses)
    prog = _Progress(progress, sweep.n_points, skipped)
    prog.start()
    if session is not None and n_tasks and session.n_workers == 0:
        # dask waits for workers to join (a batch system may start them later): say so
        prog.note(f"the scheduler {scheduler} has no workers yet: waiting for workers to "
                  "join (Ctrl-C stops)")

    def write(task, result):
        group, outputs = groups[task.study]
        _store.write_point(group, task.index, result, outputs)
        prog.step(task.values if not multi else {"study": task.study, **task.values})

    if not n_tasks:
        n_workers = 0  # nothing left to compute: no worker ran
    elif session is None:
        for t in tasks:
            write(t, evaluate(t.analysis, t.case_toml, t.parameters, t.settings))
        n_workers = None
    else:
        n_workers = session.n_workers
        _run_distributed(tasks, session.client, write)
    done = failed = 0
    variables = []
    for name, (group, outputs) in groups.items():
        status = _store.read_status(group)
        done += int(np.count_nonzero(status == STATUS_DONE))
        failed += int(np.count_nonzero(status == STATUS_FAILED))
        variables += [f"{name}/{o.name}" if name else o.name for o in outputs]
    return SweepResult(str(store), sweep.n_points, done, failed, skipped, n_tasks,
                       tuple(variables), time.perf_counter() - t0, scheduler,
                       n_workers, tuple(n for n, _, _ in parts if n))


def _pending_tasks(parts, statuses):
    """The points not marked done, generated as they are submitted (a million-point sweep
    held a million task objects, 1.4 GB): one case variant after another, ordered by its
    case TOML across the studies, so that a worker reuses the model it built, and within a
    variant in C order of the other axes.  One case TOML per variant (building it cost
    1.5 ms; it had been built per point)."""
    variants: dict[str, list] = {}
    for k, (_, sp, _) in enumerate(parts):
        case_axes = [a for a in sp.axes if a.kind in ("case", "variant")]
        for combo in itertools.product(*(range(a.size) for a in case_axes)):
            fixed = {a.name: i for a, i in zip(case_axes, combo)}
            toml = sp.case_toml({a.name: a.values[i] for a, i in zip(case_axes, combo)})
            variants.setdefault(toml, []).append((k, fixed))
    for toml in sorted(variants):
        for k, fixed in variants[toml]:
            name, sp, _ = parts[k]
            status, settings = statuses[k], sp.settings_dict()
            ranges = [(fixed[a.name],) if a.name in fixed else range(a.size) for a in sp.axes]
            for idx in itertools.product(*ranges):
                if status[idx] == STATUS_DONE:
                    continue
                values = {a.name: a.values[i] for a, i in zip(sp.axes, idx)}
                yield _Task(toml, name, idx, values, sp.analysis, sp.parameters(values),
                            settings)


@dataclass(frozen=True)
class _Task:
    case_toml: str
    study: str
    index: tuple[int, ...]
    values: dict
    analysis: str
    parameters: dict
    settings: dict


@dataclass(frozen=True, eq=False)
class _Session:
    """A dask client, its local cluster (or None for an existing scheduler) and its size."""

    client: object
    cluster: object
    n_workers: int

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _connect(scheduler: str, workers: int | None) -> _Session:
    """Start the local cluster, or connect to the scheduler at an address."""
    from distributed import Client, LocalCluster
    if scheduler in ("local", "processes"):
        n = 2 if workers is None else workers
        # The scheduler's HTTP server on a free port of the loopback interface (8787 may
        # be another run's).  The workers start with Ctrl-C ignored: it stops them through
        # this process (a Ctrl-C during these 1-3 s of start-up is ignored too).
        # A SIGTERM during the start is raised as the block ends, the cluster up: closed too.
        cluster = None
        try:
            with sigint_ignored():
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address="127.0.0.1:0", env=dict(WORKER_ENV),
                                       silence_logs=logging.ERROR)
            client = Client(cluster)
            client.register_plugin(_quiet_local_worker_plugin())
            return _Session(client, cluster, n)
        except BaseException:
            if cluster is not None:
                cluster.close()
            raise
    _probe(scheduler)
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except OSError as exc:
        raise CaseError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    return _Session(client, None, len(client.scheduler_info().get("workers", {})))


def _probe(scheduler: str) -> None:
    """For a TCP-based address (tcp, tls, ws, wss), one plain TCP connection first: a
    refused or unresolvable address is reported at once (dask's Client retries it for
    CONNECT_TIMEOUT_S)."""
    import socket

    scheme, host, port = _endpoint(scheduler)
    if host is None:
        return
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise CaseError(f"--scheduler {scheduler}: cannot connect: "
                        f"{exc.strerror or exc}") from None


def _run_distributed(tasks, client, write) -> None:
    """Run the tasks on the client's workers, at most MAX_IN_FLIGHT at a time, writing each
    point as it comes back."""
    from distributed import as_completed
    pending = iter(tasks)
    where = {}
    ac = as_completed()

    def submit_next() -> bool:
        t = next(pending, None)
        if t is None:
            return False
        fut = client.submit(evaluate, t.analysis, t.case_toml, t.parameters, t.settings,
                            pure=False)
        where[fut.key] = t
        ac.add(fut)
        return True

    for _ in range(MAX_IN_FLIGHT):
        if not submit_next():
            break
    for fut in ac:
        task = where.pop(fut.key)
        try:
            result = fut.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker fails its point only
            result = {"values": {}, "status": STATUS_FAILED,
                      "error": f"{type(exc).__name__}: {exc}"}
        write(task, result)
        fut.release()
        submit_next()


EXAMPLE_SPEC = '''\
# aeroplate sweep example: tip response of the reference plate to a harmonic gust over
# airspeed and gust frequency, for two in-plane truncations of the von Karman condensation.
#   aeroplate sweep example.toml --out example.zarr [--workers 2] [--resume]
# then, in Python:
#   ds = xarray.open_zarr("example.zarr")
#   ds.rms_deflection_over_thickness.sel({"modes.n_inplane": 10}).to_pandas()
analysis = "simulate"

[axes]
U = [10.0, 15.0, 20.0]             # airspeed, m/s (a list)
"gust.frequency_hz" = "5:40:5"     # gust frequency, Hz (start:stop:step, stop included)
"modes.n_inplane" = [5, 10]        # a case field: each value is a case variant, built once

[case]                             # the base case: the reference case with these overrides
# (the study configuration, examples/cases/study-configuration.toml: element-centre loads
# and the ROM rule that skips the far-wake cluster; the published quarter-chord loads
# carry an unstable mode-8 artifact from 7.5 m/s, which a longer run would grow into)
lattice = {load_point = "centre"}
rom = {selection = "slowest-excluding-wake-relaxation"}

[settings]
alpha0_deg = 1.0                   # steady angle of attack, deg (not an axis here)
duration = 4.0                     # simulated time per point, s
gust = {kind = "harmonic", amplitude_deg = 0.75}
aero = "rom"                       # reduced-order aerodynamics ("full": the whole lattice)
'''


def example_spec() -> str:
    """A small runnable sweep spec (the text ``aeroplate sweep --example`` prints)."""
    return EXAMPLE_SPEC
