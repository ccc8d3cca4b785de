"""The command line's plumbing: the app, its options, output, progress and the helpers every
command family uses (nothing physical)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Optional

import typer
from typer.core import TyperCommand, TyperGroup


def _no_help_placeholder(option):
    """The --help option with no value placeholder (typer showed '<bool>' after it)."""
    if option is not None:
        option.metavar = ""
    return option


class _Command(TyperCommand):
    def get_help_option(self, ctx):
        return _no_help_placeholder(super().get_help_option(ctx))


class _Group(TyperGroup):
    def get_help_option(self, ctx):
        return _no_help_placeholder(super().get_help_option(ctx))


class _App(typer.Typer):
    """typer.Typer whose groups and commands show --help as the flag it is."""

    def __init__(self, **kwargs):
        super().__init__(cls=_Group, **kwargs)

    def command(self, *args, **kwargs):
        kwargs.setdefault("cls", _Command)
        return super().command(*args, **kwargs)


app = _App(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Nonlinear aeroelastic gust response of a cantilevered plate wing.")
case_app = _App(no_args_is_help=True, help="Case descriptions.")
app.add_typer(case_app, name="case")

def Flag(default: bool, *names: str, **kwargs):
    """An on/off option: no value placeholder in --help (typer showed '<bool>' after a flag
    that takes no value)."""
    return typer.Option(default, *names, metavar="", **kwargs)


CaseOption = typer.Option(None, "--case", help="Case file (TOML); the default case if omitted.")
JsonOption = Flag(False, "--json", help="Print exactly one JSON object on stdout.")
AeroOption = typer.Option("rom", "--aero", help="Aerodynamics: 'rom' (the case's R_a and "
                          "selection rule) or 'full' (the full-order lattice).")
SpeedOption = typer.Option(..., "--speed", help="Airspeed U (m/s).")
AlphaOption = typer.Option(..., "--alpha0-deg", help="Angle of attack (deg).")

_STATE = {"quiet": False, "debug": False}


# ----------------------------------------------------------------------------- plumbing

def _jsonable(obj):
    """NaN and infinities become null (JSON has no such numbers); numpy scalars plain."""
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "item"):  # numpy scalar
        return _jsonable(obj.item())
    return obj


def emit(data: dict) -> None:
    """Write one JSON object to stdout."""
    sys.stdout.write(json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def say(text: str) -> None:
    """A human-readable result line on stdout."""
    sys.stdout.write(text + "\n")


class Progress:
    """Progress on stderr: a bar with ETA on a terminal, plain log lines otherwise.

    Called as ``progress(i, n, label)`` before step i of n; silent with --quiet.
    """

    def __init__(self, title: str):
        self.title = title
        self.bar = None
        self.task = None
        self.enabled = not _STATE["quiet"]
        self._stages = None

    def _stage(self, name: str, seconds: float) -> None:
        from ..runtime import STAGE_MIN_S
        if seconds >= STAGE_MIN_S:
            self.note(f"{name}: {seconds:.1f} s")

    def __enter__(self):
        from ..runtime import reporting_stages
        self._stages = reporting_stages(self._stage)
        self._stages.__enter__()
        if self.enabled and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (BarColumn, Progress as Bar, TextColumn,
                                       TimeRemainingColumn)
            self.bar = Bar(TextColumn("{task.description}"), BarColumn(),
                           TextColumn("{task.completed}/{task.total}"), TimeRemainingColumn(),
                           console=Console(stderr=True), transient=True)
            self.bar.__enter__()
            self.task = self.bar.add_task(self.title, total=None)
        return self

    def __call__(self, i: int, n: int, label: str = "") -> None:
        self.advance(i, n, label, counted=False)

    def advance(self, i: int, n: int, label: str, counted: bool = True) -> None:
        """Step i of n: the bar moves; a plain line prints ``i/n label``, or the label
        alone when it already counts (``counted``: the sweep's "i/n points, ETA")."""
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(self.task, completed=i, total=n,
                            description=f"{self.title}: {label}")
        else:
            self.note(label if counted else f"{i}/{n} {label}")

    def note(self, text: str) -> None:
        if self.enabled:
            if self.bar is not None:
                self.bar.update(self.task, description=f"{self.title}: {text}")
            else:
                sys.stderr.write(f"{self.title}: {text}\n")
                sys.stderr.flush()

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)
        if self._stages is not None:
            self._stages.__exit__(*exc)
        return False


def _case(path: Optional[str]):
    """The case of --case (taken as typed: an empty path is refused, not read as '.')."""
    from ..case import Case
    return Case.default() if path is None else Case.from_toml(path)


def _model(case, progress: Progress | None = None):
    from ..model import build
    if progress is not None:
        progress.note("building the model (cached on disk after the first time)")
    return build(case)


def _onset(value: float) -> float:
    """--gust-onset: 0 (the default) or a finite time within (0, MAX_DURATION] s."""
    from ..errors import InputError
    from ..inputs import MAX_DURATION, _real
    t = _real(value, "--gust-onset", f"a finite time in [0, {MAX_DURATION:g}] s")
    if not 0 <= t <= MAX_DURATION:
        raise InputError(f"--gust-onset must be a finite time in [0, {MAX_DURATION:g}] s; got "
                        f"{value!r}")
    return t


def _check_turbulence_options(spectrum: str, scale_m, sigma_m_s, seed) -> None:
    """The options of --gust turbulence that do not need the model, before it is built."""
    from ..errors import InputError
    from ..gusts.turbulence import SPECTRA
    if spectrum not in SPECTRA:
        raise InputError(f"--spectrum must be one of {', '.join(SPECTRA)}; got {spectrum!r}")
    if scale_m is None or sigma_m_s is None:
        raise InputError("--gust turbulence needs --scale-m (m) and --sigma-m-s (m/s)")
    if seed < 0:
        raise InputError(f"--seed must be a non-negative integer; got {seed}")


def _out_file(path: Optional[str], name: str) -> Optional[Path]:
    """The checked output file of an option (as typed: "" and a trailing "/" are refused);
    a figure option (all but --out) must name a .png, .pdf or .svg file."""
    from ..errors import InputError
    from ..plots.base import PLOT_FORMATS
    from ..inputs import output_file
    if path is None:
        return None
    out = output_file(path, name)
    if name == "--out" and out.suffix.lower() != ".nc":  # what it writes is NetCDF-4
        raise InputError(f"--out writes NetCDF: it must name a file ending in .nc; got "
                        f"{path!r}")
    if name != "--out" and out.suffix.lstrip(".").lower() not in PLOT_FORMATS:
        raise InputError(f"{name} must name a figure file ending in "
                        f"{', '.join('.' + f for f in PLOT_FORMATS)}; got {path!r}")
    return out


def _write(path: Optional[Path], writer, data: dict, key: str) -> None:
    """Write an output (``writer(path)``, which goes through the one atomic writer of
    :mod:`aeroplate.storage`) and name it in the result."""
    if path is not None:
        writer(path)
        data[key] = str(path)


def _warn(data: dict, case) -> None:
    """The result's own warnings (where it leaves what the package verifies), one
    ``warning: ...`` line each on stderr; the case's are printed when its model is built."""
    import warnings

    from ..errors import AeroplateWarning
    inherited = set(case.warnings())
    for text in data.get("warnings", ()):
        if text not in inherited:
            warnings.warn(text, AeroplateWarning, stacklevel=2)


def _outcome(completed: bool, message: str) -> None:
    """End a command whose computation stopped (its outputs already written and printed):
    one ``stopped: ...`` line on stderr and exit status 1 (the failure contract,
    :mod:`aeroplate.errors`)."""
    if not completed:
        sys.stderr.write(f"stopped: {message}\n")
        raise typer.Exit(1)


def _netcdf(path: Path, dataset) -> None:
    from ..storage import write_netcdf
    write_netcdf(path, dataset)


def _aero(value: str) -> str:
    from ..aeroelastic import AERO_KINDS
    from ..errors import InputError
    if value not in AERO_KINDS:
        raise InputError(f"--aero must be 'rom' or 'full'; got {value!r}")
    return value


def _table(title: str, columns, rows, console=None) -> None:
    """A table on stdout.  In a narrow terminal (or a pipe, 80 columns) a cell that does not
    fit is folded onto more lines, never cut short with an ellipsis: a run id or a status
    is printed whole.  The first column (what the row is) keeps the width of its widest
    cell.  A table whose columns need more than the console's width (flutter --grid-check's
    nine columns in 80), or that rich would draw wider than it (correlate's seven), is
    printed at its natural width: rich would crop its right-hand columns."""
    from rich.console import Console
    from rich.measure import Measurement
    from rich.table import Table
    rows = [tuple(row) for row in rows]
    table = Table(title=title)
    for i, col in enumerate(columns):
        # a column is never narrower than its longest word (so 'recovery' is not split)
        # nor, for the first, than its widest cell (and its header's longest word: "0"
        # under "alpha0 (deg)" had made a table look one that fits, and rich cropped it)
        cells = [str(r[i]) for r in rows]
        words = [len(w) for text in [col, *cells] for w in text.split()]
        widest = max(words, default=0)
        if i == 0:
            widest = max([widest, *(len(c) for c in cells)])
        table.add_column(col, justify="right", overflow="fold", min_width=min(widest, 40))
    for row in rows:
        table.add_row(*row)
    console = console or Console()
    # each column's least width, its padding (2) and a rule (1), and the closing rule; when
    # that does not fit, rich's folding overshoots the width, so print the natural width
    need = sum(col.min_width for col in table.columns) + 3 * len(table.columns) + 1
    if need > console.width or _drawn_width(console, table) > console.width:
        console.width = Measurement.get(console, console.options.update(max_width=10_000),
                                        table).maximum
    console.print(table)


def _drawn_width(console, table) -> int:
    """The widest line of ``table`` as rich draws it at ``console``'s width, uncropped: its
    collapse of the columns can overshoot the width even when their least widths fit
    (correlate's seven columns in 80 were drawn 85 wide, and cropped)."""
    import io

    from rich.cells import cell_len
    from rich.console import Console
    probe = Console(file=io.StringIO(), width=console.width, color_system=None)
    probe.print(table, crop=False)
    return max((cell_len(line) for line in probe.file.getvalue().splitlines()), default=0)


@app.callback(invoke_without_command=True)
def _root(ctx: typer.Context,
          version: bool = Flag(False, "--version", help="Print the version and exit.",
                                       is_eager=True),
          quiet: bool = Flag(False, "--quiet", help="No progress messages on stderr."),
          debug: bool = Flag(False, "--debug", help="Show the traceback of an "
                                     "unexpected error.")):
    """Nonlinear aeroelastic gust response of a cantilevered plate wing."""
    if version:
        from .._version import __version__
        say(__version__)
        raise typer.Exit()
    _STATE["quiet"], _STATE["debug"] = quiet, debug
    if ctx.invoked_subcommand is None:
        say(ctx.get_help())
        raise typer.Exit()
