"""Vortex-lattice build and one full-order aerodynamic step (default lattice, 645 unknowns).

Run: python benchmarks/bench_aero.py
Compares, in one run, the structured step (wake shift + wing-sized inverse), the
dense explicit propagator (P Gamma + G w) and a step that solves with the LU
factors of A each time.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from _unit import report  # noqa: E402



def best(fn, repeat=7, number=2000):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def main() -> dict:
    import aeroplate
    from aeroplate.aero.vlm import build_lattice, dense_propagator, propagator

    case = aeroplate.Case.default()
    pf = case.geometry.planform_shape()
    build_lattice(pf, case.lattice)  # warm imports
    t0 = time.perf_counter()
    for _ in range(5):
        lat = build_lattice(pf, case.lattice)
    t_build = (time.perf_counter() - t0) / 5
    t0 = time.perf_counter()
    prop = propagator(lat)
    P, G = dense_propagator(lat)
    t_prep = time.perf_counter() - t0
    lu = sla.lu_factor(lat.A)
    rng = np.random.default_rng(0)
    gamma = rng.normal(size=lat.n_unknowns) * 1e-3
    w = rng.normal(size=lat.n_wing) * 1e-3
    out = np.empty_like(gamma)
    t_struct = best(lambda: prop.step(gamma, w, out=out))
    t_dense = best(lambda: P @ gamma + G @ w)
    t_lu = best(lambda: sla.lu_solve(lu, lat.T @ w - lat.B @ gamma), number=300)
    print(f"lattice: {lat.n_wing} wing + {lat.layout.n_wake} wake = {lat.n_unknowns} unknowns")
    print(f"build A, B, T, loads          {t_build * 1e3:8.2f} ms   (target <= 1000 ms)")
    print(f"propagators (structured+dense) {t_prep * 1e3:7.2f} ms")
    print(f"step, structured              {t_struct * 1e6:8.1f} us   (target <= 50 us)")
    print(f"step, dense propagator        {t_dense * 1e6:8.1f} us   ({t_dense / t_struct:.1f}x)")
    print(f"step, LU solve each step      {t_lu * 1e6:8.1f} us   ({t_lu / t_struct:.1f}x)")
    return {"build_s": t_build, "step_structured_s": t_struct, "step_dense_s": t_dense,
            "step_lu_s": t_lu}


if __name__ == "__main__":
    report(main())
