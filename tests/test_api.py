"""The Python API as a notebook user meets it: one convention for grids, every analysis of
the command line a method of Model with its name, results that say when they leave what
the package verifies, and a sweep script without a main guard told what to do."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import aeroplate
from aeroplate.errors import CaseError
from aeroplate.gusts import Harmonic
from aeroplate.inputs import Range, grid


def test_one_grid_convention_everywhere(default_model):
    # a Range, its text and an explicit list mean what they say, in every function; a
    # two-element sequence is two points (it had been a range for flutter and two points
    # for frequency_response and lco_map), and anything else is refused naming the forms
    assert grid(Range(5, 7, 0.5), "x").tolist() == [5.0, 5.5, 6.0, 6.5, 7.0]
    assert grid("5:7:0.5", "x").tolist() == grid(Range(5, 7, 0.5), "x").tolist()
    assert grid((2.0, 20.0), "f").tolist() == [2.0, 20.0]
    for bad in (5.0, "2:20", "x", [1.0, float("nan")], None):
        with pytest.raises(CaseError, match=r"Range\(start, stop, step\)|start:stop:step|finite"):
            grid(bad, "frequencies")
    from aeroplate.analyses.response import frequency_response
    s = default_model.system("rom")
    # the same grid given three ways gives the same stepping, bit for bit
    runs = [frequency_response(s, 20.0, 1.0, f, duration=0.3)
            for f in ("8:9:0.5", Range(8, 9, 0.5), [8.0, 8.5, 9.0])]
    assert all(np.array_equal(r.rms_deflection_over_thickness,
                              runs[0].rms_deflection_over_thickness) for r in runs)
    fl = default_model.flutter([0.0], "18:21:1")
    assert fl.speeds.tolist() == [18.0, 19.0, 20.0, 21.0]
    assert default_model.flutter([0.0], [18.0, 21.0]).speeds.tolist() == [18.0, 21.0]
    with pytest.raises(CaseError, match="speeds must be ascending"):
        default_model.flutter([0.0], [21.0, 18.0])
    with pytest.raises(CaseError, match="at least 2 points"):
        default_model.flutter([0.0], "20:20:1")
    with pytest.raises(TypeError):  # the old keyword is gone, not silently ignored
        default_model.flutter([0.0], (5.0, 45.0), step=0.5)


def test_every_analysis_of_the_command_line_is_a_method_of_model(default_model):
    from aeroplate.cli import app
    import typer.main
    commands = set(typer.main.get_command(app).commands)
    studies = {"case", "reproduce", "sweep", "measured", "correlate",
               "validation", "cache"}  # not of one model
    for name in commands - studies:
        method = name.replace("-", "_")
        assert callable(getattr(aeroplate.Model, method, None)), name
    m = default_model
    fr = m.frequency_response(20.0, 1.0, "8:9:1", run_duration=0.3)
    assert fr.frequency.tolist() == [8.0, 9.0]
    hb = m.frequency_response(20.0, 1.0, "8:9:1", method="hb", n_harmonics=3, stability=False)
    assert abs(hb.frequency_hz[0] - 8.0) < 1e-9 and abs(hb.frequency_hz[-1] - 9.0) < 1e-6
    with pytest.raises(CaseError, match="n_harmonics applies to method='hb'"):
        m.frequency_response(20.0, 1.0, "8:9:1", n_harmonics=3)
    assert m.lco(30.0, 0.0, 0.3).status == m.limit_cycle(30.0, 0.0, 0.3).status
    assert m.modes().to_dict()["frequencies_hz"][0] == pytest.approx(7.47, rel=1e-6)
    assert m.aero(1.0).to_dict()["lift_slope_per_rad"] > 0


def test_results_say_when_they_leave_what_is_verified(default_model):
    m = default_model
    # the two incidences agree on where static divergence is: one criterion (K - Kaero)
    with pytest.raises(aeroplate.ConvergenceError, match="K - Kaero has lost definiteness"):
        m.static(60.0, 0.0)
    eq = m.static(60.0, 1.0)
    assert any("K - Kaero has lost definiteness" in w for w in eq.warnings)
    assert any("1.7 h" in w for w in eq.warnings)  # 3.76 h: beyond the verified deflection
    assert m.static(20.0, 1.0).warnings == ()
    # the README's 12 Hz run does not settle in 4 s: it says so (it had returned
    # settled: false without a word), and its largest deflection (3.1 h) too
    r = m.simulate(20.0, 1.0, Harmonic(frequency=12.0), 4.0)
    assert not r.settled and any("did not settle" in w for w in r.to_dict()["warnings"])
    ok = m.simulate(20.0, 1.0, Harmonic(frequency=10.0), 0.3, transient_s=0.1)
    assert not any("settle" in w for w in ok.to_dict()["warnings"])
    # a gust the time step does not resolve: named with its omega dt
    fast = m.simulate(20.0, 1.0, Harmonic(frequency=200.0, amplitude_deg=0.01), 0.05)
    assert any("omega dt" in w for w in fast.to_dict()["warnings"])


def test_a_decayed_point_of_an_lco_map_is_not_settled(default_model):
    # the map's 'settled' was 1 for points whose status is 'decayed' (no limit cycle)
    from aeroplate.analyses.lco_map import lco_map
    system = default_model.system("rom", rule="slowest-excluding-wake-relaxation")
    (p,) = lco_map(system, 0.0, [20.0], max_duration=2.0).points
    assert p.status == "decayed" and not p.settled and p.criterion_met
    assert p.to_dict()["settled"] is False and p.to_dict()["criterion_met"] is True


def test_a_sweep_script_without_a_main_guard_is_told_what_to_do(tmp_path):
    # dask's local workers import the script again; an unguarded run_sweep had failed with
    # "store ... is being written by another run" and then "Nanny failed to start"
    script = tmp_path / "sweep.py"
    script.write_text("from aeroplate.sweeps.runner import example_spec, run_sweep\n"
                      "run_sweep(example_spec(), 's.zarr', workers=1)\n")
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode != 0
    assert 'if __name__ == "__main__":' in done.stderr, done.stderr[-2000:]
    assert "ClusterError" in done.stderr.splitlines()[-1]
