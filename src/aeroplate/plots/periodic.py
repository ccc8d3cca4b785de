"""Figures of the periodic solutions by harmonic balance (functions of their results)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..results import axis_label
from .base import finish, subplots


def _segments(x, y, stable):
    """Runs of consecutive points with the same stability, each with its end points shared."""
    out, start = [], 0
    for k in range(1, len(x) + 1):
        if k == len(x) or stable[k] != stable[start]:
            stop = min(k + 1, len(x))
            out.append((x[start:stop], y[start:stop], bool(stable[start])))
            start = k
    return out


def draw_periodic_curve(ax, curve, color=None, label=None):
    """The continued curve on an axis: stable solid, unstable dashed, folds marked."""
    f, r = np.asarray(curve.frequency_hz), np.asarray(curve.rms_deflection_over_thickness)
    stable = np.asarray(curve.stable) if curve.stability_computed else np.ones(f.size, bool)
    for i, (x, y, st) in enumerate(_segments(f, r, stable)):
        line, = ax.plot(x, y, "-" if st else "--", color=color, lw=1.2,
                        label=label if i == 0 else None)
        color = line.get_color()
    for ff, rr in curve.folds:
        ax.plot(ff, rr, "kx", ms=5)
    return color


def plot_periodic_curve(curve, path: str | Path) -> Path:
    """Tip RMS / h against gust frequency by harmonic balance (unstable dashed, folds x)."""
    fig, ax = subplots(figsize=(7, 4))
    draw_periodic_curve(ax, curve)
    ax.set_xlabel(axis_label("gust_frequency"))
    ax.set_ylabel(axis_label("rms_deflection_over_thickness"))
    key = "dashed unstable, x folds" if curve.stability_computed else \
        "stability not computed, x folds"
    ax.set_title(f"HB, H = {curve.harmonics}: U = {curve.speed:g} m/s, alpha0 = "
                 f"{curve.alpha0_deg:g} deg ({key})", fontsize=10)
    return finish(fig, path)


def plot_lco_branch(branch, path: str | Path) -> Path:
    """LCO amplitude and frequency against airspeed by harmonic balance."""
    fig, (a1, a2) = subplots(1, 2, figsize=(10, 4))
    u = np.asarray(branch.speed)
    stable = np.asarray(branch.stable) if branch.stability_computed else np.ones(u.size, bool)
    for x, y, st in _segments(u, np.asarray(branch.rms_deflection_over_thickness), stable):
        a1.plot(x, y, "-" if st else "--", color="C0")
    a2.plot(u, branch.frequency_hz, "-", color="C1")
    a1.set_xlabel(axis_label("speed", short="U"))
    a1.set_ylabel(axis_label("lco_rms_over_thickness"))
    a2.set_xlabel(axis_label("speed", short="U"))
    a2.set_ylabel(axis_label("lco_frequency"))
    key = "dashed: unstable" if branch.stability_computed else "stability not computed"
    fig.suptitle(f"LCO branch from the onset at {branch.onset_speed:.2f} m/s ({key})")
    return finish(fig, path)
