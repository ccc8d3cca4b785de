"""The command line fails cleanly: one line, exit status 2, before any model is built.

Also: --version, Ctrl-C (a real subprocess interrupted with SIGINT exits 130 and leaves
only complete files), resumable reproduction, progress lines, and a hypothesis fuzz of
arguments.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from aeroplate import _version
from aeroplate.cli import main


@pytest.fixture
def no_build(monkeypatch):
    """Make any model build fail loudly: an error must be reported before one starts."""
    import aeroplate.model

    def refuse(*args, **kwargs):
        raise AssertionError("a model was built before the arguments were checked")

    monkeypatch.setattr(aeroplate.model, "load_or_build", refuse)


def run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_clean_error(code, out, err, *words):
    assert code == 2, (code, err)
    assert out == ""
    assert "Traceback" not in err and err.count("\n") == 1, err
    for w in words:
        assert w in err, err


def test_version(capsys):
    code, out, err = run(["--version"], capsys)
    assert code == 0 and out.strip() == _version.__version__


def test_no_command_prints_the_help(capsys):
    code, out, err = run([], capsys)
    assert code == 0 and "Usage" in out and "flutter" in out and err == ""


@pytest.mark.parametrize("group, subcommand", [("case", "new"), ("measured", "synthesize"),
                                               ("cache", "clear")])
def test_a_group_without_its_command_prints_its_help(capsys, group, subcommand):
    # as 'aeroplate' alone: the help on stdout, exit 0, no empty "error:" line on stderr
    code, out, err = run([group], capsys)
    assert (code, err) == (0, "") and "Usage" in out and subcommand in out


@pytest.mark.parametrize("argv, words", [
    (["static", "--speed", "-5", "--alpha0-deg", "1"], ["--speed", "-5"]),
    (["static", "--speed", "20", "--alpha0-deg", "1e300"], ["--alpha0-deg", "1e+300"]),
    (["flutter", "--speeds", "45:5:0.5"], ["--speeds", "45:5:0.5"]),
    (["flutter", "--speeds", "nan:45:1"], ["--speeds", "nan"]),
    (["flutter", "--alpha0-deg", "0,x"], ["--alpha0-deg"]),
    (["flutter", "--aero", "medium"], ["--aero", "medium"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "harmonic"],
     ["--gust-frequency"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "gale"], ["--gust", "gale"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--duration", "inf"], ["--duration"]),
    (["frequency-response", "--speed", "20", "--alpha0-deg", "1", "--direction", "sideways"],
     ["--direction", "sideways"]),
    (["lco", "--speed", "20", "--alpha0-deg", "0", "--duration", "0"], ["--duration"]),
    (["reproduce", "F11", "--out", "x"], ["F11"]),
    (["reproduce", "F4", "--out", "x", "--workers", "0"], ["--workers", "0", "[1, 64]"]),
    # a value the option's type refuses: the value given and the command's own help
    (["reproduce", "F4", "--out", "x", "--workers", "x"],
     ["--workers", "got 'x'", "(see 'aeroplate reproduce --help')"]),
    (["sweep", "--example", "--workers=2.5"],
     ["--workers", "got '2.5'", "(see 'aeroplate sweep --help')"]),
    (["sweep", "--example", "--workers", "2", "--workers", "x"], ["--workers", "got 'x'"]),
    # checked before the build, naming the option, values shown as typed numbers
    (["flutter", "--speeds", "5:5:1"], ["--speeds", "at least 2 airspeeds", "'5:5:1'"]),
    (["flutter", "--speeds", "5:200:1"], ["--speeds", "got 200.0"]),
    (["lco-map", "--alpha0-deg", "0", "--speeds", "5:200:1"], ["--speeds", "got 200.0"]),
    (["frequency-response", "--speed", "20", "--alpha0-deg", "1", "--frequencies",
      "2:2000:1"], ["--frequencies", "got 2000.0"]),
    (["modes", "--fit", "7.47"], ["--fit", "two or more", "'7.47'"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "turbulence", "--spectrum",
      "pink", "--scale-m", "25", "--sigma-m-s", "1"], ["--spectrum", "'pink'"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "turbulence", "--seed", "-1",
      "--scale-m", "25", "--sigma-m-s", "1"], ["--seed", "-1"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "turbulence", "--scale-m",
      "25"], ["--sigma-m-s"]),
    (["turbulence-response", "--speed", "10", "--alpha0-deg", "1", "--scale-m", "25",
      "--sigma-m-s", "0.7", "--spectrum", "pink"], ["--spectrum", "'pink'"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "harmonic",
      "--gust-frequency", "5", "--gust-onset", "-1"], ["--gust-onset", "[0, 600] s", "-1"]),
    # options that would be ignored are refused
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "none", "--gust-frequency",
      "5"], ["--gust-frequency applies to --gust harmonic or two-harmonic", "'none'"]),
    (["sweep", "--example", "spec.toml"], ["--example", "without SPEC"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--gust", "harmonic",
      "--gust-frequency", "5", "--gust-onset", "2", "--duration", "0.5"],
     ["--gust-onset 2 s is at or after the end of the run", "never act"]),
    (["flutter", "--alpha0-deg", "0,0"], ["--alpha0-deg", "twice", "'0,0'"]),
    (["frequency-response", "--speed", "20", "--alpha0-deg", "1", "--method", "hb",
      "--phase", "restart"], ["--phase applies to --method march"]),
    (["frequency-response", "--speed", "20", "--alpha0-deg", "1", "--method", "hb",
      "--direction", "down", "--run-duration", "2"],
     ["--direction, --run-duration apply to --method march"]),
])
def test_bad_arguments_are_refused_before_any_model_is_built(no_build, capsys, argv, words):
    assert_clean_error(*run(argv, capsys), *words)


@pytest.mark.parametrize("value", ["x", "0", "-1", ""])
def test_a_bad_blas_thread_count_is_refused(no_build, capsys, monkeypatch, value):
    monkeypatch.setenv("AEROPLATE_BLAS_THREADS", value)
    assert_clean_error(*run(["static", "--speed", "20", "--alpha0-deg", "1"], capsys),
                       "AEROPLATE_BLAS_THREADS", repr(value))


def test_output_paths_are_checked_before_the_run(no_build, capsys, tmp_path):
    missing = tmp_path / "no" / "run.nc"
    assert_clean_error(*run(["simulate", "--speed", "20", "--alpha0-deg", "1", "--out",
                             str(missing)], capsys), "--out")
    assert_clean_error(*run(["simulate", "--speed", "20", "--alpha0-deg", "1", "--plot",
                             str(tmp_path)], capsys), "--plot")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert_clean_error(*run(["reproduce", "F4", "--out", str(a_file)], capsys), "--out")


@pytest.mark.skipif(not Path("/proc/self").is_dir() or not Path("/sys/kernel").is_dir(),
                    reason="needs Linux /proc and /sys")
@pytest.mark.parametrize("folder", ["/proc/aeroplate-out", "/sys/kernel"])
def test_a_reproduce_folder_that_cannot_be_written_is_refused_before_the_run(
        no_build, capsys, monkeypatch, folder):
    # As root every permission check passes (here made so for any user): /proc refused the
    # folder with "cannot read or write '/proc/...'", not naming --out, and /sys/kernel only
    # after the first figure was computed.
    import aeroplate.inputs
    monkeypatch.setattr(aeroplate.inputs.os, "access", lambda *a, **k: True)
    assert_clean_error(*run(["reproduce", "F4", "--quick", "--json", "--out", folder],
                            capsys), "--out", folder, "this process can write")


@pytest.mark.parametrize("argv, words", [
    # an empty value (an unset shell variable) is not the current directory
    (["reproduce", "F4", "--out", ""], ["--out", "got ''"]),
    (["sweep", "spec.toml", "--out", ""], ["--out", "got ''"]),
    (["simulate", "--speed", "20", "--alpha0-deg", "1", "--out", ""], ["--out", "got ''"]),
    # a folder-like value is not a file name
    (["modes", "--plot", "figs/"], ["--plot", "got 'figs/'"]),
    (["modes", "--plot", "f.txt"], ["--plot", ".png, .pdf, .svg", "got 'f.txt'"]),
    (["flutter", "--vg", "vg"], ["--vg", ".png, .pdf, .svg", "got 'vg'"]),
    (["flutter", "--root-locus", ""], ["--root-locus", "got ''"]),
])
def test_output_paths_are_checked_as_typed(no_build, capsys, tmp_path, monkeypatch, argv,
                                           words):
    monkeypatch.chdir(tmp_path)
    if argv[0] == "sweep":
        from aeroplate.sweeps import example_spec
        (tmp_path / "spec.toml").write_text(example_spec())
    assert_clean_error(*run(argv, capsys), *words)
    assert list(tmp_path.iterdir()) == ([tmp_path / "spec.toml"] if argv[0] == "sweep" else [])


@pytest.mark.parametrize("argv, words", [
    (["static", "--speed", "20", "--alpha0-deg", "1", "--case", ""], ["case file", "got ''"]),
    (["case", "validate", ""], ["case file", "got ''"]),
    (["sweep", "", "--out", "s.zarr"], ["SPEC", "got ''"]),
    (["correlate", "", "--out", "r"], ["campaign folder", "got ''"]),
])
def test_empty_input_paths_are_refused_not_read_as_the_current_folder(
        no_build, capsys, tmp_path, monkeypatch, argv, words):
    # Path('') is '.': the message named '.' as the file it could not read
    monkeypatch.chdir(tmp_path)
    assert_clean_error(*run(argv, capsys), *words)
    assert list(tmp_path.iterdir()) == []


def test_bad_case_files_name_the_file(no_build, capsys, tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    assert_clean_error(*run(["static", "--speed", "20", "--alpha0-deg", "1", "--case",
                             str(binary)], capsys), str(binary))
    stiff = tmp_path / "stiff.toml"
    stiff.write_text("[material]\nyoungs_modulus = 1e300\n")
    assert_clean_error(*run(["modes", "--case", str(stiff)], capsys),
                       "material.youngs_modulus", "1e+300")
    huge = tmp_path / "huge.toml"
    huge.write_text("[geometry]\nroot_chord = 1e300\n")
    assert_clean_error(*run(["aero", "--alpha0-deg", "1", "--case", str(huge), "--json"],
                            capsys), "geometry.root_chord")


@pytest.mark.parametrize("argv, option", [
    (["simulate", "--duration", "0.003"], "--duration"),
    (["frequency-response", "--run-duration", "0.001", "--frequencies", "5:6:1"],
     "--run-duration"),
])
def test_a_run_too_short_for_its_statistics_names_the_option(default_model, capsys, argv,
                                                               option, monkeypatch):
    # 2 steps of 1.27 ms at 20 m/s: 3 samples, where the tip statistics need 4.  simulate
    # had failed with "a signal must be a 1-D array of at least 4 samples", frequency-response
    # had exited 0 with "no frequency computed"; neither named the option.  dt needs only
    # the lattice: it is refused before the coupled system (a ROM build when not cached).
    from aeroplate.model import Model

    def no_system(*args, **kwargs):
        raise AssertionError("the coupled system was built before the refusal")

    monkeypatch.setattr(Model, "system", no_system)
    code, out, err = run([*argv[:1], "--speed", "20", "--alpha0-deg", "1", *argv[1:],
                          "--json"], capsys)
    assert code == 2 and out == "", (code, err)
    assert f"error: {option} must cover at least 3 time steps (4 samples for the tip " \
           f"statistics): dt = dx / U = 0.00127 s at U = 20 m/s" in err, err


def test_case_validate(capsys, tmp_path):
    good = tmp_path / "good.toml"
    assert main(["case", "show"]) == 0
    good.write_text(capsys.readouterr().out)
    code, out, err = run(["case", "validate", str(good), "--json"], capsys)
    assert code == 0 and json.loads(out)["valid"] is True
    bad = tmp_path / "bad.toml"
    bad.write_text("[fe]\nmesh_level = 6\n")
    assert_clean_error(*run(["case", "validate", str(bad)], capsys), "fe.mesh_level", "6")


def test_progress_lines_on_a_pipe_and_quiet(default_model, capsys):
    code, out, err = run(["static", "--speed", "20", "--alpha0-deg", "1"], capsys)
    assert code == 0 and "static:" in err  # plain log lines when stderr is not a terminal
    code, out, err = run(["--quiet", "static", "--speed", "20", "--alpha0-deg", "1"], capsys)
    assert code == 0 and err == ""


def test_reproduce_resumes_complete_figures(default_model, capsys, tmp_path):
    assert main(["--quiet", "reproduce", "F4", "--quick", "--out", str(tmp_path), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["skipped"] == []
    stamp = (tmp_path / "F4.nc").stat().st_mtime_ns
    assert main(["--quiet", "reproduce", "F4", "--quick", "--out", str(tmp_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == ["F4"]
    assert (tmp_path / "F4.nc").stat().st_mtime_ns == stamp
    assert main(["--quiet", "reproduce", "F4", "--quick", "--force", "--out", str(tmp_path),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == []
    summary = (tmp_path / "summary.md").read_text()
    assert f"Package version {_version.__version__}" in summary and "[geometry]" in summary
    import xarray as xr
    with xr.open_dataset(tmp_path / "F4.nc", engine="h5netcdf") as ds:
        assert ds.attrs["package_version"] == _version.__version__
        assert "[geometry]" in ds.attrs["case_toml"]


def test_ctrl_c_exits_130_and_leaves_only_complete_files(default_model, tmp_path):
    # A real subprocess, started as a user starts it from a terminal, interrupted once it
    # is computing.  (A shell's background jobs ignore SIGINT, and a child inherits that:
    # restore Python's default handler as an interactive start would have it.)
    env = dict(os.environ)
    start = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
             "from aeroplate.cli import run; run()")
    proc = subprocess.Popen([sys.executable, "-c", start, "reproduce", "F3", "F4", "--quick",
                             "--workers", "1", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    deadline = time.monotonic() + 120
    seen = ""
    while time.monotonic() < deadline:  # wait until it reports work on a figure
        line = proc.stderr.readline()
        seen += line
        if "reproduce: 0/2 F3" in line or not line:
            break
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, seen + err)
    assert "interrupted" in err and "Traceback" not in err
    names = sorted(p.name for p in Path(tmp_path).iterdir())
    assert not [n for n in names if ".tmp" in n], names
    assert "F4.nc" not in names  # interrupted during F3: nothing after it was started


COMMANDS = {
    "static": ["--speed", "--alpha0-deg"],
    "stability": ["--speed", "--alpha0-deg"],
    "lco": ["--speed", "--alpha0-deg", "--duration"],
    "simulate": ["--speed", "--alpha0-deg", "--duration", "--gust-frequency",
                 "--gust-amplitude-deg"],
    "frequency-response": ["--speed", "--alpha0-deg", "--frequencies", "--run-duration"],
    "flutter": ["--speeds", "--alpha0-deg"],
}
junk = st.one_of(st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e300", "-1e300", "",
                                  "1:2", "5:1:1", "1,,2", "x", "1e-320", "0x10"]),
                 st.text(max_size=12))


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(sorted(COMMANDS)), data=st.data())
def test_fuzzed_arguments_fail_cleanly(no_build, capsys, command, data):
    # Every option gets a value; at least one is junk.  The command must either refuse
    # with one clean line (exit 2) or reach the model build (which no_build turns into
    # an AssertionError, reported as an internal error, exit 70): never a traceback.
    argv = [command]
    options = COMMANDS[command]
    bad = data.draw(st.sampled_from(options))
    good = {"--speed": "20", "--alpha0-deg": "1", "--duration": "1",
            "--gust-frequency": "5", "--gust-amplitude-deg": "0.5",
            "--frequencies": "5:6:1", "--run-duration": "1", "--speeds": "10:12:1"}
    for opt in options:
        argv += [opt, data.draw(junk) if opt == bad else good[opt]]
    if command == "simulate":
        argv += ["--gust", "harmonic"]
    code, out, err = run(argv, capsys)
    assert "Traceback" not in err
    if code == 2:
        assert out == "" and err.count("\n") == 1 and err.strip(), err
    else:
        assert code == 70 and "a model was built" in err, (code, err)
