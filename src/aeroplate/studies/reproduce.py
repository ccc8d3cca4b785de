"""Run reference figures into a folder: PNG + NetCDF per figure and ``summary.md``.

Every file is written atomically (a temporary name, then a rename), so an
interrupted run leaves only complete files.  A figure whose PNG and NetCDF are
there and whose NetCDF records the same case, settings and package version is
skipped (``force=True`` recomputes), so an interrupted run resumes where it
stopped.  The summary carries the package version and the case TOML.

With ``workers`` > 1 the figures are shared between this process and worker processes
(started by spawn, each computing whole figures, those drawn from the same runs
together); every figure is computed by the same function on the same inputs, so the
files do not depend on the number of workers.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..runtime import STAGE_MIN_S, reporting_stages, sigint_ignored
from .._locks import exclusive_lock
from .._version import __version__
from ..case import Case
from ..errors import CaseError
from ..plots.base import save
from ..storage import atomic_temporaries, write_netcdf, write_text
from .figures import (EXCLUDING, FIGURES, GUST_DEG, PUBLISHED_CONFIGURATION, SHARED_RUNS,
                      StudySettings, study_system)
from ..runtime import blas_limited


@dataclass(frozen=True)
class Reproduction:
    """What a reproduction wrote.

    Attributes
    ----------
    out : the folder
    figures : the names run or found complete, in order
    timings_s : seconds per figure (0 for a skipped one; with workers, figures overlap,
        so these add up to more than the wall time); skipped : found complete
    configuration : which configuration ran
    rows : the summary rows
    elapsed_s : wall time of the whole run, s
    workers : processes that computed figures
        (1 when the workers could not start or died before computing any)
    """

    out: Path
    figures: tuple[str, ...]
    timings_s: dict
    skipped: tuple[str, ...]
    configuration: str
    rows: tuple
    elapsed_s: float = float("nan")
    workers: int = 1

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate reproduce --json``)."""
        return {"out": str(self.out), "figures": list(self.figures),
                "timings_s": dict(self.timings_s), "skipped": list(self.skipped),
                "configuration": self.configuration, "summary": str(self.out / "summary.md"),
                "package_version": __version__, "elapsed_s": self.elapsed_s,
                "workers": self.workers}


LOCK_NAME = ".aeroplate-reproduce.lock"
"""The lock file in an output folder, held by the run writing it."""


def figure_names(figures) -> list[str]:
    """The figures asked for (``all`` or none: every one), checked against the table.

    Names are matched in any case and may be separated by commas (``F2,F5`` as the other
    commands take lists) or spaces within one argument (``"F2 F5"``, a quoted shell
    variable); a figure named twice runs once, at its first place.  An empty name (``""``,
    ``F2,,F5``) is refused.
    """
    given = [word for f in (figures or ()) for part in str(f).split(",")
             for word in (part.split() or [""])]
    if not given or any(g.lower() == "all" for g in given):
        return list(FIGURES)
    by_upper = {name.upper(): name for name in FIGURES}
    bad = [g for g in given if g.upper() not in by_upper]
    if bad:
        raise CaseError(f"unknown figure(s) {bad}; expected some of {', '.join(FIGURES)} or all")
    return list(dict.fromkeys(by_upper[g.upper()] for g in given))


def _complete(out: Path, name: str, settings: StudySettings) -> tuple | None:
    """The summary rows of a figure already complete in ``out`` for these settings, or None."""
    nc, png = out / f"{name}.nc", out / f"{name}.png"
    if not (nc.is_file() and png.is_file()):
        return None
    try:
        import xarray as xr
        with xr.open_dataset(nc, engine="h5netcdf") as ds:
            a = dict(ds.attrs)
    except (OSError, ValueError):
        return None
    if (a.get("case_toml") != settings.case_toml or a.get("package_version") != __version__
            or a.get("configuration") != settings.configuration
            or int(a.get("quick", -1)) != int(settings.quick)):
        return None
    rows = a.get("summary_rows", "")
    return tuple(tuple(r.split(" | ", 2)) for r in rows.split("\n") if r)


UNGUSTED = ("F2", "F2L")
"""The figures without a gust (flutter boundaries, the free response's limit cycles)."""


def stamp(settings: StudySettings, gusted: bool = True) -> str:
    """The line under every reproduced figure: package version, configuration, quick or
    full, and the gust amplitude (deg) where the figure has a gust, so that an image taken
    out of its folder still says what produced it."""
    config = ("published configuration (the case as given)"
              if settings.configuration == PUBLISHED_CONFIGURATION else
              f"study configuration (element-centre loads, ROM rule '{EXCLUDING}')")
    run = "QUICK run (coarse steps, short runs)" if settings.quick else "full run"
    gust = f"; gust {GUST_DEG:g} deg" if gusted else "; no gust"
    return f"aeroplate {__version__} reproduce: {config}; {run}{gust}"


def _stamped(fig, settings: StudySettings, name: str = ""):
    """Write :func:`stamp` below the figure's content (the saved image grows to hold it)."""
    fig.text(0.5, 0.0, stamp(settings, gusted=name not in UNGUSTED), ha="center", va="top",
             fontsize=7, color="0.3")
    return fig


def _write_figure(folder: Path, name: str, fig, settings: StudySettings) -> None:
    """Write NAME.png (stamped with its inputs: :func:`stamp`), then NAME.nc, whose inputs
    mark the pair complete (``_complete``).

    An older NAME.nc goes first: a run stopped between the two files must not leave the
    new image beside a NetCDF whose inputs (perhaps other inputs than the image's) would
    mark the pair complete.
    """
    (folder / f"{name}.nc").unlink(missing_ok=True)
    image = _stamped(fig.figure, settings, name)
    save(image, folder / f"{name}.png", bbox_inches="tight")  # atomic, as every writer
    write_netcdf(folder / f"{name}.nc", fig.data)


_computing: list = []  # [(folder, names)] while a worker computes: left unfinished if
# its parent dies (see _exit_with_parent)


def _on_stderr(text: str) -> None:
    """A worker process's progress line, on the stderr it shares with the command line."""
    import sys
    sys.stderr.write(f"reproduce: {text} (worker)\n")
    sys.stderr.flush()


def _figure_stages(name: str, note):
    """A stage reporter for figure ``name``: ``note("NAME: stage: T s")`` for every stage
    of at least STAGE_MIN_S."""
    def tell(stage_name: str, seconds: float) -> None:
        if seconds >= STAGE_MIN_S:
            note(f"{name}: {stage_name}: {seconds:.1f} s")
    return tell


def _compute(settings: StudySettings, names, folder: str, report=None) -> list:
    """Compute and write the figures ``names`` in order: [(name, rows, seconds)].

    ``report``: a callable ``note(text)`` (this process's progress line, or in a worker
    :func:`_on_stderr`) told each figure's stages (the model builds, F3's steppings and
    curves) as they end, named for the figure; None: not told."""
    import contextlib

    out = []
    _computing[:] = [(folder, tuple(names))]
    try:
        for name in names:
            t0 = time.perf_counter()
            with (reporting_stages(_figure_stages(name, report)) if report is not None
                  else contextlib.nullcontext()):
                fig = FIGURES[name](settings)
            fig.data.attrs["summary_rows"] = "\n".join(" | ".join(r) for r in fig.rows)
            _write_figure(Path(folder), name, fig, settings)
            out.append((name, tuple(fig.rows), time.perf_counter() - t0))
    finally:
        _computing.clear()
    return out


def _groups(names) -> list[tuple[str, ...]]:
    """The figures to compute as units of work: those drawn from the same runs together,
    the others alone; in the order asked for."""
    groups, seen = [], set()
    for name in names:
        if name in seen:
            continue
        shared = next((g for g in SHARED_RUNS if name in g), (name,))
        group = tuple(n for n in shared if n in names)
        groups.append(group)
        seen.update(group)
    return groups


def check_workers(workers, name: str = "workers") -> int:
    """The number of processes for :func:`reproduce`, checked: an integer in [1, 64]."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 64:
        raise CaseError(f"{name} must be an integer within [1, 64]; got {workers!r}")
    return workers


@blas_limited
def reproduce(case: Case, figures, out: str | Path, quick: bool = False,
              as_published: bool = False, force: bool = False,
              progress: Callable | None = None, workers: int = 1) -> Reproduction:
    """Run the named figures (or all) into ``out``; writes summary.md.

    ``progress(i, n, label)`` is called before each figure this process computes and, as
    they come back, for the workers' figures (then from a thread of this process that
    waits for them; the calls never overlap).  ``workers`` > 1
    computes figures in that many processes in all (this one and ``workers - 1`` started by
    spawn: call it under ``if __name__ == "__main__":`` in a script); this process takes
    F3, the longest, first and then the figures no worker has started.  A figure that
    fails stops the run with its error once the running figures are written; a worker
    that dies has its figures computed here, and so do all figures if the workers cannot
    start (e.g. in a daemonic process); Ctrl-C terminates the workers, leaving only
    complete files.  One run writes a folder at a time: while another live process holds
    the lock file :data:`LOCK_NAME` in ``out``, a CaseError names it; holding the lock,
    the run first removes the temporaries a killed run left there.
    """
    names = figure_names(figures)
    n_proc = check_workers(workers)
    settings = StudySettings.of(case, quick, as_published)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    # one run writes a folder at a time; under the lock, what a killed run left half-written
    # (a worker's or this process's temporary files) is a dead run's and goes
    with exclusive_lock(folder / LOCK_NAME, f"cannot take the lock of --out {str(folder)!r}",
                        f"--out {str(folder)!r} is being written by another reproduce run "
                        "({holder}); wait for it to end or stop it, or choose another --out"):
        _remove_partial(folder, [*FIGURES, "summary"])
        return _reproduce_in(folder, names, settings, n_proc, force, progress)


def _reproduce_in(folder: Path, names, settings: StudySettings, n_proc: int, force: bool,
                  progress) -> Reproduction:
    """:func:`reproduce`'s run, in its locked folder."""
    quick = settings.quick
    t_start = time.perf_counter()
    study_system(settings.case_toml)  # built (and cached on disk) before any worker starts
    done_rows, timings, skipped = {}, {}, []
    todo = []
    for name in names:
        done = None if force else _complete(folder, name, settings)
        if done is None:
            todo.append(name)
        else:
            done_rows[name], timings[name] = list(done), 0.0
            skipped.append(name)
    groups = _groups(todo)
    n_proc = max(1, min(n_proc, len(groups)))
    if n_proc > 1 and "F3" in todo:  # the longest figure starts at once, here
        groups.sort(key=lambda g: g != ("F3",))
    count = [len(skipped)]
    telling = threading.Lock()  # the workers' figures are told from the threads awaiting them

    def record(results):
        with telling:
            for name, rows, seconds in results:
                done_rows[name], timings[name] = list(rows), seconds
                count[0] += 1

    telling_stages = progress is not None and getattr(progress, "enabled", True)

    def here(group):  # compute a group in this process, telling each figure as it starts
        for name in group:
            if progress is not None:
                with telling:
                    progress(count[0], len(names), name)
            record(_compute(settings, (name,), str(folder),
                            getattr(progress, "note", None) if telling_stages else None))

    by_workers = []

    def came_back(group, results):  # a group a worker computed, told as it comes back
        by_workers.append(group)
        record(results)
        if progress is not None:
            with telling:
                progress(count[0], len(names), ", ".join(group) + " (done by the worker)")

    if n_proc == 1:
        for group in groups:
            here(group)
    else:
        import functools
        _run_on_workers(settings, groups, folder, n_proc, here, came_back,
                        functools.partial(_compute, report=_on_stderr) if telling_stages else None)
        if not by_workers:  # the workers could not start or died: all computed here
            n_proc = 1
    rows = [r for name in names for r in done_rows[name]]
    timings = {name: timings[name] for name in names}
    if progress is not None:
        progress(len(names), len(names), "summary")
    system = study_system(settings.case_toml)
    c = settings.case
    lines = ["# aeroplate reference studies", "",
             f"Package version {__version__}. Configuration: {settings.configuration}.", "",
             f"Aerodynamics: {system.aero.describe()}; structure: condensation "
             f"'{c.modes.condensation}'"
             + (" (10 in-plane modes: the reference work's model, not a converged von Karman "
                "plate)" if c.modes.condensation == "inplane-modes" else "") + ".",
             f"Grid: lattice km = {c.lattice.chordwise_elements}, not grid-converged; "
             f"{'quick (coarse steps, short runs)' if quick else 'full'} run. Gust 0.75 deg.", "",
             "| figure | case | headline |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {r} |" for a, b, r in rows]
    # the folder's other figures: a run of some figures must not hide the rest
    earlier = {name: _complete(folder, name, settings) for name in FIGURES if name not in names}
    same = [name for name, r in earlier.items() if r is not None]
    other = [name for name, r in earlier.items()
             if r is None and (folder / f"{name}.nc").is_file()]
    if same:
        lines += ["", "Also complete in this folder, from an earlier run with the same "
                  "inputs:", "", "| figure | case | headline |", "|---|---|---|"]
        lines += [f"| {a} | {b} | {r} |" for name in same for a, b, r in earlier[name]]
    if other:
        lines += ["", f"Also in this folder, from a run with other inputs (case, configuration, "
                  f"--quick or version; not listed): {', '.join(other)}."]
    lines += ["", "| figure | seconds |", "|---|---|"]
    was_complete = "- (complete from an earlier run, skipped)"
    lines += [f"| {f} | {was_complete if f in skipped else f'{t:.1f}'} |"
              for f, t in timings.items()]
    lines += ["", "The case that ran:", "", "```toml", settings.case_toml.rstrip(), "```"]
    write_text(folder / "summary.md", "\n".join(lines) + "\n")
    return Reproduction(folder, tuple(names), timings, tuple(skipped), settings.configuration,
                        tuple(rows), time.perf_counter() - t_start, n_proc)


def _worker_start() -> None:
    """Worker start-up: Ctrl-C is the parent's to handle (it stops the workers), and the
    worker ends with its parent (:func:`_exit_with_parent`)."""
    import multiprocessing
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with_parent, args=(parent.sentinel,),
                         daemon=True).start()


def _exit_with_parent(sentinel) -> None:
    """Wait for the parent's end; then remove what this worker was writing and exit.

    A parent killed by SIGKILL, SIGTERM or the out-of-memory killer cannot stop its
    workers; a worker would otherwise finish its figure, write it for nobody, and then
    wait forever on its task queue (it holds that queue's write end itself), keeping its
    memory.  A normal end or Ctrl-C stops the workers before the parent ends.
    """
    from multiprocessing.connection import wait
    wait([sentinel])
    for folder, names in list(_computing):
        _remove_partial(Path(folder), names)
    os._exit(1)


def _start_workers(pool, n: int) -> None:
    """Start the pool's ``n`` processes now, from this thread, with Ctrl-C ignored.

    A spawned process inherits an ignored SIGINT (:func:`aeroplate.runtime.sigint_ignored`),
    so a Ctrl-C during its start-up (before the pool's initializer runs) cannot kill it
    with a traceback.  (From a thread other than the main one the signal handler cannot
    change; the initializer alone covers that case.)
    """
    with sigint_ignored():
        for _ in range(n):  # each submit to a pool without idle processes starts one
            pool.submit(int)


def _stop_workers(pool) -> None:
    """Terminate the pool's processes now (their running figures are dropped)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()


def _remove_partial(folder: Path, names) -> None:
    """Remove the temporary files a terminated worker left while writing ``names`` (figure
    names: NAME.png and NAME.nc; ``summary``: summary.md), and no other file."""
    for name in names:
        for suffix in (".md",) if name == "summary" else (".png", ".nc"):
            for path in atomic_temporaries(Path(folder) / f"{name}{suffix}"):
                path.unlink(missing_ok=True)


def _run_on_workers(settings, groups, folder, n_proc, here, came_back, compute=None):
    """Compute ``groups`` here and on ``n_proc - 1`` spawned processes.

    One feeder thread per worker takes the next group not started, submits it and waits
    for it (never submitting from a future's callback).  This process starts with the
    first group, then takes the rest the same way.  A worker that dies puts its group
    back, to be computed here; a figure that fails anywhere stops the taking of new
    groups.  On Ctrl-C the workers are terminated and what they were writing is removed.

    ``here(group)`` computes a group in this process; ``came_back(group, results)`` takes
    a worker's as soon as it is back, called from that worker's feeder thread (so
    possibly while ``here`` runs, and from two feeders at once with more workers); and
    ``compute(settings, names, folder) -> [(name, rows, seconds)]`` is what the workers
    run: ``_compute`` unless given (a module-level function: the workers import it).
    """
    import multiprocessing
    import queue
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    compute = _compute if compute is None else compute

    pending = deque(groups[1:])
    lock = threading.Lock()
    failed = threading.Event()
    finished = queue.Queue()      # (group, results or the exception raised)
    running = {}                  # feeder -> the group on its worker
    pool = ProcessPoolExecutor(max_workers=n_proc - 1, initializer=_worker_start,
                               mp_context=multiprocessing.get_context("spawn"))

    def take():
        with lock:
            return None if failed.is_set() or not pending else pending.popleft()

    def feeder(k):
        while (group := take()) is not None:
            running[k] = group
            try:
                try:
                    future = pool.submit(compute, settings, group, str(folder))
                except RuntimeError:  # a broken or shut-down pool
                    with lock:
                        pending.appendleft(group)  # computed here, unless the run stops
                    return
                try:
                    results = future.result()
                except BrokenProcessPool:  # the worker died
                    _remove_partial(folder, group)
                    with lock:
                        pending.appendleft(group)
                    return
                except BaseException as exc:  # noqa: BLE001 - a figure failed there
                    failed.set()
                    finished.put((group, exc))
                    return
            finally:
                running.pop(k, None)
            try:
                came_back(group, results)
            except BaseException as exc:  # noqa: BLE001 - raised here, at the end
                failed.set()
                finished.put((group, exc))
                return

    errors = []

    def report():  # the errors of the workers' groups
        while True:
            try:
                errors.append(finished.get_nowait()[1])
            except queue.Empty:
                return

    feeders = [threading.Thread(target=feeder, args=(k,), daemon=True)
               for k in range(n_proc - 1)]
    try:
        try:
            _start_workers(pool, n_proc - 1)
        except Exception:  # noqa: BLE001 - e.g. no child processes allowed: all here
            failed.set()
            for group in groups:
                here(group)
            return
        for t in feeders:
            t.start()
        group = groups[0]
        while group is not None:
            here(group)
            report()
            group = take()
        for t in feeders:
            t.join()
        report()
        while (group := take()) is not None:  # put back by a worker that died
            here(group)
        if errors:
            raise errors[0]
    except KeyboardInterrupt:
        failed.set()
        stale = [name for g in list(running.values()) for name in g]
        _stop_workers(pool)
        for t in feeders:
            if t.ident is not None:
                t.join()
        _remove_partial(folder, stale)
        raise
    finally:
        failed.set()  # after an error here: no new groups; the running ones are written
        pool.shutdown(wait=True, cancel_futures=True)
        for t in feeders:
            if t.ident is not None:
                t.join()
