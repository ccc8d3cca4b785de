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
    write_figure(out, fig, dpi=dpi, format=fmt if fmt in PLOT_FORMATS else "png",
                 bbox_inches=bbox_inches)
    return out
