"""Planform, clamp and sensor points of a cantilevered plate wing.

Coordinates (metres): x streamwise from the apex of the root leading edge,
positive downstream; y spanwise from the root; z normal to the plate.

The planform is a trapezoid with its root on y = 0, a straight leading edge
x_le(y) = y tan(sweep) and a straight trailing edge x_te(y) = c + y tan(sweep_te)
(unswept, x_te = c, unless a trailing-edge sweep is given).  Sweeps are
measured from the spanwise axis, the usual aeronautical convention.  A zero
tip chord gives a delta wing, whose semi-span is then b = c / tan(sweep);
for the 45-degree default this is b = c.  A zero sweep gives a rectangle.

Sensor points are kept relative to the planform, as (x / c, y / b), so that
they follow a change of the root chord or the span; :class:`SensorPoints` is
the immutable, hashable mapping that holds them.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np


def tan_deg(angle_deg: float) -> float:
    """tan of an angle in degrees, exact at 0 and 45 degrees.

    ``math.tan(math.radians(45))`` is 1 - 1.1e-16, which would give the
    reference delta wing a semi-span one ulp longer than its root chord.
    """
    a = float(angle_deg)
    if a == 45.0:
        return 1.0
    if a == 0.0:
        return 0.0
    return math.tan(math.radians(a))


@dataclass(frozen=True)
class Planform:
    """A trapezoidal planform with straight leading and trailing edges.

    Parameters
    ----------
    root_chord
        Root chord c (m).
    semi_span
        Semi-span b (m), root to tip.
    leading_edge_sweep_deg
        Leading-edge sweep from the spanwise axis (degrees).
    trailing_edge_sweep_deg
        Trailing-edge sweep from the spanwise axis (degrees; 0, an unswept trailing edge
        at x = c, unless given).
    """

    root_chord: float
    semi_span: float
    leading_edge_sweep_deg: float
    trailing_edge_sweep_deg: float = 0.0

    @property
    def tan_sweep(self) -> float:
        return tan_deg(self.leading_edge_sweep_deg)

    @property
    def tan_trailing_sweep(self) -> float:
        return tan_deg(self.trailing_edge_sweep_deg)

    @property
    def swept_trailing_edge(self) -> bool:
        return self.trailing_edge_sweep_deg != 0.0

    @property
    def tip_chord(self) -> float:
        """Tip chord (m); zero for a delta wing."""
        return max(float(self.local_chord(self.semi_span)), 0.0)

    @property
    def tip_trailing_edge_x(self) -> float:
        """x (m) of the trailing-edge tip (c for an unswept trailing edge)."""
        return float(self.trailing_edge_x(self.semi_span))

    @property
    def is_delta(self) -> bool:
        return self.tip_chord <= 1e-12 * self.root_chord

    @property
    def area(self) -> float:
        """Planform area of the half wing (m^2)."""
        return 0.5 * (self.root_chord + self.tip_chord) * self.semi_span

    def leading_edge_x(self, y):
        """Leading-edge x (m) at span station y (m)."""
        return np.asarray(y, dtype=float) * self.tan_sweep

    def trailing_edge_x(self, y):
        """Trailing-edge x (m) at span station y (m)."""
        return self.root_chord + np.asarray(y, dtype=float) * self.tan_trailing_sweep

    def local_chord(self, y):
        """Local chord (m) at span station y (m)."""
        return self.trailing_edge_x(y) - self.leading_edge_x(y)

    def vertices(self) -> np.ndarray:
        """Corner points, counter-clockwise from the apex, shape (n, 2) in m."""
        c, b = self.root_chord, self.semi_span
        if self.is_delta:
            return np.array([[0.0, 0.0], [c, 0.0], [self.tip_trailing_edge_x, b]])
        return np.array([[0.0, 0.0], [c, 0.0], [self.tip_trailing_edge_x, b],
                         [b * self.tan_sweep, b]])

    def contains(self, points, tol: float = 1e-9) -> np.ndarray:
        """Whether points (shape (2, n) in m) lie on the planform (within tol, m)."""
        x, y = np.asarray(points, dtype=float)
        return ((y >= -tol) & (y <= self.semi_span + tol)
                & (x >= self.leading_edge_x(y) - tol) & (x <= self.trailing_edge_x(y) + tol))


@dataclass(frozen=True)
class ClampSegment:
    """A straight part of the boundary where the plate is clamped.

    Clamped means w = dw/dn = 0 for bending and u = v = 0 in plane.

    Parameters
    ----------
    start, end
        End points (x, y) in m.
    """

    start: tuple[float, float]
    end: tuple[float, float]

    def contains(self, points, tol: float) -> np.ndarray:
        """Whether points (shape (2, n), m) lie on the segment within tol (m)."""
        p = np.asarray(points, dtype=float)
        a = np.asarray(self.start, dtype=float)[:, None]
        d = np.asarray(self.end, dtype=float)[:, None] - a
        length2 = float((d * d).sum())
        s = ((p - a) * d).sum(axis=0) / length2
        foot = a + d * np.clip(s, 0.0, 1.0)
        return np.hypot(*(p - foot)) <= tol


def root_clamp(start_x: float, end_x: float) -> ClampSegment:
    """The clamp along the root y = 0 from x = start_x to x = end_x (m)."""
    return ClampSegment((float(start_x), 0.0), (float(end_x), 0.0))


def lattice_wing_elements(planform: Planform, chordwise: int, spanwise: int) -> int:
    """Number of wing elements of the vortex lattice on a planform.

    Strip j of ``spanwise`` holds the cells of the uniform grid of pitch
    c / ``chordwise`` whose trailing edge lies behind the leading edge at the
    strip's mid-span (the layout of :mod:`aeroplate.aero.lattice`); the lattice
    has this many wing unknowns plus ``spanwise`` times the wake rows.  A swept
    trailing edge gives ``chordwise`` elements on every strip.
    """
    km, kn = int(chordwise), int(spanwise)
    if planform.swept_trailing_edge:
        return km * kn
    dx = planform.root_chord / km
    y_mid = (np.arange(kn) + 0.5) * (planform.semi_span / kn)
    first = np.minimum(np.floor(planform.leading_edge_x(y_mid) / dx + 1e-9), km - 1)
    return int((km - first).sum())


class SensorPoints(Mapping):
    """An immutable, hashable mapping {name: (x, y)} of points.

    Equality and hashing ignore the order of the names; iteration keeps it.

    Parameters
    ----------
    points
        A mapping or iterable of (name, (x, y)) pairs; the coordinates are
        stored as floats.

    Examples
    --------
    >>> s = SensorPoints({"mid": (0.5, 0.25)})
    >>> s["mid"]
    (0.5, 0.25)
    >>> s["mid"] = (0.0, 0.0)
    Traceback (most recent call last):
    ...
    TypeError: 'SensorPoints' object does not support item assignment
    """

    __slots__ = ("_items",)

    def __init__(self, points=()):
        items = points.items() if isinstance(points, Mapping) else points
        data = {str(k): (float(v[0]), float(v[1])) for k, v in items}
        object.__setattr__(self, "_items", data)

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __getitem__(self, name: str) -> tuple[float, float]:
        return self._items[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(frozenset(self._items.items()))

    def __eq__(self, other) -> bool:
        if isinstance(other, SensorPoints):
            return self._items == other._items
        if isinstance(other, Mapping):
            return self._items == dict(other)
        return NotImplemented

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._items!r})"

    def __reduce__(self):
        return (type(self), (self._items,))
