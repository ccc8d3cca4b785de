"""Sweeps: the spec, the store, the dask path, resume after SIGKILL, failures.

The reference of every sweep is the library run point by point (the same
functions called directly, outside the sweep machinery): a sweep must store
those numbers at the right coordinates (to a few ulps, see ``_close``); and the
stores of two runs of one sweep, on any scheduler and however often
interrupted, must be identical (bit for bit: each point is independent of the
others and computed by the same arithmetic with one BLAS thread).
"""

from __future__ import annotations

import dataclasses
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("zarr")

from aeroplate.errors import CaseError, ConvergenceError  # noqa: E402
from aeroplate.sweeps import example_spec, load_spec, run_sweep  # noqa: E402
from aeroplate.sweeps import analyses as sweep_analyses  # noqa: E402
from aeroplate.sweeps import runner  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

STATIC_SPEC = """
analysis = "static"
[axes]
U = "10:20:5"
alpha0_deg = [0.5, 1.0]
"""

STABILITY_SPEC = """
analysis = "stability"
[axes]
U = [12.0, 24.0]
alpha0_deg = [0.0, 1.5]
"lattice.load_point" = ["quarter-chord", "centre"]
"""

# Points of about 0.1 s each (1.5 s of gust response at 10-20 m/s), so that a
# subprocess can be killed while the sweep runs.
SIMULATE_SPEC = """
analysis = "simulate"
[axes]
U = [10.0, 15.0, 20.0]
"gust.frequency_hz" = [6.0, 9.0, 12.0, 15.0]
[settings]
alpha0_deg = 1.0
duration = 1.5
gust = {amplitude_deg = 0.5}
"""


def _open(path):
    return xr.open_zarr(path).load()


def _close(stored, reference):
    """The stored number is the library's at that point.

    Not bit for bit: the reference uses another model object than the sweep's (built
    in memory, or read back from the disk cache), and the Newton solve and LAPACK's
    eigensolver may take other SIMD paths on other array alignments.  Both are
    backward stable, so results agree to a few ulps times the condition of the
    problem; 1e-10 relative is far below any physical difference and far above that.
    """
    np.testing.assert_allclose(float(stored), reference, rtol=1e-10, atol=0.0)


def _stores_agree(path, reference):
    """Every variable of the store at ``path`` is the reference store's: numbers computed in
    other processes to the tolerance of :func:`_close`, the rest (status, errors) exactly."""
    ds, ref = _open(path), _open(reference)
    for name in ref.data_vars:
        if ref[name].dtype.kind == "f":
            np.testing.assert_allclose(ds[name].values, ref[name].values, rtol=1e-10)
        else:
            np.testing.assert_array_equal(ds[name].values, ref[name].values)


def test_static_sweep_equals_points_one_by_one(default_model, tmp_path):
    res = run_sweep(STATIC_SPEC, tmp_path / "s.zarr", scheduler="synchronous")
    assert res.to_dict()["n_points"] == 6 and res.done == 6 and res.failed == 0
    ds = _open(tmp_path / "s.zarr")
    system = default_model.system("rom")
    for U in (10.0, 15.0, 20.0):
        for a in (0.5, 1.0):
            eq = system.static(U, a)
            point = ds.sel(U=U, alpha0_deg=a)
            _close(point.tip_deflection_over_thickness, eq.tip_deflection_over_thickness)
            _close(point.tip_deflection_m, eq.tip_deflection)
            assert int(point.status) == 1 and str(point.error.values) == ""
    assert ds.attrs["analysis"] == "static"
    assert ds.attrs["spec_toml"] == STATIC_SPEC
    assert ds.attrs["case_toml"] == default_model.case.to_toml()
    assert ds.tip_deflection_m.attrs["units"] == "m"


def test_stability_sweep_equals_points_and_dask_equals_in_process(default_model, tmp_path):
    """Stability over (U, alpha0, load point): the LocalCluster of worker processes stores
    exactly what the in-process path stores, and both are the library's numbers."""
    import aeroplate
    from aeroplate.analyses.flutter import stability

    local = run_sweep(STABILITY_SPEC, tmp_path / "sync.zarr", scheduler="synchronous")
    dask = run_sweep(STABILITY_SPEC, tmp_path / "dask.zarr", scheduler="local", workers=2)
    assert local.done == dask.done == 8 and dask.workers == 2
    a, b = _open(tmp_path / "sync.zarr"), _open(tmp_path / "dask.zarr")
    assert a.identical(b)
    centre = aeroplate.build(dataclasses.replace(
        default_model.case, lattice=dataclasses.replace(default_model.case.lattice,
                                                        load_point="centre")))
    for lp, model in (("quarter-chord", default_model), ("centre", centre)):
        for U in (12.0, 24.0):
            p = stability(model.system("rom"), U, 1.5)
            point = a.sel(U=U, alpha0_deg=1.5, **{"lattice.load_point": lp})
            _close(point.max_abs_eigenvalue, p.max_abs_eigenvalue)
            _close(point.critical_frequency_hz, p.critical_frequency_hz)
            assert float(point.stable) == float(p.stable)


def _status(path):
    import zarr
    try:
        return np.asarray(zarr.open_group(str(path), mode="r")["status"][...])
    except Exception:  # noqa: BLE001 - not created yet (or being renamed into place)
        return None


def _sweep_subprocess(tmp_path, name):
    """SIMULATE_SPEC running in a real Python subprocess into tmp_path / name (in process
    there, scheduler 'synchronous'): (spec path, store path, the Popen).

    Its progress callback waits 0.25 s after each point is written: a point takes only
    15-20 ms once the model is loaded, so unpaced, a poll of the store (tens of ms) could
    see none done and then all twelve (it did once in CI), and the kill missed the sweep.
    The pause changes nothing that is written."""
    spec = tmp_path / "SPEC.toml"
    spec.write_text(SIMULATE_SPEC)
    store = tmp_path / name
    code = ("import time; from aeroplate.sweeps import run_sweep; "
            f"run_sweep({str(spec)!r}, {str(store)!r}, scheduler='synchronous', "
            "progress=lambda i, n, label: time.sleep(0.25))")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-c", code], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return spec, store, proc


def test_resume_after_sigkill_is_identical(default_model, tmp_path):
    """A real subprocess runs the sweep and is SIGKILLed after a random number of points;
    resuming computes only the rest, and the store equals an uninterrupted run's."""
    rng = random.Random(1313)
    kill_after = rng.randint(2, 8)
    spec, store, proc = _sweep_subprocess(tmp_path, "killed.zarr")
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            st = _status(store)
            if st is not None and np.count_nonzero(st == 1) >= kill_after:
                break
            if proc.poll() is not None:
                break
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-2000:]
    done_at_kill = int(np.count_nonzero(_status(store) == 1))
    assert kill_after <= done_at_kill < 12  # killed mid-sweep
    resumed = run_sweep(spec, store, scheduler="synchronous", resume=True)
    assert resumed.skipped_done == done_at_kill
    assert resumed.computed == 12 - done_at_kill and resumed.done == 12
    whole = run_sweep(spec, tmp_path / "whole.zarr", scheduler="synchronous")
    assert whole.done == 12
    assert _open(store).identical(_open(tmp_path / "whole.zarr"))
    # a completed store resumes to itself, computing nothing
    again = run_sweep(spec, store, scheduler="synchronous", resume=True)
    assert again.computed == 0 and again.skipped_done == 12


def test_a_corrupt_or_foreign_store_is_refused_clearly(tmp_path):
    # a corrupt zarr.json was an "internal error: JSONDecodeError" (exit 1)
    import warnings
    bad = tmp_path / "corrupt.zarr"
    bad.mkdir()
    (bad / "zarr.json").write_text("garbage")
    with pytest.raises(CaseError, match=r"'.*corrupt.zarr' is not a readable sweep store"):
        run_sweep(STATIC_SPEC, bad, scheduler="synchronous", resume=True)
    plain = tmp_path / "plain.zarr"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        xr.Dataset({"a": ("x", np.arange(3.0))}).to_zarr(plain, zarr_format=3)
    with pytest.raises(CaseError, match=r"not a readable sweep store \(no sweep_format"):
        run_sweep(STATIC_SPEC, plain, scheduler="synchronous", resume=True)


def test_a_run_removes_what_a_run_killed_while_creating_the_store_left(default_model, tmp_path):
    # SIGKILL between the temporary directory and its rename left .x.zarr.*.tmp for good
    # (a newcomer's report): the next run, holding the writer lock, removes it
    stale = tmp_path / ".x.zarr.k3j2l1.tmp"
    (stale / "status").mkdir(parents=True)
    other = tmp_path / ".y.zarr.k3j2l1.tmp"  # another store's: left alone
    other.mkdir()
    run_sweep(STATIC_SPEC.replace('"10:20:5"', "[10.0]"), tmp_path / "x.zarr",
              scheduler="synchronous")
    assert not stale.exists() and other.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".y.zarr.k3j2l1.tmp", "x.zarr",
                                                           "x.zarr.lock"]


def test_second_writer_is_refused_and_a_killed_writer_releases_the_store(
        default_model, tmp_path, monkeypatch):
    """Two runs must not write one store: while a real subprocess runs the sweep, a
    second run (resume) is refused with the holder's pid before it computes anything; once
    the holder is SIGKILLed the operating system releases its lock and the store
    resumes to the uninterrupted result."""
    spec, store, proc = _sweep_subprocess(tmp_path, "shared.zarr")
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            st = _status(store)
            if st is not None and np.count_nonzero(st == 1) >= 1:
                break
            time.sleep(0.01)
        assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
        evaluated = []
        monkeypatch.setattr(runner, "evaluate_block", lambda *a, **k: evaluated.append(a))
        with pytest.raises(CaseError, match=rf"being written by another run \(pid {proc.pid} "):
            run_sweep(spec, store, scheduler="synchronous", resume=True)
        link = tmp_path / "link.zarr"  # the same store by another path: the same lock
        link.symlink_to(store, target_is_directory=True)
        with pytest.raises(CaseError, match=rf"being written by another run \(pid {proc.pid} "):
            run_sweep(spec, link, scheduler="synchronous", resume=True)
        assert evaluated == []  # refused before computing anything
        monkeypatch.undo()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert (tmp_path / "shared.zarr.lock").is_file()  # beside the store, not in it
    resumed = run_sweep(spec, store, scheduler="synchronous", resume=True)
    assert resumed.done == 12
    assert run_sweep(spec, tmp_path / "whole.zarr", scheduler="synchronous").done == 12
    assert _open(store).identical(_open(tmp_path / "whole.zarr"))


def test_simulate_point_equals_the_library(default_model, tmp_path):
    from aeroplate.analyses.simulation import simulate
    from aeroplate.gusts import Harmonic

    spec = SIMULATE_SPEC.replace("[10.0, 15.0, 20.0]", "[15.0]").replace(
        "[6.0, 9.0, 12.0, 15.0]", "[9.0]")
    run_sweep(spec, tmp_path / "one.zarr", scheduler="synchronous")
    point = _open(tmp_path / "one.zarr").sel(U=15.0, **{"gust.frequency_hz": 9.0})
    r = simulate(default_model.system("rom"), 15.0, 1.0,
                 Harmonic(amplitude_deg=0.5, frequency=9.0), 1.5)
    _close(point.rms_deflection_over_thickness, r.tip.rms_deflection_over_thickness)
    _close(point.dominant_frequency_hz, r.tip.dominant_frequency_hz)
    _close(point.rms_velocity_m_s, r.tip.rms_velocity_m_s)


def test_failing_point_is_recorded_and_the_sweep_goes_on(default_model, tmp_path, monkeypatch):
    kind = sweep_analyses.ANALYSES["static"]

    def failing(model, p, st):  # an injected failure at one speed
        if p["U"] == 15.0:
            raise ConvergenceError("static equilibrium lost (injected)")
        return kind.run(model, p, st)

    monkeypatch.setitem(sweep_analyses.ANALYSES, "static", dataclasses.replace(kind, run=failing))
    seen = []
    res = run_sweep(STATIC_SPEC, tmp_path / "f.zarr", scheduler="synchronous",
                    progress=lambda i, n, label: seen.append((i, n, label)))
    assert (res.done, res.failed) == (4, 2)
    ds = _open(tmp_path / "f.zarr")
    bad = ds.sel(U=15.0)
    assert (bad.status.values == 2).all()
    assert all("ConvergenceError: static equilibrium lost (injected)" == str(e)
               for e in bad.error.values)
    assert np.isnan(bad.tip_deflection_m.values).all()
    assert (ds.sel(U=[10.0, 20.0]).status.values == 1).all()
    assert seen[0][:2] == (0, 6) and seen[-1][:2] == (6, 6) and "ETA" in seen[-1][2]


def test_frequency_response_partial_result_is_kept(default_model, tmp_path, fail_march):
    """A frequency stepping that stops keeps what it computed: status 2, values kept."""
    fail_march(3)
    spec = """
analysis = "frequency-response"
[axes]
alpha0_deg = [1.0]
[settings]
U = 10.0
frequencies = [6.0, 8.0, 10.0]
duration = 0.5
"""
    res = run_sweep(spec, tmp_path / "fr.zarr", scheduler="synchronous")
    assert res.failed == 1
    ds = _open(tmp_path / "fr.zarr").isel(alpha0_deg=0)
    assert "ran away (injected)" in str(ds.error.values)
    rms = ds.rms_deflection_over_thickness.values
    assert np.isfinite(rms[:2]).all() and np.isnan(rms[2])


def test_a_simulate_point_that_stops_early_keeps_what_it_computed(default_model, tmp_path,
                                                                 monkeypatch):
    """As ``aeroplate simulate`` does (keep_partial): a run that stops early is stored with
    its statistics up to where it stopped, marked failed with the reason.  The sweep had
    stored only NaN (a newcomer's report: 45 m/s, 93 Hz, 60 s stops at 19 s)."""
    import dataclasses

    from aeroplate.aeroelastic.system import CoupledSystem
    from aeroplate.errors import DivergenceError

    real = CoupledSystem.march

    def stops_at_15(self, speed, *args, **kw):
        r = real(self, speed, *args, **kw)
        if speed != 15.0:
            return r
        rows = 150  # about 0.25 s of the 0.5 s run (296 rows)
        raise DivergenceError("ran away (injected)", partial=dataclasses.replace(
            r, q=r.q[:rows].copy(), v=r.v[:rows].copy(),
            newton_iterations=r.newton_iterations[:rows - 1], completed=False))

    monkeypatch.setattr(CoupledSystem, "march", stops_at_15)
    # the two points go to the batched march as one block: its run at 15 m/s is made to
    # fail there too, and is run again alone (the single march above), as evaluate does
    from aeroplate.analyses import simulation
    batch = simulation.simulate_batch

    def batch_stops_at_15(system, runs, **kw):
        out = batch(system, runs, **kw)
        return [DivergenceError("ran away (injected)") if run[0] == 15.0 else r
                for run, r in zip(runs, out)]
    monkeypatch.setattr(simulation, "simulate_batch", batch_stops_at_15)
    spec = SIMULATE_SPEC.replace("U = [10.0, 15.0, 20.0]", "U = [10.0, 15.0]").replace(
        '"gust.frequency_hz" = [6.0, 9.0, 12.0, 15.0]', '"gust.frequency_hz" = [9.0]').replace(
        "duration = 1.5", "duration = 0.5")
    res = run_sweep(spec, tmp_path / "p.zarr", scheduler="synchronous")
    assert (res.done, res.failed) == (1, 1)
    ds = _open(tmp_path / "p.zarr").isel({"gust.frequency_hz": 0})
    ok, stopped = ds.sel(U=10.0), ds.sel(U=15.0)
    assert int(ok.status) == 1 and int(stopped.status) == 2
    assert "stopped at" in str(stopped.error.values) and "injected" in str(stopped.error.values)
    assert np.isfinite(float(stopped.rms_deflection_over_thickness))
    dt = default_model.system("rom").blocks(15.0).dt
    assert float(stopped.simulated_s) == pytest.approx(149 * dt)
    assert float(ok.simulated_s) == pytest.approx(0.5, abs=default_model.system("rom")
                                                  .blocks(10.0).dt)
    assert ds.simulated_s.attrs["units"] == "s"


@pytest.mark.parametrize("text, match", [
    ('analysis = "statik"\n[axes]\nU = [10.0]', r"analysis must be one of .*got 'statik'"),
    ('analysis = "static"\n[axes]\nU = [10.0, 200.0]', r"axes.U\[1\] must be a finite airspeed"),
    ('analysis = "static"\n[axes]\nU = "10:5:1"', r"axes.U"),
    ('analysis = "static"\n[axes]\nU = [10.0, 10.0]', r"axes.U has the value 10.0 twice"),
    ('analysis = "static"\n[axes]\n"modes.n_inplane" = [5, -1]\n[settings]\nU = 10.0',
     r"case variant modes.n_inplane = -1: modes.n_inplane must be"),
    ('analysis = "static"\n[axes]\n"modes.n_inplanes" = [5]\n[settings]\nU = 10.0',
     r"unknown case field modes.n_inplanes \(did you mean 'n_inplane'\?\)"),
    ('analysis = "static"\n[axes]\nalpha0_deg = [1.0]', r"needs U: give it as an axis"),
    ('analysis = "static"\n[axes]\nU = [10.0]\n[settings]\nduration = 2.0',
     r"unknown setting settings.duration for analysis 'static'"),
    ('analysis = "flutter"\n[axes]\nalpha0_deg = [1.0]', r"settings.speeds is required"),
    ('analysis = "flutter"\n[axes]\nU = [10.0]\n[settings]\nspeeds = "5:10:1"',
     r"does not take U as an axis"),
    ('analysis = "simulate"\n[axes]\nU = [10.0]\n[settings]\ngust = {kind = "square"}',
     r"settings.gust.kind must be one of"),
    ('analysis = "static"\n[axes]\nU = [10.0]\n[case]\nlattice = {load_point = "tip"}',
     r"\[case\]: lattice.load_point"),
    ('analysis = "static"\n[axes]\nU = [10.0]\n[variants]\nbad = {material = {poisson_ratio '
     '= 0.7}}', r"variants.bad: material.poisson_ratio"),
    ('analysis = "static"\nspeed = 3\n[axes]\nU = [10.0]', r"unknown key 'speed'"),
    # axes and settings that would leave every point the same, or measure nothing
    ('analysis = "simulate"\n[axes]\n"gust.frequency_hz" = [5.0, 10.0]\n[settings]\nU = 10.0'
     '\ngust = {kind = "sweep"}', r"axes.gust.frequency_hz applies to gust.kind 'harmonic'"),
    ('analysis = "simulate"\n[axes]\n"gust.amplitude_deg" = [0.5]\n[settings]\nU = 10.0\n'
     'gust = {kind = "none"}', r"axes.gust.amplitude_deg applies to gust.kind 'harmonic' or"),
    ('analysis = "simulate"\n[axes]\nU = [10.0]\n[settings]\ngust = {f_end_hz = 30.0}',
     r"settings.gust.f_end_hz applies to gust.kind 'sweep'; settings.gust.kind is 'harmonic'"),
    ('analysis = "simulate"\n[axes]\nU = [10.0]\n[settings]\nduration = 1.0\ntransient_s = 5.0',
     r"settings.transient_s must be shorter than settings.duration \(1 s\).*got 5"),
    ('analysis = "static"\n[variants]\na = {modes = {n_inplane = 20}}\n[axes]\n'
     '"modes.n_inplane" = [5]\n[settings]\nU = 10.0',
     r"variants.a sets modes.n_inplane, which is also an axis"),
    # a number given as text is not read as one (TOML strings are strings)
    ('analysis = "static"\n[axes]\nalpha0_deg = ["1", "2"]\n[settings]\nU = 10.0',
     r"axes.alpha0_deg\[0\] must be a finite angle of attack .*got '1'"),
    ('analysis = "static"\n[axes]\nalpha0_deg = [1.0]\n[settings]\nU = "1_5"',
     r"settings.U must be a finite airspeed .*got '1_5'"),
    # one setting written two ways
    ('analysis = "simulate"\n[axes]\nU = [10.0]\n[settings]\n"gust.frequency_hz" = 5.0\n'
     'gust = {frequency_hz = 7.0}', r"settings.gust.frequency_hz is given twice"),
    # an unquoted dotted axis is the same axis as the quoted one: its own checks apply
    ('analysis = "static"\n[axes]\nmodes.n_inplane = [5, -1]\n[settings]\nU = 10.0',
     r"case variant modes.n_inplane = -1: modes.n_inplane must be"),
    ('analysis = "simulate"\n[axes]\n"gust.frequency_hz" = [1.0, 2.0]\ngust.frequency_hz = '
     '[3.0]\n[settings]\nU = 10.0', r"axes.gust.frequency_hz is given twice"),
    ('analysis = "static"\n[axes]\nU = {begin = 5, end = 10}',
     r"axes.U as a table must have exactly the keys start, stop, step"),
    # the point limit holds for a [studies] file as a whole
    ('[studies.a]\nanalysis = "static"\n[studies.a.axes]\nU = "1:40:0.001"\n'
     'alpha0_deg = "0:10:0.5"\n[studies.b]\nanalysis = "static"\n[studies.b.axes]\n'
     'U = "1:40:0.001"\nalpha0_deg = "0:10:0.5"',
     r"the studies have 1638042 points together \(819021 \+ 819021\); at most 1000000"),
    ('description = 5\nanalysis = "static"\n[axes]\nU = [10.0]', r"description must be a text"),
    ('analysis = "static"\n[axes]\nU = [10.0]\n[variants]\n"" = {}',
     r"a variant name must be letters, digits, _ or -; got ''"),
    # settings every point would fail on (a newcomer's report: accepted, then all failed)
    ('analysis = "flutter"\n[axes]\nalpha0_deg = [0.0]\n[settings]\nspeeds = [20.0]',
     r"settings.speeds must give at least 2 points; got \[20.0\]"),
    ('analysis = "simulate"\n[axes]\nU = [10.0, 20.0]\n[settings]\nduration = 0.0001',
     r"settings.duration must cover at least one time step: dt = dx / U = 0.00254 s at "
     r"U = 10 m/s; got 0.0001 s"),
    ('analysis = "frequency-response"\n[axes]\nU = [20.0]\n[settings]\nfrequencies = [5.0, 6.0]'
     '\nfirst_duration = 0.0005', r"settings.first_duration must cover at least one time step"),
    ('analysis = "simulate"\n[axes]\n"lattice.chordwise_elements" = [10, 30]\n[settings]\n'
     'U = 20.0\nduration = 0.0005', r"dt = dx / U = 0.00191 s at U = 20 m/s \(case variant "
     r"lattice.chordwise_elements = 10\)"),
    ('analysis = "lco-map"\n[axes]\nalpha0_deg = [0.0]\n[settings]\nspeeds = [40.0]\n'
     'window_periods = 0.001', r"settings.window_periods must be at least 1"),
    # no settling window after the period probe: every speed had been 'not settled'
    ('analysis = "lco-map"\n[axes]\nalpha0_deg = [0.0]\n[settings]\nspeeds = [40.0]\n'
     'max_duration = 0.2', r"settings.max_duration must exceed the 0.3 s marched first"),
])
def test_bad_spec_is_refused_before_anything_runs(tmp_path, text, match):
    with pytest.raises(CaseError, match=match):
        run_sweep(text, tmp_path / "never.zarr", scheduler="synchronous")
    assert not (tmp_path / "never.zarr").exists()


@pytest.mark.parametrize("analysis", ['["static"]', '{name = "static"}'])
def test_an_analysis_that_is_not_a_text_is_refused_naming_it(tmp_path, analysis):
    # a list or a table is unhashable: `in ANALYSES` had raised TypeError (exit 1, "internal
    # error") instead of the CaseError that names the key and the value
    for text in (f"analysis = {analysis}\n[axes]\nU = [10.0]",
                 f"[studies.a]\nanalysis = {analysis}\n[studies.a.axes]\nU = [10.0]"):
        with pytest.raises(CaseError, match=r"analysis must be one of 'static', .*; got "):
            run_sweep(text, tmp_path / "never.zarr", scheduler="synchronous")
    assert not (tmp_path / "never.zarr").exists()


def test_a_case_axis_the_settings_leave_unused_is_refused(tmp_path):
    # aero = "full" does not use the ROM, nor a linear run (nonlinear = false) the in-plane
    # condensation: such axes had run, every point bit for bit the same (measured: the static
    # tip deflection at R_a = 5 and 9; at n_inplane 5 and 10 x both condensations)
    base = 'analysis = "static"\n[axes]\nU = [20.0]\n{axis}\n[settings]\n{setting}\n'
    for axis, setting, match in (
            ('"rom.n_aero_modes" = [5, 9]', 'aero = "full"',
             r'axes.rom.n_aero_modes applies to the ROM aerodynamics; settings.aero is "full"'),
            ('"rom.selection" = ["slowest", "participation"]', 'aero = "full"',
             r"axes.rom.selection applies to the ROM"),
            ('"modes.n_inplane" = [5, 10]', "nonlinear = false",
             r"axes.modes.n_inplane applies to the von Karman condensation; "
             r"settings.nonlinear is false"),
            ('"modes.condensation" = ["full", "inplane-modes"]', "nonlinear = false",
             r"axes.modes.condensation applies to the von Karman condensation")):
        text = base.format(axis=axis, setting=setting)
        with pytest.raises(CaseError, match=match):
            run_sweep(text, tmp_path / "never.zarr", scheduler="synchronous")
        assert not (tmp_path / "never.zarr").exists()
        # with the ROM, or nonlinear, the axis is swept
        used = text.replace('"full"', '"rom"') if "aero" in setting else \
            text.replace("false", "true")
        assert load_spec(used).shape == (1, 2)
    # nor does the full in-plane condensation use in-plane modes (measured: the same static
    # tip deflection at n_inplane 5 and 10); a variant that uses them makes the axis count
    full = base.format(axis='"modes.n_inplane" = [5, 10]', setting="") + \
        '[case]\nmodes = {condensation = "full"}\n'
    with pytest.raises(CaseError, match=r'axes.modes.n_inplane applies to modes.condensation '
                                        r'= "inplane-modes"; the case has .* = "full"'):
        run_sweep(full, tmp_path / "never.zarr", scheduler="synchronous")
    assert not (tmp_path / "never.zarr").exists()
    mixed = full + '[variants]\nfull = {}\nmodal = {modes = {condensation = "inplane-modes"}}\n'
    assert load_spec(mixed).shape == (2, 1, 2)
    # the other case fields stay axes of a linear full-order run
    other = base.format(axis='"modes.n_bending" = [5, 10]',
                        setting='nonlinear = false\naero = "full"')
    assert load_spec(other).shape == (1, 2)


def test_a_resume_refused_says_why_for_studies_too(tmp_path):
    # no point is computed: the stores are made empty (every point pending)
    from aeroplate.sweeps import store
    one = 'analysis = "static"\n[axes]\nU = [10.0]\n[case]\npath = "wing.toml"\n'
    many = '[case]\npath = "wing.toml"\n[studies.a]\nanalysis = "static"\n' \
        '[studies.a.axes]\nU = [10.0]\n'
    (tmp_path / "wing.toml").write_text("[air]\ndensity = 1.2\n")
    for name, text in (("one", one), ("many", many)):
        (tmp_path / f"{name}.toml").write_text(text)
    store.create(tmp_path / "one.zarr", load_spec(tmp_path / "one.toml"))
    store.create_set(tmp_path / "many.zarr", load_spec(tmp_path / "many.toml"))
    # one sweep against [studies] and back: it had said "the base case differs, line 1:
    # '(nothing)' in the store", though neither case had changed
    with pytest.raises(CaseError, match=r"made by another sweep .*: the store holds one "
                                        r"sweep, this spec has \[studies\]\)"):
        run_sweep(tmp_path / "many.toml", tmp_path / "one.zarr", resume=True)
    with pytest.raises(CaseError, match=r"made by another sweep .*: the store holds the "
                                        r"\[studies\] a, this spec has no \[studies\]\)"):
        run_sweep(tmp_path / "one.toml", tmp_path / "many.zarr", resume=True)
    # a case file edited since: a [studies] store had said nothing of why
    (tmp_path / "wing.toml").write_text("[air]\ndensity = 1.0\n")
    with pytest.raises(CaseError, match=r"the base case differs, line \d+: 'density = 1.2.*' "
                                        r"in the store, 'density = 1.0.*' now\)"):
        run_sweep(tmp_path / "many.toml", tmp_path / "many.zarr", resume=True)


def test_bad_scheduler_store_and_resume_mismatch(default_model, tmp_path):
    with pytest.raises(CaseError, match="--scheduler must be one of"):
        run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="threads")
    for bad in (0, 65):
        with pytest.raises(CaseError, match=r"--workers must be an integer within \[1, 64\]"):
            run_sweep(STATIC_SPEC, tmp_path / "x.zarr", workers=bad)
    # malformed addresses and --workers where no local cluster starts: refused before the
    # store or its lock is touched
    for bad in ("foo://bar", "tcp://", "tcp://127.0.0.1:notaport", "tcp://127.0.0.1:70000"):
        with pytest.raises(CaseError, match=r"is not a scheduler address .*expected an "
                                            r"address such as tcp://127\.0\.0\.1:8786"):
            run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler=bad)
    # schemes that cannot reach a scheduler of another process
    with pytest.raises(CaseError, match=r"^--scheduler 'inproc://127.0.0.1/1/1': an inproc:// "
                                        r"address is a scheduler inside one Python "
                                        r"process.*tcp://127\.0\.0\.1:8786$"):
        run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="inproc://127.0.0.1/1/1")
    import importlib.util
    if importlib.util.find_spec("ucp") is None:
        with pytest.raises(CaseError, match="ucx:// needs the ucx-py package"):
            run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="ucx://127.0.0.1:8786")
    with pytest.raises(CaseError, match="--scheduler synchronous runs every point in this"):
        run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="synchronous", workers=2)
    assert list(tmp_path.iterdir()) == []
    run_sweep(STATIC_SPEC.replace('"10:20:5"', "[10.0]"), tmp_path / "x.zarr",
              scheduler="synchronous")
    with pytest.raises(CaseError, match="exists; pass --resume"):
        run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="synchronous")
    with pytest.raises(CaseError, match=r"was made by another sweep .*: the spec text differs, "
                                        r"line \d+: 'U = \[10.0\]' in the store, "
                                        r"'U = \"10:20:5\"' now"):
        run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="synchronous", resume=True)
    # a case edited since: the message says the base case differs, and where
    edited = STATIC_SPEC.replace('"10:20:5"', "[10.0]") + "\n[case]\nair = {density = 1.0}\n"
    with pytest.raises(CaseError, match=r"the base case differs, line \d+: 'density = 1.225 .*' "
                                        r"in the store, 'density = 1.0 .*' now"):
        run_sweep(edited, tmp_path / "x.zarr", scheduler="synchronous", resume=True)


def test_a_store_resumes_only_with_the_version_that_wrote_it(default_model, tmp_path,
                                                              monkeypatch):
    from aeroplate.sweeps import store
    spec = STATIC_SPEC.replace('"10:20:5"', "[10.0, 15.0]")
    run_sweep(spec, tmp_path / "x.zarr", scheduler="synchronous")
    monkeypatch.setattr(store, "__version__", "99.0")
    with pytest.raises(CaseError, match=r"was written by aeroplate \S+; this is aeroplate 99.0"):
        run_sweep(spec, tmp_path / "x.zarr", scheduler="synchronous", resume=True)


def test_a_scheduler_that_cannot_be_reached_leaves_no_store(tmp_path, monkeypatch):
    import distributed

    from aeroplate.sweeps import runner
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 2)
    # a refused port is reported by the plain TCP probe, before dask's Client retries it
    # for the whole timeout
    def no_client(*args, **kwargs):
        raise AssertionError("dask's Client was tried on a refused address")

    monkeypatch.setattr(distributed, "Client", no_client)
    with pytest.raises(CaseError, match=r"--scheduler tcp://127.0.0.1:1: cannot connect"):
        run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler="tcp://127.0.0.1:1")
    assert not (tmp_path / "x.zarr").exists()  # so the same command can be run again


def test_a_spec_file_with_a_byte_order_mark_reads_as_without(tmp_path):
    # Some Windows editors save UTF-8 with a byte-order mark; tomllib refuses it, and the
    # spec was refused as "Invalid statement (at line 1, column 1)".
    from aeroplate.sweeps.store import sweep_key
    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    plain.write_text(example_spec(), encoding="utf-8")
    marked.write_text(example_spec(), encoding="utf-8-sig")
    assert marked.read_bytes()[:3] == b"\xef\xbb\xbf"
    a, b = load_spec(plain), load_spec(marked)
    assert b.text == a.text and sweep_key(b) == sweep_key(a)


def test_example_spec_is_the_shipped_file_and_valid():
    assert (ROOT / "examples" / "sweeps" / "example.toml").read_text() == example_spec()
    spec = load_spec(example_spec())
    assert spec.n_points == 48 and spec.analysis == "simulate"


def test_dotted_axes_read_the_same_quoted_or_not():
    # TOML reads an unquoted gust.frequency_hz = [...] as a nested table; it is the same
    # axis as the quoted key, and a {start, stop, step} table stays one axis's grid
    quoted = load_spec('analysis = "simulate"\n[axes]\n"gust.frequency_hz" = [5.0, 8.0]\n'
                       '"modes.n_inplane" = {start = 5, stop = 10, step = 5}\n'
                       '[settings]\nU = 10.0')
    bare = load_spec('analysis = "simulate"\n[axes]\ngust.frequency_hz = [5.0, 8.0]\n'
                     'modes.n_inplane = {start = 5, stop = 10, step = 5}\n[settings]\nU = 10.0')
    assert [(a.name, a.values, a.kind) for a in bare.axes] == \
        [(a.name, a.values, a.kind) for a in quoted.axes] == \
        [("gust.frequency_hz", (5.0, 8.0), "point"), ("modes.n_inplane", (5, 10), "case")]


def test_model_choices_spec_is_valid():
    """Every case variant of the model-choice study is a valid case (checked up front)."""
    spec = load_spec(ROOT / "examples" / "sweeps" / "model_choices.toml")
    studies = dict(spec.studies)
    assert list(studies) == ["static", "flutter", "rms_peak", "sweep_dominant"]
    for sp in studies.values():
        names = sp.axes[0].values
        assert sp.axes[0].name == "variant" and "reference" in names and len(names) == 18
    assert studies["flutter"].shape == (18, 3)


def test_sweep_command(default_model, tmp_path, capsys):
    import json

    from aeroplate.cli import main

    assert main(["sweep", "--example"]) == 0
    assert capsys.readouterr().out == example_spec()
    assert main(["sweep", "--example", "--json"]) == 0  # stdout: one JSON object, always
    assert json.loads(capsys.readouterr().out) == {"spec": example_spec()}
    spec = tmp_path / "s.toml"
    spec.write_text(STATIC_SPEC)
    code = main(["sweep", str(spec), "--out", str(tmp_path / "c.zarr"), "--scheduler",
                 "synchronous", "--json"])
    captured = capsys.readouterr()
    assert code == 0 and json.loads(captured.out)["done"] == 6
    assert "6/6" in captured.err
    assert main(["sweep", str(spec)]) == 2  # --out is required to run
    assert "--out" in capsys.readouterr().err


@pytest.mark.slow
def test_resume_after_sigkill_of_a_local_cluster(default_model, tmp_path):
    """The same kill on the dask path: the client and its worker processes (one process
    group) are SIGKILLed mid-sweep; the resumed store equals an uninterrupted run's."""
    spec = tmp_path / "SPEC.toml"
    spec.write_text(SIMULATE_SPEC.replace("duration = 1.5", "duration = 4.0"))
    store = tmp_path / "killed.zarr"
    # paced as _sweep_subprocess is (0.25 s after each point is written): unpaced, the
    # twelve points were all written between two polls of a loaded machine (slow run)
    code = ("import time; from aeroplate.sweeps import run_sweep; "
            f"run_sweep({str(spec)!r}, {str(store)!r}, scheduler='local', workers=2, "
            "progress=lambda i, n, label: time.sleep(0.25))")
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            st = _status(store)
            if (st is not None and np.count_nonzero(st == 1) >= 4) or proc.poll() is not None:
                break
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    done_at_kill = int(np.count_nonzero(_status(store) == 1))
    assert 4 <= done_at_kill < 12
    resumed = run_sweep(spec, store, scheduler="local", workers=2, resume=True)
    assert resumed.skipped_done == done_at_kill and resumed.done == 12
    assert resumed.workers == 2
    run_sweep(spec, tmp_path / "whole.zarr", scheduler="synchronous")
    assert _open(store).identical(_open(tmp_path / "whole.zarr"))
    # a finished store: nothing to compute, so no cluster starts and no worker is reported
    # (it reported the 2 workers of a cluster started for nothing)
    import distributed

    from aeroplate.sweeps import runner

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started with nothing to compute")

    mp = pytest.MonkeyPatch()
    mp.setattr(distributed, "LocalCluster", no_cluster)
    try:
        again = runner.run_sweep(spec, store, scheduler="local", resume=True)
    finally:
        mp.undo()
    assert (again.computed, again.workers, again.done) == (0, 0, 12)


STUDIES_SPEC = """
[variants]
reference = {}
rom_R_a_6 = {rom = {n_aero_modes = 6}}

[studies.static]
analysis = "static"
axes = {U = [10.0, 20.0]}
settings = {alpha0_deg = 1.0}

[studies.stability]
analysis = "stability"
axes = {alpha0_deg = [0.0, 2.0]}
settings = {U = 15.0}
"""


def test_studies_share_variants_and_equal_single_sweeps(default_model, tmp_path):
    """A [studies] spec stores one group per study, each equal to its sweep run alone."""
    res = run_sweep(STUDIES_SPEC, tmp_path / "m.zarr", scheduler="synchronous")
    assert res.studies == ("static", "stability") and res.n_points == 8 and res.done == 8
    assert "stability/max_abs_eigenvalue" in res.variables
    alone = """
analysis = "stability"
[variants]
reference = {}
rom_R_a_6 = {rom = {n_aero_modes = 6}}
[axes]
alpha0_deg = [0.0, 2.0]
[settings]
U = 15.0
"""
    run_sweep(alone, tmp_path / "alone.zarr", scheduler="synchronous")
    a = xr.open_zarr(tmp_path / "m.zarr", group="stability").load()
    b = _open(tmp_path / "alone.zarr")
    assert a.drop_attrs().identical(b.drop_attrs())
    assert list(a.variant.values) == ["reference", "rom_R_a_6"]
    static = xr.open_zarr(tmp_path / "m.zarr", group="static").load()
    _close(static.tip_deflection_m.sel(variant="reference", U=20.0),
           default_model.system("rom").static(20.0, 1.0).tip_deflection)
    with pytest.raises(CaseError, match=r"studies.stability: axes.U: analysis 'stability' "
                                         r"does not take|settings.U and axes.U"):
        run_sweep(STUDIES_SPEC.replace("axes = {alpha0_deg", "axes = {U = [5.0], alpha0_deg"),
                  tmp_path / "bad.zarr", scheduler="synchronous")


@pytest.mark.slow
def test_example_spec_runs_on_two_workers(default_model, tmp_path):
    """The shipped example on a LocalCluster: every point done (its time, under a minute
    here, is measured, not asserted: docs/sweeps.md), and at U = 10 m/s (well below the
    first onset) the tip follows the gust: a stable linear
    time-invariant system forced harmonically settles at the forcing frequency (the
    nonlinearity at 0.75 deg adds harmonics, not a shift of the fundamental); 1 % is
    the FFT peak's resolution over a steady window of several periods."""
    res = run_sweep(ROOT / "examples" / "sweeps" / "example.toml", tmp_path / "ex.zarr",
                    scheduler="local", workers=2)
    assert res.done == 48 and res.failed == 0
    ds = _open(tmp_path / "ex.zarr").sel(U=10.0)
    ratio = ds.dominant_frequency_hz / ds["gust.frequency_hz"]
    np.testing.assert_allclose(ratio.values, 1.0, rtol=0.01)


def test_flutter_sweep_equals_the_branch_tracking(default_model, tmp_path):
    """Per alpha0 the flutter sweep stores every crossing that the branch tracking finds."""
    from aeroplate.analyses.branches import track_branches

    spec = """
analysis = "flutter"
[axes]
alpha0_deg = [0.0, 1.0]
[settings]
speeds = "10:30:2"
max_boundaries = 4
"""
    res = run_sweep(spec, tmp_path / "fl.zarr", scheduler="synchronous")
    assert res.done == 2
    ds = _open(tmp_path / "fl.zarr")
    assert ds.boundary.size == 4
    for a in (0.0, 1.0):
        scan = track_branches(default_model.system("rom"), a, np.arange(10.0, 30.0 + 1e-9, 2.0),
                              classify=False)
        cross = sorted((c for b in scan.branches for c in b.crossings), key=lambda c: c.speed)
        point = ds.sel(alpha0_deg=a)
        assert int(point.n_onsets) + int(point.n_recoveries) == len(cross)
        stored = point.boundary_speed_m_s.values
        for i, c in enumerate(cross[:4]):
            _close(stored[i], c.speed)
            assert point.boundary_kind.values[i] == (1.0 if c.kind == "onset" else -1.0)
        assert np.isnan(stored[len(cross):]).all()
        onsets = [c.speed for c in cross if c.kind == "onset"]
        if onsets:
            _close(point.first_onset_speed_m_s, onsets[0])
        else:
            assert np.isnan(float(point.first_onset_speed_m_s))


def test_jobqueue_cluster_runs_the_sweep_as_documented(default_model, tmp_path):
    """The SLURM/PBS recipe of docs/sweeps.md, on this machine: the documented SLURMCluster
    and PBSCluster arguments give job scripts with one single-threaded worker per job and
    the prologue; dask-jobqueue's own test cluster (``dask_jobqueue.local.LocalCluster``,
    whose jobs are local processes started with the job script's worker command; it runs
    no shell, so no prologue: the workers inherit this process's environment) takes the
    sweep by its scheduler address, and the store equals the in-process run."""
    jq = pytest.importorskip("dask_jobqueue")
    from dask_jobqueue.local import LocalCluster as JobqueueTestCluster
    prologue = ["export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1",
                f"export AEROPLATE_CACHE_DIR={os.environ.get('AEROPLATE_CACHE_DIR', '')}"]
    for cls, extra in ((jq.SLURMCluster, {"queue": "normal"}),
                       (jq.PBSCluster, {"resource_spec": "select=1:ncpus=1:mem=4GB"})):
        with cls(cores=1, processes=1, memory="4GB", walltime="02:00:00",
                 job_script_prologue=prologue, scheduler_options={"dashboard_address": None},
                 **extra) as cl:
            script = cl.job_script()
        assert all(line in script for line in prologue)
        assert "--nthreads 1" in script  # one worker (processes=1) of one thread per job
        assert "--nworkers" not in script or "--nworkers 1" in script
    spec = tmp_path / "SPEC.toml"
    spec.write_text(STATIC_SPEC)
    with JobqueueTestCluster(cores=1, processes=1, memory="2GB",
                             scheduler_options={"dashboard_address": None}) as cluster:
        cluster.scale(jobs=2)
        res = run_sweep(spec, tmp_path / "jq.zarr", scheduler=cluster.scheduler_address)
    assert res.done == 6 and res.failed == 0
    run_sweep(spec, tmp_path / "here.zarr", scheduler="synchronous")
    _stores_agree(tmp_path / "jq.zarr", tmp_path / "here.zarr")


def _stop_a_local_cluster_sweep(tmp_path, signum):
    """Run a real `aeroplate sweep` of 6 points on a LocalCluster of 2 workers and send
    ``signum`` to its process group once a point is written; then check the run, what
    was written (1-5 points) and that it resumes to the full store.  Returns
    (exit code, stderr)."""
    spec = tmp_path / "SPEC.toml"
    spec.write_text('analysis = "frequency-response"\n[axes]\nalpha0_deg = [0.0, 0.5, 1.0, '
                    '1.5, 2.0, 2.5]\n[settings]\nU = 10.0\nfrequencies = "4:30:1"\n'
                    'duration = 2.0\n')
    store = tmp_path / "s.zarr"
    code = "import sys; from aeroplate.cli import main; sys.exit(main(sys.argv[1:]))"
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-c", code, "sweep", str(spec), "--out",
                             str(store), "--workers", "2"], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    seen = []
    for line in proc.stderr:  # plain progress lines (not a terminal)
        seen.append(line)
        if "1/6 points" in line:
            break
    os.killpg(proc.pid, signum)
    out, err = proc.communicate(timeout=120)
    err = "".join(seen) + err
    assert "Traceback" not in err, err
    assert out == ""
    done = int((_open(store).status.values == 1).sum())
    assert 1 <= done < 6
    resumed = run_sweep(spec, store, scheduler="synchronous", resume=True)
    assert resumed.done == 6 and resumed.skipped_done == done
    return proc.returncode, err


def test_ctrl_c_stops_a_local_cluster_run_without_worker_tracebacks(default_model, tmp_path):
    """Ctrl-C at a terminal reaches every process of the group: the command and its dask
    workers.  A real `aeroplate sweep` on a LocalCluster gets SIGINT to its process group
    once a point is written: it prints `interrupted` and exits 130, with no traceback from
    the workers (they start with SIGINT ignored and are stopped by the command), and what
    was written resumes."""
    code, err = _stop_a_local_cluster_sweep(tmp_path, signal.SIGINT)
    assert code == 130 and "interrupted" in err, err


@pytest.mark.slow
def test_sigterm_stops_a_local_cluster_run_and_what_was_written_resumes(default_model,
                                                                       tmp_path):
    """A batch system's time limit sends SIGTERM to the whole job: the command and its dask
    workers.  The run had died by the signal (exit -15, a resource-tracker warning of
    leaked semaphores); it now stops as for Ctrl-C, says "terminated (SIGTERM)" and exits
    143, and what was written resumes to the full store."""
    code, err = _stop_a_local_cluster_sweep(tmp_path, signal.SIGTERM)
    assert code == 143, err
    assert "terminated (SIGTERM)" in err and "leaked" not in err, err


def test_a_sigterm_while_workers_start_is_raised_once_they_are_up():
    # A KeyboardInterrupt in the middle of a cluster's start could leave its processes
    # behind, so the CLI's SIGTERM handler defers inside sigint_ignored (where workers
    # start) and the stop is raised at its end; outside, it raises at once.
    from aeroplate import cli
    from aeroplate.runtime import sigint_ignored
    previous = signal.signal(signal.SIGTERM, cli._on_sigterm)
    reached = []
    try:
        with pytest.raises(KeyboardInterrupt):
            with sigint_ignored():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # the handler runs here, between bytecodes
                reached.append("after the signal")
        assert reached == ["after the signal"]
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
    finally:
        signal.signal(signal.SIGTERM, previous)
        cli._STATE.update(interrupted=False, terminated=False)


def test_a_deferred_sigterm_is_neither_lost_nor_left_pending_nor_moved_to_a_thread():
    # An error of the start (a pool that cannot start its processes) had carried the
    # deferred stop away and left it pending: the run went on (all figures here) and a
    # later, unrelated start in the process raised a KeyboardInterrupt.  And a start in
    # another thread had deferred the main thread's SIGTERM, raising it in that thread.
    import threading

    from aeroplate import cli
    from aeroplate.runtime import _STARTING, sigint_ignored
    previous = signal.signal(signal.SIGTERM, cli._on_sigterm)
    try:
        with pytest.raises(KeyboardInterrupt) as stop:
            with sigint_ignored():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                raise RuntimeError("the workers cannot start")
        assert isinstance(stop.value.__context__, RuntimeError)
        with sigint_ignored():  # nothing left pending
            time.sleep(0.05)
        inside, leave, seen = threading.Event(), threading.Event(), []

        def start_elsewhere():
            try:
                with sigint_ignored():
                    inside.set()
                    leave.wait(10)
            except BaseException as exc:  # noqa: BLE001 - recorded for the assertion
                seen.append(exc)

        t = threading.Thread(target=start_elsewhere)
        t.start()
        try:
            assert inside.wait(10)
            with pytest.raises(KeyboardInterrupt):
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # raised here, at once
        finally:
            leave.set()
            t.join(10)
        assert seen == [] and _STARTING == {"depth": 0, "pending": False}
    finally:
        signal.signal(signal.SIGTERM, previous)
        cli._STATE.update(interrupted=False, terminated=False)
        _STARTING.update(depth=0, pending=False)


def test_a_sigterm_while_the_local_cluster_starts_closes_it(monkeypatch):
    # The SIGTERM deferred while the local cluster starts is raised as the start ends: the
    # cluster, already up, had been left running (its worker processes behind the run).
    import distributed

    from aeroplate import cli
    from aeroplate.runtime import _STARTING
    clusters = []

    class Cluster:  # a stand-in that gets the SIGTERM in the middle of its start
        def __init__(self, **kwargs):
            clusters.append(self)
            self.closed = False
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)

        def close(self):
            self.closed = True

    monkeypatch.setattr(distributed, "LocalCluster", Cluster)
    monkeypatch.setattr(distributed, "Client", lambda *a, **k: pytest.fail("no client"))
    previous = signal.signal(signal.SIGTERM, cli._on_sigterm)
    try:
        with pytest.raises(KeyboardInterrupt):
            runner._connect("local", 2)
    finally:
        signal.signal(signal.SIGTERM, previous)
        cli._STATE.update(interrupted=False, terminated=False)
        _STARTING.update(depth=0, pending=False)
    assert len(clusters) == 1 and clusters[0].closed


def test_a_scheduler_without_workers_is_said_to_be_waiting(default_model, tmp_path):
    """dask waits for workers to join (a batch system may start them later); the run had
    waited silently after 'starting' (a newcomer's report).  A real scheduler with no
    workers; the progress callback stops the run once it says so."""
    from distributed import LocalCluster

    class Seen(Exception):
        pass

    def progress(i, n, label):
        if "no workers yet" in label:
            raise Seen(label)

    with LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address=None, scheduler_port=0) as cluster:
        with pytest.raises(Seen, match=r"the scheduler tcp://127\.0\.0\.1:\d+ has no workers "
                                       r"yet: waiting for workers to join"):
            run_sweep(STATIC_SPEC, tmp_path / "w.zarr", scheduler=cluster.scheduler_address,
                      progress=progress)


def test_the_dask_sync_cancel_noise_of_a_ctrl_c_is_dropped_and_nothing_else():
    # The record tornado logs when a Ctrl-C lands in distributed.utils.sync before its
    # future exists (seen once in the Ctrl-C test above): dropped; any other is kept.
    import logging

    from aeroplate.sweeps.runner import _sync_cancel_noise

    def record(msg, exc):
        try:
            raise exc
        except Exception:
            import sys
            info = sys.exc_info()
        return logging.LogRecord("tornado.application", logging.ERROR, __file__, 1, msg, (),
                                 info)

    noise = record("Exception in callback functools.partial(<function sync.<locals>.cancel "
                   "at 0x7f8b503adbc0>)", NameError("cannot access free variable 'future' "
                                                    "where it is not associated with a value"))
    assert _sync_cancel_noise(noise) is False
    assert _sync_cancel_noise(record("Exception in callback functools.partial(<function "
                                     "sync.<locals>.cancel>)", ValueError("x"))) is True
    assert _sync_cancel_noise(record("Exception in callback other", NameError("future"))) is True
    assert _sync_cancel_noise(logging.LogRecord("tornado.application", logging.ERROR, "", 1,
                                                "plain", (), None)) is True


def test_axis_coordinates_carry_units_and_a_float_field_is_float():
    # The extra dimensions and the case-field axes had no units, and [1, 2] of a float field
    # was an int64 coordinate with another sweep_key than [1.0, 2.0] (a newcomer's report)
    from aeroplate.sweeps import load_spec
    from aeroplate.sweeps.store import _template, sweep_key
    base = ('analysis = "frequency-response"\n[axes]\n"air.density" = {}\n'
            '"lattice.chordwise_elements" = [10, 15]\n[settings]\nU = 20.0\n'
            'frequencies = [5.0, 6.0]\n')
    ints, floats = (load_spec(base.format(v)) for v in ("[1, 2]", "[1.0, 2.0]"))
    assert sweep_key(ints) == sweep_key(floats)
    ds, _ = _template(ints)
    assert ds["air.density"].dtype == np.float64 and ds["air.density"].attrs["units"] == "kg/m^3"
    assert ds["lattice.chordwise_elements"].dtype == np.int64
    assert ds["frequency_hz"].attrs["units"] == "Hz"
    with pytest.raises(CaseError, match=r"a 'start:stop:step' range is for a numeric field; "
                                        r"this one is 'calibrate' in the base case"):
        load_spec('analysis = "static"\n[axes]\n"material.youngs_modulus" = "3e9:3.5e9:0.25e9"'
                  '\n[settings]\nU = 20.0\n')


def test_pending_points_come_variant_by_variant_and_only_once(monkeypatch, tmp_path):
    # The points are generated as they are submitted (a million-point sweep held a list of
    # a million tasks, about 600 MB), grouped by case variant so that a worker reuses its
    # model, each pending point once and no done point.
    from aeroplate.sweeps import runner
    seen = []

    def fake(analysis, case_toml, parameter_list, settings):
        seen.extend((case_toml, p["U"], p["alpha0_deg"]) for p in parameter_list)
        return [{"values": {}, "status": 1, "error": ""} for _ in parameter_list]

    monkeypatch.setattr(runner, "evaluate_block", fake)
    spec = ('analysis = "static"\n[axes]\nU = [10.0, 20.0]\n"modes.n_inplane" = [5, 10, 20]\n'
            'alpha0_deg = [0.0, 1.0]\n')
    res = runner.run_sweep(spec, tmp_path / "s.zarr", scheduler="synchronous")
    assert res.computed == len(seen) == 12 and len(set(seen)) == 12
    tomls = [t for t, _, _ in seen]
    changes = sum(a != b for a, b in zip(tomls, tomls[1:]))
    assert changes == 2  # three variants, each contiguous
    # a resumed store: only what is not done, still variant by variant
    import zarr
    g = zarr.open_group(str(tmp_path / "s.zarr"), mode="r+")
    g["status"][1, :, 0] = 0  # U = 20, every variant, alpha0 = 0: pending again
    seen.clear()
    again = runner.run_sweep(spec, tmp_path / "s.zarr", scheduler="synchronous", resume=True)
    assert again.computed == 3 and sorted(seen) == sorted(
        (t, 20.0, 0.0) for t in sorted(set(tomls)))


def test_a_local_workers_heartbeat_into_the_closed_scheduler_is_dropped_and_nothing_else():
    # After a Ctrl-C a local worker still busy with a point heartbeated once into the
    # scheduler the sweep had closed, and its traceback broke the Ctrl-C test's "no
    # traceback" (once, in CI).  The local workers drop exactly that record.
    import logging

    from aeroplate.sweeps.runner import _lost_scheduler_heartbeat

    def record(msg):
        return logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, (), None)

    assert _lost_scheduler_heartbeat(record("Failed to communicate with scheduler during "
                                            "heartbeat.")) is False
    for kept in ("Unexpected exception during heartbeat. Closing worker.", "Compute Failed",
                 "Failed to communicate with scheduler"):
        assert _lost_scheduler_heartbeat(record(kept)) is True


def test_a_new_store_inside_a_store_is_refused_naming_the_outer_one(tmp_path):
    # zarr reads a store made inside another as one of its groups; it had been created there.
    from aeroplate.sweeps.store import check_path
    outer = tmp_path / "s.zarr"
    (outer / "status").mkdir(parents=True)
    for folder in (outer, outer / "status"):  # a store and one of its arrays
        (folder / "zarr.json").write_text("{}")
    for inner in (outer / "inner.zarr", outer / "status" / "deeper.zarr"):
        with pytest.raises(CaseError, match=f"inside the zarr store {str(outer.resolve())!r}"):
            check_path(inner, resume=False)
    assert check_path(tmp_path / "beside.zarr", resume=False) is False


def test_a_lock_that_cannot_be_opened_is_refused_with_what_it_needs(tmp_path):
    # The refusal had said "its directory must be writable" whatever the cause: also for a
    # folder where the lock file belongs, and for a parent folder that does not exist.
    from aeroplate.sweeps.store import lock_path, writer_lock
    store = tmp_path / "s.zarr"
    lock_path(store).mkdir()
    with pytest.raises(CaseError, match=r"Is a directory .*; it must be a file: remove that "
                       r"folder$"):
        with writer_lock(store):
            pass
    with pytest.raises(CaseError, match=r"; its directory must exist$"):
        with writer_lock(tmp_path / "none" / "s.zarr"):
            pass


def test_a_lock_file_that_is_not_writable_is_named_not_its_directory(tmp_path, monkeypatch):
    # EACCES also comes from an existing lock file this user may not write (a store made by
    # another user): the refusal had said "its directory must be writable" of a folder that
    # may well be.  (os.open is made to refuse: as root, permissions are not enforced.)
    import errno
    from aeroplate.sweeps.store import lock_path, writer_lock
    store = tmp_path / "s.zarr"
    lock_path(store).write_text("")

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(os, "open", refuse)
    with pytest.raises(CaseError, match=r"Permission denied .*; the lock file exists: it "
                                        r"must be writable$"):
        with writer_lock(store):
            pass
    lock_path(store).unlink()
    with pytest.raises(CaseError, match=r"Permission denied .*; its directory must be "
                                        r"writable$"):
        with writer_lock(store):
            pass


@pytest.mark.skipif(sys.platform == "win32", reason="flock: two opens in one process")
def test_the_lock_refusals_read_as_before_also_for_paths_with_braces(tmp_path):
    # The texts of the store's writer lock are those it had before aeroplate._locks (tests
    # and scripts compare them); a path with braces ({1}, {x}) had made the refusal an
    # IndexError / KeyError ("internal error"), the holder being put in by str.format.
    # flock locks belong to an open file, so a second open in this process is refused too.
    import socket

    from aeroplate import Case
    from aeroplate._locks import exclusive_lock
    from aeroplate.studies.reproduce import LOCK_NAME, reproduce
    from aeroplate.sweeps.store import lock_path, writer_lock
    holder = f"pid {os.getpid()} on {socket.gethostname()}"
    store = tmp_path / "run{1}.zarr"
    with writer_lock(store):
        with pytest.raises(CaseError) as err:
            with writer_lock(store):
                pass
    assert str(err.value) == (
        f"store {str(store)!r} is being written by another run ({holder}); wait for it to "
        "end or stop it (a killed run releases the store), then --resume")
    missing = tmp_path / "no-such-dir" / "s{x}.zarr"
    with pytest.raises(CaseError) as err:
        with writer_lock(missing):
            pass
    assert str(err.value) == (
        f"cannot take the writer lock of store {str(missing)!r}: No such file or directory "
        f"({str(lock_path(missing))!r}); its directory must exist")
    out = tmp_path / "out{x}"
    out.mkdir()
    with exclusive_lock(out / LOCK_NAME, "cannot", "busy"):
        with pytest.raises(CaseError) as err:
            reproduce(Case.default(), ["F4"], out, quick=True)
    assert str(err.value) == (
        f"--out {str(out)!r} is being written by another reproduce run ({holder}); wait for "
        "it to end or stop it, or choose another --out")


def _dask_process(tmp_path, *args, env=None):
    """A real `dask scheduler` or `dask worker` process (as a user starts one), its output in
    a file of tmp_path; killed by the caller."""
    log = open(tmp_path / f"{args[0]}-{time.monotonic_ns()}.log", "w")
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_" + args[0],
                             *args[1:]], stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ, **(env or {})), start_new_session=True)


def _scheduler_and_worker(tmp_path, worker_env=None):
    """A real scheduler and one single-threaded worker: (scheduler address, processes)."""
    import json
    sched_file = tmp_path / "scheduler.json"
    procs = [_dask_process(tmp_path, "scheduler", "--port", "0", "--host", "127.0.0.1",
                           "--no-dashboard", "--scheduler-file", str(sched_file))]
    deadline = time.monotonic() + 60
    while not sched_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    address = json.loads(sched_file.read_text())["address"]
    procs.append(_dask_process(tmp_path, "worker", address, "--nworkers", "1", "--nthreads",
                               "1", "--no-dashboard", env=worker_env))
    from distributed import Client
    with Client(address, timeout="60s") as client:
        client.wait_for_workers(1, timeout=60)
    return address, procs


def _kill_all(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)


@pytest.mark.slow
def test_a_lost_scheduler_stops_the_run_and_leaves_the_rest_pending(default_model, tmp_path):
    """A real `dask scheduler` SIGKILLed once a point is written: the run stops at once with
    one ClusterError (an AeroplateError: exit 69, the cluster unavailable) saying so and how
    many points are kept;
    the points not computed stay pending (dask cancels every future when the scheduler
    goes, and they had been recorded as failed, "FutureCancelledError: ...", in a run that
    ended with code 0), and the store resumes to the uninterrupted run's."""
    from aeroplate.errors import AeroplateError, ClusterError
    spec = tmp_path / "SPEC.toml"
    spec.write_text(SIMULATE_SPEC)
    address, procs = _scheduler_and_worker(tmp_path)
    try:
        def progress(i, n, label):
            if i >= 1 and procs[0].poll() is None:
                os.kill(procs[0].pid, signal.SIGKILL)

        t0 = time.monotonic()
        with pytest.raises(ClusterError, match=rf"^--scheduler {address}: lost the connection "
                           r"to the scheduler; \d+ of 12 points are done in .* and kept: "
                           r"restart the scheduler and its workers, then run the same "
                           r"command with --resume$") as err:
            run_sweep(spec, tmp_path / "s.zarr", scheduler=address, progress=progress)
        assert time.monotonic() - t0 < 60
    finally:
        _kill_all(procs)
    assert isinstance(err.value, AeroplateError)
    stored = _open(tmp_path / "s.zarr")
    status = stored.status.values
    done = int((status == 1).sum())
    assert 1 <= done < 12, done
    assert set(np.unique(status)) == {0, 1}, stored.error.values[status == 2]  # none failed
    resumed = run_sweep(spec, tmp_path / "s.zarr", scheduler="synchronous", resume=True)
    assert resumed.done == 12 and resumed.skipped_done == done
    run_sweep(spec, tmp_path / "whole.zarr", scheduler="synchronous")
    _stores_agree(tmp_path / "s.zarr", tmp_path / "whole.zarr")


@pytest.mark.slow
def test_a_run_whose_last_worker_leaves_says_so_and_goes_on_when_one_joins(
        default_model, tmp_path, monkeypatch):
    """The only worker of a real scheduler SIGKILLed once a point is written (a batch job's
    walltime, a lost node): dask waits for a worker without a word, and the run looked
    hung (40 s of silence measured).  The progress now says that no worker is left; a new
    worker started then is said to have joined, and the run completes the store."""
    monkeypatch.setattr(runner, "WORKER_WATCH_S", 0.5, raising=False)
    spec = tmp_path / "SPEC.toml"
    spec.write_text(SIMULATE_SPEC)
    address, procs = _scheduler_and_worker(tmp_path)
    labels, lock = [], threading.Lock()

    def new_worker():  # once: on the note, or 30 s after the kill without it
        with lock:
            if len(procs) == 2:
                procs.append(_dask_process(tmp_path, "worker", address, "--nworkers", "1",
                                           "--nthreads", "1", "--no-dashboard"))

    fallback = threading.Timer(30.0, new_worker)
    killed = []
    try:
        def progress(i, n, label):
            labels.append(label)
            # once: the points of a block come back together, and the killed process is
            # not reaped before the next of them is reported
            if i >= 1 and not killed and len(procs) == 2 and procs[1].poll() is None:
                killed.append(i)
                os.killpg(procs[1].pid, signal.SIGKILL)
                fallback.start()
            if "no workers left" in label:
                new_worker()

        result = run_sweep(spec, tmp_path / "s.zarr", scheduler=address, progress=progress)
    finally:
        fallback.cancel()
        _kill_all(procs)
    left = [i for i, t in enumerate(labels) if "no workers left: waiting for workers" in t]
    back = [i for i, t in enumerate(labels) if "joined: running again" in t]
    assert left and back and left[0] < back[0], labels
    assert result.done == 12 and result.failed == 0


@pytest.mark.slow
def test_a_worker_running_another_aeroplate_is_refused_before_the_store(tmp_path):
    """A real worker started with a PYTHONPATH holding another aeroplate (a copy of these
    sources with another version number, as a stale checkout or environment is): refused
    before the store is created, naming the worker's version and folder and this one's.
    The points had been computed by the worker's code into a store labelled with this
    version, with no word, and a worker without aeroplate had died on its first point."""
    import shutil

    from aeroplate.errors import ClusterError
    other = tmp_path / "other"
    shutil.copytree(Path(runner.__file__).parents[1], other / "aeroplate",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (other / "aeroplate" / "_version.py").write_text('__version__ = "0.0.1"\n')
    address, procs = _scheduler_and_worker(tmp_path, worker_env={"PYTHONPATH": str(other)})
    try:
        with pytest.raises(ClusterError, match=rf"^--scheduler {address}: worker tcp://\S+ "
                           rf"\(host .*\) runs aeroplate 0\.0\.1 from {other}/aeroplate, but "
                           r"this sweep runs aeroplate .* its points could differ; start "
                           r"every worker in the sweep's Python environment"):
            run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler=address)
    finally:
        _kill_all(procs)
    assert not (tmp_path / "x.zarr").exists()


def test_the_worker_check_runs_where_aeroplate_is_another_or_missing(tmp_path):
    """The functions the workers run are pickled by value, so that a Python that imports
    another aeroplate, or none, runs them: one that cannot import it says why; a point
    sent with another identity is not computed but answered with the worker's identity,
    which the run reports (a worker that joined after the check at the start)."""
    import cloudpickle
    check, run_block = (runner._WORKER_NAMESPACE[k]
                        for k in ("identity", "checked_evaluate_block"))
    blob = cloudpickle.dumps(check)
    assert b"aeroplate.sweeps" not in blob
    broken = tmp_path / "broken" / "aeroplate"
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text("raise ImportError('no such install (test)')\n")
    code = "import pickle, sys; print(pickle.loads(sys.stdin.buffer.read())())"
    env = dict(os.environ, PYTHONPATH=f"{broken.parent}{os.pathsep}"
               f"{os.environ.get('PYTHONPATH', '')}")
    out = subprocess.run([sys.executable, "-c", code], input=blob, env=env,
                         capture_output=True, check=True).stdout.decode()
    assert "'error': 'ImportError: no such install (test)'" in out
    [me] = run_block(("0.0.1", "0" * 16), "static", "", [{}], {})
    assert set(me) == {"environment"} and me["environment"]["version"] != "0.0.1"
    me = dict(me["environment"], version="0.0.1", worker="tcp://10.0.0.9:4242")
    assert runner._foreign_worker(me).startswith("worker tcp://10.0.0.9:4242 (host ")
    assert " runs aeroplate 0.0.1 from " in runner._foreign_worker(me)
    assert runner._foreign_worker({"error": "ModuleNotFoundError: No module named "
                                   "'aeroplate'"}).startswith(
        "worker ? (host ?, Python ?) cannot import aeroplate (ModuleNotFoundError")


def test_an_address_where_no_dask_scheduler_answers_is_refused_in_time(tmp_path,
                                                                      monkeypatch):
    """What listens at the address is not a dask scheduler: one that says nothing (the
    dashboard's HTTP server: dask's handshake waits for it without a time limit, and the run
    had waited for good) is refused after CONNECT_TIMEOUT_S; one that speaks first (an SSH
    banner, read by dask as a frame length: an internal MemoryError, exit 1) at once.
    Neither leaves a store."""
    import socket
    import threading
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 1)
    for banner, match in ((None, r"no dask scheduler answered there within 1 s \(is it "
                                 r"another server, such as the scheduler's dashboard\?\)"),
                          (b"SSH-2.0-OpenSSH_9.6p1 Ubuntu-3ubuntu13\r\n",
                           r"what answered there is not a dask scheduler \(")):
        server = socket.create_server(("127.0.0.1", 0))
        held = []

        def serve(server=server, banner=banner, held=held):
            while True:
                try:
                    conn, _ = server.accept()
                except OSError:
                    return
                held.append(conn)
                if banner:
                    conn.sendall(banner * 4)

        threading.Thread(target=serve, daemon=True).start()
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        t0 = time.monotonic()
        try:
            with pytest.raises(CaseError, match=rf"^--scheduler {address}: {match}.*expected "
                               r"the address of a dask scheduler"):
                run_sweep(STATIC_SPEC, tmp_path / "x.zarr", scheduler=address)
        finally:
            server.close()
            for conn in held:
                conn.close()
        assert time.monotonic() - t0 < 10
        assert not (tmp_path / "x.zarr").exists()


def test_dasks_cancelled_reconnect_record_is_dropped_and_nothing_else():
    # Closing the client after a lost scheduler cancels its reconnect, which dask logged as
    # an ERROR with the CancelledError's traceback below the sweep's one-line error.
    import asyncio
    import logging

    from aeroplate.sweeps.runner import _cancelled_reconnect

    async def _reconnect():
        raise asyncio.CancelledError()

    def record(exc_func):
        try:
            asyncio.run(exc_func())
        except BaseException as exc:  # noqa: BLE001
            info = (type(exc), exc, exc.__traceback__)
        return logging.LogRecord("distributed.client", logging.ERROR, __file__, 1, "", (),
                                 info)

    async def other():
        raise asyncio.CancelledError()

    async def failing():
        raise RuntimeError("kept")

    assert _cancelled_reconnect(record(_reconnect)) is False
    assert _cancelled_reconnect(record(other)) is True
    assert _cancelled_reconnect(record(failing)) is True
    assert _cancelled_reconnect(logging.LogRecord("distributed.client", logging.ERROR,
                                                  __file__, 1, "plain", (), None)) is True


def test_the_eta_counts_the_builds_of_the_variants_still_to_come():
    # 8 points of 4 case variants on 2 workers: the first variant's first point came back
    # after a 12-s build and 1 s of analysis, its second after 1 s; three variants are
    # still unbuilt, six points are left: (6 x 1 s + 3 x 12 s) / 2 = 21 s.  The rate of
    # the points done alone (elapsed / done x left) counts the first build only, once.
    from aeroplate.sweeps.runner import _Progress
    seen = []
    prog = _Progress(lambda i, n, text: seen.append(text), 8, 0, variants_pending=4,
                     parallel=2)
    prog.step({"U": 1.0}, "variant A", {"build_s": 12.0, "compute_s": 1.0})
    prog.step({"U": 2.0}, "variant A", {"build_s": 1e-6, "compute_s": 1.0})
    assert prog.eta() == pytest.approx(21.0)
    assert "ETA 21 s" in seen[-1]
    prog.step({"U": 1.0}, "variant B", {"build_s": 10.0, "compute_s": 1.0})
    # builds seen: 12 and 10 s (mean 11); two variants unbuilt, five points left
    assert prog.eta() == pytest.approx((5 * 1.0 + 2 * 11.0) / 2)
    # a model from the disk cache (0.3 s) is not a build
    prog.step({"U": 2.0}, "variant C", {"build_s": 0.3, "compute_s": 1.0})
    assert prog.n_builds == 2


BLOCK_SPEC = """
analysis = "simulate"
[axes]
U = [10.0, 12.0, 14.0, 16.0]
"gust.frequency_hz" = [4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0]
[settings]
alpha0_deg = 1.0
duration = 3.0
gust = {amplitude_deg = 0.5}
"""


def test_held_points_are_written_as_one_point_at_a_time_writes_them(tmp_path, monkeypatch):
    # PointWriter (blocks of points, one read and write per chunk) against write_point
    # (one point at a time), in a shuffled order across chunks of 64 values: the same
    # store; and a flush that fails before the statuses leaves no point marked done.
    from aeroplate.sweeps import store as st
    from aeroplate.sweeps.spec import load_spec
    chunks = st.block_chunks
    monkeypatch.setattr(st, "block_chunks", lambda shape: chunks(shape, 64))
    spec = load_spec(STATIC_SPEC.replace('U = "10:20:5"', 'U = "1:60:0.5"'))
    assert spec.n_points == 238
    outputs = spec.kind.outputs(spec.settings_dict())
    rng = np.random.default_rng(5)
    idx = [tuple(int(i) for i in np.unravel_index(k, spec.shape))
           for k in rng.permutation(spec.n_points)]
    results = [{"values": {o.name: float(rng.standard_normal()) for o in outputs},
                "status": 1 + int(rng.integers(2)), "error": f"e{k}" if k % 3 else ""}
               for k in range(len(idx))]
    st.create(tmp_path / "a.zarr", spec)
    st.create(tmp_path / "b.zarr", spec)
    a, b = st.open_group(tmp_path / "a.zarr", spec), st.open_group(tmp_path / "b.zarr", spec)
    w = st.PointWriter(a, outputs, max_points=7, max_seconds=1e9)
    for i, r in zip(idx, results):
        w.add(i, r)
        st.write_point(b, i, r, outputs)
    w.flush()
    assert _open(tmp_path / "a.zarr").identical(_open(tmp_path / "b.zarr"))
    st.create(tmp_path / "c.zarr", spec)
    c = st.open_group(tmp_path / "c.zarr", spec)
    w = st.PointWriter(c, outputs, max_points=10 ** 6, max_seconds=1e9)
    for i, r in zip(idx, results):
        w.add(i, r)
    real = st._write_points

    def fail_on_status(arr, indices, values):
        if arr is c["status"] or getattr(arr, "path", "") == c["status"].path:
            raise OSError("disk gone")
        real(arr, indices, values)
    st._write_points = fail_on_status
    try:
        with pytest.raises(OSError):
            w.flush()
    finally:
        st._write_points = real
    assert np.count_nonzero(_status(tmp_path / "c.zarr") == 1) == 0


def test_a_worker_killed_holding_a_block_loses_no_point(default_model, tmp_path):
    # 32 points on two local workers go in blocks of four (block_size(32, 2)); one worker
    # process is SIGKILLed once the first block is written, while it holds the next. dask
    # reruns what the dead worker held (or the points are recorded failed): every point
    # ends done or failed, and after a resume the store equals an in-process run's.
    import psutil

    from aeroplate.sweeps.runner import block_size
    assert block_size(32, 2) == 4
    spec = tmp_path / "SPEC.toml"
    spec.write_text(BLOCK_SPEC)
    killed = []

    def kill_one_worker(i, n, label):
        if killed:
            return
        # the worker processes the nannies (in this process) started, not the resource
        # tracker: children of this process started by spawn_main
        workers = [p for p in psutil.Process().children()
                   if any("spawn_main" in part for part in p.cmdline())]
        if workers:
            workers[-1].send_signal(signal.SIGKILL)
            killed.append(i)
    res = run_sweep(spec, tmp_path / "s.zarr", scheduler="local", workers=2,
                    progress=kill_one_worker)
    assert killed, "no worker process was found to kill"
    assert killed[0] <= 8  # within the first two blocks of each worker: it held one
    assert res.done + res.failed == 32 and res.workers == 2
    again = run_sweep(spec, tmp_path / "s.zarr", scheduler="synchronous", resume=True)
    assert again.done == 32 and again.computed == res.failed
    run_sweep(spec, tmp_path / "whole.zarr", scheduler="synchronous")
    assert _open(tmp_path / "s.zarr").identical(_open(tmp_path / "whole.zarr"))


def test_after_the_first_blocks_the_eta_is_the_measured_rate(monkeypatch):
    # 100 points: the first result at t = 10 s (cluster start, model load), then 20 points
    # in 2 s: 10 points/s measured, 79 left: 7.9 s, whatever the compute times say (here
    # 1 ms a point, which would give 0.04 s on two workers)
    from aeroplate.sweeps import runner
    now = [10.0]
    monkeypatch.setattr(runner.time, "perf_counter", lambda: now[0])
    prog = runner._Progress(None, 100, 0, variants_pending=1, parallel=2)
    prog.step({"U": 1.0}, "a", {"build_s": 0.0, "compute_s": 1e-3})
    for k in range(20):
        now[0] += 0.1
        prog.step({"U": 1.0}, "a", {"build_s": 0.0, "compute_s": 1e-3})
    assert prog.eta() == pytest.approx(79 / 10.0)
    # before RATE_POINTS points after the first result: the rule before it (no build
    # seen: the elapsed time per point, 5 s over 2 points, times the 98 left)
    start = now[0]
    fresh = runner._Progress(None, 100, 0, variants_pending=1, parallel=2)
    fresh.step({"U": 1.0}, "a", {"build_s": 0.0, "compute_s": 1e-3})
    now[0] += 5.0
    fresh.step({"U": 1.0}, "a", {"build_s": 0.0, "compute_s": 1e-3})
    assert fresh.eta() == pytest.approx((now[0] - start) / 2 * 98)
