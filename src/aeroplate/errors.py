"""Exceptions raised by aeroplate.

Every exception subclasses :class:`AeroplateError`, and also the built-in
exception a caller would expect (``CaseError`` is a ``ValueError``), so that
generic handlers keep working.
"""

from __future__ import annotations


class AeroplateError(Exception):
    """Base class of all aeroplate errors."""


class CaseError(AeroplateError, ValueError):
    """Invalid case description: names the field, the value and what was expected."""


class ConvergenceError(AeroplateError, RuntimeError):
    """An iterative solve did not converge.

    Parameters
    ----------
    message
        What failed and why.
    last_iterate
        The last iterate reached (for inspection), if any.
    residual
        The residual norm at the last iterate, if known.
    """

    def __init__(self, message: str, last_iterate=None, residual: float | None = None):
        super().__init__(message)
        self.last_iterate = last_iterate
        self.residual = residual


class DivergenceError(AeroplateError, RuntimeError):
    """A time march ran away; ``partial`` carries what was computed until then."""

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


class ClusterError(AeroplateError, RuntimeError):
    """A sweep's dask cluster cannot run it: a worker runs other aeroplate code (another
    version, other sources, or none), or the connection to the scheduler was lost."""
