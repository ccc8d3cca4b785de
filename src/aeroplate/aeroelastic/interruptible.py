"""Compiled marches that a Ctrl-C (or SIGTERM) stops at once.

A compiled call does not return to the interpreter, which therefore cannot raise
KeyboardInterrupt until the call has finished: minutes, for a large batch, and
seconds for a long single march.  :func:`interruptible` runs such a call (compiled
with ``nogil``, reading an abort flag before every step) on a helper thread while the
main thread waits in short steps and takes the signal.
"""

from __future__ import annotations

import os
import queue
import threading

import numpy as np

__all__ = ["KERNEL_LOCK", "compile_here", "interruptible", "kept_threads"]

KERNEL_LOCK = threading.Lock()
"""One batched kernel at a time per process: it already runs on every core (two at once
would only share them, and each take twice as long)."""


def _free_the_turn_in_child() -> None:
    """A process forked while a thread of its parent had the turn has no such thread (only
    the forking one, which holds it only inside a compiled call): the turn would never be
    freed, and the child's first batch would wait for ever.  (threading resets its own
    locks in a child likewise.)"""
    if KERNEL_LOCK.locked():
        KERNEL_LOCK.release()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_free_the_turn_in_child)


def kept_threads(state: dict, threads: int, name: str) -> queue.SimpleQueue:
    """The job queue of this process's kept daemon threads recorded in ``state`` (a dict
    of its caller's), at least ``threads`` of them serving it, started as needed: put a
    callable on it to run it.  Kept, not one per call (a new thread per batch paid its
    first BLAS call's buffer again, 3-25 % of a 16-case batch); daemon threads, which do
    not hold up the process's exit.  A process forked meanwhile, which has none of them,
    starts its own."""
    if state.get("pid") != os.getpid():
        state.update(pid=os.getpid(), jobs=queue.SimpleQueue(), threads=0)
    jobs = state["jobs"]

    def serve():
        while True:
            jobs.get()()

    while state["threads"] < threads:
        state["threads"] += 1
        threading.Thread(target=serve, name=f"{name}-{state['threads']}", daemon=True).start()
    return jobs


_RUNNER: dict = {}


def _in_helper_thread(job) -> None:
    """Run ``job()`` on this process's one helper thread (:func:`kept_threads`): jobs run
    in the order queued, which :func:`_wait_for_the_helper` relies on."""
    kept_threads(_RUNNER, 1, "aeroplate-march-batch").put(job)


def compile_here(kernel, args) -> None:
    """Compile (or load from numba's cache) ``kernel`` for ``args`` in the calling thread.

    Compiling takes seconds on a first run; on the helper thread a Ctrl-C would wait for
    it (12.9 s measured), here it stops it at once.
    """
    compile_for = getattr(kernel, "compile", None)
    if compile_for is None:  # not a numba dispatcher (tests pass plain functions)
        return
    if kernel.overloads:  # compiled once in this process: the calls share their types (the
        return            # check of the exact signature, typeof of 60 arguments, took 0.2 ms)
    import numba
    compile_for(tuple(numba.typeof(a) for a in args))


def interruptible(abort: np.ndarray, kernel, *args, lock: threading.Lock | None = KERNEL_LOCK):
    """``kernel(*args)`` (a nogil compiled call), stopped promptly by Ctrl-C; its value.

    From the main thread the call runs in a helper thread while this one waits in short
    steps, which take the signal; on KeyboardInterrupt (or any exception there) it sets
    ``abort[0]``, which the kernel reads before each step, waits for the call to stop
    (microseconds; a further Ctrl-C meanwhile does not cut the wait short), and re-raises.
    From another thread (which never receives the signal) the call runs in place.
    ``lock`` is the turn the call takes (the batched kernel's; None for a call that may
    run beside others).  The kernel is compiled first, in the calling thread.
    """
    if threading.current_thread() is not threading.main_thread():
        if lock is None:
            return kernel(*args)
        with lock:
            return kernel(*args)  # only the main thread receives Ctrl-C
    compile_here(kernel, args)
    failure, value = [], []
    done, stopping = threading.Event(), threading.Event()

    def run():
        try:
            if stopping.is_set():  # stopped before its turn came: not run at all
                return
            # waiting for the turn, a Ctrl-C here ends the wait: the caller raises without
            # this call having run, not after the other thread's batch (an abort flag set
            # otherwise still runs the kernel, whose cases then report it)
            if lock is not None:
                while not lock.acquire(timeout=0.05):
                    if stopping.is_set():
                        return
            try:
                value.append(kernel(*args))
            finally:
                if lock is not None:
                    lock.release()
        except BaseException as err:  # re-raised in the caller's thread
            failure.append(err)
        finally:
            done.set()

    try:
        _in_helper_thread(run)
        # short waits: the signal may reach another thread than this one, and its Python
        # handler runs only when this thread next runs Python code.  (An Event, not
        # Thread.join: a join interrupted by KeyboardInterrupt marks the thread as stopped
        # while it still runs, bpo-45274, and the next join would not wait.)
        while not done.wait(0.05):
            pass
    except BaseException:
        abort[0] = 1
        stopping.set()
        _wait_for_the_helper()
        raise
    if failure:
        raise failure[0]
    return value[0]


def _wait_for_the_helper() -> None:
    """Wait until the helper thread has finished every job queued so far, a further
    Ctrl-C (or any exception) meanwhile notwithstanding.

    It runs its jobs in order, so a marker job queued now runs after the call being
    stopped, whether the stop came before that call was queued, just after (before the
    wait began) or during it.  An exception other than KeyboardInterrupt that came
    meanwhile (a SystemExit from a signal handler) is raised once the call has stopped.
    """
    fence, later = threading.Event(), []
    queued = False
    while not fence.is_set():
        try:
            if not queued:
                _in_helper_thread(fence.set)
                queued = True
            fence.wait(0.05)
        except KeyboardInterrupt:  # a second Ctrl-C meanwhile: already stopping
            pass
        except BaseException as err:  # noqa: BLE001 - raised once the call has stopped
            later.append(err)
    if later:
        raise later[0]
