"""Every example of the README runs: the command lines through main(argv), the Python blocks by exec.

The long ones (a full quick reproduction, the grid check, mesh convergence and the material
fit, the measurement campaign) run in the slow set; the rest in the default run.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from aeroplate.cli import main

README = Path(__file__).resolve().parent.parent / "README.md"
ROOT = README.parent
SLOW = ("reproduce all", "--grid-check", "--convergence", "--fit", "measured synthesize",
        "correlate", "reproduce F3 F7", "sweep example.toml", "--converge")


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(), flags=re.S)


def _commands() -> list[str]:
    lines = []
    for block in _blocks("bash"):
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith("aeroplate "):
                lines.append(line)
    return lines


COMMANDS = _commands()


def test_the_readme_has_examples():
    assert len(COMMANDS) > 15 and any(c.startswith("aeroplate lco-map") for c in COMMANDS)


# What the README's prose says these commands print (the text after the bash block): each
# command's standard output must match every pattern given for it.
CLAIMS = {
    "aeroplate frequency-response --speed 20 --alpha0-deg 1 --frequencies 2:30:0.5 "
    "--direction down": [r"peak tip RMS 1\.63\d* h at 12 Hz", r"settled runs only",
                         r"stopped at [2-5](\.5)? Hz", r"modes 8, 7 at 139\.8 Hz",
                         r"high-mode artifact", r"try "],
    "aeroplate lco --speed 38 --alpha0-deg 0 --duration 4": [
        r"^no limit cycle", r"stopped early at t = 2\.[3-7]\d* s", r"modes 2, 1 at 22\.6 Hz"],
    "aeroplate lco --speed 41 --alpha0-deg 0 --duration 4 --case "
    "examples/cases/study-configuration.toml": [r"^limit cycle: tip RMS 0\.15\d* h at 23\.\d+ Hz",
                                                r"settled"],
}


# The README's commands whose computation stops (the runs grow until Newton's method fails):
# exit status 1, what they computed printed (the failure contract of aeroplate.errors).
STOPS = {"aeroplate frequency-response --speed 20 --alpha0-deg 1 --frequencies 2:30:0.5 "
         "--direction down", "aeroplate lco --speed 38 --alpha0-deg 0 --duration 4"}


def test_every_claim_names_a_readme_command():
    assert set(CLAIMS) <= set(COMMANDS), set(CLAIMS) - set(COMMANDS)
    assert STOPS <= set(COMMANDS), STOPS - set(COMMANDS)


def _run(line: str, tmp_path: Path, capsys) -> int:
    argv = shlex.split(line)[1:]
    redirect = None
    if ">" in argv:
        k = argv.index(">")
        argv, redirect = argv[:k], argv[k + 1]
    argv = [str(ROOT / a) if a.startswith("examples/") else a for a in argv]
    code = main(["--quiet", *argv])
    out = capsys.readouterr()
    assert code == (1 if line in STOPS else 0), (line, code, out.err)
    if line in STOPS:
        # exactly one "stopped:" line, the last one; result warnings may precede it
        lines = out.err.splitlines()
        assert [x for x in lines if x.startswith("stopped: ")] == lines[-1:], (line, out.err)
    if redirect is not None:
        (tmp_path / redirect).write_text(out.out)
    if "--json" in argv:
        json.loads(out.out)
    for pattern in CLAIMS.get(line, ()):
        assert re.search(pattern, out.out, flags=re.M), (line, pattern, out.out)
    return code


def _params():
    for line in COMMANDS:
        marks = [pytest.mark.slow] if any(s in line for s in SLOW) else []
        yield pytest.param(line, marks=marks, id=line[:60])


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_command_runs_in_order(default_model, in_tmp, capsys):
    # Run in the README's order: some use the files of earlier ones (wing.toml, campaign).
    fast = [c for c in COMMANDS if not any(s in c for s in SLOW)]
    codes = [_run(line, in_tmp, capsys) for line in fast]
    assert codes == [1 if c in STOPS else 0 for c in fast]


@pytest.mark.slow
def test_the_slow_commands_run(default_model, in_tmp, capsys):
    # with the fast commands whose files they read (wing.toml, example.toml)
    slow = [c for c in COMMANDS if c.startswith(("aeroplate case show", "aeroplate sweep --example"))
            or any(s in c for s in SLOW)]
    codes = [_run(line, in_tmp, capsys) for line in slow]
    assert codes == [1 if c in STOPS else 0 for c in slow]


def test_the_python_quickstart_runs(default_model, in_tmp):
    code = _blocks("python")
    assert code
    namespace: dict = {}
    for block in code:  # one session: later blocks use the names of earlier ones
        exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["eq"].tip_deflection_over_thickness == pytest.approx(1.388, abs=0.001)
    onset = namespace["fl"].branches[0].first_physical_onset
    assert round(onset["speed_m_s"], 1) == 20.2
    best = namespace["best"].converged[0][0]  # as the README's comment says it
    assert (round(best.speed_m_s, 1), round(best.uncertainty_m_s, 1),
            round(best.frequency_hz, 1)) == (40.9, 1.0, 22.0), best
    assert (in_tmp / "run.nc").exists()
