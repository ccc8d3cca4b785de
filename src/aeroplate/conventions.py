"""Conventions shared by every layer, each defined once (docs/model.md sections 3.3 and 6).

- Normal-wash sign: the lattice is solved for the velocity the vortices induce
  normal to the plate, divided by U, which cancels the flow through it:
  w = -alpha_eff.  A steady incidence alpha0 therefore gives w_alpha = -alpha0
  and a gust angle alpha_g = w_g / U gives w_gust = -alpha_g (radians).
- Time steps: a run of ``duration`` seconds at step dt has round(duration / dt)
  steps, at least one.
- Richardson extrapolation of a sequence refined by a constant ratio.
"""

from __future__ import annotations

import numpy as np

from .errors import CaseError

NORMALWASH_PER_RADIAN = -1.0
"""Normal-wash per radian of incidence (steady or gust): w = -alpha."""


def incidence_normalwash(alpha0_deg: float, n_points: int) -> np.ndarray:
    """w_alpha = -alpha0 (rad) at ``n_points`` collocation points; alpha0 in degrees."""
    return NORMALWASH_PER_RADIAN * np.radians(float(alpha0_deg)) * np.ones(int(n_points))


def gust_normalwash(angle_deg) -> np.ndarray:
    """w_gust = -alpha_g (rad) for gust angles alpha_g given in degrees (any shape)."""
    return NORMALWASH_PER_RADIAN * np.radians(angle_deg)


def n_steps(duration: float, dt: float, name: str = "duration") -> int:
    """Number of time steps of a run: round(duration / dt), refused below one step (and a
    duration that is not a finite number of seconds)."""
    from .inputs import _real
    steps = int(round(_real(duration, name, "a finite time in s") / float(dt)))
    if steps < 1:
        raise CaseError(f"{name} must cover at least one time step ({dt:.3g} s); got {duration}")
    return steps


def richardson(coarse, medium, fine, ratio: float = 2.0):
    """Extrapolated limit and observed order of values on three grids refined by ``ratio``.

    With errors e_k = C h_k^p the differences shrink by ratio^p; the limit is
    fine + (fine - medium) / (r - 1) with r = (medium - coarse) / (fine - medium),
    and the order p = log(r) / log(ratio).  Where the differences do not shrink
    (r <= 1) no limit can be claimed: the finest value is returned with order nan.
    Works element-wise on arrays (e.g. one value per mode).
    """
    c, m, f = (np.asarray(v, dtype=float) for v in (coarse, medium, fine))
    d1, d2 = m - c, f - m
    with np.errstate(divide="ignore", invalid="ignore"):
        r = d1 / d2
        ok = np.isfinite(r) & (r > 1.0)
        limit = np.where(ok, f + d2 / np.where(ok, r - 1.0, 1.0), f)
        order = np.where(ok, np.log(np.where(ok, r, 2.0)) / np.log(ratio), np.nan)
    if limit.ndim == 0:
        return float(limit), float(order)
    return limit, order


def richardson_two_grids(coarse, fine, ratio: float = 2.0, order: float = 1.0):
    """Limit from two grids refined by ``ratio`` with an assumed order:
    fine + (fine - coarse) / (ratio^order - 1); first order and ratio 2 give 2 fine - coarse."""
    c, f = np.asarray(coarse, dtype=float), np.asarray(fine, dtype=float)
    out = f + (f - c) / (ratio**order - 1.0)
    return float(out) if out.ndim == 0 else out
