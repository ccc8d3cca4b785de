"""The failure contract: what went wrong, whose move it is, and the exit status it gives.

Every exception the package raises on purpose subclasses :class:`AeroplateError`, and also
the built-in exception a caller would expect, so that generic handlers keep working:

================================  ===========================  ===========  ===========
class                             whose move                   built-in     exit status
================================  ===========================  ===========  ===========
:class:`InputError`               the user's: bad input (a     ValueError   2
(:class:`CaseError`)              case file, an option, a
                                  value)
:class:`StoppedError`             the computation stopped      RuntimeError 1
(:class:`ConvergenceError`,       (no convergence, a run
:class:`DivergenceError`)         that ran away); what it
                                  computed is kept
                                  (``partial``)
:class:`StorageError`             the environment's: cannot    OSError      74
                                  read or write (disk full,
                                  no permission, damaged)
:class:`ClusterError`             the environment's: the       RuntimeError 69
                                  dask cluster cannot run it
anything else                     a bug (internal error)                    70
================================  ===========================  ===========  ===========

Results that can stop before their end carry the same contract without raising: a
``status`` (``"stopped"`` when the computation stopped, with ``message`` saying why; any
other value is a completed computation), ``completed`` and ``raise_for_status()``, which
raises the :class:`StoppedError` with the result as its ``partial``.  The command line
writes what was computed, then exits 1 for such a result (:func:`exit_status`);
Ctrl-C exits 130 and SIGTERM 143.
"""

from __future__ import annotations

#: Exit statuses of the command line (sysexits.h where it has one).
EXIT_DONE = 0
EXIT_STOPPED = 1
EXIT_USAGE = 2         # bad input or usage
EXIT_UNAVAILABLE = 69  # EX_UNAVAILABLE: a service the run needs (the cluster)
EXIT_INTERNAL = 70     # EX_SOFTWARE: a bug
EXIT_IO = 74           # EX_IOERR: cannot read or write
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143   # 128 + SIGTERM


class AeroplateError(Exception):
    """Base class of all aeroplate errors."""


class InputError(AeroplateError, ValueError):
    """Bad input: names the field or option, the value and what was expected (exit 2)."""


class CaseError(InputError):
    """Invalid case description or input value: names the field, the value and what was
    expected."""


class StoppedError(AeroplateError, RuntimeError):
    """A computation stopped before its end (exit 1); ``partial`` is what it computed."""

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


class ConvergenceError(StoppedError):
    """An iterative solve did not converge.

    Parameters
    ----------
    message
        What failed and why.
    last_iterate
        The last iterate reached (for inspection), if any; also ``partial``.
    residual
        The residual norm at the last iterate, if known.
    """

    def __init__(self, message: str, last_iterate=None, residual: float | None = None):
        super().__init__(message, partial=last_iterate)
        self.last_iterate = last_iterate
        self.residual = residual


class DivergenceError(StoppedError):
    """A time march ran away; ``partial`` carries what was computed until then."""


class StorageError(AeroplateError, OSError):
    """A file cannot be read or written (exit 74): the message names the file, what the
    system said and what to do; ``errno`` and ``filename`` are the system's."""

    def __str__(self) -> str:
        return self.strerror or super().__str__()


class ClusterError(AeroplateError, RuntimeError):
    """A sweep's dask cluster cannot run it: a worker runs other aeroplate code (another
    version, other sources, or none), or the connection to the scheduler was lost (exit 69)."""


class AeroplateWarning(UserWarning):
    """Something the user should know that does not stop the run (a damaged cache entry
    rebuilt, a cache that cannot be written); the command line prints each as one
    ``warning: ...`` line on stderr."""


def exit_status(exc: BaseException) -> int:
    """The command line's exit status for an exception (the table above)."""
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, InputError):
        return EXIT_USAGE
    if isinstance(exc, StoppedError):
        return EXIT_STOPPED
    if isinstance(exc, ClusterError):
        return EXIT_UNAVAILABLE
    if isinstance(exc, OSError):  # StorageError, and an OSError no writer caught
        return EXIT_IO
    return EXIT_INTERNAL


class Outcome:
    """The failure contract of a result that can stop before its end (a mixin).

    A subclass has ``status``, ``message`` and ``completed``; ``status == "stopped"`` (and
    ``completed`` False) means the computation stopped, and the result holds what it
    computed.  (No attribute of the mixin may share a dataclass field's name: a dataclass
    would take it for the field's default.)
    """

    STOPPED = "stopped"

    def raise_for_status(self):
        """Raise :class:`StoppedError` (this result as its ``partial``) when it stopped;
        else return the result."""
        if self.status == self.STOPPED:
            raise StoppedError(self.message, partial=self)
        return self
