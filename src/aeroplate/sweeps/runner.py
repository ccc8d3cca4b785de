"""Running a sweep: in process, or on dask.distributed, into a resumable zarr store.

:func:`run_sweep` validates the spec (everything, every case variant) and the
store path before anything runs, creates the store (or opens it with
``resume=True``), and computes every point not marked done:

- ``scheduler="synchronous"``: in this process, one block of points after another;
- ``"local"`` (default) or ``"processes"``: a ``distributed.LocalCluster`` of
  ``workers`` (default 2) worker processes with one thread each and one BLAS
  thread (``OMP_NUM_THREADS=1`` etc. in the workers' environment);
- ``"tcp://host:port"`` (or any dask address): an existing scheduler, e.g. a
  SLURM/PBS cluster started with dask-jobqueue (``docs/sweeps.md``).

One task per block of points of one case variant is submitted (:func:`block_size`; the
worker runs them with :func:`aeroplate.sweeps.analyses.evaluate_block`, a simulate block
in the batched march), in the order of their case variants, and each worker process
builds the model of a case once (:func:`aeroplate.sweeps.analyses.model_for` is memoized
per process; the disk cache of :mod:`aeroplate.cache` is shared).  The client process is
the only writer: it holds the results as they complete and writes them chunk by chunk
(:class:`aeroplate.sweeps.store.PointWriter`).  A failing point is recorded (status 2 and
its message) and the sweep goes on.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runtime import sigint_ignored
from ..errors import CaseError, ClusterError
from . import store as _store
from .analyses import STATUS_DONE, STATUS_FAILED, evaluate_block
from .spec import StudySet, load_spec
from ..runtime import blas_limited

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
    scheduler, workers : how it ran (workers: worker processes of the local cluster, or
        those an existing scheduler had when the run connected, 0 if none had joined yet;
        None for the synchronous scheduler, 0 when nothing was left to compute)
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
    """Points done / total with an ETA.

    The ETA counts the two costs of what is left apart, as measured in this run: the
    analysis of each remaining point (the mean compute time of the points done) and the
    model build of each case variant that no result has come back from yet (the mean of
    the builds seen); both divided among the workers.  Before any build is seen it is the
    elapsed time per point (the first points of a sweep carry its first build, and an ETA
    from them alone had said 33 s where 58 s remained: the later variants' builds were not
    in it).  After the first blocks the rate measured since the first result replaces the
    compute times (:meth:`eta`)."""

    #: a model taken from a worker's memory takes microseconds, from the disk cache tenths
    #: of a second; longer is a build
    BUILD_S = 1.0

    def __init__(self, callback, n_total, n_already, variants_pending: int = 0,
                 parallel: int = 1):
        self.callback, self.n, self.done0 = callback, n_total, n_already
        self.count, self.t0 = 0, time.perf_counter()
        self.variants_pending, self.parallel = variants_pending, max(1, parallel)
        self.seen: set = set()
        self.compute = self.builds = 0.0
        self.n_builds = 0
        self.first = None  # (count, time) at the first result

    def start(self):
        if self.callback is not None:
            self.callback(self.done0, self.n, "starting")

    def note(self, label: str):
        if self.callback is not None:
            self.callback(self.done0 + self.count, self.n, label)

    #: points and seconds after the first result before the ETA is the measured rate
    RATE_POINTS, RATE_S = 16, 1.0

    def eta(self) -> float:
        """Seconds left, by the rule of the class docstring; once RATE_POINTS points and
        RATE_S seconds have come back after the first result, the points left at the rate
        measured since then (which holds the client's and the scheduler's costs too), plus
        the builds still to come."""
        left = self.n - self.done0 - self.count
        unbuilt = max(self.variants_pending - len(self.seen), 0)
        builds = (self.builds / self.n_builds * unbuilt / self.parallel
                  if self.n_builds else 0.0)
        if self.first is not None:
            since = time.perf_counter() - self.first[1]
            done = self.count - self.first[0]
            if done >= self.RATE_POINTS and since >= self.RATE_S:
                return left * since / done + builds
        if self.n_builds == 0:
            return (time.perf_counter() - self.t0) / max(self.count, 1) * left
        unbuilt = max(self.variants_pending - len(self.seen), 0)
        return (self.compute / self.count * left +
                self.builds / self.n_builds * unbuilt) / self.parallel

    def step(self, values, variant=None, result=None):
        self.count += 1
        if self.first is None:
            self.first = (self.count, time.perf_counter())
        result = result or {}
        self.compute += float(result.get("compute_s", 0.0))
        build = float(result.get("build_s", 0.0))
        if build > self.BUILD_S:
            self.builds += build
            self.n_builds += 1
        if variant is not None:
            self.seen.add(variant)
        if self.callback is None:
            return
        i = self.done0 + self.count
        self.callback(i, self.n, f"{i}/{self.n} points, ETA {self.eta():.0f} s "
                                 f"({_label(values)})")


@blas_limited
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
    _not_in_a_worker_start()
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
        client_log = logging.getLogger("distributed.client")
        client_log.addFilter(_cancelled_reconnect)
        try:
            if parts is None:
                (_store.create_set if multi else _store.create)(store, sweep)
                parts = _open_parts(store, sweep, multi)
            return _run(sweep, store, multi, parts, session, scheduler, progress, t0)
        finally:
            if session is not None:
                session.close()
            tornado_log.removeFilter(_sync_cancel_noise)
            client_log.removeFilter(_cancelled_reconnect)


MAIN_GUARD = ("if run_sweep is called from a script, put the call under `if __name__ == "
              "\"__main__\":`: dask starts each local worker by importing the script again, "
              "and an unguarded call runs the sweep once more in every worker")


def _not_in_a_worker_start() -> None:
    """Refuse a call made while a worker process imports the caller's script (a script
    without a main guard: the worker would start a sweep of its own, and the store's lock
    refused it as "being written by another run")."""
    import multiprocessing
    import sys
    main = sys.modules.get("__main__")
    if multiprocessing.parent_process() is not None and \
            getattr(main, "__name__", "") == "__mp_main__":
        raise CaseError(f"run_sweep was called while a worker process started: {MAIN_GUARD}")


def _sync_cancel_noise(record: logging.LogRecord) -> bool:
    """False for the one log record of dask's that a Ctrl-C can set off: when the interrupt
    lands in ``distributed.utils.sync`` before its future exists, the cancel callback that
    sync schedules raises NameError ('future' unbound), and tornado logs it with its
    traceback.  The interrupt itself is handled (the command prints 'interrupted'); any
    other record passes."""
    exc = record.exc_info[1] if record.exc_info else None
    return not (isinstance(exc, NameError) and "future" in str(exc)
                and "sync.<locals>.cancel" in record.getMessage())


def _cancelled_reconnect(record: logging.LogRecord) -> bool:
    """False for the record dask's client logs, with a CancelledError traceback, when it is
    closed while it tries to reconnect to a lost scheduler: the sweep closes it once it has
    said that the scheduler was lost (one line), and the traceback said nothing more.  Any
    other record passes."""
    import asyncio
    exc = record.exc_info[1] if record.exc_info else None
    if not isinstance(exc, asyncio.CancelledError):
        return True
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_name == "_reconnect":
            return False
        tb = tb.tb_next
    return True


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
    pending_variants = sum(1 for _ in _variants(parts, statuses))
    prog = _Progress(progress, sweep.n_points, skipped, pending_variants,
                     session.n_workers if session is not None else 1)
    prog.start()
    if session is not None and n_tasks and session.n_workers == 0:
        # dask waits for workers to join (a batch system may start them later): say so
        prog.note(f"the scheduler {scheduler} has no workers yet: waiting for workers to "
                  "join (Ctrl-C stops)")

    writers = {name: _store.PointWriter(group, outputs)
               for name, (group, outputs) in groups.items()}

    def write(task, result):
        writers[task.study].add(task.index, result)
        prog.step(task.values if not multi else {"study": task.study, **task.values},
                  task.case_toml, result)

    def flush():
        for w in writers.values():
            w.flush()

    if not n_tasks:
        n_workers = 0  # nothing left to compute: no worker ran
    elif session is None:
        try:
            for block in _blocks(tasks, MAX_BLOCK):
                t = block[0]
                results = evaluate_block(t.analysis, t.case_toml,
                                         [x.parameters for x in block], t.settings)
                for task, result in zip(block, results):
                    write(task, result)
        finally:  # what was computed is kept, however the run ends
            flush()
        n_workers = None
    else:
        n_workers = session.n_workers
        size = block_size(n_tasks, session.n_workers)
        try:
            try:
                _run_distributed(tasks, session.client, write, prog.note,
                                 session.n_workers == 0, size)
            finally:
                flush()
        except _Stop as stop:  # the points written are kept; the others stay pending
            done = sum(int(np.count_nonzero(_store.read_status(g) == STATUS_DONE))
                       for g, _ in groups.values())
            raise ClusterError(
                f"--scheduler {scheduler}: {stop.why}; {done} of {sweep.n_points} points are "
                f"done in {store} and kept: {stop.then}, then run the same command with "
                "--resume") from None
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


#: Most points in one task: a worker computes a block of points of one case variant and
#: returns them together (a task a point cost the client about 5 ms of dask's submit and
#: fetch a point).
MAX_BLOCK = 32


def block_size(n_points: int, n_workers: int) -> int:
    """Points per task: MAX_BLOCK, or fewer when that would leave fewer than four tasks a
    worker (so that the last blocks do not leave workers idle)."""
    return max(1, min(MAX_BLOCK, n_points // (4 * max(1, n_workers))))


def _blocks(tasks, size: int):
    """Consecutive tasks of one case variant, study and analysis, in lists of at most
    ``size``."""
    block: list = []
    for t in tasks:
        if block and (len(block) >= size or (t.case_toml, t.study, t.analysis) !=
                      (block[0].case_toml, block[0].study, block[0].analysis)):
            yield block
            block = []
        block.append(t)
    if block:
        yield block


def _pending_tasks(parts, statuses):
    """The points not marked done, generated as they are submitted (a million-point sweep
    held a million task objects, 1.4 GB): one case variant after another, ordered by its
    case TOML across the studies, so that a worker reuses the model it built, and within a
    variant in C order of the other axes.  One case TOML per variant (building it cost
    1.5 ms; it had been built per point)."""
    variants = _variants(parts, statuses)
    for toml in sorted(variants):
        for k, fixed in variants[toml]:
            name, sp, _ = parts[k]
            status, settings = statuses[k], sp.settings_dict()
            for idx in _indices(sp, fixed):
                if status[idx] == STATUS_DONE:
                    continue
                values = {a.name: a.values[i] for a, i in zip(sp.axes, idx)}
                yield _Task(toml, name, idx, values, sp.analysis, sp.parameters(values),
                            settings)


def _indices(sp, fixed: dict):
    """The point indices of a study with its case axes fixed."""
    ranges = [(fixed[a.name],) if a.name in fixed else range(a.size) for a in sp.axes]
    return itertools.product(*ranges)


def _variants(parts, statuses) -> dict[str, list]:
    """{case TOML: [(study number, {case axis: index})]} of the case variants that have a
    point not marked done."""
    variants: dict[str, list] = {}
    for k, (_, sp, _) in enumerate(parts):
        case_axes = [a for a in sp.axes if a.kind in ("case", "variant")]
        for combo in itertools.product(*(range(a.size) for a in case_axes)):
            fixed = {a.name: i for a, i in zip(case_axes, combo)}
            if all(statuses[k][idx] == STATUS_DONE for idx in _indices(sp, fixed)):
                continue
            toml = sp.case_toml({a.name: a.values[i] for a, i in zip(case_axes, combo)})
            variants.setdefault(toml, []).append((k, fixed))
    return variants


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
        except BaseException as exc:
            if cluster is not None:
                cluster.close()
            if "failed to start" in str(exc):  # e.g. a script without a main guard
                raise ClusterError(f"the local dask workers failed to start ({exc}); "
                                   f"{MAIN_GUARD}") from exc
            raise
    _probe(scheduler)
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except OSError as exc:
        raise CaseError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    try:
        _check_workers(client, scheduler)
    except BaseException:
        client.close()
        raise
    return _Session(client, None, len(client.scheduler_info().get("workers", {})))


#: Run on the workers, pickled by value: defined from this text in a namespace that is no
#: importable module, so that a worker whose Python imports another aeroplate (another
#: version, other sources: a PYTHONPATH or an environment the worker was started without),
#: or none, runs these functions and says so.  The task of a point had been aeroplate's
#: ``evaluate``, pickled by reference: a worker without aeroplate died on it (the sweep
#: then waited for ever), and one with another version computed the point with its code
#: into a store labelled with this version.
_WORKER_SOURCE = '''
def identity():
    import os, socket, sys
    me = {"python": sys.executable, "host": socket.gethostname()}
    try:
        from distributed import get_worker
        me["worker"] = get_worker().address
    except Exception:
        pass
    try:
        import aeroplate
        from aeroplate.cache import source_fingerprint
        me.update(version=aeroplate.__version__, fingerprint=source_fingerprint(),
                  path=os.path.dirname(aeroplate.__file__))
    except Exception as exc:
        me["error"] = f"{type(exc).__name__}: {exc}"
    return me


def checked_evaluate_block(expected, analysis, case_toml, parameter_list, settings):
    me = identity()
    if (me.get("version"), me.get("fingerprint")) != tuple(expected):
        return [{"environment": me}]
    from aeroplate.sweeps.analyses import evaluate_block
    return evaluate_block(analysis, case_toml, parameter_list, settings)
'''
_WORKER_NAMESPACE: dict = {"__name__": "aeroplate_sweep_worker_check"}
exec(compile(_WORKER_SOURCE, "<aeroplate sweep worker check>", "exec"), _WORKER_NAMESPACE)


def _expected_identity() -> tuple[str, str]:
    """(version, source fingerprint) of this process's aeroplate: what a worker must run."""
    from .._version import __version__
    from ..cache import source_fingerprint
    return __version__, source_fingerprint()


def _foreign_worker(me: dict) -> str:
    """What is wrong with a worker whose identity differs from this process's."""
    import os

    version, fingerprint = _expected_identity()
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the package
    who = f"worker {me.get('worker', '?')} (host {me.get('host', '?')}, Python " \
          f"{me.get('python', '?')})"
    if "error" in me:
        return (f"{who} cannot import aeroplate ({me['error']}); this sweep runs aeroplate "
                f"{version} from {here}")
    if me.get("version") != version:
        what = f"runs aeroplate {me.get('version')} from {me.get('path')}"
    elif me.get("path") == here:  # the sources were edited after the worker imported them
        what = (f"runs aeroplate {version} from {here} as it was when the worker started "
                f"(source fingerprint {me.get('fingerprint')}, here {fingerprint}: edited "
                "since? restart the workers)")
    else:
        what = (f"runs aeroplate {version} from other sources ({me.get('path')}, source "
                f"fingerprint {me.get('fingerprint')}; here {fingerprint})")
    return (f"{who} {what}, but this sweep runs aeroplate {version} from {here}: its points "
            "could differ")


_FIX_WORKERS = ("start every worker in the sweep's Python environment (the same aeroplate "
                "install; PYTHONPATH too)")


def _check_workers(client, scheduler: str) -> None:
    """ClusterError if a worker of the scheduler runs other aeroplate code (or none),
    before anything is created."""
    expected = _expected_identity()
    identities = client.run(_WORKER_NAMESPACE["identity"], on_error="return")
    for address, me in sorted(identities.items()):
        if isinstance(me, BaseException):
            raise ClusterError(f"--scheduler {scheduler}: worker {address} did not answer "
                               f"({type(me).__name__}: {me})")
        me.setdefault("worker", address)
        if (me.get("version"), me.get("fingerprint")) != expected:
            raise ClusterError(f"--scheduler {scheduler}: {_foreign_worker(me)}; "
                               f"{_FIX_WORKERS}")


def _scheduler_lost(client, exc: Exception, settle_s: float = 5.0) -> bool:
    """Whether a point's future failed because the client lost its scheduler: cancelled for
    that reason, or a connection error (its result could not be fetched) after which the
    client, within ``settle_s``, finds itself no longer connected."""
    from distributed.client import FutureCancelledError
    if isinstance(exc, FutureCancelledError):
        return exc.reason == "scheduler-connection-lost"
    if not isinstance(exc, OSError):  # CommClosedError is an OSError
        return False
    deadline = time.monotonic() + settle_s
    while client.status == "running" and time.monotonic() < deadline:
        time.sleep(0.05)
    return client.status != "running"


class _Stop(Exception):
    """The distributed run cannot go on: why, and what the user is to do."""

    def __init__(self, why: str, then: str):
        super().__init__(why)
        self.why, self.then = why, then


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
    _handshake(scheduler)


def _handshake(scheduler: str) -> None:
    """dask's handshake with what listens at the address, within CONNECT_TIMEOUT_S:
    dask's own connect waits for the other side's handshake without a time limit, so a
    server that is not a dask scheduler and says nothing (the scheduler's dashboard, an
    HTTP server) had held the run for good, and one that speaks first (an SSH server)
    had ended it with an internal MemoryError (its banner read as a frame length)."""
    import asyncio

    from distributed.comm import connect
    from distributed.security import Security

    async def hello():
        comm = await connect(scheduler, timeout=CONNECT_TIMEOUT_S,
                             **Security().get_connection_args("client"))
        await comm.close()

    expected = "expected the address of a dask scheduler, such as tcp://127.0.0.1:8786"
    try:
        asyncio.run(asyncio.wait_for(hello(), CONNECT_TIMEOUT_S))
    except (asyncio.TimeoutError, TimeoutError):
        raise CaseError(f"--scheduler {scheduler}: no dask scheduler answered there within "
                        f"{CONNECT_TIMEOUT_S} s (is it another server, such as the "
                        f"scheduler's dashboard?); {expected}") from None
    except OSError as exc:
        raise CaseError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - what answered speaks another protocol
        raise CaseError(f"--scheduler {scheduler}: what answered there is not a dask "
                        f"scheduler ({type(exc).__name__}: {exc}); {expected}") from None


WORKER_WATCH_S = 5.0
"""How often a run on a cluster looks whether its scheduler still has workers, s."""


def _watch_workers(client, note, stop: threading.Event, alone: bool) -> None:
    """Say when the scheduler has no workers left (a batch job's walltime, a lost node) and
    when workers are back: dask then waits without a word, and the run looked hung.
    ``alone``: it had none at the start (which the run has said)."""
    while not stop.wait(WORKER_WATCH_S):
        try:
            n = len(client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - a closing client: the run says why it ends
            return
        if n == 0 and not alone:
            note("the scheduler has no workers left: waiting for workers to join "
                 "(Ctrl-C stops)")
        elif n and alone:
            note(f"{n} worker(s) joined: running again")
        alone = n == 0


def _run_distributed(tasks, client, write, note=None, alone: bool = False,
                     size: int = 1) -> None:
    """Run the tasks on the client's workers in blocks of ``size`` points, at most
    MAX_IN_FLIGHT blocks at a time, handing each point to ``write`` as its block comes
    back; ``note(text)`` is told when no worker is left and when workers are back."""
    stop = threading.Event()
    if note is not None:
        threading.Thread(target=_watch_workers, args=(client, note, stop, alone),
                         daemon=True, name="aeroplate-sweep-workers").start()
    try:
        _collect(_blocks(tasks, size), client, write)
    finally:
        stop.set()


def _collect(blocks, client, write) -> None:
    from distributed import as_completed
    pending = iter(blocks)
    where = {}
    ac = as_completed()
    expected = _expected_identity()
    run_block = _WORKER_NAMESPACE["checked_evaluate_block"]

    def submit_next() -> bool:
        b = next(pending, None)
        if b is None:
            return False
        t = b[0]
        fut = client.submit(run_block, expected, t.analysis, t.case_toml,
                            [x.parameters for x in b], t.settings, pure=False)
        where[fut.key] = b
        ac.add(fut)
        return True

    for _ in range(MAX_IN_FLIGHT):
        if not submit_next():
            break
    for fut in ac:
        block = where.pop(fut.key)
        try:
            results = fut.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker fails its block only
            if _scheduler_lost(client, exc):
                # dask cancels every future when the scheduler goes, and the result of a
                # block computed just before cannot be fetched: these points are not
                # failed (they had been recorded so, and the run ended with code 0)
                raise _Stop("lost the connection to the scheduler",
                            "restart the scheduler and its workers") from None
            results = [{"values": {}, "status": STATUS_FAILED,
                        "error": f"{type(exc).__name__}: {exc}"}] * len(block)
        if results and "environment" in results[0]:  # a worker that joined after the check
            raise _Stop(_foreign_worker(results[0]["environment"]), _FIX_WORKERS)
        for task, result in zip(block, results):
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
