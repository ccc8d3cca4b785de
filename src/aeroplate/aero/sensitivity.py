"""Sensitivity of the lattice's answers to its numerical settings (wake length, beta, ...).

Three measures of the rigid planform under a uniform normal-wash (incidence):
the steady lift slope, the magnitude of the harmonic lift at reduced frequency
k (over its steady value), and the indicial lift after a step in incidence at
a number of semi-chords travelled (over its steady value).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..case import Lattice as LatticeSettings
from ..conventions import NORMALWASH_PER_RADIAN
from ..geometry import Planform
from .vlm import build_lattice, frequency_response, march
from ..runtime import blas_limited


@dataclass(frozen=True)
class LatticeMeasures:
    """Lift slope (1/rad), |L(k)/L(0)| and L(s)/L(infinity) of one lattice setting."""

    settings: LatticeSettings
    lift_slope_per_rad: float
    harmonic_ratio: float
    indicial_ratio: float


def lattice_measures(planform: Planform, settings: LatticeSettings,
                     reduced_frequency: float = 0.3, semi_chords: float = 4.0) -> LatticeMeasures:
    """The three measures for one lattice (k = omega c / 2U, s = 2 U t / c)."""
    lat = build_lattice(planform, settings)
    c = planform.root_chord
    dt_nd = 2 * lat.layout.dx / c  # semi-chords per step
    F = frequency_response(lat, NORMALWASH_PER_RADIAN * np.ones(lat.n_wing),
                           [0.0, reduced_frequency * dt_nd]).sum(axis=1)
    n = max(1, int(round(semi_chords / dt_nd)))
    w = NORMALWASH_PER_RADIAN * np.ones((n + 1, lat.n_wing))
    w[0] = 0.0
    indicial = march(lat, w, 1.0, 1.0).lift[-1] / (F[0].real * lat.load_scale(1.0, 1.0))
    slope = float(F[0].real) * lat.chord * lat.layout.dy / (0.5 * planform.area)
    return LatticeMeasures(settings, slope, float(abs(F[1] / F[0])), float(indicial))


@blas_limited
def sensitivity_table(planform: Planform, base: LatticeSettings, variations: dict[str, dict],
                      **kwargs) -> dict[str, LatticeMeasures]:
    """Measures of the base settings and of each named variation of them."""
    out = {"base": lattice_measures(planform, base, **kwargs)}
    for name, changes in variations.items():
        out[name] = lattice_measures(planform, replace(base, **changes), **kwargs)
    return out
