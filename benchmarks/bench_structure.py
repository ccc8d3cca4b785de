"""Cold vs cached build of the default structural model (modes + von Karman coefficients).

Run: python benchmarks/bench_structure.py
Prints the wall times of a cold build (fresh cache folder) and of a cached build
of the same case, and their ratio, in one run.
"""

from __future__ import annotations

import os
import tempfile
import time

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from _unit import report  # noqa: E402



def main(repeats: int = 3) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["AEROPLATE_CACHE_DIR"] = tmp
        import aeroplate

        case = aeroplate.Case.default()
        t0 = time.perf_counter()
        model = aeroplate.build(case)
        cold = time.perf_counter() - t0
        cached = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            aeroplate.build(case)
            cached.append(time.perf_counter() - t0)
        warm = min(cached)
        s = model.structure
        print(f"default case: {s.n_bending_dofs} bending dofs, {s.n_inplane_dofs} in-plane dofs, "
              f"{s.n_modes} bending + {case.modes.n_inplane} in-plane modes")
        print(f"cold build   {cold:8.3f} s   (target <= 10 s)")
        print(f"cached build {warm:8.3f} s   (target <= 0.5 s)   cold/cached = {cold / warm:.0f}x")
        return {"cold_s": cold, "cached_s": warm}


if __name__ == "__main__":
    report(main())
