"""The machine unit every benchmark prints beside its times, measured in the same run.

This host's speed varies by 2-3x between sittings, so a time alone cannot be compared with
another sitting's; in units of a fixed workload measured in the same run it can.  The unit
is the time of five ``numpy.linalg.eig`` of a 400 x 400 random matrix (seeded) on the BLAS
threads of the run (about 1.2 s on a quiet 2-core sitting of the development machine).
"""

from __future__ import annotations

import os
import time


def machine_unit_s(repeat: int = 3) -> float:
    """Seconds of the unit workload (the minimum of ``repeat`` runs)."""
    import numpy as np

    a = np.random.default_rng(400).standard_normal((400, 400))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(5):
            np.linalg.eig(a)
        best = min(best, time.perf_counter() - t0)
    return best


def settings() -> dict:
    """The thread settings of the run, for the benchmark's report."""
    import numba

    from aeroplate import runtime
    return {"blas_threads_in_package_calls": runtime.blas_threads(),
            "blas_threads_outside": runtime.current_blas_threads(),
            "numba_threads": int(numba.get_num_threads()),
            "load_average_1min": float(os.getloadavg()[0])}


def report(times: dict) -> dict:
    """Print the machine unit measured now, every ``*_s`` entry of ``times`` in that unit,
    and the thread settings; return ``times`` with ``unit_s`` and the ``*_units`` added."""
    unit = machine_unit_s()
    out = dict(times, unit_s=unit)
    parts = []
    for key, value in times.items():
        if key.endswith("_s") and isinstance(value, (int, float)):
            out[key[:-2] + "_units"] = value / unit
            parts.append(f"{key[:-2]} {value / unit:.4g}")
    print(f"machine unit {unit:.3f} s (benchmarks/_unit.py, same run); in units: "
          + ", ".join(parts))
    print(f"settings {settings()}")
    return out
