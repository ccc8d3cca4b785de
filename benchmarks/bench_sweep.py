"""Sweep throughput: points/s and the client's CPU per point, beside the batched march.

The workload: the ``simulate`` analysis of the study configuration (1 s per point) over
airspeed x gust frequency x alpha0, N points (default 400), run by ``run_sweep`` into a
fresh zarr store with the synchronous scheduler and with local clusters of 1, 2 and 4
workers; beside it the same points through ``simulate_batch`` in this process.  The
client's CPU per point is this process's CPU time (``time.process_time``: the workers are
other processes) over the points.  One BLAS thread.

    python benchmarks/bench_sweep.py [--points 400] [--workers 1,2,4] [--blocks 1,8,32]

``--blocks`` runs two local workers once more for each largest block size (the runner's
``MAX_BLOCK``; 1 is a task a point, as before the blocks).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _unit import report  # noqa: E402

SPEC = """\
analysis = "simulate"
[axes]
U = {speeds}
"gust.frequency_hz" = {freqs}
alpha0_deg = [0.5, 1.0]
[case]
lattice = {{load_point = "centre"}}
rom = {{selection = "slowest-excluding-wake-relaxation"}}
[settings]
duration = 1.0
gust = {{kind = "harmonic", amplitude_deg = 0.75}}
"""


def spec_text(n_points: int) -> str:
    n_f = 20
    n_u = max(1, n_points // (2 * n_f))
    speeds = [round(float(u), 3) for u in np.linspace(10.0, 25.0, n_u)]
    freqs = [round(float(f), 3) for f in np.linspace(2.0, 30.0, n_f)]
    return SPEC.format(speeds=speeds, freqs=freqs)


def run(text: str, scheduler: str, workers: int | None) -> dict:
    from aeroplate.sweeps import run_sweep
    stamps = []
    with tempfile.TemporaryDirectory() as tmp:
        c0, t0 = time.process_time(), time.perf_counter()
        res = run_sweep(text, Path(tmp) / "s.zarr", scheduler=scheduler, workers=workers,
                        progress=lambda i, n, label: stamps.append((i, time.perf_counter())))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    # the steady rate: from a quarter of the points on (after the cluster's start, the
    # workers' model loads and the first blocks)
    q = next(k for k, (i, _) in enumerate(stamps) if i >= len(stamps) // 4)
    steady = (stamps[-1][0] - stamps[q][0]) / max(stamps[-1][1] - stamps[q][1], 1e-9)
    return {"points": res.done, "wall_s": wall, "client_cpu_s": cpu, "steady": steady}


def batched(text: str) -> dict:
    from aeroplate import build
    from aeroplate.analyses.simulation import simulate_batch
    from aeroplate.gusts import Harmonic
    from aeroplate.sweeps.spec import load_spec
    sp = load_spec(text)
    system = build(sp.case, warn=False).system("rom")
    axes = {a.name: a.values for a in sp.axes}
    cases = [(float(u), float(a), Harmonic(frequency=float(f), amplitude_deg=0.75), 1.0)
             for u in axes["U"] for f in axes["gust.frequency_hz"] for a in axes["alpha0_deg"]]
    t0 = time.perf_counter()
    simulate_batch(system, cases, keep=lambda i, r: r.tip.rms_deflection_m)
    return {"points": len(cases), "wall_s": time.perf_counter() - t0}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=400)
    ap.add_argument("--workers", default="1,2,4")
    ap.add_argument("--blocks", default="")
    args = ap.parse_args(argv)
    text = spec_text(args.points)
    run(spec_text(40), "synchronous", None)  # warm-up: the model, the numba cache
    out = {}
    b = batched(text)
    out["batched_s"] = b["wall_s"]
    print(f"batched in process: {b['points']} points in {b['wall_s']:.2f} s "
          f"({b['points'] / b['wall_s']:.0f} points/s)")
    for scheduler, workers in [("synchronous", None)] + [
            ("local", int(w)) for w in args.workers.split(",")]:
        r = run(text, scheduler, workers)
        name = scheduler if workers is None else f"local{workers}"
        out[f"{name}_s"] = r["wall_s"]
        print(f"{name:12s} {r['points']} points in {r['wall_s']:6.2f} s: "
              f"{r['points'] / r['wall_s']:6.1f} points/s ({r['steady']:6.1f} steady, from a "
              f"quarter on), client CPU "
              f"{1e3 * r['client_cpu_s'] / r['points']:.2f} ms per point")
    from aeroplate.sweeps import runner
    default_block = runner.MAX_BLOCK
    for size in [int(b) for b in args.blocks.split(",") if b]:
        runner.MAX_BLOCK = size
        try:
            r = run(text, "local", 2)
        finally:
            runner.MAX_BLOCK = default_block
        out[f"local2_block{size}_s"] = r["wall_s"]
        print(f"local2, blocks of at most {size:3d}: {r['points'] / r['wall_s']:6.1f} points/s "
              f"({r['steady']:6.1f} steady), client CPU "
              f"{1e3 * r['client_cpu_s'] / r['points']:.2f} ms per point")
    return out


if __name__ == "__main__":
    report(main())
