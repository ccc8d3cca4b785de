"""Figures drawn from results (functions of results; nothing is computed here).

:mod:`aeroplate.plots.figures` draws the reference figures F2-F10.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..results import axis_label
from ..structure import StructuralModel
from .base import figure, finish, save, subplots

__all__ = ["plot_flutter", "plot_frequency_response", "plot_history", "plot_mode_shapes",
           "figure", "save", "subplots"]


def plot_mode_shapes(structure: StructuralModel, path: str | Path, n_modes: int = 6,
                     clamp: tuple[float, float] | None = None) -> Path:
    """Contour plots of the first mode shapes on the planform, written to ``path`` (PNG)."""
    import matplotlib.tri as mtri

    n = min(n_modes, structure.n_modes)
    p, t = structure.mesh_points, structure.mesh_triangles
    tri = mtri.Triangulation(p[0], p[1], t.T)
    values = structure.vertex_values()
    cols = 3
    rows = int(np.ceil(n / cols))
    fig, axes = subplots(rows, cols, figsize=(4 * cols, 3.8 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.axis("off")
            continue
        w = values[:, k] / np.max(np.abs(values[:, k]))
        ax.tricontourf(tri, w, levels=np.linspace(-1, 1, 21), cmap="RdBu_r")
        ax.tricontour(tri, w, levels=[0.0], colors="k", linewidths=0.8)
        if clamp is not None:
            ax.plot(clamp, [0, 0], color="k", linewidth=4, solid_capstyle="butt")
        ax.set_aspect("equal")
        ax.set_title(f"mode {k + 1}: {structure.frequencies_hz[k]:.2f} Hz")
        ax.set_xlabel(axis_label("x"))
        ax.set_ylabel(axis_label("y"))
    fig.suptitle(f"Bending modes ({structure.element}, {structure.n_bending_dofs} dofs); "
                 "thick line: clamp, black: nodal lines")
    fig.tight_layout()
    return save(fig, path, 110)


def plot_flutter(scans, path: str | Path, title: str = "") -> Path:
    """Flutter speed and frequency of every boundary against alpha0 (PNG)."""
    from .figures import draw_f2
    return finish(draw_f2(scans, title), path)


def plot_history(result, path: str | Path) -> Path:
    """Tip deflection and gust angle of a SimulationResult (PNG)."""
    w, v = result.sensors["tip"]
    h = result.tip.rms_deflection_m / max(result.tip.rms_deflection_over_thickness, 1e-300)
    fig, (ax1, ax2) = subplots(2, 1, figsize=(9, 5), sharex=True)
    ax1.plot(result.time, w / h if np.isfinite(h) and h > 0 else w)
    ax1.axvline(result.time[result.steady_from], color="k", ls=":", lw=0.8)
    ax1.set_ylabel(axis_label("tip_deflection_over_thickness"))
    ax2.plot(result.time, result.gust_angle_deg)
    ax2.set_ylabel(axis_label("gust_angle_deg"))
    ax2.set_xlabel(axis_label("time"))
    fig.suptitle(result.labels.aero)
    return finish(fig, path)


def plot_frequency_response(result, path: str | Path) -> Path:
    """Tip RMS / h against gust frequency of a FrequencyResponse (PNG)."""
    fig, ax = subplots(figsize=(7, 4))
    f, rms, ok = result.frequency, result.rms_deflection_over_thickness, result.settled
    ax.plot(f, rms, "-", color="C0", lw=1)
    ax.plot(f[ok], rms[ok], "o", ms=3, color="C0", label="settled")
    if (~ok & np.isfinite(rms)).any():  # drawn apart: no peak is read from them
        ax.plot(f[~ok], rms[~ok], "o", ms=4, mfc="none", color="C3",
                label="not settled (not a steady response)")
    if result.stopped_hz is not None:
        ax.axvline(result.stopped_hz, color="0.5", ls=":", lw=1,
                   label=f"stepping stopped at {result.stopped_hz:g} Hz")
    ax.legend(fontsize=8)
    ax.set_xlabel(axis_label("gust_frequency"))
    ax.set_ylabel(axis_label("rms_deflection_over_thickness"))
    ax.set_title(f"U = {result.speed:g} m/s, alpha0 = {result.alpha0_deg:g} deg, "
                 f"{result.direction}")
    return finish(fig, path)
