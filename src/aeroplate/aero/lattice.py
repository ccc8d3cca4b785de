"""Layout of the discrete-time vortex lattice on a planform (docs/model.md section 3.1).

The wing is cut into kn spanwise strips of width dy = b / kn and a uniform
streamwise grid of pitch dx = c / km from the apex; the wake continues the
grid behind the (unswept) trailing edge with the same dx, so that with
dt = dx / U every wake vortex moves exactly one element per step.

A planform with a swept trailing edge (:attr:`Planform.swept_trailing_edge`)
has no common grid line at its trailing edge; there every strip holds km equal
elements from its leading to its trailing edge at mid-span (length
chord(y_mid) / km), and its wake starts at its own trailing edge, with the same
dx = c / km per step.

Strip j holds the grid cells whose trailing edge lies behind the leading edge
at the strip's mid-span.  On the 45-degree delta with km = kn = 15 this is
the reference work's arrangement: strip j holds cells j..km-1, 120 in all.
The first cell of a strip is cut by the leading edge.  Two treatments:

- ``"full"``: the cell is kept whole (its front on the grid line, partly
  ahead of the leading edge);
- ``"trimmed"``: its front is moved back to the leading edge at mid-span, so
  it is shorter; vortex and collocation points stay at its 1/4 and 3/4 chord.

Each wing element carries a discrete spanwise vortex at its quarter chord
and a collocation point at its three-quarter chord, mid-span of the strip.
The wake of each strip has kmm - km elements whose vortices lie at
c + dx/4 + r dx.  All lengths are in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._arrays import readonly as _readonly
from ..case import Lattice as LatticeSettings
from ..errors import CaseError
from ..geometry import Planform


@dataclass(frozen=True, eq=False)
class LatticeLayout:
    """Geometry of the wing and wake elements.

    Attributes
    ----------
    dx, dy : element length (streamwise) and strip width, m
    strip_edges : (kn + 1,) spanwise strip boundaries, m
    strip : (n_wing,) strip index of each wing element (strip-major order)
    front, chord : (n_wing,) element front x and streamwise length, m
    vortex_x, collocation_x, centre_x : (n_wing,) m
    y_mid : (n_wing,) strip mid-span, m
    area : (n_wing,) element area, m^2
    first_in_strip, last_in_strip : (kn,) index of each strip's leading and
        trailing-edge element
    wake_rows : wake elements per strip
    wake_x : (wake_rows,) wake vortex x behind an unswept trailing edge at x = c, m
    wake_start : (kn,) trailing-edge x of each strip, where its wake starts, m
    """

    dx: float
    dy: float
    strip_edges: np.ndarray
    strip: np.ndarray
    front: np.ndarray
    chord: np.ndarray
    vortex_x: np.ndarray
    collocation_x: np.ndarray
    centre_x: np.ndarray
    y_mid: np.ndarray
    area: np.ndarray
    first_in_strip: np.ndarray
    last_in_strip: np.ndarray
    wake_rows: int
    wake_x: np.ndarray
    leading_edge: str
    wake_start: np.ndarray | None = None

    @property
    def wake_vortex_x(self) -> np.ndarray:
        """(n_wake,) x of every wake vortex, strip-major (strip j's rows together), m."""
        if self.wake_start is None:
            return np.tile(self.wake_x, self.n_strips)
        rows = self.wake_x - self.wake_x[0] + 0.25 * self.dx
        return (self.wake_start[:, None] + rows[None, :]).ravel()

    @property
    def n_strips(self) -> int:
        return self.first_in_strip.size

    @property
    def n_wing(self) -> int:
        return self.strip.size

    @property
    def n_wake(self) -> int:
        return self.n_strips * self.wake_rows

    @property
    def n_unknowns(self) -> int:
        return self.n_wing + self.n_wake

    @property
    def collocation_points(self) -> np.ndarray:
        """(2, n_wing) m."""
        return np.vstack([self.collocation_x, self.y_mid])

    def load_points(self, where: str) -> np.ndarray:
        """(2, n_wing) load points: ``"quarter-chord"`` (on the vortex) or ``"centre"``."""
        if where == "quarter-chord":
            return np.vstack([self.vortex_x, self.y_mid])
        if where == "centre":
            return np.vstack([self.centre_x, self.y_mid])
        raise CaseError(f"lattice.load_point must be 'quarter-chord' or 'centre'; got {where!r}")

    @property
    def wetted_area(self) -> float:
        """Sum of element areas (m^2); exceeds the planform area for full LE elements."""
        return float(self.area.sum())


def layout(planform: Planform, settings: LatticeSettings) -> LatticeLayout:
    """Lay the lattice of docs/model.md section 3.1 on a planform."""
    km, kn = settings.chordwise_elements, settings.spanwise_elements
    c, b = planform.root_chord, planform.semi_span
    dx, dy = c / km, b / kn
    edges = np.linspace(0.0, b, kn + 1)
    if planform.swept_trailing_edge:
        return _chordwise_layout(planform, settings, edges)
    strip, front, chord, first, last = [], [], [], [], []
    for j in range(kn):
        y_mid = 0.5 * (edges[j] + edges[j + 1])
        x_le = float(planform.leading_edge_x(y_mid))
        # first grid cell whose trailing edge lies behind the leading edge
        i0 = int(np.floor(x_le / dx + 1e-9))
        i0 = min(i0, km - 1)
        first.append(len(strip))
        for i in range(i0, km):
            f = i * dx
            if i == i0 and settings.leading_edge == "trimmed":
                f = max(f, x_le)
            strip.append(j)
            front.append(f)
            chord.append((i + 1) * dx - f)
        last.append(len(strip) - 1)
    strip = np.array(strip)
    front = np.array(front)
    chord = np.array(chord)
    y_mid = 0.5 * (edges[strip] + edges[strip + 1])
    wake_rows = settings.total_rows - km
    return LatticeLayout(
        dx=dx, dy=dy, strip_edges=_readonly(edges), strip=_readonly(strip),
        front=_readonly(front), chord=_readonly(chord),
        vortex_x=_readonly(front + 0.25 * chord), collocation_x=_readonly(front + 0.75 * chord),
        centre_x=_readonly(front + 0.5 * chord), y_mid=_readonly(y_mid),
        area=_readonly(chord * dy), first_in_strip=_readonly(np.array(first)),
        last_in_strip=_readonly(np.array(last)), wake_rows=wake_rows,
        wake_x=_readonly(c + dx * (0.25 + np.arange(wake_rows))),
        leading_edge=settings.leading_edge)


def _chordwise_layout(planform: Planform, settings: LatticeSettings,
                      edges: np.ndarray) -> LatticeLayout:
    """km equal elements per strip between its leading and trailing edges at mid-span."""
    km, kn = settings.chordwise_elements, settings.spanwise_elements
    dx, dy = planform.root_chord / km, float(edges[1] - edges[0])
    y_strip = 0.5 * (edges[:-1] + edges[1:])
    x_le, local = planform.leading_edge_x(y_strip), planform.local_chord(y_strip)
    strip = np.repeat(np.arange(kn), km)
    chord = np.repeat(local / km, km)
    front = np.repeat(x_le, km) + np.tile(np.arange(km), kn) * chord
    wake_rows = settings.total_rows - km
    return LatticeLayout(
        dx=dx, dy=dy, strip_edges=_readonly(edges), strip=_readonly(strip),
        front=_readonly(front), chord=_readonly(chord),
        vortex_x=_readonly(front + 0.25 * chord), collocation_x=_readonly(front + 0.75 * chord),
        centre_x=_readonly(front + 0.5 * chord), y_mid=_readonly(y_strip[strip]),
        area=_readonly(chord * dy), first_in_strip=_readonly(np.arange(kn) * km),
        last_in_strip=_readonly(np.arange(kn) * km + km - 1), wake_rows=wake_rows,
        wake_x=_readonly(planform.root_chord + dx * (0.25 + np.arange(wake_rows))),
        leading_edge=settings.leading_edge,
        wake_start=_readonly(planform.trailing_edge_x(y_strip)))
