"""HB frequency-response curve vs stepping the time march, at U = 20 m/s, alpha0 = 0, 4-16 Hz.

Both in one run, one BLAS thread (set OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 before
starting Python).  The march steps the frequencies of the HB curve's own points (sorted,
each a 3-s run from the previous end state, as aeroplate.studies.frequency_response);
HB is timed with and without the stability of the points (the default, the monodromy).
A warm-up of both (numba compilation, static map, Schur form) is not timed.

    python benchmarks/bench_harmonic_balance.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from aeroplate import Case, build
from aeroplate.analyses.harmonic_balance import frequency_response_hb
from aeroplate.studies import frequency_response

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _unit import machine_unit_s, settings  # noqa: E402

try:
    from aeroplate.studies.figures import study_case
except ImportError:  # the layout before the restructuring
    from aeroplate.studies.reproduce import study_case


def main():
    case, _ = study_case(Case.default())
    system = build(case).system("rom")
    U, a0 = 20.0, 0.0
    frequency_response_hb(system, U, a0, 4.0, 5.0, stability=False)  # warm-up
    frequency_response(system, U, a0, [4.0, 4.5], duration=0.5)
    t = time.perf_counter()
    curve = frequency_response_hb(system, U, a0, 4.0, 16.0)
    t_hb = time.perf_counter() - t
    t = time.perf_counter()
    frequency_response_hb(system, U, a0, 4.0, 16.0, stability=False)
    t_hb_nostab = time.perf_counter() - t
    grid = np.unique(np.round(curve.frequency_hz, 6))
    t = time.perf_counter()
    frequency_response(system, U, a0, grid, "up", duration=3.0)
    t_march = time.perf_counter() - t
    print(f"HB curve: {curve.frequency_hz.size} points, H = {curve.harmonics}, "
          f"peak {curve.peak_frequency_hz:.3f} Hz, folds "
          f"{[round(f, 3) for f, _ in curve.folds]}")
    print(f"HB with stability      {t_hb:8.2f} s")
    print(f"HB without stability   {t_hb_nostab:8.2f} s")
    print(f"march stepping ({grid.size} frequencies x 3 s) {t_march:8.2f} s")
    print(f"ratio march / HB: {t_march / t_hb:.2f} (with stability), "
          f"{t_march / t_hb_nostab:.2f} (without)")
    unit = machine_unit_s()
    print(f"machine unit {unit:.3f} s (benchmarks/_unit.py); HB {t_hb / unit:.3f} units with "
          f"stability, {t_hb_nostab / unit:.3f} without; march {t_march / unit:.3f} units; "
          f"settings {settings()}")


if __name__ == "__main__":
    main()
