"""The first run against a later one: cold builds, as a user starts them, in one sitting.

Each round runs, as fresh processes with one BLAS thread:

- ``aeroplate static --speed 20 --alpha0-deg 1`` on the default case with an empty cache
  folder (``AEROPLATE_CACHE_DIR``: the cold build), then again with that folder filled (the
  warm run a user sees afterwards);
- ``aeroplate modes`` cold, on the default case and on the 3:1 rectangle of
  ``examples/cases/rectangle-recommended.toml`` (mesh level 3, the recommended choices).

It prints each run's wall time and peak memory (the process's maximum resident set, from
``wait4``), and per round the ratios of issue 28's targets: cold static against warm
static (at most 5x), the cold build's peak (at most 500 MB), and the rectangle's cold
``modes`` against the default's (at most 2x).  Ratios are taken within a round (adjacent
runs), their median over the rounds is the figure; the machine unit of
``benchmarks/_unit.py`` and the thread settings are printed beside them.

    python benchmarks/bench_first_run.py [--rounds 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os

# the runs' thread setting for the machine unit measured in this process too (before numpy)
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _unit import report  # noqa: E402

AEROPLATE = str(Path(sys.executable).with_name("aeroplate"))
RECTANGLE = Path(__file__).resolve().parents[1] / "examples" / "cases" / \
    "rectangle-recommended.toml"
STATIC = ["--quiet", "static", "--speed", "20", "--alpha0-deg", "1", "--json"]
MODES = ["--quiet", "modes", "--json"]


def run(argv: list[str], cache: str) -> tuple[float, float]:
    """(wall s, peak resident memory MB) of one ``aeroplate`` process."""
    env = {**os.environ, "AEROPLATE_CACHE_DIR": cache, "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    with tempfile.TemporaryFile() as err_file:  # a file: a pipe could fill and block
        t0 = time.perf_counter()
        p = subprocess.Popen([AEROPLATE, *argv], stdout=subprocess.DEVNULL, stderr=err_file,
                             env=env)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        code = p.returncode = os.waitstatus_to_exitcode(status)
        err_file.seek(0)
        err = err_file.read().decode(errors="replace")
    if code != 0:
        raise SystemExit(f"aeroplate {' '.join(argv)} exited {code}: {err.strip()}")
    return wall, usage.ru_maxrss / 1024.0  # Linux: kilobytes


def one_round() -> dict:
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b, \
            tempfile.TemporaryDirectory() as c:
        cold_static = run(STATIC, a)
        warm_static = run(STATIC, a)
        cold_modes = run(MODES, b)
        rectangle = run([*MODES, "--case", str(RECTANGLE)], c)
    return {"cold_static": cold_static, "warm_static": warm_static,
            "cold_modes_default": cold_modes, "cold_modes_rectangle": rectangle,
            "cold_over_warm": cold_static[0] / warm_static[0],
            "rectangle_over_default": rectangle[0] / cold_modes[0],
            "cold_peak_mb": max(cold_static[1], cold_modes[1])}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rounds = []
    for k in range(args.rounds):
        r = one_round()
        rounds.append(r)
        if not args.json:
            print(f"round {k + 1}: cold static {r['cold_static'][0]:.2f} s "
                  f"({r['cold_static'][1]:.0f} MB), warm {r['warm_static'][0]:.2f} s "
                  f"({r['warm_static'][1]:.0f} MB): {r['cold_over_warm']:.1f}x; cold modes "
                  f"default {r['cold_modes_default'][0]:.2f} s "
                  f"({r['cold_modes_default'][1]:.0f} MB), rectangle "
                  f"{r['cold_modes_rectangle'][0]:.2f} s "
                  f"({r['cold_modes_rectangle'][1]:.0f} MB): "
                  f"{r['rectangle_over_default']:.2f}x", flush=True)
    summary = {k: statistics.median(r[k] for r in rounds)
               for k in ("cold_over_warm", "rectangle_over_default", "cold_peak_mb")}
    summary["cold_peak_mb_max"] = max(r["cold_peak_mb"] for r in rounds)
    times = {"cold_static_s": statistics.median(r["cold_static"][0] for r in rounds),
             "warm_static_s": statistics.median(r["warm_static"][0] for r in rounds),
             "cold_modes_default_s": statistics.median(r["cold_modes_default"][0]
                                                       for r in rounds),
             "cold_modes_rectangle_s": statistics.median(r["cold_modes_rectangle"][0]
                                                         for r in rounds)}
    import contextlib
    with contextlib.redirect_stdout(sys.stderr if args.json else sys.stdout):
        measured = report(times)  # the unit's lines stay off a --json stdout
    out = {"rounds": rounds, "median": summary,
           "targets": {"cold_over_warm": 5.0, "rectangle_over_default": 2.0,
                       "cold_peak_mb": 500.0}, **measured}
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"median over {len(rounds)} rounds: cold/warm static {summary['cold_over_warm']:.1f}x "
          f"(target <= 5), cold peak {summary['cold_peak_mb']:.0f} MB (largest "
          f"{summary['cold_peak_mb_max']:.0f}; target <= 500), rectangle/default cold modes "
          f"{summary['rectangle_over_default']:.2f}x (target <= 2)")
    print(json.dumps({k: v for k, v in out.items() if k not in ("rounds",)}, indent=1))


if __name__ == "__main__":
    main()
