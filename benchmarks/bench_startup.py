"""Start-up of the command line, as ratios to importing numpy and scipy.linalg, in one run.

Measures the wall time of fresh processes (the minimum over repeats, the machine being
shared): ``python -c "import numpy, scipy.linalg"`` (the baseline: what any numerical
Python program pays), ``aeroplate --help``, ``aeroplate --version`` and a warm
``aeroplate static --speed 20 --alpha0-deg 1`` (model parts already in the disk cache).
Targets: warm static <= 3x and --help <= 1.2x the baseline.  One BLAS thread.

Run: python benchmarks/bench_startup.py [--json] [--repeats N]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from _unit import report  # noqa: E402



def wall(argv: list[str], env: dict, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main(repeats: int = 5) -> dict:
    cli = [sys.executable, "-c", "from aeroplate.cli import run; run()"]
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, AEROPLATE_CACHE_DIR=cache, OPENBLAS_NUM_THREADS="1",
                   OMP_NUM_THREADS="1")
        static = [*cli, "--quiet", "static", "--speed", "20", "--alpha0-deg", "1"]
        subprocess.run(static, env=env, stdout=subprocess.DEVNULL, check=True)  # fill cache
        base = wall([sys.executable, "-c", "import numpy, scipy.linalg"], env, repeats)
        out = {"baseline_import_numpy_scipy_s": base,
               "help_s": wall([*cli, "--help"], env, repeats),
               "version_s": wall([*cli, "--version"], env, repeats),
               "warm_static_s": wall(static, env, repeats)}
    out["help_ratio"] = out["help_s"] / base
    out["version_ratio"] = out["version_s"] / base
    out["warm_static_ratio"] = out["warm_static_s"] / base
    return out


if __name__ == "__main__":
    n = int(sys.argv[sys.argv.index("--repeats") + 1]) if "--repeats" in sys.argv else 5
    res = main(n)
    if "--json" in sys.argv:
        print(json.dumps(res, indent=2))
    else:
        print(f"import numpy, scipy.linalg   {res['baseline_import_numpy_scipy_s']:.3f} s")
        print(f"aeroplate --help             {res['help_s']:.3f} s  ({res['help_ratio']:.2f}x,"
              " target <= 1.2x)")
        print(f"aeroplate --version          {res['version_s']:.3f} s  "
              f"({res['version_ratio']:.2f}x)")
        print(f"warm aeroplate static        {res['warm_static_s']:.3f} s  "
              f"({res['warm_static_ratio']:.2f}x, target <= 3x)")
        report({k: v for k, v in res.items() if k.endswith("_s")})
