"""Command-line interface: parse -> validate -> call -> print or write.

Nothing physical is decided here: every command checks its arguments and
output paths (before any model is built), calls one library function and
prints the result's ``to_dict()`` (under ``--json``, exactly one JSON object
on stdout) or a short table.  Errors a user can cause print one line and exit
with status 2; Ctrl-C prints "interrupted" and exits with 130 (SIGTERM: "terminated
(SIGTERM)", 143); ``--debug``
shows the traceback of an unexpected error.  Progress goes to stderr (a bar
on a terminal, plain lines otherwise) and ``--quiet`` silences it.
"""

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

    def __enter__(self):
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
        return False


def _case(path: Optional[str]):
    """The case of --case (taken as typed: an empty path is refused, not read as '.')."""
    from .case import Case
    return Case.default() if path is None else Case.from_toml(path)


def _model(case, progress: Progress | None = None):
    from .model import build
    if progress is not None:
        progress.note("building the model (cached on disk after the first time)")
    return build(case)


def _onset(value: float) -> float:
    """--gust-onset: 0 (the default) or a finite time within (0, MAX_DURATION] s."""
    from .errors import InputError
    from .inputs import MAX_DURATION, _real
    t = _real(value, "--gust-onset", f"a finite time in [0, {MAX_DURATION:g}] s")
    if not 0 <= t <= MAX_DURATION:
        raise InputError(f"--gust-onset must be a finite time in [0, {MAX_DURATION:g}] s; got "
                        f"{value!r}")
    return t


def _check_turbulence_options(spectrum: str, scale_m, sigma_m_s, seed) -> None:
    """The options of --gust turbulence that do not need the model, before it is built."""
    from .errors import InputError
    from .gusts.turbulence import SPECTRA
    if spectrum not in SPECTRA:
        raise InputError(f"--spectrum must be one of {', '.join(SPECTRA)}; got {spectrum!r}")
    if scale_m is None or sigma_m_s is None:
        raise InputError("--gust turbulence needs --scale-m (m) and --sigma-m-s (m/s)")
    if seed < 0:
        raise InputError(f"--seed must be a non-negative integer; got {seed}")


def _out_file(path: Optional[str], name: str) -> Optional[Path]:
    """The checked output file of an option (as typed: "" and a trailing "/" are refused);
    a figure option (all but --out) must name a .png, .pdf or .svg file."""
    from .errors import InputError
    from .plots.base import PLOT_FORMATS
    from .inputs import output_file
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


def _outcome(completed: bool, message: str) -> None:
    """End a command whose computation stopped (its outputs already written and printed):
    one ``stopped: ...`` line on stderr and exit status 1 (the failure contract,
    :mod:`aeroplate.errors`)."""
    if not completed:
        sys.stderr.write(f"stopped: {message}\n")
        raise typer.Exit(1)


def _netcdf(path: Path, dataset) -> None:
    from .storage import write_netcdf
    write_netcdf(path, dataset)


def _aero(value: str) -> str:
    from .aeroelastic import AERO_KINDS
    from .errors import InputError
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
        from ._version import __version__
        say(__version__)
        raise typer.Exit()
    _STATE["quiet"], _STATE["debug"] = quiet, debug
    if ctx.invoked_subcommand is None:
        say(ctx.get_help())
        raise typer.Exit()


# ----------------------------------------------------------------------------- case

@case_app.command("show")
def case_show(case: Optional[str] = CaseOption) -> None:
    """Print a case (the default one unless --case) as TOML."""
    sys.stdout.write(_case(case).to_toml())


@case_app.command("validate")
def case_validate(path: str = typer.Argument(..., help="Case file (TOML)."),
                  json_out: bool = JsonOption) -> None:
    """Check a case file: every key known, every value in its plausible range."""
    from .case import Case
    c = Case.from_toml(path)
    data = {"file": str(path), "valid": True, "key": c.key()}
    if json_out:
        emit(data)
    else:
        say(f"{path}: valid case")


# ----------------------------------------------------------------------------- structure

@app.command()
def modes(case: Optional[str] = CaseOption, json_out: bool = JsonOption,
          plot: Optional[str] = typer.Option(None, "--plot", help="Draw the first six mode "
                                              "shapes to this PNG file."),
          convergence: bool = Flag(False, "--convergence", help="Also report the first "
                                           "six frequencies at mesh levels L-2, L-1, L and their "
                                           "extrapolated limit."),
          fit: Optional[str] = typer.Option(None, "--fit", help="Comma-separated target "
                                            "frequencies (Hz): also fit (E, nu) to them by "
                                            "least squares.")) -> None:
    """Plate bending modes against the published FE and experimental frequencies."""
    from .inputs import parse_list
    c = _case(case)
    targets = None if fit is None else parse_list(fit, "--fit")
    if targets is not None and (len(targets) < 2 or min(targets) <= 0):
        from .errors import InputError
        raise InputError(f"--fit must give two or more positive frequencies in Hz (E and nu "
                        f"are fitted together); got {fit!r}")
    plot = _out_file(plot, "--plot")
    from .structure.report import modes_report
    with Progress("modes") as progress:
        model = _model(c, progress)
        if convergence:
            progress.note("mesh convergence (three levels)")
        report = modes_report(c, model.structure, convergence, targets)
    data = report.to_dict()
    if plot is not None:
        from .plots import plot_mode_shapes
        _write(plot, lambda p: plot_mode_shapes(model.structure, p, clamp=(
            c.geometry.clamp_start, c.geometry.clamp_end)), data, "plot")
    if json_out:
        emit(data)
        return
    f = data["frequencies_hz"]
    pub, ex = data["published_fe_frequencies_hz"], data["experiment_frequencies_hz"]
    rows = [(str(k + 1), f"{fk:.3f}", f"{fk / f[0]:.3f}",
             f"{pub[k]:.2f}" if k < len(pub) else "",
             f"{pub[k] / pub[0]:.3f}" if k < len(pub) else "",
             f"{ex[k]:.2f}" if k < len(ex) else "") for k, fk in enumerate(f)]
    _table(f"Bending modes ({data['element']}, mesh level {data['mesh_level']}, "
           f"{data['n_bending_dofs']} dofs)",
           ("mode", "f (Hz)", "f/f1", "published FE (Hz)", "FE ratio", "experiment (Hz)"), rows)
    say(f"E = {data['youngs_modulus_pa'] / 1e9:.4f} GPa "
        f"({'calibrated to f1' if data['youngs_modulus_calibrated'] else 'given'}), "
        f"nu = {data['poisson_ratio']}, rho_m = {data['density_kg_m3']} kg/m^3; in-plane dofs "
        f"{data['n_inplane_dofs']}; first in-plane mode {data['inplane_frequencies_hz'][0]:.1f} Hz")
    if "convergence" in data:
        cv = data["convergence"]
        say(f"mesh levels {cv['levels']}: extrapolated "
            f"{[round(v, 3) for v in cv['extrapolated_hz']]} Hz; finest level error "
            f"{[round(100 * v, 3) for v in cv['relative_error_finest']]} %")
    if "material_fit" in data:
        mf = data["material_fit"]
        say(f"fit: E = {mf['youngs_modulus_pa'] / 1e9:.4f} GPa, nu = {mf['poisson_ratio']:.4f}, "
            f"errors {[round(100 * v, 2) for v in mf['relative_errors']]} %")
    if plot is not None:
        say(f"mode shapes written to {plot}")


# ----------------------------------------------------------------------------- aerodynamics

@app.command()
def aero(alpha0_deg: float = AlphaOption, case: Optional[str] = CaseOption,
         json_out: bool = JsonOption) -> None:
    """Steady aerodynamics of the rigid flat plate on the case's lattice, and its grid limit."""
    from .aero.report import steady_report
    from .inputs import alpha0_deg as check_alpha
    a = check_alpha(alpha0_deg, "--alpha0-deg")
    data = steady_report(_case(case), a).to_dict()
    if json_out:
        emit(data)
        return
    cv = data["converged"]
    rows = [(f"case (km={data['lattice']['chordwise_elements']})",
             f"{data['lift_coefficient']:.4f}", f"{data['lift_slope_per_rad']:.4f}",
             f"{data['center_of_pressure_x_over_c']:.4f}")]
    rows += [(f"km={km}", f"{sl * math.radians(a):.4f}", f"{sl:.4f}", "")
             for km, sl in zip(cv["chordwise_elements"], cv["lift_slope_per_rad"])]
    rows.append(("converged (limit)", f"{cv['lift_coefficient_limit']:.4f}",
                 f"{cv['lift_slope_per_rad_limit']:.4f}",
                 f"{cv['center_of_pressure_x_over_c_limit']:.4f}"))
    _table(f"Steady aerodynamics, rigid plate at alpha0 = {a:g} deg",
           ("lattice", "C_L", "dC_L/dalpha (1/rad)", "x_cp / c"), rows)
    say(f"{data['n_wing_elements']} wing + {data['n_wake_elements']} wake elements; case-lattice "
        f"grid error {cv['grid_error_of_case_lattice'] * 100:+.1f} % (observed order "
        f"{cv['observed_order']:.2f})")


# ----------------------------------------------------------------------------- coupled system

@app.command()
def static(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
           case: Optional[str] = CaseOption, linear: bool = Flag(
               False, "--linear", help="Switch the von Karman terms off."),
           json_out: bool = JsonOption) -> None:
    """Static aeroelastic equilibrium: tip deflection at (U, alpha0)."""
    from .analyses.static import static_report
    from .inputs import alpha0_deg as check_alpha, speed as check_speed
    U, a = check_speed(speed, "--speed"), check_alpha(alpha0_deg, "--alpha0-deg")
    c = _case(case)
    with Progress("static") as progress:
        model = _model(c, progress)
        report = static_report(model.system("rom", nonlinear=not linear), U, a)
    data = report.to_dict()
    if json_out:
        emit(data)
        return
    eq = report.equilibrium
    say(f"static tip deflection at U = {U:g} m/s, alpha0 = {a:g} deg: "
        f"{eq.tip_deflection * 1e3:.3f} mm = {eq.tip_deflection_over_thickness:.4f} h "
        f"({'nonlinear' if eq.nonlinear else 'linear'}, residual {eq.relative_residual:.1e})")


@app.command()
def stability(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
              case: Optional[str] = CaseOption, aero: str = AeroOption,
              json_out: bool = JsonOption) -> None:
    """Linear stability about the static equilibrium at (U, alpha0)."""
    from .inputs import alpha0_deg as check_alpha, speed as check_speed
    U, a, kind = check_speed(speed, "--speed"), check_alpha(alpha0_deg, "--alpha0-deg"), \
        _aero(aero)
    c = _case(case)
    with Progress("stability") as progress:
        p = _model(c, progress).stability(U, a, kind)
    data = p.to_dict()
    if json_out:
        emit(data)
        return
    say(f"{'stable' if p.stable else 'UNSTABLE'}: max |z| = {p.max_abs_eigenvalue:.6f} at "
        f"{p.critical_frequency_hz:.2f} Hz, modes {list(p.dominant_modes)}"
        f"{'' if p.dominant_modes_resolved else ' (not resolved by dt: artifact?)'}; "
        f"{data['aero']}")


@app.command()
def flutter(alpha0_deg: str = typer.Option("0,0.5,1,1.5,2", "--alpha0-deg",
                                           help="Comma-separated angles of attack (deg)."),
            speeds: str = typer.Option("5:45:0.5", "--speeds", help="start:stop:step (m/s)."),
            case: Optional[str] = CaseOption, aero: str = AeroOption,
            json_out: bool = JsonOption,
            plot: Optional[str] = typer.Option(None, "--plot", help="Draw the boundaries "
                                                "(speed and frequency vs alpha0) to a PNG "
                                                "(PDF, SVG by the suffix)."),
            check_grid: bool = Flag(False, "--grid-check", help="Repeat on a lattice "
                                            "twice as fine (km, kn, kmm doubled) and report how "
                                            "far each boundary moves (slow)."),
            vg: Optional[str] = typer.Option(None, "--vg", help="Draw damping and frequency "
                                              "versus speed per tracked branch (V-g / V-f) to "
                                              "a PNG (PDF, SVG by the suffix); artifacts faint."),
            root_locus: Optional[str] = typer.Option(None, "--root-locus", help="Draw the "
                                                      "tracked eigenvalues in the z-plane, "
                                                      "coloured by speed, to a PNG (PDF, SVG "
                                                      "by the suffix).")
            ) -> None:
    """Flutter boundaries: every eigenvalue branch tracked in airspeed, per angle of attack.

    Each branch is classified as physical or as a discretization artifact (with the
    evidence); first_physical_onset excludes the artifacts."""
    from .inputs import alpha0_deg as check_alpha, parse_list, parse_range, speed as check_speed
    U = parse_range(speeds, "--speeds", positive=True, each=check_speed)
    if U.size < 2:
        from .errors import InputError
        raise InputError(f"--speeds must give at least 2 airspeeds to track the branches "
                        f"between; got {speeds!r} ({U.size} point)")
    alphas = [check_alpha(v, "--alpha0-deg") for v in parse_list(alpha0_deg, "--alpha0-deg")]
    if len(set(alphas)) != len(alphas):
        from .errors import InputError
        raise InputError(f"--alpha0-deg lists an angle twice; got {alpha0_deg!r}")
    kind = _aero(aero)
    plot, vg, root_locus = (_out_file(p, n) for p, n in ((plot, "--plot"), (vg, "--vg"),
                                                          (root_locus, "--root-locus")))
    c = _case(case)
    with Progress("flutter") as progress:
        model = _model(c, progress)
        if check_grid:
            progress.note("scanning the case lattice and a lattice twice as fine (slow)")
        result = model.flutter(alphas, U, aero=kind, grid_check=check_grid, progress=progress)
    data = result.to_dict()
    from .plots.branches import plot_root_locus, plot_vg
    from .plots import plot_flutter
    _write(plot, lambda p: plot_flutter(result.scans, p, title=result.labels.aero), data, "plot")
    _write(vg, lambda p: plot_vg(result.branches, p), data, "vg")
    _write(root_locus, lambda p: plot_root_locus(result.branches, p), data, "root_locus")
    if json_out:
        emit(data)
        return
    columns = ["alpha0 (deg)", "U (m/s)", "f (Hz)", "kind", "modes", "resolved by dt"]
    if check_grid:
        columns += ["U on 2 km (m/s)", "shift", "grid-converged"]
    rows = []
    for pt in data["points"]:
        for b in pt["boundaries"]:
            row = [f"{pt['alpha0_deg']:g}", f"{b['speed_m_s']:.2f}", f"{b['frequency_hz']:.1f}",
                   b["kind"], ",".join(map(str, b["dominant_modes"])),
                   "yes" if b["time_step_resolves_dominant_modes"] else "NO"]
            if check_grid:
                fine = b["fine_grid_speed_m_s"]
                row += ["gone" if fine is None else f"{fine:.2f}",
                        "" if b["grid_shift"] is None else f"{100 * b['grid_shift']:+.1f} %",
                        "yes" if b["grid_converged"] else "NO"]
            rows.append(row)
        if not pt["boundaries"]:
            rows.append([f"{pt['alpha0_deg']:g}", "none"] + [""] * (len(columns) - 2))
    _table(f"Flutter boundaries: every |z| = 1 crossing of a tracked branch ({data['aero']})",
           columns, rows)
    rows = []
    for pt in data["points"]:
        low = {u["branch_id"]: u for u in pt["unstable_at_lowest_speed"]}
        for b in pt["branches"]:
            if not (b["onsets_m_s"] or b["recoveries_m_s"] or b["id"] in low):
                continue
            onsets = ", ".join(f"{u:.2f}" for u in b["onsets_m_s"])
            if b["id"] in low:  # unstable from the first speed: its onset is below the grid
                onsets = ", ".join(x for x in (f"< {low[b['id']]['speed_m_s']:.2f}", onsets)
                                   if x)
            rows.append([f"{pt['alpha0_deg']:g}", str(b["id"]),
                         ",".join(map(str, b["dominant_modes"])), onsets or "-",
                         ", ".join(f"{u:.2f}" for u in b["recoveries_m_s"]) or "-",
                         "not judged" if b["id"] in low and not b["onsets_m_s"] else
                         "ARTIFACT" if b["artifact"] else "physical"])
    _table("Tracked branches that cross |z| = 1 or are unstable from the lowest speed "
           "(evidence under --json: artifact_reason)",
           ["alpha0 (deg)", "branch", "modes", "onsets (m/s)", "recoveries (m/s)", "verdict"],
           rows)
    for pt in data["points"]:
        f, low = pt["first_physical_onset"], pt["unstable_at_lowest_speed"]
        say(f"alpha0 = {pt['alpha0_deg']:g} deg: first physical onset " +
            ("none in the scanned speeds" if f is None else
             f"{f['speed_m_s']:.2f} m/s, {f['frequency_hz']:.1f} Hz, modes "
             f"{','.join(map(str, f['dominant_modes']))}"))
        if low:
            say(f"alpha0 = {pt['alpha0_deg']:g} deg: UNSTABLE at the lowest speed "
                f"{low[0]['speed_m_s']:g} m/s already: {len(low)} branch(es), the most unstable "
                f"|z| = {low[0]['abs_eigenvalue']:.6f} at {low[0]['frequency_hz']:.1f} Hz, modes "
                f"{','.join(map(str, low[0]['dominant_modes']))}"
                f"{'' if low[0]['time_step_resolves_dominant_modes'] else ' (not resolved by dt)'}"
                "; their onsets lie below the scan (start --speeds lower to locate and judge "
                "them)")


@app.command()
def lco(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
        duration: float = typer.Option(4.0, "--duration", help="Simulated time (s)."),
        case: Optional[str] = CaseOption, aero: str = AeroOption,
        json_out: bool = JsonOption) -> None:
    """Free response from the perturbed static state: limit-cycle amplitude and frequency."""
    from .inputs import alpha0_deg as check_alpha, duration as check_duration, \
        speed as check_speed
    U, a = check_speed(speed, "--speed"), check_alpha(alpha0_deg, "--alpha0-deg")
    T, kind = check_duration(duration, "--duration"), _aero(aero)
    c = _case(case)
    with Progress("lco") as progress:
        lc = _model(c, progress).limit_cycle(U, a, T, kind)
    data = lc.to_dict()
    stopped = (f"the march stopped at t = {lc.simulated_s:.4g} s of {T:g} s: {lc.message}; "
               f"what it computed is reported")
    if json_out:
        emit(data)
        return _outcome(lc.completed, stopped)
    say(f"{lc.summary()}; {data['aero']}")
    _outcome(lc.completed, stopped)


@app.command("lco-map")
def lco_map_cmd(alpha0_deg: float = AlphaOption,
                speeds: str = typer.Option(..., "--speeds", help="start:stop:step (m/s)."),
                direction: str = typer.Option("up", "--direction", help="up | down | both"),
                case: Optional[str] = CaseOption, aero: str = AeroOption,
                method: str = typer.Option("march", "--method", help="march (each speed from "
                                           "the previous end state) | hb (the LCO branch by "
                                           "harmonic balance from the flutter onset, with its "
                                           "stability)"),
                plot: Optional[str] = typer.Option(None, "--plot", help="Amplitude and "
                                                    "frequency versus speed, PNG."),
                out: Optional[str] = typer.Option(None, "--out", help="The marched map as "
                                                  "NetCDF (--method march)."),
                json_out: bool = JsonOption) -> None:
    """LCO amplitude and frequency versus airspeed: marched from speed to speed, or the
    periodic branch by harmonic balance (--method hb)."""
    from .analyses.lco_map import DIRECTIONS
    from .errors import InputError
    from .inputs import alpha0_deg as check_alpha, parse_range, speed as check_speed
    a = check_alpha(alpha0_deg, "--alpha0-deg")
    U = parse_range(speeds, "--speeds", positive=True, each=check_speed)
    if direction not in DIRECTIONS:
        raise InputError(f"--direction must be one of {', '.join(DIRECTIONS)}; got {direction!r}")
    kind, plot = _aero(aero), _out_file(plot, "--plot")
    if method not in ("march", "hb"):
        raise InputError(f"--method must be 'march' or 'hb'; got {method!r}")
    out = _out_file(out, "--out")
    c = _case(case)
    if method == "hb":
        from .analyses.harmonic_balance import lco_branch_hb
        from .plots.periodic import plot_lco_branch
        with Progress("lco-map") as progress:
            system = _model(c, progress).system(kind)
            progress.note("LCO branch by harmonic balance from the flutter onset")
            branch = lco_branch_hb(system, a, float(U[-1]), speed_start=float(U[0]),
                                   stability=kind == "rom")
        data = branch.to_dict()
        _write(out, lambda p: _netcdf(p, branch.to_xarray()), data, "out")
        _write(plot, lambda p: plot_lco_branch(branch, p), data, "plot")
        if json_out:
            emit(data)
            return
        onset = data["onset_speed_m_s"]
        if onset is None or onset != onset:  # none (or NaN): no onset in the speeds
            say(f"no flutter onset of the modes the branch follows between {U[0]:g} and "
                f"{U[-1]:g} m/s: no LCO branch")
            return
        say(f"LCO branch from the onset at {onset:.2f} m/s, "
            f"{data['onset_frequency_hz']:.2f} Hz: {len(data['points'])} points")
        return
    with Progress("lco-map") as progress:
        model = _model(c, progress)
        progress.note(f"marching {U.size} speeds {direction}")
        result = model.lco_map(a, U, direction, kind)
    data = result.to_dict()
    from .plots.branches import plot_lco_map
    _write(out, lambda p: _netcdf(p, result.to_xarray()), data, "out")
    _write(plot, lambda p: plot_lco_map([result], p), data, "plot")
    if json_out:
        emit(data)
        return
    _table(f"LCO map at alpha0 = {a:g} deg ({direction})",
           ["U (m/s)", "direction", "tip RMS / h", "peak-to-peak / h", "f (Hz)", "status"],
           [(f"{p['speed_m_s']:.2f}", p["direction"], _number(p["tip_rms_over_thickness"], 4),
             _number(p["tip_peak_to_peak_over_thickness"], 4), _number(p["frequency_hz"], 2),
             p["status"]) for p in data["points"]])


def _interval(ci, digits: int = 4) -> str:
    """A 95 % interval [low, high] to ``digits`` decimals, as the estimate beside it (it
    printed the floats' full repr)."""
    if ci is None or any(c is None for c in ci):  # one realization: no interval
        return "(no interval)"
    low, high = ci
    return f"(95 % CI {low:.{digits}f}-{high:.{digits}f})"


def _number(value, digits: int) -> str:
    """A table cell: the number to ``digits`` decimals, or "-" where a point has none (a
    diverged point, a lost equilibrium)."""
    return "-" if value is None else f"{value:.{digits}f}"


GradientOption = typer.Option(None, "--gradient-m", help="1-cosine gust gradient H (m).")
GustVelocityOption = typer.Option(None, "--gust-velocity-m-s", help="1-cosine gust amplitude "
                                  "U_ds (m/s), or use --design.")
DesignOption = typer.Option(None, "--design", help="Design gust velocity by a standard: cs25 "
                            "(CS-25.341 / FAR 25.341).")
AltitudeOption = typer.Option(None, "--altitude-m", help="Altitude for the design gust (m).")
FgOption = typer.Option(None, "--fg", help="Flight profile alleviation factor F_g (0-1].")
SpectrumOption = typer.Option("von-karman", "--spectrum", help="Turbulence spectrum: "
                              "von-karman | dryden.")
ScaleOption = typer.Option(None, "--scale-m", help="Turbulence scale length L (m).")
SigmaOption = typer.Option(None, "--sigma-m-s", help="Turbulence intensity sigma_w (m/s).")
SeedOption = typer.Option(0, "--seed", help="Random seed of the turbulence realization.")


def _positive_or_none(value, name):
    from .inputs import positive
    return None if value is None else positive(value, name)


@app.command()
def simulate(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
             gust: str = typer.Option("none", "--gust", help="none | harmonic | two-harmonic | "
                                      "sweep | one-minus-cosine | turbulence"),
             gust_amplitude_deg: float = typer.Option(0.75, "--gust-amplitude-deg"),
             gust_frequency: Optional[float] = typer.Option(None, "--gust-frequency",
                                                            help="Hz"),
             second_harmonic_deg: float = typer.Option(0.0, "--second-harmonic-deg"),
             sweep_from: float = typer.Option(0.0, "--sweep-from", help="Hz"),
             sweep_to: float = typer.Option(40.0, "--sweep-to", help="Hz"),
             sweep_duration: float = typer.Option(2.8, "--sweep-duration", help="s"),
             sweep_direction: Optional[str] = typer.Option(
                 None, "--sweep-direction", help="up | down (default: from --sweep-from to "
                 "--sweep-to)"),
             gust_onset: float = typer.Option(0.0, "--gust-onset", help="s"),
             gradient_m: Optional[float] = GradientOption,
             gust_velocity_m_s: Optional[float] = GustVelocityOption,
             design: Optional[str] = DesignOption, altitude_m: Optional[float] = AltitudeOption,
             fg: Optional[float] = FgOption, spectrum: str = SpectrumOption,
             scale_m: Optional[float] = ScaleOption, sigma_m_s: Optional[float] = SigmaOption,
             seed: int = SeedOption,
             duration: float = typer.Option(4.0, "--duration", help="Simulated time (s)."),
             case: Optional[str] = CaseOption, aero: str = AeroOption,
             out: Optional[str] = typer.Option(None, "--out", help="Write the run as NetCDF."),
             plot: Optional[str] = typer.Option(None, "--plot", help="Tip history PNG."),
             json_out: bool = JsonOption) -> None:
    """Nonlinear gust response from the static equilibrium; tip statistics."""
    from . import inputs as v
    from .gusts.options import GUST_KINDS, from_options
    from .errors import InputError
    U, a = v.speed(speed, "--speed"), v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    T, kind = v.duration(duration, "--duration"), _aero(aero)
    if gust not in GUST_KINDS:
        raise InputError(f"--gust must be one of {', '.join(GUST_KINDS)}; got {gust!r}")
    options = dict(
        amplitude_deg=v.amplitude_deg(gust_amplitude_deg, "--gust-amplitude-deg"),
        second_amplitude_deg=v.amplitude_deg(second_harmonic_deg, "--second-harmonic-deg"),
        frequency=None if gust_frequency is None else v.frequency_hz(gust_frequency,
                                                                     "--gust-frequency"),
        sweep_from=v.frequency_hz(sweep_from, "--sweep-from"),
        sweep_to=v.frequency_hz(sweep_to, "--sweep-to"),
        sweep_duration=v.duration(sweep_duration, "--sweep-duration"),
        direction=sweep_direction,
        onset=_onset(gust_onset),
        gradient_m=_positive_or_none(gradient_m, "--gradient-m"),
        gust_velocity_m_s=gust_velocity_m_s, design=design,
        altitude_m=altitude_m, fg=fg, speed=U, spectrum=spectrum,
        scale_m=_positive_or_none(scale_m, "--scale-m"),
        sigma_m_s=_positive_or_none(sigma_m_s, "--sigma-m-s"), seed=int(seed), duration=T)
    if gust != "none" and options["onset"] >= T:
        raise InputError(f"--gust-onset {options['onset']:g} s is at or after the end of the run "
                        f"(--duration {T:g} s): the gust would never act; expected an onset "
                        f"before {T:g} s")
    if gust != "turbulence":
        g = from_options(gust, **options)  # every gust but turbulence is checked before the build
    else:  # turbulence needs the time step: its options are checked here, the gust made later
        _check_turbulence_options(spectrum, scale_m, sigma_m_s, seed)
    out, plot = _out_file(out, "--out"), _out_file(plot, "--plot")
    c = _case(case)
    with Progress("simulate") as progress:
        model = _model(c, progress)
        _covers_statistics(model.lattice, U, T, "--duration")  # before the system's build
        system = model.system(kind)
        transient = None
        if gust == "turbulence":
            from .analyses.random_response import transient_for
            g = from_options(gust, dt=system.blocks(U).dt, chord_m=system.lattice.chord,
                             **options)
            transient = transient_for(system, None, T)
        # a march that stops early keeps what it computed: written, reported, flagged
        r = model.simulate(U, a, g, T, aero=kind, transient_s=transient, keep_partial=True)
    data = r.to_dict()
    from .plots import plot_history
    _write(out, lambda p: _netcdf(p, r.to_xarray()), data, "out")
    _write(plot, lambda p: plot_history(r, p), data, "plot")
    stopped = (f"the march stopped at t = {r.simulated_s:.4g} s of {T:g} s: {r.message}; what "
               f"it computed is reported" + (" and written" if out or plot else ""))
    if json_out:
        emit(data)
        return _outcome(r.completed, stopped)
    t = r.tip
    h = c.geometry.thickness
    say(f"tip: mean {t.mean_deflection_m / h:.4f} h, RMS {t.rms_deflection_over_thickness:.4f} h, "
        f"velocity RMS {t.rms_velocity_m_s:.4g} m/s, dominant {t.dominant_frequency_hz:.2f} Hz "
        f"({r.n_steps} steps of {r.dt * 1e3:.3f} ms; {data['aero']})" +
        ("" if r.completed else f"; stopped early at t = {r.simulated_s:.4g} s of {T:g} s: "
         f"{r.message}"))
    _outcome(r.completed, stopped)


def _covers_statistics(lattice, speed: float, duration: float, option: str) -> None:
    """Refuse a run too short for the tip statistics (``option`` the CLI's name for it);
    dt = dx / U needs only the lattice, not the coupled system (its aerodynamics built)."""
    from .conventions import n_steps
    from .errors import InputError
    from .signals import MIN_SAMPLES
    dt = lattice.time_step(speed)
    if n_steps(duration, dt, option) + 1 < MIN_SAMPLES:
        raise InputError(f"{option} must cover at least {MIN_SAMPLES - 1} time steps "
                        f"({MIN_SAMPLES} samples for the tip statistics): dt = dx / U = "
                        f"{dt:.3g} s at U = {speed:g} m/s; got {duration:g} s")


@app.command("gust-envelope")
def gust_envelope_cmd(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
                      gradients: str = typer.Option(..., "--gradients", help="start:stop:step "
                                                    "of the gust gradient H (m)."),
                      gust_velocity_m_s: Optional[float] = GustVelocityOption,
                      design: Optional[str] = DesignOption,
                      altitude_m: Optional[float] = AltitudeOption,
                      fg: Optional[float] = FgOption, case: Optional[str] = CaseOption,
                      aero: str = AeroOption,
                      plot: Optional[str] = typer.Option(None, "--plot", help="Peaks versus "
                                                          "H, PNG."),
                      json_out: bool = JsonOption) -> None:
    """Peak responses to 1-cosine gusts versus the gust gradient H, and the tuned gust."""
    from . import inputs as v
    from .analyses.gust_envelope import gust_envelope
    U, a = v.speed(speed, "--speed"), v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    H = v.parse_range(gradients, "--gradients", positive=True)
    kind, plot = _aero(aero), _out_file(plot, "--plot")
    c = _case(case)
    with Progress("gust-envelope") as progress:
        system = _model(c, progress).system(kind)
        progress.note(f"marching {H.size} gusts")
        env = gust_envelope(system, U, a, H, velocity_m_s=gust_velocity_m_s, design=design,
                            altitude_m=altitude_m, fg=fg)
    data = env.to_dict()
    from .plots.gusts import plot_gust_envelope
    _write(plot, lambda p: plot_gust_envelope(env, p), data, "plot")
    if json_out:
        emit(data)
        return
    _table(f"1-cosine gusts at U = {U:g} m/s, alpha0 = {a:g} deg",
           ["H (m)", "U_ds (m/s)", "peak tip / h", "peak root moment (N m)"],
           [(f"{h:.2f}", f"{u:.3f}", f"{d:.4f}", f"{m:.4g}") for h, u, d, m in zip(
               data["gradients_m"], data["velocities_m_s"],
               data["peak_deflection_over_thickness"], data["peak_root_bending_moment_n_m"])])
    say(f"tuned gust: H = {data['tuned_gradient_m']:.2f} m, peak tip "
        f"{data['tuned_peak_deflection_over_thickness']:.4f} h")


@app.command("turbulence-response")
def turbulence_response_cmd(
        speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
        spectrum: str = SpectrumOption,
        scale_m: float = typer.Option(..., "--scale-m", help="Scale length L (m)."),
        sigma_m_s: float = typer.Option(..., "--sigma-m-s", help="Intensity sigma_w (m/s)."),
        realizations: int = typer.Option(16, "--realizations", help="Monte Carlo samples."),
        duration: float = typer.Option(30.0, "--duration", help="s per realization."),
        seed: int = SeedOption, case: Optional[str] = CaseOption,
        plot: Optional[str] = typer.Option(None, "--plot", help="PSD of the tip response, "
                                            "PNG."),
        json_out: bool = JsonOption) -> None:
    """RMS response to continuous turbulence: linear PSD beside linear and nonlinear Monte Carlo."""
    from . import inputs as v
    from .analyses.random_response import turbulence_response
    from .errors import InputError
    U, a = v.speed(speed, "--speed"), v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    T = v.duration(duration, "--duration")
    L, sigma = _positive_or_none(scale_m, "--scale-m"), _positive_or_none(sigma_m_s,
                                                                         "--sigma-m-s")
    if not 1 <= realizations <= 10_000:
        raise InputError(f"--realizations must be within [1, 10000]; got {realizations}")
    _check_turbulence_options(spectrum, L, sigma, seed)
    plot = _out_file(plot, "--plot")
    c = _case(case)
    with Progress("turbulence-response") as progress:
        model = _model(c, progress)
        progress.note(f"{realizations} realizations of {T:g} s, nonlinear and linear")
        res = turbulence_response(model.system("rom"), model.system("rom", nonlinear=False), U,
                                  a, spectrum, L, sigma, realizations, T, seed)
    data = res.to_dict()
    from .plots.gusts import plot_turbulence_response
    _write(plot, lambda p: plot_turbulence_response(res, p), data, "plot")
    if json_out:
        emit(data)
        return
    lin, nl, lmc = data["linear"], data["nonlinear"], data["linear_monte_carlo"]
    say(f"tip RMS / h: linear PSD {lin['rms_deflection_over_thickness']:.4f} (N0 "
        f"{lin['n0_hz']:.2f} Hz), linear Monte Carlo {lmc['rms_deflection_over_thickness']:.4f} "
        f"{_interval(lmc['ci95'])}, nonlinear Monte Carlo "
        f"{nl['rms_deflection_over_thickness']:.4f} {_interval(nl['ci95'])}; gust sigma "
        f"{data['gust_check']['sigma_measured_m_s']:.4f} m/s "
        f"(target {data['gust_check']['sigma_target_m_s']:.4f})")


@app.command("frequency-response")
def frequency_response_cmd(
        speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
        frequencies: str = typer.Option("2:30:0.5", "--frequencies", help="start:stop:step Hz"),
        direction: Optional[str] = typer.Option(None, "--direction",
                                                help="march: up (default) | down"),
        gust_amplitude_deg: float = typer.Option(0.75, "--gust-amplitude-deg"),
        run_duration: Optional[float] = typer.Option(
            None, "--run-duration", help="march: s per frequency (default 3)"),
        case: Optional[str] = CaseOption, aero: str = AeroOption,
        method: str = typer.Option("march", "--method", help="march (step the nonlinear march "
                                   "through the frequencies) | hb (harmonic balance with "
                                   "continuation: the whole curve with its unstable branch)"),
        phase: Optional[str] = typer.Option(
            None, "--phase", help="march: continuous (default: each run continues the gust "
            "phase of the previous one, as a gust generator does) | restart (each run starts "
            "at phase 0)"),
        out: Optional[str] = typer.Option(None, "--out", help="NetCDF file."),
        plot: Optional[str] = typer.Option(None, "--plot", help="PNG file."),
        json_out: bool = JsonOption) -> None:
    """Tip RMS vs gust frequency: stepping the march up or down (each run from the previous
    end), or the periodic solutions by harmonic balance and continuation (--method hb)."""
    from . import inputs as v
    from .errors import InputError
    from .studies.response import DIRECTIONS, PHASES, frequency_response
    U, a = v.speed(speed, "--speed"), v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    f = v.parse_range(frequencies, "--frequencies", each=v.frequency_hz)
    if method == "hb":  # the march's options mean nothing to the continued curve
        given = [name for name, value in (("--direction", direction), ("--phase", phase),
                                          ("--run-duration", run_duration)) if value is not None]
        if given:
            raise InputError(f"{', '.join(given)} appl{'ies' if len(given) == 1 else 'y'} to "
                            f"--method march; --method hb continues the whole curve")
    direction = "up" if direction is None else direction
    phase = "continuous" if phase is None else phase
    run_duration = 3.0 if run_duration is None else run_duration
    if direction not in DIRECTIONS:
        raise InputError(f"--direction must be 'up' or 'down'; got {direction!r}")
    amp = v.amplitude_deg(gust_amplitude_deg, "--gust-amplitude-deg")
    T, kind = v.duration(run_duration, "--run-duration"), _aero(aero)
    if method not in ("march", "hb"):
        raise InputError(f"--method must be 'march' or 'hb'; got {method!r}")
    if phase not in PHASES:
        raise InputError(f"--phase must be one of {', '.join(PHASES)}; got {phase!r}")
    out, plot = _out_file(out, "--out"), _out_file(plot, "--plot")
    c = _case(case)
    if method == "hb":
        from .analyses.harmonic_balance import frequency_response_hb
        from .plots.periodic import plot_periodic_curve
        with Progress("frequency-response") as progress:
            system = _model(c, progress).system(kind)
            progress.note("harmonic balance with pseudo-arclength continuation")
            curve = frequency_response_hb(system, U, a, float(f[0]), float(f[-1]),
                                          amplitude_deg=amp, stability=kind == "rom")
        data = curve.to_dict()
        _write(out, lambda p: _netcdf(p, curve.to_xarray()), data, "out")
        _write(plot, lambda p: plot_periodic_curve(curve, p), data, "plot")
        if json_out:
            emit(data)
            return
        folds = ", ".join(f"{d['frequency_hz']:.3f} Hz" for d in data["folds"]) or "none"
        say(f"peak at {data['peak_frequency_hz']:.3f} Hz ({data['harmonics']} harmonics, "
            f"{len(data['points'])} points); folds: {folds}")
        return
    with Progress("frequency-response") as progress:
        model = _model(c, progress)
        _covers_statistics(model.lattice, U, T, "--run-duration")  # before the system's build
        system = model.system(kind)
        fr = frequency_response(system, U, a, f, direction, amp, T, progress=progress,
                                phase=phase)
    data = {"method": "march", **fr.to_dict()}
    from .plots import plot_frequency_response
    _write(out, lambda p: _netcdf(p, fr.to_xarray()), data, "out")
    _write(plot, lambda p: plot_frequency_response(fr, p), data, "plot")
    stopped = f"the stepping {fr.stopped}; the frequencies before it are reported" + (
        " and written" if out or plot else "")
    if json_out:
        emit(data)
        return _outcome(fr.completed, stopped)
    if fr.computed_hz is None:
        say(f"no frequency computed ({direction}; {data['aero']}); {fr.stopped}")
        return _outcome(fr.completed, stopped)
    # the settled runs' peak (of the range computed when the stepping stopped), the runs
    # that did not settle, where and why the stepping stopped, and what to try
    say(f"{fr.summary} ({direction}; {data['aero']})")
    _outcome(fr.completed, stopped)


@app.command()
def reproduce(figures: list[str] = typer.Argument(None, help="F2, F2L, F3 ... F10 or all "
                                                  "(spaces or commas)"),
              out: str = typer.Option(..., "--out", help="Output folder."),
              quick: bool = Flag(False, "--quick", help="Coarser steps, shorter runs."),
              as_published: bool = Flag(
                  False, "--as-published", help="Run the case exactly as given (the published "
                  "quarter-chord lattice and ROM rule), artifacts included."),
              force: bool = Flag(False, "--force", help="Recompute figures whose files "
                                         "are already complete for the same inputs."),
              workers: Optional[int] = typer.Option(
                  None, "--workers", help="Processes computing figures, 1-64 (default: 2, or "
                  "1 on one CPU); the files do not depend on it."),
              case: Optional[str] = CaseOption, json_out: bool = JsonOption) -> None:
    """The reference studies F2-F10 (and F2L, the LCO map): figures, NetCDF data, summary.md."""
    from .runtime import usable_cpus
    from .studies.reproduce import check_workers, figure_names, reproduce as run
    from .inputs import created_output_dir, output_dir
    names = figure_names(figures)
    n_workers = check_workers(min(2, usable_cpus()) if workers is None else workers,
                              "--workers")
    folder = output_dir(out, "--out")
    c = _case(case)
    folder = created_output_dir(folder, "--out")  # after the case: no folder for a bad one
    with Progress("reproduce") as progress:
        res = run(c, names, folder, quick=quick, as_published=as_published, force=force,
                  progress=progress, workers=n_workers)
    data = res.to_dict()
    if json_out:
        emit(data)
        return
    computed = len(res.figures) - len(res.skipped)
    skipped = f"; {len(res.skipped)} already complete" if res.skipped else ""
    say(f"wrote {computed} figure{'' if computed == 1 else 's'} and summary.md to {out} "
        f"({res.elapsed_s:.0f} s{skipped})")


# ----------------------------------------------------------------------------- sweeps

@app.command()
def sweep(spec: Optional[str] = typer.Argument(None, help="Sweep spec (TOML)."),
          out: Optional[str] = typer.Option(None, "--out", help="The zarr store (a folder)."),
          scheduler: str = typer.Option("local", "--scheduler", help="local | processes | "
                                        "synchronous | a dask scheduler address tcp://host:port"),
          workers: Optional[int] = typer.Option(None, "--workers", help="Local worker "
                                                "processes (default 2)."),
          resume: bool = Flag(False, "--resume", help="Complete an existing store of "
                                      "this spec: compute only the points not marked done."),
          example: bool = Flag(False, "--example", help="Print a small runnable spec "
                                       "and exit."),
          json_out: bool = JsonOption) -> None:
    """A parameter study over any axes (U, alpha0, gust, case fields) into a resumable zarr
    store, run on dask.distributed (a local cluster by default)."""
    from .errors import InputError
    from .sweeps import example_spec, load_spec, run_sweep
    if example:
        if spec is not None or out is not None or resume:
            raise InputError("sweep --example prints the example spec and runs nothing: give "
                            "it without SPEC, --out or --resume")
        if json_out:  # stdout under --json holds one JSON object, also here
            emit({"spec": example_spec()})
        else:
            sys.stdout.write(example_spec())
        return
    if spec is None or out is None:
        raise InputError("sweep needs SPEC.toml and --out STORE (or --example)")
    from .inputs import input_path
    spec = input_path(spec, "SPEC, the path of a sweep spec (TOML),")  # a file, never text
    load_spec(spec)  # a bad spec is refused before anything runs
    from .inputs import output_dir
    out = output_dir(out, "--out")
    with Progress("sweep") as progress:
        result = run_sweep(spec, out, scheduler=scheduler, workers=workers, resume=resume,
                           progress=progress.advance)
    data = result.to_dict()
    failed = (f"{data['failed']} of {data['n_points']} points failed; the others are in {out}, "
              f"each failure's reason in its 'error' variable")
    if json_out:
        emit(data)
        return _outcome(not data["failed"], failed)
    say(f"{data['done']} of {data['n_points']} points done, {data['failed']} failed, in {out}")
    _outcome(not data["failed"], failed)


# ----------------------------------------------------------------------------- measurements

measured_app = _App(no_args_is_help=True, help="Measurement campaigns.")
app.add_typer(measured_app, name="measured")
AsPublishedOption = Flag(
    False, "--as-published", help="Run the case exactly as given (the published quarter-chord "
    "lattice and ROM rule, artifacts included) instead of the study configuration.")


@measured_app.command("synthesize")
def measured_synthesize(out: str = typer.Option(..., "--out", help="Folder for the campaign."),
                        quick: bool = Flag(False, "--quick", help="15 runs and one "
                                                   "short sweep instead of 43 runs."),
                        case: Optional[str] = CaseOption, json_out: bool = JsonOption) -> None:
    """Write a clearly labelled SYNTHETIC campaign (manifest + series; truth in the table \\[truth])."""
    from .measured import synthesize_campaign
    from .inputs import output_dir
    folder = output_dir(out, "--out")
    c = None if case is None else _case(case)
    with Progress("measured synthesize") as progress:
        progress.note("marching the runs of the synthetic campaign")
        manifest = synthesize_campaign(folder, quick=quick, case=c)
    data = {"manifest": str(manifest), "quick": quick, "synthetic": True}
    if json_out:
        emit(data)
        return
    say(f"wrote the synthetic campaign {manifest}")


@app.command()
def correlate(campaign: str = typer.Argument(..., help="Campaign folder (campaign.toml)."),
              out: str = typer.Option(..., "--out", help="Folder for the figures and "
                                       "report.md."),
              case: Optional[str] = CaseOption, as_published: bool = AsPublishedOption,
              json_out: bool = JsonOption) -> None:
    """Identify the measured gusts, run the theory for every run, compare, and report."""
    from .measured import correlate_campaign
    from .measured.campaign import load_campaign
    from .studies.figures import study_case
    from .inputs import output_dir
    load_campaign(campaign)  # a bad campaign is refused before any model is built
    folder = output_dir(out, "--out")
    c, _ = study_case(_case(case), as_published)
    with Progress("correlate") as progress:
        progress.note("identifying the gusts and running the theory for every run")
        result = correlate_campaign(campaign, folder, case=c)
    data = result.to_dict()
    if json_out:
        emit(data)
        return

    def num(v, fmt):
        return "-" if v is None else format(v, fmt)
    _table("theory beside test", ["run", "kind", "U (m/s)", "peak f test (Hz)",
                                  "peak f theory (Hz)", "RMS test (m/s)", "RMS theory (m/s)"],
           [(r["id"], r["kind"], num(r["speed_m_s"], ".1f"),
             num(r["measured_peak_frequency_hz"], ".2f"),
             num(r["theory_peak_frequency_hz"], ".2f"), num(r["measured_rms_velocity_m_s"], ".4g"),
             num(r["theory_rms_velocity_m_s"], ".4g")) for r in data["runs"]])
    say(f"report: {data['report']}")


# ----------------------------------------------------------------------------- entry points

def limit_blas_threads() -> None:
    """The package's threading policy (:mod:`aeroplate.runtime`), validated before any
    work: a bad ``AEROPLATE_BLAS_THREADS`` exits 2, and the BLAS libraries' own variables
    are set to the policy's thread count where unset, before numpy is imported, so that
    the BLAS starts no thread it will not use."""
    from .runtime import configure_environment
    configure_environment()


def _on_sigint(signum, frame):
    _STATE["interrupted"] = True
    raise KeyboardInterrupt


def _on_sigterm(signum, frame):
    """SIGTERM (``kill``, a batch system's time limit) stops a run as Ctrl-C does: workers
    stopped, partial files removed, what is complete kept; the exit code is then 143."""
    from .runtime import defer_stop
    _STATE["interrupted"] = _STATE["terminated"] = True
    if not defer_stop():
        raise KeyboardInterrupt


def _unraisable_stop(previous):
    """The ``sys.unraisablehook`` of a run.  A Ctrl-C or SIGTERM whose KeyboardInterrupt
    lands in a callback Python cannot raise from (a garbage-collector callback of dask's,
    ``distributed.gc``) is not printed as an ignored exception with its traceback, and it
    is delivered again to the main thread: dropped, it had let a sweep run on to its end
    (a SIGTERM 1.5 s after the start was lost 2 times in 6).  Any other exception goes to
    ``previous``."""
    def hook(u):
        if not isinstance(u.exc_value, KeyboardInterrupt):
            return previous(u)
        import _thread
        import signal
        import threading
        # this process's handler (_on_sigterm or _on_sigint) runs again in the main thread,
        # 50 ms later: called from here, its KeyboardInterrupt would be swallowed too;
        # nothing happens when the signal is ignored or default by then
        again = threading.Timer(0.05, _thread.interrupt_main,
                                (signal.SIGTERM if _STATE.get("terminated") else signal.SIGINT,))
        again.daemon = True
        again.start()
    return hook


def _show_warning(previous):
    """``warnings.showwarning`` of a run: the package's own warnings (a damaged cache entry
    rebuilt, a cache that cannot be written) as one ``warning: ...`` line on stderr, never
    on stdout; any other warning as ``previous`` shows it."""
    from .errors import AeroplateWarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, AeroplateWarning):
            sys.stderr.write(f"warning: {message}\n")
        else:
            previous(message, category, filename, lineno, file, line)
    return show


def _stopped() -> int:
    """Say why the run stopped (Ctrl-C or SIGTERM) and return the shell's exit code."""
    if _STATE.get("terminated"):
        sys.stderr.write("terminated (SIGTERM)\n")
        return 143
    sys.stderr.write("interrupted\n")
    return 130


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with the given arguments; returns the exit code (for tests and scripts)."""
    import signal
    import threading
    from .errors import AeroplateError
    try:
        limit_blas_threads()
    except AeroplateError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    command = typer.main.get_command(app)
    _STATE.update(quiet=False, debug=False, interrupted=False, terminated=False)
    if not (sys.argv[1:] if argv is None else argv):
        argv = ["--help"]  # no command: the help, not an error
    # Remember a Ctrl-C even where a library swallows the KeyboardInterrupt it raises (a
    # SIGINT ignored by the parent, as for a shell's background job, stays ignored).
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
    previous_term = signal.getsignal(signal.SIGTERM)
    if previous_term is signal.SIG_DFL and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _on_sigterm)
    unraisable = sys.unraisablehook
    sys.unraisablehook = _unraisable_stop(unraisable)
    import warnings
    shown = warnings.showwarning
    warnings.showwarning = _show_warning(shown)
    try:
        code = _dispatch(command, argv, AeroplateError)
    finally:
        warnings.showwarning = shown
        sys.unraisablehook = unraisable
        if previous is signal.default_int_handler:
            signal.signal(signal.SIGINT, previous)
        if previous_term is signal.SIG_DFL and \
                threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous_term)
    if _STATE["interrupted"] and code not in (130, 143):
        return _stopped()
    return code


def _bad_value(exc, argv) -> str | None:
    """The text given to the option a click usage error names, from the command line."""
    opts = getattr(getattr(exc, "param", None), "opts", None) or []
    argv = list(argv or [])
    if "--" in argv:  # what follows is not options
        argv = argv[:argv.index("--")]
    for i in range(len(argv) - 1, -1, -1):  # the last occurrence is the one used
        item = argv[i]
        for opt in opts:
            if item == opt and i + 1 < len(argv):
                return argv[i + 1]
            if opt.startswith("--") and item.startswith(opt + "="):
                return item[len(opt) + 1:]
    return None


def _dispatch(command, argv, AeroplateError) -> int:
    """Run the command; its exit status from the failure contract (:mod:`aeroplate.errors`):
    0 done, 1 a computation stopped, 2 bad input or usage, 69 the cluster unavailable,
    70 an internal error, 74 cannot read or write, 130 / 143 interrupted / terminated."""
    from .errors import (EXIT_INTERNAL, EXIT_IO, EXIT_STOPPED, EXIT_USAGE, StoppedError,
                         exit_status)
    try:
        # without standalone mode click returns the status of a typer.Exit (_outcome's 1)
        code = command.main(args=argv, prog_name="aeroplate", standalone_mode=False)
        if isinstance(code, int) and code:
            return _stopped() if code in (130, 143) else code
    except AeroplateError as exc:
        code = exit_status(exc)
        head = "stopped" if isinstance(exc, StoppedError) else "error"
        sys.stderr.write(f"{head}: {exc}\n")
        return code
    except KeyboardInterrupt:
        return _stopped()
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except OSError as exc:  # one no writer turned into a StorageError: still the disk's
        if _STATE["debug"]:
            raise
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"error: cannot read or write{where}: {exc.strerror or exc}\n")
        return EXIT_IO
    except Exception as exc:  # an unexpected error: one line unless --debug
        if _interrupted(exc):  # Ctrl-C inside compiled code surfaces as its SystemError
            return _stopped()
        # The click layer (typer vendors its own click): usage errors and Ctrl-C at a prompt.
        if type(exc).__name__ == "Abort":
            return _stopped()
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):  # usage error
            message = " ".join(exc.format_message().split())
            value = _bad_value(exc, sys.argv[1:] if argv is None else argv)
            if value is not None and repr(value) not in message:
                message += f"; got {value!r}"
            ctx = getattr(exc, "ctx", None)
            where = getattr(ctx, "command_path", None) or "aeroplate"
            sys.stderr.write(f"error: {message} (see '{where} --help')\n")
            return EXIT_USAGE
        if _STATE["debug"]:
            raise
        sys.stderr.write(f"internal error: {type(exc).__name__}: {exc} (a bug: please report "
                         "it; run with --debug for the traceback)\n")
        return EXIT_INTERNAL
    assert EXIT_STOPPED == 1  # a stopped result exits through typer.Exit(1) (_outcome)
    return 0


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt lies in the chain of causes of an exception."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def run() -> None:
    """Console entry point."""
    raise SystemExit(main())
