"""Coupled system: per-speed block rebuild, one nonlinear step (ROM vs full order), and
the flutter curve of the CLI example (5 angles, 81 speeds), all in one run.

Run: python benchmarks/bench_aeroelastic.py
"""

from __future__ import annotations

import time

import numpy as np

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from _unit import report  # noqa: E402



def main() -> dict:
    import aeroplate
    from aeroplate.aeroelastic.blocks import _blocks
    from aeroplate.analyses.flutter import flutter_scan

    model = aeroplate.build(aeroplate.Case.default())
    t0 = time.perf_counter()
    model.aero_spectrum
    t_spec = time.perf_counter() - t0
    rom = model.system("rom")
    full = model.system("full")
    rom.blocks(20.0)  # imports once
    speeds = np.linspace(10, 40, 30)
    t0 = time.perf_counter()
    _blocks.cache_clear()
    for U in speeds:
        rom.blocks(float(U))
        rom.step_matrices(float(U))
    t_blocks = (time.perf_counter() - t0) / speeds.size

    def per_step(system, duration, **kw):
        eq = system.static(30.0, 1.0)
        pert = np.zeros(system.n_modes)
        pert[:3] = 2e-5
        system.march(30.0, 1.0, 0.01, initial=eq, perturbation=pert, **kw)  # warm (JIT)
        t = time.perf_counter()
        run = system.march(30.0, 1.0, duration, initial=eq, perturbation=pert, **kw)
        return (time.perf_counter() - t) / (run.q.shape[0] - 1), run.newton_iterations.mean()

    t_rom, it_rom = per_step(rom, 4.0)
    t_rom_np, _ = per_step(rom, 1.0, compiled=False)
    t_full, _ = per_step(full, 0.3)
    t0 = time.perf_counter()
    for a in (0, 0.5, 1, 1.5, 2):
        flutter_scan(rom, a, np.arange(5, 45 + 1e-9, 0.5))
    t_flutter = time.perf_counter() - t0
    print(f"aerodynamic Schur form (once per lattice)   {t_spec:8.3f} s")
    print(f"ROM blocks for a new airspeed               {t_blocks * 1e3:8.2f} ms  (target <= 50 ms)")
    print(f"nonlinear step, ROM (R_a = 9), compiled     {t_rom * 1e6:8.1f} us  (target <= 20 us; "
          f"{it_rom:.2f} Newton iterations per step)")
    print(f"nonlinear step, ROM, numpy loop             {t_rom_np * 1e6:8.1f} us  "
          f"(numpy / compiled = {t_rom_np / t_rom:.1f})")
    print(f"nonlinear step, full order (645 vortices)   {t_full * 1e6:8.1f} us  "
          f"(full / ROM = {t_full / t_rom:.1f})")
    print(f"flutter curve, 5 angles x 81 speeds (ROM)   {t_flutter:8.2f} s   (target <= 20 s)")
    return {"blocks_s": t_blocks, "rom_step_s": t_rom, "rom_step_numpy_s": t_rom_np, "full_step_s": t_full,
            "flutter_s": t_flutter}


if __name__ == "__main__":
    report(main())
