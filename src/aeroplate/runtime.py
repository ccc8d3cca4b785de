"""The process the package runs in: its BLAS threads, the CPUs it may use, and Ctrl-C or
SIGTERM while it starts worker processes.

One threading policy, applied by the library itself (``docs/reproducibility.md``): every
public entry point that does dense linear algebra (the model build, the coupled system's
methods, the analyses, the studies, a sweep's points) runs with the BLAS libraries limited
to :func:`blas_threads` threads, one unless ``AEROPLATE_BLAS_THREADS`` says otherwise,
and restores the caller's setting on return.  The same policy holds in a notebook, on the
command line, in a sweep's dask workers (local or on a cluster) and in the tests, whatever
``OPENBLAS_NUM_THREADS`` and its kin say, so that one machine gives one answer.

Why one thread: the package solves many small dense problems (10-1000 unknowns), where a
second BLAS thread costs more in synchronisation than it gains (on a 2-core machine one
thread made a flutter scan about 5x faster), and the threaded kernels sum in another order,
so that a run's round-off depended on the thread count.

>>> from aeroplate import runtime
>>> @runtime.blas_limited
... def threads_inside():
...     return runtime.current_blas_threads()
>>> threads_inside() == [runtime.blas_threads()] * len(threads_inside())
True
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import os
import signal
import threading

__all__ = ["BLAS_THREADS_VARIABLE", "BLAS_ENVIRONMENT", "blas_threads", "blas_limited",
           "blas_limit", "current_blas_threads", "configure_environment", "usable_cpus",
           "defer_stop", "sigint_ignored", "stage", "reporting_stages", "STAGE_MIN_S"]

#: The one setting that overrides the policy: a whole number of BLAS threads.
BLAS_THREADS_VARIABLE = "AEROPLATE_BLAS_THREADS"
#: The BLAS libraries' own variables, which the command line sets before numpy loads (so
#: that the BLAS starts no thread it will not use); the limit applies whatever they say.
BLAS_ENVIRONMENT = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

_LOCK = threading.RLock()
_STATE = {"depth": 0, "limiter": None, "controller": None}


def blas_threads() -> int:
    """BLAS threads of the package's dense work: ``AEROPLATE_BLAS_THREADS``, default 1.

    Raises
    ------
    CaseError
        When the variable is not a whole number in [1, 1024] (the command line exits 2).
    """
    value = os.environ.get(BLAS_THREADS_VARIABLE, "1").strip()
    if not (value.isdigit() and 1 <= int(value) <= 1024):
        from .errors import CaseError
        raise CaseError(f"the environment variable {BLAS_THREADS_VARIABLE} must be a whole "
                        f"number of threads in [1, 1024]; got {value!r}")
    return int(value)


def configure_environment() -> int:
    """Set the BLAS libraries' variables to :func:`blas_threads` where the user has not
    (the command line calls it before numpy is imported); returns the thread count."""
    threads = blas_threads()
    for name in BLAS_ENVIRONMENT:
        os.environ.setdefault(name, str(threads))
    return threads


def _controller():
    """The threadpoolctl controller of the BLAS libraries loaded (numpy's and scipy's),
    made once: scipy.linalg is imported first so that its own OpenBLAS is among them."""
    if _STATE["controller"] is None:
        import numpy  # noqa: F401  (loads numpy's BLAS)
        import scipy.linalg  # noqa: F401  (loads scipy's)
        from threadpoolctl import ThreadpoolController
        _STATE["controller"] = ThreadpoolController()
    return _STATE["controller"]


def current_blas_threads() -> list[int]:
    """The thread count of each BLAS library loaded, as the libraries report it now."""
    return [int(lib.num_threads) for lib in _controller().select(user_api="blas").lib_controllers]


@contextlib.contextmanager
def blas_limit():
    """Run the block with the BLAS limited to :func:`blas_threads` threads.

    Reentrant and shared by the threads of a process (the BLAS's setting is the
    process's): the outermost block sets the limit, the last one out restores what the
    caller had.
    """
    with _LOCK:
        if _STATE["depth"] == 0:
            threads = blas_threads()
            _STATE["limiter"] = _controller().limit(limits=threads, user_api="blas")
            if threading.current_thread() is not threading.main_thread():
                _check_taken(threads)
        _STATE["depth"] += 1
    try:
        yield
    finally:
        with _LOCK:
            _STATE["depth"] -= 1
            if _STATE["depth"] == 0:
                limiter, _STATE["limiter"] = _STATE["limiter"], None
                limiter.restore_original_limits()


def _check_taken(threads: int) -> None:
    """Warn (once) when a limit set from a thread other than the main one did not take.

    OpenBLAS ignores a thread count set from another thread once the main thread has set
    one (measured with OpenBLAS 0.3.30-0.3.31): the package's calls from that thread then
    run on the main thread's count, and their round-off may differ from the policy's.
    The package's own threads (the stability along a branch, the batched march) start
    inside a limit set by their caller, where this does not arise.
    """
    now = current_blas_threads()
    if any(n != threads for n in now) and not _STATE.get("warned"):
        import warnings

        from .errors import AeroplateWarning
        _STATE["warned"] = True
        warnings.warn(f"aeroplate could not limit the BLAS to {threads} thread(s) from this "
                      f"thread (the BLAS reports {now}): OpenBLAS ignores a thread count set "
                      f"outside the main thread once the main thread has set one; call "
                      f"aeroplate from the main thread, or set OPENBLAS_NUM_THREADS before "
                      f"Python starts, for results independent of the thread count",
                      AeroplateWarning, stacklevel=4)


def blas_limited(func):
    """Decorator: ``func`` runs under :func:`blas_limit` (the package's public entry points
    that do dense work carry it)."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with blas_limit():
            return func(*args, **kwargs)
    wrapper.__aeroplate_blas_limited__ = True
    return wrapper


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity, e.g. a batch job's allocation)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


# ----------------------------------------------------------------------------- stop signals

_STARTING = {"depth": 0, "pending": False}  # inside sigint_ignored; a stop signal came


def defer_stop() -> bool:
    """Called by a stop-signal handler (SIGTERM): True while workers are being started, when
    the stop is remembered and raised as KeyboardInterrupt once they are up (a
    KeyboardInterrupt in the middle of a cluster's start could leave its processes behind);
    False otherwise, when the handler raises at once."""
    if _STARTING["depth"] > 0:
        _STARTING["pending"] = True
        return True
    return False


@contextlib.contextmanager
def sigint_ignored():
    """Ignore Ctrl-C (SIGINT) in this process for the duration, where it can.

    A process started meanwhile (spawn, or dask's nanny) inherits the ignored SIGINT, and
    Python then installs no KeyboardInterrupt handler in it: a Ctrl-C at the terminal,
    which reaches every process of the group, stops the run through this process alone,
    which then stops its workers, instead of printing a traceback from each of them.
    Outside the main thread the handler cannot change, and this does nothing.  A SIGTERM
    meanwhile (the CLI's handler, :func:`defer_stop`) is raised as KeyboardInterrupt at the
    end of the main thread's outermost block, also when the block raised; SIGTERM itself
    is not ignored, since the workers inherit an ignored signal and their pools stop them
    with SIGTERM.
    """
    try:
        previous, in_main = signal.signal(signal.SIGINT, signal.SIG_IGN), True
    except ValueError:  # not the main thread, where signal handlers run: nothing to defer
        previous, in_main = None, False
    if in_main:
        _STARTING["depth"] += 1
    try:
        yield
    finally:
        if in_main:
            _STARTING["depth"] -= 1
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
            if _STARTING["depth"] == 0 and _STARTING["pending"]:
                _STARTING["pending"] = False
                # also over an exception of the start (then its context): the stop wins,
                # and none is left pending for a later start
                raise KeyboardInterrupt


# ----------------------------------------------------------------------------- stages

_STAGE_REPORTER = contextvars.ContextVar("aeroplate_stage_reporter", default=None)


#: stages shorter than this (s) are not told on a progress line (the command line's and
#: reproduce's workers')
STAGE_MIN_S = 0.2


@contextlib.contextmanager
def stage(name: str):
    """Time one stage of a long computation (a model build's mesh, modes, Schur form, ...)
    and report ``(name, seconds)`` to the reporter of :func:`reporting_stages`, if any,
    when it ends.  Nothing is reported for a stage that raises."""
    import time

    t0 = time.perf_counter()
    yield
    report = _STAGE_REPORTER.get()
    if report is not None:
        report(name, time.perf_counter() - t0)


@contextlib.contextmanager
def reporting_stages(callback):
    """Within the block, every :func:`stage` that ends calls ``callback(name, seconds)``
    (the command line's progress lines)."""
    token = _STAGE_REPORTER.set(callback)
    try:
        yield
    finally:
        _STAGE_REPORTER.reset(token)
