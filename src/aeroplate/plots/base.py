"""The plotting backend and figure files, shared by every figure module."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def finish(fig, path: str | Path, dpi: int = 100) -> Path:
    """Lay out a figure tightly, write it as PNG and close it."""
    fig.tight_layout()
    return save(fig, path, dpi)


#: The figure formats a plot is written in, by the file's suffix (any other suffix: PNG).
PLOT_FORMATS = ("png", "pdf", "svg")


def save(fig, path: str | Path, dpi: int = 100, bbox_inches: str | None = None) -> Path:
    """Write a figure atomically (PNG, or PDF / SVG by the suffix: :data:`PLOT_FORMATS`) and
    close it;
    ``bbox_inches="tight"`` fits the image to what is drawn (text outside the axes too)."""
    from ..storage import write_figure
    out = Path(path)
    fmt = out.suffix.lstrip(".").lower()
    try:  # atomically, through the package's one writer
        write_figure(out, fig, dpi=dpi, format=fmt if fmt in PLOT_FORMATS else "png",
                     bbox_inches=bbox_inches)
    finally:
        pyplot().close(fig)
    return out
