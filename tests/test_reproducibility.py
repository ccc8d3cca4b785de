"""The reproducibility contract of docs/reproducibility.md, kept by subprocesses.

On one machine and package version a result is bit-identical whatever the environment's BLAS
variables say (the library applies its own threading policy, aeroplate.runtime). Settled
results agree within a stated tolerance under another BLAS kernel and another thread count.
Where a run grows until Newton's method fails, the step at which it fails is not part of
the contract, and nothing here asserts it.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import numpy as np
import pytest

# Settled results of the default case: a static solve, a flutter onset, a short frequency
# stepping around the 20 m/s resonance and a harmonic-gust run (each settles: no growing
# branch has time to matter in these few seconds).
SCRIPT = r'''
import json, sys
import aeroplate
from aeroplate import runtime
from aeroplate.gusts import Harmonic
from aeroplate.studies import frequency_response

m = aeroplate.build(aeroplate.Case.default())
out = {}
out["static_tip_over_h"] = m.static(20.0, 1.0).tip_deflection_over_thickness
on = m.flutter(alpha0_deg=[0.0], speeds="5:45:0.5").branches[0].first_physical_onset
out["onset_speed_m_s"], out["onset_frequency_hz"] = on["speed_m_s"], on["frequency_hz"]
r = frequency_response(m.system("rom"), 20.0, 1.0, [11.5, 12.0, 12.5], "up")
out["fr_peak_hz"], out["fr_peak_rms"] = r.peak_frequency_hz, r.peak_rms_over_thickness
out["fr_all_settled"] = bool(r.settled.all())
s = m.simulate(20.0, 1.0, Harmonic(frequency=10.0), 3.0)
out["sim_rms"], out["sim_settled"] = s.tip.rms_deflection_over_thickness, s.settled
out["blas_inside"] = runtime.blas_limited(runtime.current_blas_threads)()
out["kernel"] = sorted({lib["architecture"] for lib in
                        __import__("threadpoolctl").threadpool_info() if "architecture" in lib})
print(json.dumps(out))
'''

#: Relative agreement of settled results across BLAS kernels and thread counts: measured
#: 1.4e-11 (static), 2.5e-11 (onset), 1.0e-10 (the stepping's RMS), 4.1e-11 (the run's RMS)
#: between OpenBLAS's Haswell and SkylakeX kernels, each building its model cold; 1e-8
#: leaves a hundredfold margin for other kernels and machines (docs/reproducibility.md).
ACROSS_KERNELS = 1e-8
VALUES = ("static_tip_over_h", "onset_speed_m_s", "onset_frequency_hz", "fr_peak_rms", "sim_rms")


def test_the_policy_holds_inside_the_package_and_restores_the_callers_setting(
        default_model, monkeypatch):
    # the caller runs the BLAS on two threads; inside a package call (here the static solve,
    # seen from its stability check's eigenvalues) it runs on one; afterwards on two again, also
    # when the call raised; nested calls keep the limit; a bad setting is refused by name
    from threadpoolctl import threadpool_limits

    from aeroplate import runtime
    from aeroplate.aeroelastic import statics
    from aeroplate.errors import CaseError
    seen = []
    real = np.linalg.eigvals

    def eigvals(*args, **kw):
        seen.append(runtime.current_blas_threads())
        return real(*args, **kw)

    system = default_model.system("rom")
    with threadpool_limits(2, user_api="blas"):
        monkeypatch.setattr(statics.np.linalg, "eigvals", eigvals)
        system.static(21.0, 1.0)
        monkeypatch.undo()
        assert seen and all(t == [1] * len(t) for t in seen), seen
        assert runtime.current_blas_threads() == [2] * len(seen[0])

        @runtime.blas_limited
        def fails():
            assert runtime.blas_limited(runtime.current_blas_threads)() == [1] * len(seen[0])
            raise ValueError("inside")
        with pytest.raises(ValueError):
            fails()
        assert runtime.current_blas_threads() == [2] * len(seen[0])
        monkeypatch.setenv("AEROPLATE_BLAS_THREADS", "two")
        with pytest.raises(CaseError, match="AEROPLATE_BLAS_THREADS.*'two'"):
            system.static(22.0, 1.0)
        assert runtime.current_blas_threads() == [2] * len(seen[0])


def _run(env_changes: dict, cache_dir=None) -> dict:
    env = dict(os.environ)
    for k, v in env_changes.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    if cache_dir is not None:
        env["AEROPLATE_CACHE_DIR"] = str(cache_dir)
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


def _flags() -> set[str]:
    try:
        with open("/proc/cpuinfo") as f:
            return set(next(line for line in f if line.startswith("flags")).split()[2:])
    except (OSError, StopIteration):
        return set()


def second_kernel() -> str | None:
    """An OpenBLAS kernel other than the one this process runs (OPENBLAS_CORETYPE), or None
    where the machine is not x86-64 with AVX2."""
    if platform.machine() not in ("x86_64", "AMD64") or "avx2" not in _flags():
        return None
    from threadpoolctl import threadpool_info
    now = {lib.get("architecture", "") for lib in threadpool_info()}
    if "Haswell" not in now:
        return "Haswell"
    return "SkylakeX" if "avx512f" in _flags() else "Sandybridge"


@pytest.fixture(scope="module")
def here(default_model):
    """The results in a subprocess with this session's environment and warm model cache."""
    return _run({})


def test_the_blas_variables_do_not_change_a_result(here):
    # two BLAS threads asked for by the environment: the library's policy (one thread)
    # holds inside its calls, and every value is bit for bit the same
    two = _run({"OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2", "MKL_NUM_THREADS": "2"})
    assert two["blas_inside"] == [1] * len(two["blas_inside"])
    assert {k: two[k] for k in VALUES} == {k: here[k] for k in VALUES}
    assert here["fr_peak_hz"] == 12.0 and here["fr_all_settled"] and here["sim_settled"]


@pytest.mark.skipif(second_kernel() is None, reason="needs an x86-64 CPU with AVX2")
def test_settled_results_agree_under_a_second_kernel_and_two_threads(here):
    other = _run({"OPENBLAS_CORETYPE": second_kernel()})
    assert other["kernel"] != here["kernel"], (other["kernel"], here["kernel"])
    threads = _run({"AEROPLATE_BLAS_THREADS": "2"})
    assert threads["blas_inside"] == [2] * len(threads["blas_inside"])
    for run in (other, threads):
        assert run["fr_peak_hz"] == here["fr_peak_hz"] and run["fr_all_settled"]
        for k in VALUES:
            assert run[k] == pytest.approx(here[k], rel=ACROSS_KERNELS), k


# The README's frequency-response example and the 10 m/s case of the issue that set the
# contract: long steppings in which the mode-8 artifact grows until Newton fails (at a
# frequency that depends on round-off); the settled peak must not.
STEPPINGS = r'''
import json, sys
import numpy as np
import aeroplate
from aeroplate.studies import frequency_response
m = aeroplate.build(aeroplate.Case.default())
out = []
for U, f, d in ((20.0, np.arange(2.0, 30.01, 0.5), "down"),
                (10.0, np.arange(5.0, 20.01, 0.25), "up")):
    r = frequency_response(m.system("rom"), U, 1.0, f, d, amplitude_deg=0.75)
    out.append([r.peak_frequency_hz, r.peak_rms_over_thickness, r.stopped_hz])
print(json.dumps(out))
'''


@pytest.mark.slow
@pytest.mark.skipif(second_kernel() is None, reason="needs an x86-64 CPU with AVX2")
def test_long_steppings_report_one_settled_peak_under_any_kernel(tmp_path):
    # each kernel builds its own model (cold cache): the whole chain under that kernel
    runs = {}
    for kernel in (None, second_kernel()):
        for threads in ("1", "2"):
            env = dict(os.environ, AEROPLATE_CACHE_DIR=str(tmp_path / f"cache-{kernel}"),
                       AEROPLATE_BLAS_THREADS=threads)
            if kernel is None:
                env.pop("OPENBLAS_CORETYPE", None)
            else:
                env["OPENBLAS_CORETYPE"] = kernel
            done = subprocess.run([sys.executable, "-c", STEPPINGS], env=env,
                                  capture_output=True, text=True, timeout=1800)
            assert done.returncode == 0, done.stderr[-3000:]
            runs[(kernel, threads)] = json.loads(done.stdout)
    first = next(iter(runs.values()))
    assert [p[0] for p in first] == [12.0, 9.25]  # the peaks the issue measured
    for key, run in runs.items():
        for (f, rms, _), (f0, rms0, _) in zip(run, first):
            # the settled peak: the same frequency, its RMS within 1 % (the runs carry the
            # artifact's content, grown from round-off: measured 0.03 % apart at 20 m/s)
            assert f == f0, (key, run)
            assert rms == pytest.approx(rms0, rel=0.01), (key, run)
    stops = {tuple(p[2] for p in run) for run in runs.values()}
    assert all(s[0] is not None for s in stops)  # the 20-m/s stepping stops, somewhere
