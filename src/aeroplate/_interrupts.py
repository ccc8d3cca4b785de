"""Ctrl-C and the worker processes a run starts."""

from __future__ import annotations

import contextlib
import signal


@contextlib.contextmanager
def sigint_ignored():
    """Ignore Ctrl-C (SIGINT) in this process for the duration, where it can.

    A process started meanwhile (spawn, or dask's nanny) inherits the ignored SIGINT, and
    Python then installs no KeyboardInterrupt handler in it: a Ctrl-C at the terminal,
    which reaches every process of the group, stops the run through this process alone,
    which then stops its workers, instead of printing a traceback from each of them.
    Outside the main thread the handler cannot change, and this does nothing.
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        previous = None
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)

