"""Wall time of the reference studies: `reproduce all --quick` and the full `reproduce all`.

Run: python benchmarks/bench_reproduce.py [--quick-only] [--workers N]
Targets (docs/limits.md section 8, where they are measured and explained): the full run
within 2.5 times the quick run of the same sitting, and the quick run within 10 machine
units (benchmarks/_unit.py, measured in the same run).  Thread settings: one BLAS
thread (set below unless given), numba threads = one per core, figures on ``--workers``
processes (default 2, as the CLI).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")  # before numpy is imported (inside main)

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from _unit import report  # noqa: E402



def main(quick_only: bool = False, workers: int = 2) -> dict:
    import aeroplate
    from aeroplate.studies.reproduce import reproduce

    case = aeroplate.Case.default()
    aeroplate.build(case)  # structure from the cache: not part of the study time
    out = {}
    for quick in ((True,) if quick_only else (True, False)):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = reproduce(case, ["all"], tmp, quick=quick, force=True, workers=workers)
            dt = time.perf_counter() - t0
        label = "quick" if quick else "full"
        out[f"{label}_s"] = dt
        per = ", ".join(f"{k} {v:.1f}" for k, v in res.timings_s.items())
        print(f"reproduce all {'--quick' if quick else '       '}  {dt:7.1f} s on {workers} "
              f"process(es)   ({per})")
    return out


if __name__ == "__main__":
    args = sys.argv[1:]
    res = main(quick_only="--quick-only" in args,
               workers=int(args[args.index("--workers") + 1]) if "--workers" in args else 2)
    res = report(res)
    if "full_s" in res:
        print(f"reproduce all / reproduce all --quick = {res['full_s'] / res['quick_s']:.2f} "
              "(target <= 2.5); quick run "
              f"{res['quick_units']:.1f} units (target <= 10)")
