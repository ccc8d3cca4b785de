"""Ctrl-C, SIGTERM and the worker processes a run starts."""

from __future__ import annotations

import contextlib
import signal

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
