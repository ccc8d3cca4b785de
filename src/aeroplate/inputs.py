"""Checks of user inputs made before any model is built (named ``inputs``: in this field
"validation" means comparison with tests and other codes).

The command line and the analyses call these on every airspeed, angle,
duration, list, range and output path they receive, so that a bad value is
refused at once, with one line naming the option, the value received and what
was expected, instead of after a minute of model building (or never, as a
NaN in the results).  Each function returns the cleaned value and raises
:class:`~aeroplate.errors.CaseError` (a ``ValueError``) otherwise.

The bounds are those of the theory, not of the code: the lattice is
incompressible and linear in the incidence, so airspeeds and angles beyond
its validity are refused rather than computed.  Every bound can be tightened
or widened per call with ``maximum=``.

Examples
--------
>>> speed(20.0)
20.0
>>> parse_range("5:7:0.5", "--speeds", positive=True).tolist()
[5.0, 5.5, 6.0, 6.5, 7.0]
>>> speed(float("nan"), "--speed")
Traceback (most recent call last):
...
aeroplate.errors.CaseError: --speed must be a finite airspeed in (0, 100] m/s; got nan
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CaseError

#: Highest airspeed (m/s).  The lattice is incompressible: at Mach 0.3 (about
#: 102 m/s at sea level, speed of sound 340.3 m/s) the Prandtl-Glauert factor
#: 1 / sqrt(1 - M^2) = 1.048 already changes the lift by 5 %.
MAX_SPEED = 100.0

#: Highest airspeed (m/s) of a case with a compressibility correction (``air.mach`` > 0):
#: its flutter search runs at a fixed Mach number over airspeeds, and 400 m/s is Mach 1.2
#: at sea level, beyond any subsonic test (the AGARD 445.6 wing flutters at 172-231 m/s).
COMPRESSIBLE_MAX_SPEED = 400.0


def speed_bound(mach: float) -> float:
    """The airspeed bound (m/s) of a case at Mach number ``mach`` (0: incompressible)."""
    return MAX_SPEED if float(mach) == 0.0 else COMPRESSIBLE_MAX_SPEED

#: Largest steady incidence (deg).  The theory is linear in the angle (tan a
#: and sin a replaced by a, 1 % off at 10 deg) and the flat-plate delta wing
#: carries leading-edge vortex lift, which the lattice omits, that grows with
#: the angle; 10 deg is past the 0-2 deg of the reference work.
MAX_ALPHA0_DEG = 10.0

#: Largest gust angle amplitude (deg), for the same small-angle reason as
#: ``MAX_ALPHA0_DEG`` (the reference work's gusts are 0.75-2.5 deg).
MAX_AMPLITUDE_DEG = 10.0

#: Longest simulated time (s).  Twenty times the longest measured record of
#: the reference work (ten sweeps in 30 s); at 100 m/s and the default lattice
#: (dt = 0.25 ms) it is 2.4 million steps, minutes of marching.
MAX_DURATION = 600.0

#: Highest frequency (Hz).  The gusts of the reference work span 0-40 Hz and
#: the first ten plate modes lie below about 300 Hz; the time step dt = dx / U
#: of the default lattice resolves at most U / (2 dx), 750 Hz at 38 m/s.
MAX_FREQUENCY_HZ = 1000.0

#: Most points in a start:stop:step range: each is at least one model solve.
MAX_RANGE_POINTS = 100_000


def _shown(value: Any) -> str:
    """A value as a message shows it: numpy scalars and 0-d arrays as the Python number."""
    if isinstance(value, np.generic) or (isinstance(value, np.ndarray) and value.ndim == 0):
        value = value.item()
    return repr(value)


def _real(value: Any, name: str, expected: str) -> float:
    """``value`` as a finite float, or CaseError '<name> must be <expected>; got <value>'.

    A number must be given as a number: a string (``"20"``, a quoted TOML value) is
    refused rather than read, as bools are.  Text is parsed by :func:`parse_list` and
    :func:`parse_range`.
    """
    if isinstance(value, (bool, str, bytes)):
        raise CaseError(f"{name} must be {expected}; got {_shown(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise CaseError(f"{name} must be {expected}; got {_shown(value)}") from None
    if not math.isfinite(v):
        raise CaseError(f"{name} must be {expected}; got {_shown(value)}")
    return v


def _bounded(value: Any, name: str, low: float, high: float, *, low_open: bool,
             what: str, unit: str) -> float:
    lb = "(" if low_open else "["
    expected = f"{what} in {lb}{low:g}, {high:g}] {unit}".rstrip()
    v = _real(value, name, expected)
    if (v <= low if low_open else v < low) or v > high:
        raise CaseError(f"{name} must be {expected}; got {_shown(value)}")
    return v


def speed(value: Any, name: str = "speed", *, maximum: float = MAX_SPEED) -> float:
    """An airspeed U (m/s): finite, 0 < U <= ``maximum`` (default :data:`MAX_SPEED`)."""
    return _bounded(value, name, 0.0, maximum, low_open=True, what="a finite airspeed",
                    unit="m/s")


def alpha0_deg(value: Any, name: str = "alpha0_deg", *,
               maximum: float = MAX_ALPHA0_DEG) -> float:
    """A steady angle of attack (deg): finite, |alpha0| <= ``maximum`` (default 10 deg).

    The lattice and the aerodynamic stiffness are linear in the incidence
    (small-angle theory; see :data:`MAX_ALPHA0_DEG`).
    """
    return _bounded(value, name, -maximum, maximum, low_open=False,
                    what="a finite angle of attack", unit="deg")


def duration(value: Any, name: str = "duration", *, maximum: float = MAX_DURATION) -> float:
    """A simulated time T (s): finite, 0 < T <= ``maximum`` (default 600 s)."""
    return _bounded(value, name, 0.0, maximum, low_open=True, what="a finite duration",
                    unit="s")


def frequency_hz(value: Any, name: str = "frequency", *,
                 maximum: float = MAX_FREQUENCY_HZ) -> float:
    """A frequency f (Hz, cycles per second): finite, 0 <= f <= ``maximum`` (default 1 kHz)."""
    return _bounded(value, name, 0.0, maximum, low_open=False, what="a finite frequency",
                    unit="Hz")


def amplitude_deg(value: Any, name: str = "amplitude_deg", *,
                  maximum: float = MAX_AMPLITUDE_DEG) -> float:
    """A gust angle amplitude (deg): finite, |a| <= ``maximum`` (default 10 deg)."""
    return _bounded(value, name, -maximum, maximum, low_open=False,
                    what="a finite gust amplitude", unit="deg")


def finite(value: Any, name: str, unit: str = "") -> float:
    """A finite number (any sign)."""
    return _real(value, name, f"a finite number{' in ' + unit if unit else ''}")


def positive(value: Any, name: str, unit: str = "", *, maximum: float = 1e6) -> float:
    """A finite positive quantity (a length, an intensity, ...) below ``maximum``."""
    return _bounded(value, name, 0.0, maximum, low_open=True, what="a positive finite number",
                    unit=unit)


def count(value: Any, name: str, *, low: int = 1, high: int | None = None) -> int:
    """A whole number in [low, high] (a number of harmonics, steps, ...)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not (
            low <= value and (high is None or value <= high)):
        upto = f" and at most {high}" if high is not None else ""
        raise CaseError(f"{name} must be a whole number of at least {low}{upto}; got "
                        f"{_shown(value)}")
    return int(value)


def _parse_number(item: str) -> float | None:
    """A finite float from one item of a list, or None."""
    try:
        v = float(item)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _points_as_written(start: str, step: str, n: int) -> np.ndarray | None:
    """start + k step for k < n, each the double nearest the exact decimal value.

    "0:1:0.1" gives 0.3, not the 0.30000000000000004 of floating-point arithmetic, so
    that a point is selected by the value it was written with.  None if the numbers are
    not decimals or a point is not finite.
    """
    from decimal import Decimal, InvalidOperation
    try:
        a, h = Decimal(start.strip()), Decimal(step.strip())
        out = np.array([float(a + k * h) for k in range(n)])
    except (InvalidOperation, OverflowError, ValueError):
        return None
    if not np.all(np.isfinite(out)):
        return None
    return out + 0.0  # -0.0 (from "-0.9:0:0.3") as 0.0


def parse_list(text: Any, name: str,
               each: Callable[[float, str], float] | None = None) -> list[float]:
    """Parse a comma-separated list of finite numbers, e.g. ``"0, 0.5, 1"``.

    Parameters
    ----------
    text
        The option's text.
    name
        The option's name for messages (``"--alpha0-deg"``).
    each
        Optional check applied to every item, called as ``each(value, name)``
        (e.g. :func:`alpha0_deg`); its return value is kept.

    Raises
    ------
    CaseError
        On an empty list, an empty item (``"1,,2"``), a non-number, nan or inf.
    """
    expected = f"{name} must be a comma-separated list of finite numbers"
    if not isinstance(text, str):
        raise CaseError(f"{expected}; got {text!r}")
    items = [t.strip() for t in text.split(",")]
    if not any(items):
        raise CaseError(f"{expected}; got an empty list {text!r}")
    values = []
    for item in items:
        v = _parse_number(item) if item else None
        if v is None:
            raise CaseError(f"{expected}; got {item!r} in {text!r}")
        values.append(each(v, name) if each is not None else v)
    return values


@dataclass(frozen=True)
class Range:
    """An inclusive grid start, start + step, ..., <= stop: the command line's
    ``"start:stop:step"`` in Python (``stop`` is a point when it lies on the grid).

    Every function of the package that takes a grid (speeds, frequencies) reads it with
    :func:`grid`: a Range, its text, or an explicit sequence of points, one meaning each.

    >>> Range(5.0, 7.0, 0.5).values().tolist()
    [5.0, 5.5, 6.0, 6.5, 7.0]
    >>> str(Range(2, 20, 0.5))
    '2:20:0.5'
    """

    start: float
    stop: float
    step: float

    def values(self, name: str = "range", positive: bool = False, each=None) -> np.ndarray:
        return parse_range(str(self), name, positive, each=each)

    def __str__(self) -> str:
        return f"{self.start:g}:{self.stop:g}:{self.step:g}" if all(
            float(f"{v:g}") == v for v in (self.start, self.stop, self.step)) else \
            f"{self.start!r}:{self.stop!r}:{self.step!r}"


def grid(value: Any, name: str, *, positive: bool = False,
         each: Callable[[float, str], float] | None = None,
         at_least: int = 1) -> np.ndarray:
    """The points of a grid, read one way everywhere: a :class:`Range`, its text
    ``"start:stop:step"``, or an explicit sequence (list, tuple, array) of points, each a
    point (``(2.0, 20.0)`` is the two points 2 and 20, never a range).

    Raises
    ------
    CaseError
        Naming ``name``, the value and the three forms, for anything else (a number alone,
        a text that is not a range, non-finite points, fewer than ``at_least`` points).
    """
    forms = ("a Range(start, stop, step), its text 'start:stop:step', or a list of points")
    if isinstance(value, Range):
        points = value.values(name, positive, each)
    elif isinstance(value, str):
        points = parse_range(value, name, positive, each=each)
    else:
        try:
            points = np.array(value, dtype=float).ravel()
        except (TypeError, ValueError):
            raise CaseError(f"{name} must be {forms}; got {value!r}") from None
        if np.ndim(value) == 0:
            raise CaseError(f"{name} must be {forms}; got the single number {value!r} "
                            f"(give [{value!r}] for one point)")
        if not np.all(np.isfinite(points)):
            raise CaseError(f"{name} must hold finite points; got {value!r}")
        if positive and np.any(points <= 0):
            raise CaseError(f"{name} must hold positive points; got {value!r}")
        if each is not None:
            for v in points:
                each(float(v), name)
    if points.size < at_least:
        raise CaseError(f"{name} must hold at least {at_least} points; got {value!r} "
                        f"({points.size})")
    return points


def parse_range(text: Any, name: str, positive: bool = False, *,
                max_points: int = MAX_RANGE_POINTS,
                each: Callable[[float, str], float] | None = None) -> np.ndarray:
    """Parse ``start:stop:step`` into the points start, start + step, ..., <= stop.

    ``stop`` is included when it lies on the grid (to 1e-9 of a step).

    Parameters
    ----------
    text
        The option's text, e.g. ``"5:45:0.5"``.
    name
        The option's name for messages (``"--speeds"``).
    positive
        Require start > 0 (airspeeds).
    max_points
        Most points allowed (default 100 000).
    each
        Optional check of the points, called as ``each(value, name)`` on the
        first and the last (e.g. :func:`speed`; a bound check on the ends
        covers the whole range).

    Returns
    -------
    numpy.ndarray
        (n,) float points.
    """
    rule = ("0 < start <= stop" if positive else "start <= stop") + " and step > 0"
    expected = f"{name} must be start:stop:step with {rule}"
    if not isinstance(text, str):
        raise CaseError(f"{expected}; got {text!r}")
    texts = text.split(":")
    parts = [_parse_number(p.strip()) for p in texts]
    if len(parts) != 3 or any(p is None for p in parts):
        raise CaseError(f"{expected} (finite numbers); got {text!r}")
    start, stop, step = parts
    if stop < start or step <= 0 or (positive and start <= 0):
        raise CaseError(f"{expected}; got {text!r}")
    steps = (stop - start) / step
    if not math.isfinite(steps) or steps + 1 > max_points:
        raise CaseError(f"{name} must have at most {max_points} points; got {text!r} "
                        f"({steps + 1:.3g} points)")
    n = int(math.floor(steps + 1e-9)) + 1
    points = _points_as_written(texts[0], texts[2], n)
    if points is None:
        points = start + step * np.arange(n)
    if each is not None:
        each(float(points[0]), name)
        each(float(points[-1]), name)
    return points


def output_file(path: Any, name: str) -> Path:
    """A path a file can be written to, checked without creating anything.

    The path must not be an existing directory (nor end with a separator), its
    parent must exist, be a directory and be writable, and an existing file
    there must be writable.
    """
    if isinstance(path, str) and (path == "" or path.endswith(("/", os.sep))):
        raise CaseError(f"{name} must be a file path; got {path!r}")
    try:
        p = Path(path)
    except TypeError:
        raise CaseError(f"{name} must be a file path; got {path!r}") from None
    if p.is_dir():
        raise CaseError(f"{name} must be a file path, not a directory; got {str(p)!r}")
    parent = p.absolute().parent
    if not parent.exists():
        raise CaseError(f"{name} must be in an existing directory; {str(parent)!r} does not "
                        f"exist (got {str(p)!r})")
    if not parent.is_dir():
        raise CaseError(f"{name} must be in a directory; {str(parent)!r} is not one "
                        f"(got {str(p)!r})")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CaseError(f"{name} must be in a writable directory; cannot write to "
                        f"{str(parent)!r} (got {str(p)!r})")
    if p.exists() and not os.access(p, os.W_OK):
        raise CaseError(f"{name} must be a writable file; {str(p)!r} exists and is read-only")
    return p


def input_path(path: Any, what: str) -> Path:
    """A path to read, as typed: an empty or blank string is refused (``Path("")`` is
    ``"."``, so an unset shell variable would name the current folder).  ``what`` names
    it in the message ("a case file path")."""
    if isinstance(path, str) and not path.strip():
        raise CaseError(f"{what} must not be empty; got {path!r} (an unset shell variable?)")
    return Path(path)


def output_dir(path: Any, name: str) -> Path:
    """A directory that exists and is writable, or that can be created.

    The path must not be an existing non-directory; if it exists it must be
    writable; if not, its nearest existing ancestor must be a writable
    directory.  Nothing is created.
    """
    if isinstance(path, str) and path == "":
        raise CaseError(f"{name} must be a directory path; got ''")
    try:
        p = Path(path)
    except TypeError:
        raise CaseError(f"{name} must be a directory path; got {path!r}") from None
    if p.exists():
        if not p.is_dir():
            raise CaseError(f"{name} must be a directory; {str(p)!r} exists and is not one")
        if not os.access(p, os.W_OK | os.X_OK):
            raise CaseError(f"{name} must be a writable directory; {str(p)!r} is not writable")
        return p
    ancestor = p.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise CaseError(f"{name} cannot be created: {str(ancestor)!r} exists and is not a "
                        f"directory (got {str(p)!r})")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise CaseError(f"{name} cannot be created: {str(ancestor)!r} is not writable "
                        f"(got {str(p)!r})")
    return p


def created_output_dir(path: Any, name: str) -> Path:
    """:func:`output_dir`, then created, with a file written in it and removed.

    The permission bits :func:`output_dir` reads do not tell everything: root passes every
    such check, also on a read-only mount or in /proc and /sys, where the first write of
    a run would fail only after its computing, with the system's message and not the
    option's name.
    """
    import tempfile
    p = output_dir(path, name)
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=p, prefix=".aeroplate-write-check.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise CaseError(f"{name} must be a directory this process can write; {str(p)!r}: "
                        f"{exc.strerror or exc}") from None
    return p
