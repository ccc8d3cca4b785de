"""The reference studies on several processes: the same files as on one, a worker that is
killed has its figures computed by the parent, and Ctrl-C leaves only complete files."""

from __future__ import annotations

import filecmp
import functools
import multiprocessing
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from aeroplate import Case
from aeroplate.errors import CaseError
from aeroplate.studies.reproduce import LOCK_NAME, _run_on_workers, figure_names, reproduce

# F4 alone, the F7/F8 pair and the F9/F10 pair (each pair drawn from one set of runs): with
# two processes the parent starts with F4 and a spawned worker takes a pair at a time.
# Quick runs: about 2 s of figures and 2 s of start-up.
NAMES = ["F4", "F7", "F8", "F9", "F10"]


def data(folder: Path, name: str) -> dict:
    import xarray as xr
    with xr.open_dataset(folder / f"{name}.nc", engine="h5netcdf") as ds:
        return {k: ds[k].values.copy() for k in ds.variables}, dict(ds.attrs)


@pytest.fixture(scope="module")
def one_process(default_model, tmp_path_factory):
    out = tmp_path_factory.mktemp("one")
    return out, reproduce(Case.default(), NAMES, out, quick=True, workers=1)


def assert_same_figures(a: Path, b: Path, names):
    for name in names:
        (va, aa), (vb, ab) = data(a, name), data(b, name)
        assert va.keys() == vb.keys()
        for k in va:
            np.testing.assert_array_equal(va[k], vb[k], err_msg=f"{name}: {k}")
        assert aa == ab, name  # provenance and summary rows included
        assert filecmp.cmp(a / f"{name}.png", b / f"{name}.png", shallow=False), name


def test_two_processes_write_what_one_writes(one_process, tmp_path):
    ref_dir, ref = one_process
    res = reproduce(Case.default(), NAMES, tmp_path, quick=True, workers=2)
    assert res.workers == 2 and ref.workers == 1
    assert res.rows == ref.rows and res.figures == ref.figures
    assert_same_figures(ref_dir, tmp_path, NAMES)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"{n}.{e}" for n in NAMES for e in ("nc", "png")] + ["summary.md", LOCK_NAME])
    assert res.to_dict()["elapsed_s"] > 0 and res.to_dict()["workers"] == 2


def test_a_killed_worker_has_its_figures_computed_here(one_process, tmp_path):
    # SIGKILL the spawned worker as soon as it exists, while both pairs are still to do:
    # the one it was given comes back as a broken pool, the other was never given; the
    # parent computes both, and the files are the same.
    ref_dir, ref = one_process
    before = {p.pid for p in multiprocessing.active_children()}
    killed = []

    def kill_the_worker():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            for p in multiprocessing.active_children():
                if p.pid not in before:
                    os.kill(p.pid, signal.SIGKILL)
                    killed.append(p.pid)
                    break
            time.sleep(0.005)

    killer = threading.Thread(target=kill_the_worker)
    killer.start()
    res = reproduce(Case.default(), NAMES, tmp_path, quick=True, workers=2)
    killer.join()
    assert killed, "no worker process was started"
    assert res.workers == 1  # the parent computed every figure
    assert res.rows == ref.rows
    assert_same_figures(ref_dir, tmp_path, NAMES)
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def _stop_a_two_process_run(start, out, signum, to_group=True, options=()):
    """Start ``reproduce F3 F4 --quick --workers 2`` (the parent computing F3, the worker
    F4) with the code ``start``, in a session of its own so the test runner is not hit;
    once F3 is under way send ``signum`` to the process group (or to the command alone).
    Returns (exit code, stdout, stderr, the folder's file names)."""
    proc = subprocess.Popen([sys.executable, "-c", start, "reproduce", "F3", "F4", "--quick",
                             "--workers", "2", "--out", str(out), *options],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    seen = ""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        seen += line
        if "reproduce: 0/2 F3" in line or not line:
            break
    time.sleep(1.0)
    (os.killpg if to_group else os.kill)(proc.pid, signum)
    stdout, err = proc.communicate(timeout=120)
    return proc.returncode, stdout, seen + err, sorted(p.name for p in Path(out).iterdir())


def test_ctrl_c_on_two_processes_leaves_only_complete_files(default_model, tmp_path):
    # As a terminal's Ctrl-C does: SIGINT to the whole process group.
    start = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
             "from aeroplate.cli import run; run()")
    code, _, err, names = _stop_a_two_process_run(start, tmp_path, signal.SIGINT)
    assert code == 130, (code, err)
    assert "interrupted" in err and "Traceback" not in err
    assert not [n for n in names if ".tmp" in n], names
    assert "F3.nc" not in names  # interrupted during F3


def test_sigterm_stops_a_run_as_ctrl_c_does(default_model, tmp_path):
    # kill, or a batch system's time limit, sends SIGTERM, to the command alone or to its
    # whole job: the run had died by the signal (exit -15), the multiprocessing resource
    # tracker warning of leaked semaphores.  It now stops as for Ctrl-C: workers stopped,
    # partial files removed, "terminated (SIGTERM)", exit 143 (128 + 15, as a shell gives),
    # and nothing on stdout under --json.
    start = "import sys; from aeroplate.cli import main; sys.exit(main(sys.argv[1:]))"
    for to_group in (False, True):
        code, stdout, err, names = _stop_a_two_process_run(
            start, tmp_path / f"group_{to_group}", signal.SIGTERM, to_group, ["--json"])
        assert code == 143, (to_group, code, err)
        assert "terminated (SIGTERM)" in err and "Traceback" not in err, err
        assert "leaked" not in err and stdout == "", (err, stdout)
        assert not [n for n in names if ".tmp" in n] and "F3.nc" not in names, names


def test_one_run_writes_a_folder_and_clears_what_a_killed_run_left(default_model, tmp_path):
    # Two runs into one folder would overwrite each other's figures and summary; and a run
    # killed while writing left hidden temporary files that no later run removed.  The
    # folder's lock refuses the second run, naming --out and the holder; under the lock the
    # temporaries of a dead run go.  (A real second process holds the lock, as another run
    # would; flock locks belong to an open file, so a second open here is refused too.)
    import tempfile

    from aeroplate._locks import exclusive_lock
    stale = [Path(tempfile.mkstemp(dir=tmp_path, prefix=f".{stem}.", suffix=f".tmp{ext}")[1])
             for stem, ext in (("F10", ".png"), ("F2", ".nc"), ("summary", ".md"))]
    for p in stale:  # the names write_atomically gives its temporaries
        p.write_text("left by a killed run")
    # the user's files, also those that look like a temporary but are not write_atomically's
    keep = [tmp_path / n for n in ("notes.txt", ".F2.notes.tmp.txt", ".F10.notebook.tmp.txt",
                                   ".F10.x1y2.tmp.png", ".summary.md.tmp")]
    for p in keep:
        p.write_text("the user's")
    code = ("import sys, time; from aeroplate._locks import exclusive_lock\n"
            "with exclusive_lock(sys.argv[1], 'cannot', 'busy'):\n"
            "    print('held', flush=True); time.sleep(60)\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / LOCK_NAME)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(CaseError, match=r"--out .* is being written by another reproduce "
                                            r"run \(pid \d+ on .*\)"):
            reproduce(Case.default(), ["F10"], tmp_path, quick=True)
        assert all(p.exists() for p in stale)  # nothing touched without the lock
    finally:
        holder.kill()
        holder.wait()
    reproduce(Case.default(), ["F10"], tmp_path, quick=True)
    assert not any(p.exists() for p in stale)
    assert all(p.read_text() == "the user's" for p in keep)
    assert (tmp_path / "F10.nc").is_file()
    with exclusive_lock(tmp_path / LOCK_NAME, "cannot", "busy"):  # released by the run
        pass


def test_f4_without_a_gust_says_whether_the_static_state_holds(one_process):
    # Without a gust the march starts at the static state; an unstable system departs from
    # it growing from round-off, too small for w_rms/h (0.0000) to show.  The rule, on
    # w = w0 + eps exp(sigma t) sin(2 pi 50 t) over 4 s: the largest departure in the last
    # quarter against the first half is exp(sigma T / 2) = e^3 to within the one cycle
    # (0.02 s, 3 %) by which a sampled peak can fall short of the envelope.
    from aeroplate.studies.figures import _at_rest_or_growing
    t = np.arange(0.0, 4.0, 1e-3)
    grow = 1.0 + 1e-9 * np.exp(1.5 * t) * np.sin(2 * np.pi * 50 * t)
    text = _at_rest_or_growing(grow, 1.0)
    ratio = float(re.search(r"growing x([\d.]+)", text).group(1))
    assert ratio == pytest.approx(np.exp(3.0), rel=0.05) and "unstable here" in text
    rest = 1.0 + 1e-9 * np.sin(2 * np.pi * 50 * t)  # a bounded residual
    assert _at_rest_or_growing(rest, 1.0).startswith("; at rest at the static state")
    # the quick F4 of the study configuration: the verdict is that of the linear stability
    # at 30 m/s, 1 deg (eigenvalues of the step, an independent computation)
    _, ref = one_process
    row = next(r for r in ref.rows if r[0] == "F4" and "gust 0 Hz" in r[1])[2]
    from aeroplate import build
    from aeroplate.studies.figures import StudySettings
    stable = build(StudySettings.of(Case.default(), True).case).stability(30.0, 1.0).stable
    assert ("at rest at the static state" in row) == stable, row
    assert ("unstable here" in row) == (not stable), row


def test_f4s_no_gust_verdict_on_histories_that_are_empty_or_not_finite():
    # A history that turned NaN (a march that blew up) had read "at rest at the static
    # state (largest departure nan h)", NaN failing the growth test; an empty one raised
    # IndexError.
    from aeroplate.studies.figures import _at_rest_or_growing
    w = np.full(400, 1e-3)
    w[300:] = np.nan
    text = _at_rest_or_growing(w, 1e-3)
    assert "at rest" not in text and "not finite (from sample 300 on)" in text, text
    assert "unstable here" in text
    w[300:] = np.inf
    assert "at rest" not in _at_rest_or_growing(w, 1e-3)
    assert _at_rest_or_growing(np.array([]), 1e-3) == "; no history"
    assert _at_rest_or_growing(np.array([2e-3]), 1e-3).startswith("; at rest")


@pytest.mark.slow
def test_f2_does_not_headline_the_high_mode_branch_the_finer_lattice_removes(default_model):
    # docs/limits.md section 1: in the study configuration a mode-7 branch (about 130 Hz)
    # has onsets in 28-39 m/s at alpha0 = 0.2-0.6 deg and is gone on the lattice twice as
    # fine.  F2 classified without that check and headlined it as the first physical onset
    # (28.8 m/s, 129.3 Hz at 0.5 deg); the modes 1-3 onset at 0 deg, 38.69 m/s (the
    # published-work comparison of docs/limits.md), stays physical.
    import aeroplate.studies.figures as fg
    fig = fg.figure_f2(fg.StudySettings.of(Case.default(), quick=True))
    rows = {case: text for _, case, text in fig.rows}
    assert rows["alpha0 = 0 deg"].startswith("first physical onset 38.7 m/s 22.8 Hz")
    half = rows["alpha0 = 0.5 deg"]
    assert half.startswith("first physical onset none in 5-45 m/s"), half
    assert "artifact onsets 28.8 m/s" in half, half


def test_a_run_of_some_figures_keeps_the_others_in_the_summary(one_process, tmp_path):
    # Running F4 into a folder that already holds F7 and F8 (same inputs) must not drop
    # their headlines from summary.md; a figure from other inputs is named, not listed.
    import shutil

    ref_dir, ref = one_process
    for name in ("F7", "F8"):
        for ext in ("nc", "png"):
            shutil.copy(ref_dir / f"{name}.{ext}", tmp_path / f"{name}.{ext}")
    shutil.copy(ref_dir / "F9.nc", tmp_path / "F9.nc")
    shutil.copy(ref_dir / "F9.png", tmp_path / "F9.png")
    res = reproduce(Case.default(), ["F4"], tmp_path, quick=False, workers=1)  # F4 full
    summary = (tmp_path / "summary.md").read_text()
    assert res.rows and all(f"| {a} | {b} | {r} |" in summary for a, b, r in res.rows)
    assert "F9" not in "".join(r[0] for r in res.rows)
    quick_rows = [r for r in ref.rows if r[0] in ("F7", "F8", "F9")]
    assert quick_rows
    for a, b, r in quick_rows:  # quick-run rows: other inputs than this full run
        assert f"| {a} | {b} | {r} |" not in summary
    assert "from a run with other inputs" in summary and "F7, F8, F9" in summary
    again = reproduce(Case.default(), ["F7"], tmp_path, quick=True, workers=1)
    summary = (tmp_path / "summary.md").read_text()
    assert again.skipped == ("F7",)
    assert "| F7 | - (complete from an earlier run, skipped) |" in summary  # not 0.0 s
    for a, b, r in [r for r in ref.rows if r[0] in ("F8", "F9")]:  # same inputs: listed
        assert f"| {a} | {b} | {r} |" in summary
    assert "Also complete in this folder, from an earlier run with the same inputs" in summary
    assert "F4" in summary.split("from a run with other inputs")[1]


def stub_compute(mode, names, folder):
    """A stand-in for the figures: in a worker it dies or fails on C as ``mode`` says."""
    if multiprocessing.parent_process() is not None:
        if mode == "die":
            os._exit(1)
        if mode == "hang":  # half-way through writing its figures, for minutes
            from aeroplate.studies import reproduce as module
            getattr(module, "_computing", [])[:] = [(folder, tuple(names))]  # as _compute
            for n in names:  # a name as write_atomically gives it
                (Path(folder) / f".{n}.half0000.tmp.png").write_bytes(b"half")
            (Path(folder) / "worker.pid").write_text(str(os.getpid()))
            time.sleep(300)
        if mode == "fail" and "C" in names:
            raise CaseError("figure C failed")
    else:
        time.sleep(0.3)  # the parent is slow: the workers take B and C first
    return [(n, (("row", n),), 0.0) for n in names]


@pytest.mark.parametrize("mode", ["ok", "die", "fail"])
def test_every_group_is_computed_once_or_the_run_stops(mode, tmp_path):
    # The scheduling alone, on two real spawned workers: every group once (here or on a
    # worker, also when the workers die with groups still to give out), or, when a figure
    # fails on a worker, its error, with no group started after it.
    groups = [("A",), ("B",), ("C",), ("D", "E"), ("F",), ("G",)]
    done = []

    def here(group):
        done.extend(name for name, _, _ in stub_compute(mode, group, str(tmp_path)))

    def came_back(group, results):
        done.extend(name for name, _, _ in results)

    run = functools.partial(_run_on_workers, mode, groups, tmp_path, 3, here, came_back,
                            compute=stub_compute)
    if mode == "fail":
        with pytest.raises(CaseError, match="figure C failed"):
            run()
        assert "C" not in done and len(done) == len(set(done))
    else:
        run()
        assert sorted(done) == list("ABCDEFG")


def test_a_worker_ends_with_its_killed_parent(tmp_path):
    # SIGKILL (or the out-of-memory killer) ends the parent without a word to its worker;
    # the worker must not live on: it removes what it was writing and exits at once.
    start = ("import sys, time; sys.path.insert(0, sys.argv[1]); "
             "from test_reproduce import stub_compute; "
             "from aeroplate.studies.reproduce import _run_on_workers; "
             "_run_on_workers('hang', [('A',), ('B',)], sys.argv[2], 2, "
             "lambda g: time.sleep(300), lambda g, r: None, compute=stub_compute)")
    parent = subprocess.Popen([sys.executable, "-c", start, str(Path(__file__).parent),
                               str(tmp_path)], start_new_session=True)
    pid_file = tmp_path / "worker.pid"

    def alive(pid):  # a zombie (exited, not yet reaped) is not alive
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
        except FileNotFoundError:
            return False

    worker = None
    try:
        deadline = time.monotonic() + 60
        while not pid_file.exists() and time.monotonic() < deadline and parent.poll() is None:
            time.sleep(0.05)
        assert pid_file.exists(), "the worker did not start"
        worker = int(pid_file.read_text())
        assert (tmp_path / ".B.half0000.tmp.png").exists()
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 20
        while alive(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(worker), "the worker outlived its parent"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if worker is not None and alive(worker):
            os.kill(worker, signal.SIGKILL)
    assert not [p.name for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_a_workers_figures_are_told_while_this_process_still_computes(tmp_path):
    # The worker's groups are reported as they come back, not only between this process's
    # own: the first group here waits (up to 60 s) for the first report.
    reported = threading.Event()
    told_during_here = []

    def here(group):
        if group == ("A",):
            told_during_here.append(reported.wait(60.0))

    def came_back(group, results):
        assert [name for name, _, _ in results] == list(group)
        reported.set()

    _run_on_workers("ok", [("A",), ("B",)], tmp_path, 2, here, came_back,
                    compute=stub_compute)
    assert told_during_here == [True]


def test_workers_that_cannot_start_leave_every_group_to_this_process(tmp_path, monkeypatch):
    # e.g. inside a daemonic process, where children are not allowed
    from aeroplate.studies import reproduce as module

    def refuse(pool, n):
        raise AssertionError("daemonic processes are not allowed to have children")

    monkeypatch.setattr(module, "_start_workers", refuse)
    groups = [("A",), ("B",), ("C",)]
    done = []
    _run_on_workers("ok", groups, tmp_path, 2, lambda g: done.extend(g),
                    lambda g, r: pytest.fail("no worker ran"), compute=stub_compute)
    assert done == ["A", "B", "C"]


@pytest.fixture(scope="module")
def figure_sets(one_process):
    """{figure: its dataset} of the quick run's F4, F7-F10 files and F5, F6 (computed)."""
    import xarray as xr

    from aeroplate.studies.figures import FIGURES, StudySettings
    ref_dir, _ = one_process
    sets = {name: xr.open_dataset(ref_dir / f"{name}.nc", engine="h5netcdf").load()
            for name in NAMES}
    settings = StudySettings.of(Case.default(), quick=True)
    sets.update({name: FIGURES[name](settings).data for name in ("F5", "F6")})
    return sets


def test_every_number_in_the_figures_data_has_units(figure_sets):
    # F3's frequencies and speeds, F4's tip histories, F6's velocities, F10's frequencies
    # and every alpha0 coordinate had none; the ratios to h say so ("1" and a long name).
    sets = figure_sets
    missing = [f"{name}: {v}" for name, ds in sets.items() for v in ds.variables
               if ds[v].dtype.kind == "f" and not ds[v].attrs.get("units")]
    assert not missing, missing
    assert sets["F4"]["tip_deflection_10hz"].attrs["units"] == "m"
    assert sets["F4"]["time"].attrs["units"] == "s"
    assert sets["F6"]["rms_velocity"].attrs["units"] == "m/s"
    assert sets["F9"]["alpha0_deg"].attrs["units"] == "deg"
    f5 = sets["F5"]["rms_deflection_over_thickness"].attrs
    assert f5["units"] == "1" and "thickness h" in f5["long_name"]


def test_every_variable_in_the_figures_data_says_what_it_is(figure_sets):
    # Only the ratios to h had a long_name: F4's histories, F6's velocities, F9's spectra,
    # F10's frequencies and every coordinate said nothing of what they were.  (F2, F2L and
    # F3, too long to run here, take theirs from the same table, LONG_NAMES.)
    from aeroplate.studies.figures import FIGURES, LONG_NAMES
    sets = figure_sets
    missing = [f"{name}: {v}" for name, ds in sets.items() for v in ds.variables
               if not ds[v].attrs.get("long_name")]
    assert not missing, missing
    assert "no gust" in sets["F4"]["tip_deflection_0hz"].attrs["long_name"]
    assert sets["F5"]["speed"].attrs["long_name"] == "airspeed"
    assert set(LONG_NAMES) == set(FIGURES)


def test_f5_and_f6_headlines_name_their_quantity_and_units(default_model):
    # They read "max 2.122 at 35.0 m/s" and "max 0.3197 at 35.0 m/s": h or m/s, which?
    # (memoized with figure_sets above: the speed scans run once)
    from aeroplate.studies.figures import FIGURES, StudySettings
    settings = StudySettings.of(Case.default(), quick=True)
    f5, f6 = FIGURES["F5"](settings), FIGURES["F6"](settings)
    assert len(f5.rows) == len(f6.rows) == 6
    tail = r"( \(the highest speed scanned\))? \(settled runs\)(; not settled: [\d., ]+ m/s)?"
    assert all(re.fullmatch(r"max w_rms/h [\d.]+ at [\d.]+ m/s" + tail, r[2])
               for r in f5.rows), f5.rows
    assert all(re.fullmatch(r"max tip velocity RMS [\d.]+ m/s at [\d.]+ m/s" + tail, r[2])
               for r in f6.rows), f6.rows
    sel = dict(gust_frequency=20.0, alpha0_deg=0.0)
    y = f5.data["rms_deflection_over_thickness"].sel(**sel).where(f5.data["settled"].sel(**sel) == 1)
    ends = int(np.nanargmax(y.values)) == y.size - 1  # the maximum is a settled run's
    assert ("(the highest speed scanned)" in f5.rows[3][2]) == ends, f5.rows[3]


def test_every_image_says_its_configuration_and_quick_or_full(tmp_path, monkeypatch):
    # The PNGs, the files a reader cites, said neither the configuration (study or
    # published) nor quick or full: an image out of its folder could not be told apart.
    import xarray as xr

    import aeroplate.studies.reproduce as rp
    from aeroplate._version import __version__
    from aeroplate.plots.base import subplots
    from aeroplate.studies.figures import Figure, StudySettings

    drawn = []

    def fake(settings):
        fig, ax = subplots(figsize=(3, 2))
        ax.set_xlabel("U (m/s)")
        drawn.append(fig)
        return Figure("F4", xr.Dataset({"x": ("i", [1.0])}), fig, (("F4", "case", "row"),))

    monkeypatch.setitem(rp.FIGURES, "F4", fake)
    monkeypatch.setitem(rp.FIGURES, "F2", fake)
    texts = {}
    for quick, published in ((True, False), (False, True)):
        settings = StudySettings.of(Case.default(), quick=quick, as_published=published)
        folder = tmp_path / f"{quick}-{published}"
        folder.mkdir()
        rp._compute(settings, ["F4"], str(folder))
        texts[quick, published] = " ".join(t.get_text() for t in drawn[-1].texts)
        assert (folder / "F4.png").stat().st_size > 0
    quick_study, full_published = texts[True, False], texts[False, True]
    assert "QUICK run" in quick_study and "study configuration" in quick_study
    assert "element-centre loads" in quick_study and __version__ in quick_study
    assert "full run" in full_published and "published configuration" in full_published
    assert "QUICK" not in full_published and "gust 0.75 deg" in full_published
    # F2 (flutter boundaries) and F2L (free limit cycles) have no gust: not "gust 0.75 deg"
    rp._compute(settings, ["F2"], str(folder))
    flutter = " ".join(t.get_text() for t in drawn[-1].texts)
    assert "no gust" in flutter and "0.75" not in flutter, flutter


def test_figure_names_take_commas_any_case_and_run_each_once():
    # A figure named twice had its headlines twice in summary.md and twice in the JSON's
    # figures and skipped; F2,F5 (the lists of the other commands) and f3 were refused.
    assert figure_names(["F3", "F3"]) == ["F3"]
    assert figure_names(["F2,F5"]) == ["F2", "F5"]
    assert figure_names(["f2l", "F10, f3", "F2L"]) == ["F2L", "F10", "F3"]
    assert figure_names(["F2 F5", " f4 "]) == ["F2", "F5", "F4"]  # "$FIGURES", quoted
    assert figure_names(["ALL"]) == figure_names(None) == figure_names(["F4", "all"])
    assert len(figure_names(["all"])) == 10
    for bad in (["F11"], [""], [" "], ["F2,,F5"], ["F2, ,F5"], ["F2;F5"]):
        with pytest.raises(CaseError, match="unknown figure"):
            figure_names(bad)


@pytest.mark.parametrize("workers", [0, 65, 1.5, True, "2"])
def test_bad_worker_counts_are_refused(workers, tmp_path):
    with pytest.raises(CaseError, match=r"workers must be an integer within \[1, 64\]"):
        reproduce(Case.default(), ["F4"], tmp_path, quick=True, workers=workers)


def test_a_run_stopped_between_a_figures_files_leaves_no_pair_marked_complete(
        one_process, tmp_path, monkeypatch):
    # A complete F4 from the quick run; a full run of F4 stops after its image is written
    # (as a kill between the two files would): the folder then holds the full run's image,
    # and neither the quick nor the full inputs may find F4 complete.
    import shutil

    import aeroplate.studies.reproduce as rp

    ref_dir, _ = one_process
    for ext in ("nc", "png"):
        shutil.copy(ref_dir / f"F4.{ext}", tmp_path / f"F4.{ext}")
    def stop_at_the_netcdf(path, dataset):
        raise KeyboardInterrupt

    monkeypatch.setattr(rp, "write_netcdf", stop_at_the_netcdf)
    with pytest.raises(KeyboardInterrupt):
        reproduce(Case.default(), ["F4"], tmp_path, quick=False, workers=1)
    monkeypatch.undo()
    assert not filecmp.cmp(ref_dir / "F4.png", tmp_path / "F4.png", shallow=False)
    assert not (tmp_path / "F4.nc").exists()
    again = reproduce(Case.default(), ["F4"], tmp_path, quick=True, workers=1)
    assert again.skipped == ()  # recomputed, to the quick run's files
    assert_same_figures(ref_dir, tmp_path, ["F4"])


def test_the_studies_table_of_the_model_page_has_every_figure_and_f2s_steps(default_model,
                                                                             monkeypatch):
    # docs/model.md section 10 had no F2L row, and gave F2's alpha0 steps as 0.25 (0.5)
    # long after F2 went to 0.1 (0.25): the table is checked against what F2 asks for.
    import aeroplate.studies.figures as fg

    page = (Path(__file__).resolve().parent.parent / "docs" / "model.md").read_text()
    section = page.split("## 10. Reference studies")[1].split("\n## ")[0]
    rows = {m.group(1): m.group(0) for m in re.finditer(r"^\| (F\w+)(?: / F\w+)? \|.*$",
                                                         section, re.M)}
    named = {n for row in rows.values() for n in re.findall(r"\bF\d+L?\b", row.split("|")[1])}
    assert named == set(fg.FIGURES)

    class Asked(Exception):
        pass

    def steps(quick):
        asked = []
        monkeypatch.setattr(fg, "flutter_scan", lambda system, a, speeds: asked.append(
            (a, speeds)))
        monkeypatch.setattr(fg, "track_branches", lambda *a, **k: (_ for _ in ()).throw(Asked))
        with pytest.raises(Asked):
            fg.figure_f2(fg.StudySettings.of(Case.default(), quick=quick))
        alphas, speeds = np.array([a for a, _ in asked]), asked[0][1]
        return np.diff(alphas)[0], np.diff(speeds)[0], alphas[-1], speeds[0], speeds[-1]

    (da, du, a1, u0, u1), (qa, qu, *_) = steps(False), steps(True)
    assert (f"`alpha0` 0-{a1:g} deg in steps of {da:g} ({qa:g}); speeds {u0:g}-{u1:g} m/s "
            f"in steps of {du:g} ({qu:g})") in rows["F2"]


def test_f3s_steppings_beside_its_curves_return_both_and_stop_on_a_failure():
    # figure_f3 continues the harmonic-balance curves on a helper thread beside the batched
    # steppings (which stay on the main thread, where Ctrl-C stops the march): both values
    # come back; when the steppings fail, the curves stop at their next progress call
    # (the callback raises) and the steppings' error is raised.
    import threading
    import time as _time

    from aeroplate.studies.figures import _beside

    steps = []
    started = threading.Event()

    def background(progress):
        for i in range(200):
            progress(i, 200, "")
            started.set()
            steps.append(i)
            _time.sleep(0.01)
        return "stepped"

    assert _beside(lambda progress: "stepped", lambda: "curves") == ("stepped", "curves")

    def failing():
        started.wait(5)
        raise ValueError("stepping failure")

    with pytest.raises(ValueError, match="stepping failure"):
        _beside(background, failing)
    assert 0 < len(steps) < 200  # stopped early, not run to its end
    done = len(steps)
    _time.sleep(0.05)
    assert len(steps) == done  # and not running on after the call


def test_a_workers_figure_tells_its_stages_on_stderr(default_model, tmp_path, capfd):
    # A figure computed in a worker process reports its stages (F3: the steppings and
    # each harmonic-balance curve) on the stderr it shares with the command line, named
    # for the figure and marked as the worker's; without report it says nothing.
    from aeroplate import Case
    from aeroplate.studies.figures import StudySettings
    from aeroplate.studies.reproduce import _compute, _on_stderr

    settings = StudySettings.of(Case.default(), quick=True)
    _compute(settings, ("F3",), str(tmp_path), report=_on_stderr)
    err = capfd.readouterr().err
    assert "reproduce: F3: 18 frequency steppings of 21 runs: " in err, err
    for speed in (10, 20, 30):
        assert f"reproduce: F3: harmonic-balance curve at {speed} m/s, 0 deg: " in err
    assert all(line.endswith(" s (worker)") for line in err.splitlines()
               if line.startswith("reproduce: F3:"))
    _compute(settings, ("F3",), str(tmp_path))
    assert "reproduce:" not in capfd.readouterr().err
