"""Batched nonlinear march against the single-case march, and the full-order step, in one run.

Run: python benchmarks/bench_batch.py [--json] [--cases N] [--duration S] [--repeat R]

The same cases (nonlinear ROM, speeds 15-33 m/s, alpha0 0-2 deg, a small
perturbation of modes 1-3, every other case in a harmonic gust, 0.5 s each) are
marched (a) one by one with the compiled single march ``system.march`` and (b)
together with ``march_batch`` on its worker threads, storing the full histories or
only the tip.  The static equilibria are computed once, before timing, and
passed to both.  Times are the minimum of ``--repeat`` repeats (the machine is
shared), per case-step.  Thread settings: numba threads = 2, BLAS threads = 1
(OPENBLAS_NUM_THREADS / OMP_NUM_THREADS = 1); the CPU / wall ratio of the batched call
(about 2 when both cores ran it) is printed.

A batch of equal-length cases in which every other one stops at its first step is
timed on two threads against one (the threads take the cases one at a time, so early
stoppers do not idle one of them).

The full-order coupled step (645 vortices) is timed with the dense propagator
and the structured lattice step (what ``system.march`` takes), next to the lattice step
alone (:meth:`aeroplate.aero.vlm.Propagator.step`).
"""

from __future__ import annotations

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from _unit import machine_unit_s  # noqa: E402


def best(fn, repeat, cpu=False):
    """Minimum wall time of ``repeat`` calls (and, with ``cpu``, that call's CPU / wall)."""
    times, out = [], None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        t = time.perf_counter() - t0
        times.append((t, (time.process_time() - c0) / t))
    t, ratio = min(times)
    return (t, ratio, out) if cpu else (t, out)


def cases_for(system, n_cases, duration):
    from aeroplate.aeroelastic.batch import BatchCase

    rng = np.random.default_rng(13)
    nw = system.lattice.n_wing
    x = system.lattice.layout.collocation_x
    out, statics = [], {}
    for i in range(n_cases):
        U = 15.0 + 18.0 * i / max(n_cases - 1, 1)
        alpha = float(i % 3)
        key = (U, alpha)
        if key not in statics:
            statics[key] = system.static(U, alpha)
        pert = np.zeros(system.n_modes)
        pert[:3] = 2e-5 * rng.uniform(0.5, 1.5, size=3)
        gust = None
        if i % 2:
            dt = system.blocks(U).dt
            t = np.arange(int(round(duration / dt)) + 1)[:, None] * dt
            f = rng.uniform(5.0, 30.0)
            gust = -np.radians(0.5) * np.sin(2 * np.pi * f * (t - x[None, :] / U)) * np.ones(nw)
        out.append(BatchCase(U, alpha, duration, perturbation=pert, initial=statics[key],
                             gust_normalwash=gust))
    return out


def uneven_batch(rom, cases, repeat):
    """Two threads against one on equal-length cases of which every other one stops at once.

    The benchmark's first case, repeated (same speed, incidence and length), where every
    even-numbered copy starts 0.5 of modal coordinate 1 away from equilibrium, so that
    Newton's method fails at its first step (as a case past divergence stops early).  The
    fixed split of the cases by predicted length used before dealt equal-length cases out
    in turn, so all the early stoppers went to one thread, which then idled while the other
    ran every long case: two threads took as long as one.  With the threads taking the
    cases one at a time, two threads are about 2x one on two free cores.  (Wall times, not
    the threads' CPU times: the batch's workers are Python threads; when they were a numba
    parallel loop, an OpenMP thread that had run out of cases spun at the loop's end, and
    that counted as CPU time.)
    """
    from aeroplate.aeroelastic.batch import BatchCase, march_batch

    c = cases[0]
    kick = np.zeros(rom.n_modes)
    kick[0] = 0.5
    uneven = [BatchCase(c.speed, c.alpha0_deg, c.duration, initial=c.initial,
                        perturbation=kick if i % 2 == 0 else c.perturbation)
              for i in range(len(cases))]
    t1, one = best(lambda: march_batch(rom, uneven, history="tip", workers=1), repeat)
    t2, two = best(lambda: march_batch(rom, uneven, history="tip", workers=2), repeat)
    assert np.array_equal(one.tip_deflection, two.tip_deflection, equal_nan=True)
    return {"uneven_early_stops": int(np.count_nonzero(two.status != 0)),
            "uneven_two_over_one_thread_speedup": t1 / t2}


def full_order_steps(model, repeat):
    from aeroplate.aero.vlm import propagator
    from aeroplate.aeroelastic.batch import BatchCase, march_batch

    full = model.system("full")
    eq = full.static(25.0, 1.0)
    pert = np.zeros(full.n_modes)
    pert[:2] = 1e-4
    short, long = (BatchCase(25.0, 1.0, T, perturbation=pert, initial=eq) for T in (0.02, 0.4))
    res = {}
    for name, step in (("dense", "dense"), ("structured", "structured")):
        march_batch(full, [short], aero_step=step)  # compile / warm
        t_long, run = best(lambda: march_batch(full, [long], aero_step=step, history="tip"),
                           repeat + 2)
        t_short, run_s = best(lambda: march_batch(full, [short], aero_step=step, history="tip"),
                              repeat + 2)
        # the difference of two durations removes the per-run setup
        res[name] = (t_long - t_short) / (run.steps_done[0] - run_s.steps_done[0])
    full.march(25.0, 1.0, 0.02, initial=eq, perturbation=pert)
    t_today, r = best(lambda: full.march(25.0, 1.0, 0.3, initial=eq, perturbation=pert), repeat)
    prop = propagator(model.lattice)
    g = np.random.default_rng(0).normal(size=model.lattice.n_unknowns) * 1e-3
    w = np.random.default_rng(1).normal(size=model.lattice.n_wing) * 1e-3
    out = np.empty_like(g)

    def lattice():
        for _ in range(500):
            prop.step(g, w, out=out)

    t_lat, _ = best(lattice, repeat)
    return {"full_order_march_us_per_step": t_today / (r.q.shape[0] - 1) * 1e6,
            "full_order_dense_kernel_us_per_step": res["dense"] * 1e6,
            "full_order_structured_kernel_us_per_step": res["structured"] * 1e6,
            "lattice_step_us": t_lat / 500 * 1e6}


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.add_argument("--cases", type=int, default=32)
    p.add_argument("--duration", type=float, default=0.5, help="s per case")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--no-full-order", action="store_true")
    args = p.parse_args(argv)

    import numba

    import aeroplate
    from aeroplate.aeroelastic.batch import march_batch

    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    model = aeroplate.build(aeroplate.Case.default())
    rom = model.system("rom")
    cases = cases_for(rom, args.cases, args.duration)

    def single():
        return [rom.march(c.speed, c.alpha0_deg, c.duration, initial=c.initial,
                          perturbation=c.perturbation, gust_normalwash=c.gust_normalwash)
                for c in cases]

    march_batch(rom, cases[:2])  # compile (or load the cache)
    rom.march(20.0, 1.0, 0.01)
    t_single, runs = best(single, args.repeat)
    t_batch, cpu_batch, batch = best(lambda: march_batch(rom, cases), args.repeat, cpu=True)
    t_tip, tip = best(lambda: march_batch(rom, cases, history="tip"), args.repeat)
    unit = machine_unit_s()
    steps = sum(r.q.shape[0] - 1 for r in runs)
    identical = all(np.array_equal(r.q, b.q) and np.array_equal(r.v, b.v)
                    for r, b in zip(runs, batch.results()))
    out = {"single_us_per_case_step": t_single / steps * 1e6,
           "batched_us_per_case_step": t_batch / steps * 1e6,
           "n_cases": len(cases),
           "speedup": t_single / t_batch,
           "batched_tip_only_us_per_case_step": t_tip / steps * 1e6,
           "speedup_tip_only": t_single / t_tip,
           "machine_unit_s": unit,
           "single_per_case_step_in_units": t_single / steps / unit,
           "batched_per_case_step_in_units": t_batch / steps / unit,
           "case_steps": int(steps),
           "newton_iterations_per_step":
               float(sum(r.newton_iterations.sum() for r in runs) / steps),
           "bit_identical": bool(identical),
           # ~2 when both cores ran the batch, ~1 when another process held one
           "batched_cpu_over_wall": float(cpu_batch),
           "numba_threads": int(numba.get_num_threads()),
           # the batch's workers are Python threads (numba's count of them, numba_threads)
           "batch_threads": "python threads (march_cases without the GIL)",
           "blas_threads": int(os.environ["OPENBLAS_NUM_THREADS"]),
           "load_average_1min": float(os.getloadavg()[0])}
    out.update(uneven_batch(rom, cases, args.repeat))
    if not args.no_full_order:
        out.update(full_order_steps(model, args.repeat))
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{len(cases)} cases, {steps} case-steps, "
              f"{out['newton_iterations_per_step']:.2f} Newton iterations per step; "
              f"numba threads {out['numba_threads']} ({out['batch_threads']}), "
              f"BLAS threads {out['blas_threads']}, load {out['load_average_1min']:.2f}, "
              f"batch CPU / wall {out['batched_cpu_over_wall']:.2f}")
        print(f"machine unit (5 eig of 400 x 400) {unit:.3f} s")
        print(f"single-case march, in a loop   {out['single_us_per_case_step']:7.2f} us per "
              f"case-step ({out['single_per_case_step_in_units'] * 1e6:.2f} units x 1e-6)")
        print(f"batched, full histories        {out['batched_us_per_case_step']:7.2f} us   "
              f"({out['speedup']:.1f}x the march; "
              f"{out['batched_per_case_step_in_units'] * 1e6:.2f} units x 1e-6)")
        tip_only = out["batched_tip_only_us_per_case_step"]
        print(f"batched, tip and final state   {tip_only:7.2f} us   "
              f"({out['speedup_tip_only']:.1f}x)")
        print(f"bit-identical per case         {identical}")
        print(f"uneven batch, 2 threads over 1 {out['uneven_two_over_one_thread_speedup']:7.2f}x  "
              f"({out['uneven_early_stops']} of {len(cases)} cases stop at their first step)")
        if not args.no_full_order:
            print(f"full-order step, march today   {out['full_order_march_us_per_step']:7.1f} us")
            dense = out["full_order_dense_kernel_us_per_step"]
            fast = out["full_order_structured_kernel_us_per_step"]
            print(f"full-order step, dense kernel  {dense:7.1f} us")
            print(f"full-order step, structured    {fast:7.1f} us   (lattice step alone "
                  f"{out['lattice_step_us']:.1f} us; target <= 2x)")
    return out


if __name__ == "__main__":
    main()
