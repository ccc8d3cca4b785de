"""The plotting backend and figure files, shared by every figure module."""

from __future__ import annotations

from pathlib import Path


def figure(width: float, height: float, layout: str | None = None):
    """A matplotlib figure of ``width`` x ``height`` inches on an Agg canvas of its own.

    The package draws with matplotlib's object API: no pyplot state, so no backend is
    switched (a notebook keeps its own) and figures drawn on several threads do not meet."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def subplots(*args, figsize: tuple[float, float] = (6.4, 4.8), layout: str | None = None,
             **kwargs):
    """``(figure, axes)`` as ``matplotlib.pyplot.subplots`` returns them, on a
    :func:`figure` of its own."""
    fig = figure(*figsize, layout=layout)
    return fig, fig.subplots(*args, **kwargs)


def finish(fig, path: str | Path, dpi: int = 100) -> Path:
    """Lay out a figure tightly, write it as PNG and close it."""
    fig.tight_layout()
    return save(fig, path, dpi)


def plain_axes(fig):
    """Turn off the offset and the shared multiplier of every linear axis of ``fig``
    ("1e-8 + 2.098", "1e-5"): an axis shows its values as they are on every tick, so that
    round-off is never drawn magnified as a signal and no scale hides in a corner."""
    from matplotlib.ticker import ScalarFormatter

    for ax in fig.get_axes():
        for axis in (ax.xaxis, ax.yaxis):
            formatter = axis.get_major_formatter()
            if isinstance(formatter, ScalarFormatter):
                formatter.set_useOffset(False)
                formatter.set_scientific(False)
    return fig


def cover(axes, values) -> None:
    """Set the x range of every axis in ``axes`` to cover ``values`` (the swept coordinate:
    every value computed appears, with a margin of 5 % of the range, at least 0.05)."""
    values = list(values)
    if not values:
        return
    pad = 0.05 * max(max(values) - min(values), 1.0)
    for ax in axes:
        ax.set_xlim(min(values) - pad, max(values) + pad)


#: A signal whose peak-to-peak variation is at most this fraction of its size (its largest
#: magnitude, or 1) is drawn as a constant: the march's Newton tolerance (1e-10 per step)
#: leaves variations of that order in a response that does not change.
CONSTANT_SIGNAL = 1e-6


def is_constant(y) -> bool:
    """Whether the finite values of ``y`` vary by at most CONSTANT_SIGNAL of their size."""
    import numpy as np

    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if y.size == 0:
        return True
    return float(np.ptp(y)) <= CONSTANT_SIGNAL * max(float(np.max(np.abs(y))), 1.0)


#: The figure formats a plot is written in, by the file's suffix (any other suffix: PNG).
PLOT_FORMATS = ("png", "pdf", "svg")


def save(fig, path: str | Path, dpi: int = 100, bbox_inches: str | None = None) -> Path:
    """Write a figure atomically (PNG, or PDF / SVG by the suffix: :data:`PLOT_FORMATS`);
    ``bbox_inches="tight"`` fits the image to what is drawn (text outside the axes too)."""
    from ..storage import write_figure
    out = Path(path)
    fmt = out.suffix.lstrip(".").lower()
    # atomically, through the package's one writer; a figure of :func:`figure` holds no
    # pyplot state, so there is nothing to close
    plain_axes(fig)
    write_figure(out, fig, dpi=dpi, format=fmt if fmt in PLOT_FORMATS else "png",
                 bbox_inches=bbox_inches)
    return out
