"""Harmonic balance on the cases users run: completion and time over a grid, beside the march.

The grid: four cases (the default case, examples/cases/study-configuration.toml,
examples/cases/rectangle-template-choices.toml and examples/cases/rectangle-recommended.toml)
x U in {10, 20, 30} m/s x alpha0 in {0, 1, 2} deg x gust amplitude {0.5, 1.0} deg, each
``aeroplate frequency-response --frequencies 2:40:1 --json`` run as a user runs it (a
subprocess, one BLAS thread), with ``--method hb`` and, unless ``--hb-only``, with the
march.  Every run's exit status, wall time, whether it covered the range (or where it
stopped, and why), H, whether the harmonic criterion held, and the continuation's steps
and folds go to a JSON file; the summary (completion by case, timings) to stdout, with the
machine unit of benchmarks/_unit.py measured in the same run.

    python benchmarks/bench_hb_grid.py [--out hb-grid.json] [--timeout 900] [--hb-only]
        [--cases default,study,template,recommended] [--stability-method none]

``--stability-method none`` times the curves alone (the march gives no stability verdicts,
so this is the like-for-like comparison of the two methods' curves).

The models are built (and cached) before the timed runs.  The harmonic-balance runs are
made without ``--quiet``: their stage lines on stderr ("continuation with H = 13: 3.8 s",
"stability (monodromy) of 566 points: 1.9 s") give the split of their time, and the
summary says, of the runs slower than the march, in how many the continuation at the
final H alone takes longer than the whole march.  HB is compared only with a march that
covered the range (exit 0): a march that stopped at F Hz (the default case's artifact, at
3-31 Hz) did a fraction of the work, and its time is not that of a march over the range.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _unit import machine_unit_s, settings  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"
CASES = {"default": None,
         "study": EXAMPLES / "study-configuration.toml",
         "template": EXAMPLES / "rectangle-template-choices.toml",
         "recommended": EXAMPLES / "rectangle-recommended.toml"}
SPEEDS = (10.0, 20.0, 30.0)
ALPHAS = (0.0, 1.0, 2.0)
GUSTS = (0.5, 1.0)
FREQUENCIES = "2:40:1"
#: the console script, as a user starts it
AEROPLATE = str(Path(sys.executable).with_name("aeroplate"))
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
       "MKL_NUM_THREADS": "1"}


#: the stage lines of a harmonic-balance run on stderr (printed without --quiet, >= 0.2 s)
CONTINUATION = re.compile(r"^frequency-response: continuation with H = (\d+): ([\d.]+) s$",
                          flags=re.M)
STABILITY = re.compile(r"^frequency-response: stability \((\w+)\) of \d+ points: ([\d.]+) s$",
                       flags=re.M)


def _command(case, U, a, g, method, stability=None):
    # the harmonic balance without --quiet: its stage lines give the split of its time
    quiet = ["--quiet"] if method == "march" else []
    cmd = [AEROPLATE, *quiet, "frequency-response", "--speed", str(U),
           "--alpha0-deg", str(a), "--gust-amplitude-deg", str(g), "--frequencies",
           FREQUENCIES, "--method", method, "--json"]
    if method == "hb" and stability is not None:
        cmd += ["--stability-method", stability]
    return cmd + ([] if case is None else ["--case", str(case)])


def _run(case, U, a, g, method, timeout, stability=None):
    t0 = time.perf_counter()
    try:
        p = subprocess.run(_command(case, U, a, g, method, stability), capture_output=True,
                           text=True, timeout=timeout, env=ENV)
    except subprocess.TimeoutExpired:
        return {"exit": None, "wall_s": time.perf_counter() - t0,
                "message": f"timed out after {timeout:g} s"}
    out = {"exit": p.returncode, "wall_s": time.perf_counter() - t0,
           "stderr_last": (p.stderr.strip().splitlines() or [""])[-1]}
    try:
        d = json.loads(p.stdout)
    except json.JSONDecodeError:
        return out
    if method == "hb":
        by_h: dict = {}
        for h, sec in CONTINUATION.findall(p.stderr):
            by_h[int(h)] = by_h.get(int(h), 0.0) + float(sec)
        out.update(continuation_s=by_h,
                   stability_s=sum(float(sec) for _, sec in STABILITY.findall(p.stderr)))
        f = [q["frequency_hz"] for q in d["points"]]
        out.update(completed=d["completed"], message=d["message"], harmonics=d["harmonics"],
                   harmonics_converged=d["harmonics_converged"], steps=d["steps"],
                   folds=len(d["folds"]), reached_hz=max(f) if f else None,
                   warnings=d["warnings"])
    else:
        out.update(completed=d.get("completed"), message=d.get("stopped") or d.get("message"),
                   computed_hz=d.get("computed_hz"))
    return out


def _split(slow: list) -> str:
    """Where the time of the runs slower than the march went: the continuation(s) at the
    final H alone, against the march's whole run.  Runs without stage lines (timed out, or
    no JSON) are counted apart; stages under 0.2 s print no line and fall in "the rest"."""
    if not slow:
        return "no run slower than the march"
    split = [r for r in slow if "continuation_s" in r["hb"]]
    final = [r["hb"]["continuation_s"].get(r["hb"].get("harmonics"), 0.0) for r in split]
    final_longer = sum(f > r["march"]["wall_s"] for f, r in zip(final, split))
    other = [r["hb"]["wall_s"] - f - r["hb"]["stability_s"] for f, r in zip(final, split)]
    stab = [r["hb"]["stability_s"] for r in split]
    apart = len(slow) - len(split)
    return (f"of those {len(slow)}: the continuation at the final H alone takes longer "
            f"than the march in {final_longer}; totals: final-H continuation "
            f"{sum(final):.0f} s, stability {sum(stab):.0f} s, the rest (start, other H, "
            f"checks) {sum(other):.0f} s" +
            (f"; {apart} timed out or failed, not split" if apart else ""))


def _prebuild(name: str) -> None:
    """Build (and cache) a case's model with a short run, so that no timed run includes
    the cold build; a refused command (exit 2) or an internal error stops the benchmark."""
    p = subprocess.run([AEROPLATE, "--quiet", "frequency-response", "--speed", "10",
                        "--alpha0-deg", "0", "--frequencies", "4:5:1", "--method", "hb",
                        "--json"] + ([] if CASES[name] is None else ["--case", str(CASES[name])]),
                       capture_output=True, text=True, env=ENV)
    if p.returncode not in (0, 1):
        raise SystemExit(f"building the {name} case failed (exit {p.returncode}): "
                         f"{p.stderr.strip()}")


def covered(run: dict) -> bool:
    """Whether a march covered the whole range (exit 0): only such a march's time is "the
    time a march over the same range takes"; one that stopped at F Hz did less work."""
    return run.get("exit") == 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="hb-grid.json")
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--hb-only", action="store_true")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--stability-method", default=None,
                    help="passed to the hb runs (none: the curve alone)")
    args = ap.parse_args(argv)
    os.environ.update(ENV)  # the machine unit, measured in this process, on the runs' thread
    names = args.cases.split(",")
    for name in names:  # build (and cache) each model before the timed runs
        _prebuild(name)
    unit = machine_unit_s()
    methods = ("hb",) if args.hb_only else ("hb", "march")
    rows = []
    for name, U, a, g in itertools.product(names, SPEEDS, ALPHAS, GUSTS):
        row = {"case": name, "speed": U, "alpha0_deg": a, "gust_deg": g}
        for m in methods:
            row[m] = _run(CASES[name], U, a, g, m, args.timeout, args.stability_method)
        rows.append(row)
        h = row["hb"]
        print(f"{name:12s} U={U:4.0f} a={a:3.0f} g={g:3.1f}  hb exit {h['exit']} "
              f"{h['wall_s']:7.1f} s H={h.get('harmonics')} steps={h.get('steps')}"
              + (f"  march exit {row['march']['exit']} {row['march']['wall_s']:6.1f} s"
                 if "march" in row else ""), flush=True)
        Path(args.out).write_text(json.dumps({"rows": rows, "unit_s": unit}, indent=1))
    unit_end = machine_unit_s()
    print(f"\nmachine unit {unit:.3f} s before, {unit_end:.3f} s after; settings "
          f"{settings()}")
    for name in names:
        mine = [r for r in rows if r["case"] == name]
        done = sum(r["hb"]["exit"] == 0 for r in mine)
        stopped = sum(r["hb"]["exit"] == 1 for r in mine)
        other = len(mine) - done - stopped
        t = [r["hb"]["wall_s"] for r in mine]
        line = (f"{name:12s} hb: {done}/{len(mine)} covered 2-40 Hz, {stopped} stopped "
                f"(exit 1), {other} other; wall {min(t):.1f}-{max(t):.1f} s, "
                f"total {sum(t):.0f} s")
        if "march" in mine[0]:
            tm = [r["march"]["wall_s"] for r in mine]
            same = [r for r in mine if covered(r["march"])]
            slow = [r for r in same if r["hb"]["wall_s"] > r["march"]["wall_s"]]
            line += (f"; march total {sum(tm):.0f} s, covered the range in {len(same)}; "
                     f"hb slower than a march over the same range in {len(slow)}/{len(same)}")
            print(line)
            line = "             " + _split(slow)
        print(line)
    done = sum(r["hb"]["exit"] == 0 for r in rows)
    stopped = sum(r["hb"]["exit"] == 1 for r in rows)
    line = f"all          hb: {done}/{len(rows)} covered 2-40 Hz, {stopped} stopped (exit 1)"
    if rows and "march" in rows[0]:
        same = [r for r in rows if covered(r["march"])]
        faster = sum(r["hb"]["wall_s"] <= r["march"]["wall_s"] for r in same)
        short = sum(r["march"].get("exit") == 1 for r in rows)
        line += (f"; of the {len(same)} runs whose march covered the range, hb as fast or "
                 f"faster in {faster}; the march stopped short (exit 1) in {short}, other "
                 f"{len(rows) - len(same) - short}")
    print(line)
    Path(args.out).write_text(json.dumps({"rows": rows, "unit_s": unit,
                                          "unit_end_s": unit_end, "settings": settings(),
                                          "stability_method": args.stability_method},
                                         indent=1))


if __name__ == "__main__":
    main()
