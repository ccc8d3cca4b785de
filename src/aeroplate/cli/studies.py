"""Commands for studies: the reference figures, parameter sweeps, measured campaigns."""

from __future__ import annotations

import sys
from typing import Optional

import typer

from .common import (app, _App, _case, CaseOption, emit, Flag, JsonOption, _outcome, Progress,
                     say, _table)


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
    from ..runtime import usable_cpus
    from ..studies.reproduce import check_workers, figure_names, reproduce as run
    from ..inputs import created_output_dir, output_dir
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
    from ..errors import InputError
    from ..sweeps import example_spec, load_spec, run_sweep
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
    from ..inputs import input_path
    spec = input_path(spec, "SPEC, the path of a sweep spec (TOML),")  # a file, never text
    load_spec(spec)  # a bad spec is refused before anything runs
    from ..inputs import output_dir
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
    from ..measured import synthesize_campaign
    from ..inputs import output_dir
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
    from ..measured import correlate_campaign
    from ..measured.campaign import load_campaign
    from ..studies.figures import study_case
    from ..inputs import output_dir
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


# ----------------------------------------------------------------------------- validation

@app.command()
def validation(out: Optional[str] = typer.Option(None, "--out", help="Output folder for "
                                                 "validation.md and the V-g figure."),
               quick: bool = Flag(False, "--quick", help="The case lattices and the ROM "
                                  "only (about a minute with the models cached); without "
                                  "it, also a finer lattice and the full-order model."),
               json_out: bool = JsonOption) -> None:
    """The validation suite: the default wing against its test, the lift slope against its
    grid limit and a lifting-surface formula, the AGARD 445.6 wing against the wind-tunnel
    test and the established codes (docs/validation.md)."""
    from ..inputs import created_output_dir, output_dir
    from ..validation import validation as run
    folder = None if out is None else created_output_dir(output_dir(out, "--out"), "--out")
    with Progress("validation") as progress:
        report = run(quick=quick, progress=progress)
    data = report.to_dict()
    if folder is not None:
        from ..plots.branches import plot_vg
        from ..storage import write_text
        from ..validation.table import markdown
        write_text(folder / "validation.md", markdown(report))
        data["table"] = str(folder / "validation.md")
        result = report.flutter.get("agard445-measured-modes-M0.499")
        if result is not None:
            path = folder / "agard445-vg-M0.499.png"
            plot_vg(result.branches, path)
            data["vg"] = str(path)
    if json_out:
        emit(data)
        return
    rows = [(r["name"], r["quantity"], f"{r['value']:.4g}", f"{r['reference']:.4g}",
             r["reference_kind"], f"{100 * r['relative_error']:+.1f} %",
             f"{100 * r['tolerance']:.1f} %", "yes" if r["passed"] else "NO")
            for r in data["cases"]]
    from .common import _table
    _table("Validation", ["case", "quantity", "value", "reference", "kind", "error",
                          "tolerance", "passed"], rows)
    say(f"{data['passed']} of {data['total']} rows within their tolerance")
    for note in data["notes"]:
        say(f"note: {note}")
