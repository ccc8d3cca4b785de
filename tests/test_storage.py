"""Faults of the disk, met as users meet them: a full disk under a result file and under the
cache, a damaged cache entry; and the exit statuses of the failure contract, one by one.

The full disk is a real small tmpfs where this process may mount one (root on Linux); else
the same runs under a file-size limit (RLIMIT_FSIZE), where a write past the limit fails as
a full disk's does (EFBIG instead of ENOSPC), inside the HDF5 library as in Python.
"""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aeroplate import errors
from aeroplate.cli import main


@contextlib.contextmanager
def small_disk(folder: Path, kib: int):
    """A folder with ``kib`` KiB of room: (path, preexec) for the subprocess to run."""
    folder.mkdir(parents=True, exist_ok=True)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs",
                              str(folder)], capture_output=True).returncode == 0
    if mounted:
        try:
            yield folder, None
        finally:
            subprocess.run(["umount", str(folder)], capture_output=True)
        return

    def limit():  # the fallback: no file beyond kib KiB; SIGXFSZ ignored, the write fails
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, kib * 1024))
    yield folder, limit


def _aeroplate(args, env=None, preexec=None, timeout=600):
    env = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-c", "import sys; from aeroplate.cli import run; "
                           "sys.argv[0] = 'aeroplate'; run()", *args], env=env,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=preexec)


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if ".tmp" in p.name]


SIMULATE = ["--quiet", "simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "harmonic",
            "--gust-frequency", "10", "--duration", "1"]


def _verdict(stderr: str) -> list[str]:
    """The lines of stderr that are not the result's ``warning:`` lines (a run beyond the
    verified amplitude says so before its outcome)."""
    return [x for x in stderr.strip().splitlines() if not x.startswith("warning: ")]


def test_a_full_disk_under_a_result_file_is_a_clean_error_with_nothing_left(
        default_model, tmp_path, capsys):
    # on a 100 kB disk the run's NetCDF (about 300 kB) cannot be written: one line naming the
    # file and the cause, exit 74 (cannot read or write), no temporary file, no crash (it had
    # printed the line and then died of a segmentation fault, exit 139, every time; the same
    # with --out sim.zarr, which wrote NetCDF under that name and is now refused up front)
    assert main(["--quiet", *SIMULATE[1:], "--out", str(tmp_path / "sim.zarr")]) == \
        errors.EXIT_USAGE
    assert "ending in .nc" in capsys.readouterr().err
    suffix = ".nc"
    with small_disk(tmp_path / "disk", 100) as (disk, preexec):
        done = _aeroplate([*SIMULATE, "--out", str(disk / f"sim{suffix}")], preexec=preexec)
        assert done.returncode == errors.EXIT_IO, (done.returncode, done.stderr)
        lines = _verdict(done.stderr)
        assert len(lines) == 1 and lines[0].startswith(f"error: cannot write '{disk}/sim"), lines
        assert "No space left on device" in lines[0] or "File too large" in lines[0], lines
        assert "Traceback" not in done.stderr and done.stdout == ""
        assert list(disk.iterdir()) == []  # neither the file nor a temporary


def test_a_full_disk_under_the_cache_warns_once_and_the_run_goes_on(tmp_path):
    # a cold build into a 2 MB cache: the structure entry does not fit; the run completes
    # with the right answer, one warning line, and no temporary file left to fill the disk
    with small_disk(tmp_path / "disk", 2048) as (disk, preexec):
        done = _aeroplate(["--quiet", "static", "--speed", "20", "--alpha0-deg", "1", "--json"],
                          env={"AEROPLATE_CACHE_DIR": str(disk / "cache")}, preexec=preexec)
        assert done.returncode == 0, done.stderr
        import json
        assert json.loads(done.stdout)["tip_deflection_over_thickness"] == \
            pytest.approx(1.388, abs=0.001)
        warnings = [line for line in done.stderr.splitlines() if line.startswith("warning:")]
        assert len(warnings) == 1 and "cannot write the cache" in warnings[0], done.stderr
        assert done.stderr.strip() == warnings[0]
        assert _temporaries(disk) == []


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_a_damaged_cache_entry_is_rebuilt_with_one_warning(default_model, tmp_path, damage):
    # the largest entry of a warm cache truncated, or 64 bytes in its middle flipped: every
    # later run had failed with "internal error: BadZipFile"; now the entry is rebuilt
    import shutil
    cache = Path(os.environ["AEROPLATE_CACHE_DIR"])
    mine = tmp_path / "cache"
    shutil.copytree(cache, mine)
    env = {"AEROPLATE_CACHE_DIR": str(mine)}
    args = ["--quiet", "static", "--speed", "20", "--alpha0-deg", "1", "--json"]
    first = _aeroplate(args, env)
    assert first.returncode == 0, first.stderr
    entries = {p.name: p.stat().st_size for p in mine.glob("*.npz")}
    # the entry a warm static reads in full (the structure's modes and coefficients)
    target = mine / next(n for n in sorted(entries, key=entries.get, reverse=True)
                         if n.startswith("structure-"))
    data = bytearray(target.read_bytes())
    if damage == "truncate":
        del data[len(data) // 2:]
    else:
        k = len(data) // 2
        data[k:k + 64] = bytes(b ^ 0xFF for b in data[k:k + 64])
    target.write_bytes(bytes(data))
    again = _aeroplate(args, env)
    assert again.returncode == 0, again.stderr
    assert again.stdout == first.stdout  # the same answer, from the entry rebuilt
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: the cache entry") and \
        "damaged" in lines[0] and "rebuilt" in lines[0], lines
    third = _aeroplate(args, env)  # the rebuilt entry reads clean
    assert third.returncode == 0 and third.stderr == "" and third.stdout == first.stdout


def test_the_one_writer_removes_its_temporary_on_every_failure(tmp_path, monkeypatch):
    # a writer that fails (an OSError: the disk's; any other error; Ctrl-C) leaves the target
    # as it was and no temporary; an OSError becomes a StorageError naming the file
    from aeroplate import storage
    target = tmp_path / "out.nc"
    target.write_bytes(b"old")

    def fails(exc):
        def write(tmp):
            tmp.write_bytes(b"half")
            raise exc
        return write

    for exc, kind in ((OSError(28, "No space left on device"), errors.StorageError),
                      (ValueError("a bug"), ValueError), (KeyboardInterrupt(), KeyboardInterrupt)):
        with pytest.raises(kind) as info:
            storage.write_atomically(target, fails(exc))
        assert target.read_bytes() == b"old" and storage.atomic_temporaries(target) == []
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]
    with pytest.raises(errors.StorageError) as info:
        storage.write_atomically(target, fails(OSError(28, "No space left on device")))
    assert info.value.errno == 28 and str(target) in str(info.value)
    assert "free some space" in str(info.value) and isinstance(info.value, OSError)
    assert errors.exit_status(info.value) == errors.EXIT_IO
    # a directory the same way (a sweep store's creation)
    with pytest.raises(errors.StorageError):
        storage.write_directory(tmp_path / "store.zarr", fails(OSError(28, "full")))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]
    # and the complete write lands, with the usual permissions
    storage.write_text(target, "new")
    assert target.read_text() == "new" and oct(target.stat().st_mode & 0o077) != "0o0"


def test_one_toml_writer_reads_back_what_it_wrote_nan_included():
    # the case writer and the manifest writer were two, and disagreed on NaN (one wrote nan,
    # the other refused it); one writer now, and tomllib reads back every value
    import math
    import tomllib

    from aeroplate._toml import dumps
    from aeroplate.measured.campaign import manifest_toml
    doc = {"campaign": {"name": "a", "rate": 2048.0, "gap": float("nan")},
           "run": [{"id": "r1", "speed": 10.0, "gust": {"kind": "harmonic"}},
                   {"id": "r2", "speed": float("inf")}]}
    text = manifest_toml(doc, header="made by a test")
    assert text == dumps(doc, header="made by a test") and text.startswith("# made by a test")
    back = tomllib.loads(text)
    assert back["campaign"]["name"] == "a" and math.isnan(back["campaign"]["gap"])
    assert [r["id"] for r in back["run"]] == ["r1", "r2"] and back["run"][1]["speed"] == math.inf
    assert back["run"][0]["gust"] == {"kind": "harmonic"}


# -- exit statuses, one by one -------------------------------------------------------------

def test_exit_status_0_done_and_2_bad_input(default_model, capsys):
    assert main(["--quiet", "static", "--speed", "20", "--alpha0-deg", "1"]) == errors.EXIT_DONE
    capsys.readouterr()
    assert main(["static", "--speed", "-3", "--alpha0-deg", "1"]) == errors.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith("error: --speed") and len(err.strip().splitlines()) == 1
    assert main(["static", "--sped", "20"]) == errors.EXIT_USAGE  # usage: an unknown option


def test_exit_status_1_a_stopped_computation_keeps_what_it_computed(default_model, capsys,
                                                                    fail_march, tmp_path):
    # the march fails (injected) in the third of four runs: the two computed are printed and
    # written, the reason is one 'stopped:' line, and the status is 1, not 2 (bad input)
    fail_march(3)
    out = tmp_path / "fr.nc"
    code = main(["--quiet", "frequency-response", "--speed", "12", "--alpha0-deg", "1",
                 "--frequencies", "6:12:2", "--run-duration", "0.5", "--json", "--out",
                 str(out)])
    assert code == errors.EXIT_STOPPED
    captured = capsys.readouterr()
    import json
    data = json.loads(captured.out)
    assert data["completed"] is False and data["computed_hz"] == [6.0, 8.0]
    assert _verdict(captured.err)[0].startswith("stopped: the stepping stopped at 10 Hz")
    import xarray as xr
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert np.isfinite(ds.rms_deflection_over_thickness.values[:2]).all()
    # a static solve beyond divergence is a computation that did not converge: 1 too
    assert main(["--quiet", "static", "--speed", "99", "--alpha0-deg", "0"]) == \
        errors.EXIT_STOPPED
    assert capsys.readouterr().err.startswith("stopped: ")


def test_exit_status_70_internal_and_74_cannot_write(default_model, capsys, monkeypatch,
                                                     tmp_path):
    import aeroplate.cli.coupled as commands
    monkeypatch.setattr(commands, "_model", lambda *a, **k: 1 / 0)  # a bug
    assert main(["--quiet", "static", "--speed", "20", "--alpha0-deg", "1"]) == \
        errors.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.startswith("internal error: ZeroDivisionError") and "a bug" in err
    monkeypatch.undo()
    from aeroplate import storage

    def full(path, data):
        raise storage.storage_error(OSError(28, "No space left on device"), path)
    monkeypatch.setattr(storage, "write_bytes", full)
    code = main(["--quiet", *SIMULATE[1:], "--duration", "0.2", "--out", str(tmp_path / "s.nc")])
    assert code == errors.EXIT_IO
    assert _verdict(capsys.readouterr().err)[0].startswith(
        f"error: cannot write '{tmp_path}/s.nc'")


def test_the_error_classes_map_to_their_statuses():
    # the table of aeroplate.errors, class by class (the CLI's mapping is exit_status)
    assert [errors.exit_status(e) for e in (
        errors.CaseError("x"), errors.InputError("x"), errors.ConvergenceError("x"),
        errors.DivergenceError("x"), errors.StoppedError("x"),
        errors.StorageError(28, "full"), OSError(13, "denied"), errors.ClusterError("x"),
        RuntimeError("bug"), KeyboardInterrupt())] == [2, 2, 1, 1, 1, 74, 74, 69, 70, 130]
    # and every stopped error carries what was computed
    assert errors.ConvergenceError("x", last_iterate=[1]).partial == [1]
    assert errors.DivergenceError("x", partial=[2]).partial == [2]
