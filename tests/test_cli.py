"""CLI smoke tests through main(argv): JSON contract, TOML output, errors, plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aeroplate import Case
from aeroplate.cli import main

MODES_KEYS = {"frequencies_hz", "youngs_modulus_pa", "poisson_ratio", "density_kg_m3",
              "n_bending_dofs", "n_inplane_dofs"}


def test_modes_json_is_exactly_one_object(default_model, capsys):
    assert main(["modes", "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)  # the whole of stdout parses as one object
    assert MODES_KEYS <= set(data)
    # f1 is the calibration target (7.47 Hz); f2 is computed: 30.22 Hz (regression pin of
    # the level-3 Morley mesh, moves with the mesh, nu or the clamp)
    assert data["frequencies_hz"][1] == pytest.approx(30.22, abs=0.01)
    assert len(data["frequencies_hz"]) == 10
    assert data["n_bending_dofs"] == default_model.structure.n_bending_dofs


def test_modes_table(default_model, capsys):
    assert main(["modes"]) == 0
    out = capsys.readouterr().out
    assert "published FE" in out and "29.61" in out


def test_modes_plot(default_model, tmp_path, capsys):
    png = tmp_path / "modes.png"
    assert main(["modes", "--json", "--plot", str(png)]) == 0
    json.loads(capsys.readouterr().out)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name, magic in (("modes.pdf", b"%PDF"), ("modes.svg", b"<?xml")):  # by the suffix
        assert main(["--quiet", "modes", "--plot", str(tmp_path / name)]) == 0
        assert (tmp_path / name).read_bytes()[:len(magic)] == magic, name


def test_case_show_round_trips(capsys, tmp_path):
    assert main(["case", "show"]) == 0
    text = capsys.readouterr().out
    assert Case.from_toml_string(text) == Case.default()
    path = tmp_path / "c.toml"
    path.write_text(text.replace("n_bending = 10", "n_bending = 4"))
    assert main(["case", "show", "--case", str(path)]) == 0
    assert Case.from_toml_string(capsys.readouterr().out).modes.n_bending == 4


def test_modes_with_a_case_file(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text("[fe]\nmesh_level = 1\n[modes]\nn_bending = 4\nn_inplane = 4\n")
    assert main(["modes", "--case", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["frequencies_hz"]) == 4 and data["mesh_level"] == 1


def test_modes_of_a_case_that_condenses_fully(tmp_path, capsys):
    # No in-plane modes are solved under the full condensation: the JSON's
    # inplane_frequencies_hz is empty and the summary line says why, instead of a first
    # in-plane mode (docs/cli.md)
    path = tmp_path / "c.toml"
    path.write_text("[fe]\nmesh_level = 1\n[modes]\nn_bending = 4\ncondensation = \"full\"\n")
    assert main(["modes", "--case", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["condensation"] == "full" and data["inplane_frequencies_hz"] == []
    assert main(["modes", "--case", str(path)]) == 0
    text = capsys.readouterr().out
    assert "condensed fully (no in-plane modes solved)" in text and "first in-plane" not in text


def test_bad_case_file_gives_a_clear_error(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[geometry]\nthicknes = 0.002\n")
    assert main(["modes", "--case", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "geometry.thicknes" in captured.err and "thickness" in captured.err


def test_unknown_option_is_a_usage_error(capsys):
    assert main(["modes", "--no-such-option"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "--no-such-option" in out.err


def test_aero_json(capsys):
    assert main(["aero", "--alpha0-deg", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"lift_coefficient", "lift_slope_per_rad", "center_of_pressure_x_over_c",
            "n_wing_elements", "n_wake_elements"} <= set(data)
    assert (data["n_wing_elements"], data["n_wake_elements"]) == (120, 525)
    assert data["lift_coefficient"] == pytest.approx(data["lift_slope_per_rad"] * 0.0349066,
                                                     rel=1e-5)
    assert "not grid-converged" in data["discretization"]
    assert data["converged"]["lift_slope_per_rad_limit"] < data["lift_slope_per_rad"]


def test_aero_requires_an_angle(capsys):
    assert main(["aero", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "--alpha0-deg" in out.err


def test_static_json(default_model, capsys):
    assert main(["static", "--speed", "20", "--alpha0-deg", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["tip_deflection_m"] > 0
    assert data["tip_deflection_over_thickness"] == pytest.approx(
        data["tip_deflection_m"] / default_model.structure.thickness)
    assert "not a converged" in data["condensation_note"]


def test_stability_json(default_model, capsys):
    assert main(["stability", "--speed", "10", "--alpha0-deg", "0", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"stable", "max_abs_eigenvalue", "critical_frequency_hz"} <= set(data)
    # At 10 m/s the published quarter-chord lattice carries the mode-8 artifact (onset
    # 7.47 m/s at 93 Hz, docs/limits.md): unstable, and flagged as unresolved by dt.  Its
    # frequency at 10 m/s, 106.7 Hz, is a regression pin (it moves with km and dt).
    assert data["stable"] is False
    assert data["dominant_modes"] == [8]
    assert data["critical_frequency_hz"] == pytest.approx(106.7, abs=0.5)
    assert data["time_step_resolves_dominant_modes"] is False


def test_flutter_json_shape(default_model, capsys, tmp_path):
    png = tmp_path / "fl.png"
    assert main(["flutter", "--alpha0-deg", "0,1", "--speeds", "5:40:1", "--json",
                 "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["alpha0_deg"] for p in data["points"]] == [0.0, 1.0]
    b = data["points"][0]["boundaries"][0]
    assert {"speed_m_s", "frequency_hz", "kind", "dominant_modes"} <= set(b)
    assert b["kind"] in ("onset", "recovery")
    assert png.exists()
    # tracked branches: the mode-8 quarter-chord branch is named an artifact and the first
    # physical onset at alpha0 = 0 is the modes 1-3 branch near 20.2 m/s (docs/limits.md)
    p0 = data["points"][0]
    keys = {"id", "dominant_modes", "speeds_m_s", "frequency_hz", "damping_ratio",
            "abs_eigenvalue", "onsets_m_s", "recoveries_m_s", "artifact", "artifact_reason"}
    assert all(keys <= set(br) for br in p0["branches"])
    mode8 = [br for br in p0["branches"] if br["dominant_modes"][:1] == [8] and br["onsets_m_s"]]
    assert mode8 and all(br["artifact"] for br in mode8)
    first = p0["first_physical_onset"]
    assert set(first) >= {"speed_m_s", "frequency_hz", "dominant_modes"}
    assert first["speed_m_s"] == pytest.approx(20.19, abs=0.05)
    # every branch starts stable at 5 m/s (the in-vacuo modes are damped): nothing reported
    assert all(p["unstable_at_lowest_speed"] == [] for p in data["points"])


def test_flutter_says_when_the_scan_starts_unstable(default_model, capsys):
    # A scan from 21 m/s starts above the modes 1-3 onset (20.19 m/s at alpha0 = 0,
    # docs/limits.md): that branch never crosses on the grid.  The output had listed only
    # crossing branches and a first physical onset, as if the wing were stable at 21 m/s.
    assert main(["flutter", "--alpha0-deg", "0", "--speeds", "21:22:1"]) == 0
    out = capsys.readouterr().out
    assert "UNSTABLE at the lowest speed 21 m/s already" in out
    assert "< 21.00" in out and "not judged" in out
    assert main(["flutter", "--alpha0-deg", "0", "--speeds", "21:22:1", "--json"]) == 0
    low = json.loads(capsys.readouterr().out)["points"][0]["unstable_at_lowest_speed"]
    assert any(set(u["dominant_modes"]) & {1, 2, 3} for u in low)
    assert all(u["speed_m_s"] == 21.0 and u["abs_eigenvalue"] >= 1.0 for u in low)


def test_lco_map_json(default_model, capsys):
    assert main(["lco-map", "--alpha0-deg", "0", "--speeds", "30:31:1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    p = data["points"][0]
    assert {"alpha0_deg", "direction", "speed_m_s", "tip_rms_over_thickness",
            "tip_peak_to_peak_over_thickness", "frequency_hz", "settled",
            "dominant_modes"} <= set(p)
    assert [q["speed_m_s"] for q in data["points"]] == [30.0, 31.0]


def test_lco_json(default_model, capsys):
    assert main(["lco", "--speed", "20", "--alpha0-deg", "0", "--duration", "0.5",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"rms_tip_deflection_over_thickness", "frequency_hz"} <= set(data)


def test_bad_speed_is_a_clear_error(capsys):
    assert main(["static", "--speed", "-3", "--alpha0-deg", "1", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "speed" in captured.err and "-3" in captured.err
    assert main(["flutter", "--speeds", "40:5:1", "--json"]) == 2
    assert "--speeds" in capsys.readouterr().err


def test_simulate_json(default_model, capsys, tmp_path):
    nc = tmp_path / "run.nc"
    assert main(["simulate", "--speed", "15", "--alpha0-deg", "1", "--gust", "harmonic",
                 "--gust-frequency", "8", "--duration", "1", "--json", "--out", str(nc)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"mean_deflection_m", "rms_deflection_m", "rms_deflection_over_thickness",
            "rms_velocity_m_s", "dominant_frequency_hz"} <= set(data["tip"])
    assert data["n_steps"] > 0 and data["dt_s"] > 0 and nc.exists()


def test_a_simulation_that_stops_early_keeps_what_it_computed(default_model, capsys,
                                                              tmp_path):
    # 15 m/s is past the default case's mode-8 (quarter-chord artifact) onset: forced at
    # 5 Hz, the response grows until Newton's method fails, some 16 s into a 30 s run.
    # The CLI writes and reports the run up to there, flagged, and exits 1 (a computation
    # that stopped, what it computed kept: aeroplate.errors); the library raises unless
    # asked to keep it, and the kept result raises on raise_for_status().
    import xarray as xr

    from aeroplate.errors import ConvergenceError, DivergenceError
    from aeroplate.gusts import Harmonic

    nc = tmp_path / "run.nc"
    argv = ["simulate", "--speed", "15", "--alpha0-deg", "1", "--gust", "harmonic",
            "--gust-frequency", "5", "--duration", "30", "--out", str(nc)]
    assert main([*argv, "--json"]) == 1
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["completed"] is False and "did not converge" in data["message"]
    assert data["status"] == "stopped" and "\nstopped: the march" in captured.err
    assert 1.0 < data["simulated_s"] < 30.0
    assert data["n_steps"] == round(data["simulated_s"] / data["dt_s"])
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds.attrs["completed"] == 0 and ds.attrs["message"] == data["message"]
        assert float(ds.time[-1]) == data["simulated_s"]
        assert np.isfinite(ds.q.values).all()
    assert main(argv[:-2]) == 1
    assert "stopped early at t = " in capsys.readouterr().out
    gust = Harmonic(amplitude_deg=0.75, frequency=5.0)
    with pytest.raises((ConvergenceError, DivergenceError)):
        default_model.simulate(15.0, 1.0, gust, 30.0)
    from aeroplate.errors import StoppedError
    kept = default_model.simulate(15.0, 1.0, gust, 30.0, keep_partial=True)
    with pytest.raises(StoppedError, match="did not converge") as info:
        kept.raise_for_status()
    assert info.value.partial is kept


def test_simulate_sweep_and_bad_gust(default_model, capsys):
    assert main(["simulate", "--speed", "15", "--alpha0-deg", "1", "--gust", "sweep",
                 "--sweep-direction", "down", "--duration", "0.5", "--json"]) == 0
    json.loads(capsys.readouterr().out)
    assert main(["simulate", "--speed", "15", "--alpha0-deg", "1", "--gust", "harmonic",
                 "--json"]) == 2
    assert "--gust-frequency" in capsys.readouterr().err


def test_frequency_response_json(default_model, capsys):
    assert main(["frequency-response", "--speed", "12", "--alpha0-deg", "1",
                 "--frequencies", "6:10:2", "--run-duration", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["frequency_hz"] == [6.0, 8.0, 10.0]
    assert data["method"] == "march" and data["phase"] == "continuous"
    assert len(data["rms_deflection_over_thickness"]) == 3
    assert data["peak_frequency_hz"] in data["frequency_hz"]
    assert data["completed"] is True and data["computed_hz"] == [6.0, 10.0]


def test_a_stepping_that_stops_says_its_peak_is_of_what_was_computed(default_model, capsys,
                                                                     fail_march):
    # The third run of 6, 8, 10, 12 Hz fails: the largest response of 6-8 Hz is not the
    # peak of 6-12 Hz, and the output says so.
    calls = fail_march(3)
    argv = ["frequency-response", "--speed", "12", "--alpha0-deg", "1", "--frequencies",
            "6:12:2", "--run-duration", "0.5"]
    assert main([*argv, "--json"]) == 1  # a stopped computation (aeroplate.errors)
    data = json.loads(capsys.readouterr().out)
    assert data["completed"] is False and data["computed_hz"] == [6.0, 8.0]
    assert "stopped at 10 Hz: ran away (injected)" == data["stopped"]
    assert data["rms_deflection_over_thickness"][2:] == [None, None]
    calls.clear()
    assert main(argv) == 1
    assert "of the frequencies computed (6 to 8 Hz)" in capsys.readouterr().out


def test_reproduce_one_figure(default_model, capsys, tmp_path):
    assert main(["reproduce", "F4", "--out", str(tmp_path), "--quick", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["figures"] == ["F4"]
    for name in ("F4.png", "F4.nc", "summary.md"):
        assert (tmp_path / name).exists()
    assert "element-centre" in (tmp_path / "summary.md").read_text()


STUDY = str(Path(__file__).resolve().parent.parent / "examples" / "cases" /
            "study-configuration.toml")


def test_frequency_response_by_harmonic_balance_json(default_model, capsys):
    # Study configuration, U = 20 m/s, alpha0 = 0: the hardening curve folds near 12.4 Hz
    # (docs/harmonic-balance.md); the contract keys and a fold between 12 and 13 Hz.
    assert main(["--quiet", "frequency-response", "--speed", "20", "--alpha0-deg", "0",
                 "--frequencies", "10:14:1", "--method", "hb", "--case", STUDY, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["method"] == "hb" and data["harmonics"] >= 5
    assert {"frequency_hz", "rms_deflection_over_thickness", "stable"} <= set(data["points"][0])
    assert any(12.0 < f["frequency_hz"] < 13.0 for f in data["folds"])
    assert 10.0 <= data["peak_frequency_hz"] <= 14.0


def test_gust_envelope_and_one_minus_cosine(default_model, capsys):
    assert main(["--quiet", "gust-envelope", "--speed", "10", "--alpha0-deg", "1",
                 "--gradients", "0.5:1.5:0.5", "--gust-velocity-m-s", "0.2", "--case", STUDY,
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["peak_deflection_over_thickness"]) >= 3
    assert data["tuned_gradient_m"] in data["gradients_m"]
    assert main(["--quiet", "simulate", "--speed", "10", "--alpha0-deg", "1", "--gust",
                 "one-minus-cosine", "--gradient-m", "1", "--gust-velocity-m-s", "0.2",
                 "--duration", "1", "--case", STUDY, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gust"].startswith("OneMinusCosine")
    assert main(["--quiet", "simulate", "--speed", "10", "--alpha0-deg", "1", "--gust",
                 "one-minus-cosine", "--json"]) == 2
    assert "--gradient-m" in capsys.readouterr().err


def test_turbulence_response_json(default_model, capsys):
    assert main(["--quiet", "turbulence-response", "--speed", "10", "--alpha0-deg", "1",
                 "--scale-m", "25", "--sigma-m-s", "0.5", "--realizations", "2", "--duration",
                 "8", "--case", STUDY, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["linear"]) >= {"rms_deflection_over_thickness", "n0_hz"}
    assert set(data["nonlinear"]) >= {"rms_deflection_over_thickness", "ci95"}
    assert set(data["gust_check"]) >= {"sigma_target_m_s", "sigma_measured_m_s"}
    assert data["gust_check"]["sigma_target_m_s"] == pytest.approx(0.5)


def test_lco_map_prints_and_writes_points_without_values(default_model, capsys, tmp_path):
    # beyond static divergence every point is "static lost", with no amplitude: the table
    # shows "-" (it raised on formatting None) and the NetCDF holds NaN
    import xarray as xr
    nc = tmp_path / "map.nc"
    assert main(["--quiet", "lco-map", "--alpha0-deg", "0", "--speeds", "69:70:1", "--case",
                 STUDY, "--out", str(nc)]) == 0
    out = capsys.readouterr().out
    assert out.count("static lost") == 2 and "│           - │" in out
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert list(ds["status"].values) == ["static lost", "static lost"]
        assert np.isnan(ds["tip_rms_over_thickness"].values).all()
    # no onset in the speeds: said so (it printed "onset at nan m/s"); --out writes the
    # empty branch with its message (it was refused with --method hb)
    assert main(["--quiet", "lco-map", "--alpha0-deg", "0", "--speeds", "5:10:1", "--method",
                 "hb", "--case", STUDY, "--out", str(nc)]) == 0
    assert "no flutter onset" in capsys.readouterr().out
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds.sizes["point"] == 0 and "no flutter onset" in ds.attrs["message"]
        assert ds.attrs["method"] == "hb" and "case_toml" in ds.attrs


def test_intervals_print_to_the_digits_of_their_estimate():
    # the turbulence response printed its 95 % intervals as the floats' repr
    # ("(0.0123456789012, 0.0134567890123)") beside estimates to 4 decimals
    from aeroplate.cli import _interval
    assert _interval((0.0123456789012, 0.0134567890123)) == "(95 % CI 0.0123-0.0135)"
    assert _interval(None) == _interval([None, None]) == "(no interval)"


def test_table_cells_are_folded_not_cut_in_a_narrow_terminal():
    # correlate's table cut run ids with an ellipsis in an 80-column pipe
    import io

    from rich.console import Console

    from aeroplate.cli import _table
    buf = io.StringIO()
    rid = "sweep-U20-alpha1-amplitude0p5-repeat3"
    _table("t", ["run", "kind", "U (m/s)", "peak f test (Hz)", "peak f theory (Hz)",
                 "RMS test (m/s)", "RMS theory (m/s)"],
           [(rid, "sweep", "20.0", "12.34", "12.56", "0.01234", "0.01256")],
           console=Console(file=buf, width=60))
    text = buf.getvalue()
    assert rid in text and "…" not in text  # the other cells fold over several lines


def test_a_table_wider_than_the_console_is_printed_whole():
    # flutter --grid-check's boundary table (9 columns) needs 86 columns: in an 80-column
    # pipe rich cropped it at the right edge, and the grid-converged verdict was lost
    import io

    from rich.console import Console

    from aeroplate.cli import _table
    buf = io.StringIO()
    _table("t", ["alpha0 (deg)", "U (m/s)", "f (Hz)", "kind", "modes", "resolved by dt",
                 "U on 2 km (m/s)", "shift", "grid-converged"],
           [("0.5", "28.79", "129.3", "recovery", "7,8", "yes", "gone", "", "NO")],
           console=Console(file=buf, width=80))
    rows = [line for line in buf.getvalue().splitlines() if "28.79" in line]
    assert rows and rows[0].rstrip().endswith("NO │")
    assert "grid-converged" in buf.getvalue()


def test_the_grid_check_table_of_the_default_case_is_printed_whole():
    # `aeroplate flutter --alpha0-deg 0 --grid-check` on the default case: alpha0 "0" and
    # "onset" only.  The first column's least width was its widest cell (1), not the
    # header's longest word ("alpha0", 6), so the table seemed to fit in 80 columns exactly:
    # rich cropped it, and the grid-converged column was lost again
    import io

    from rich.console import Console

    from aeroplate.cli import _table
    buf = io.StringIO()
    _table("t", ["alpha0 (deg)", "U (m/s)", "f (Hz)", "kind", "modes", "resolved by dt",
                 "U on 2 km (m/s)", "shift", "grid-converged"],
           [("0", "7.47", "92.9", "onset", "8", "NO", "gone", "", "NO"),
            ("0", "20.19", "27.7", "onset", "2", "yes", "31.12", "+54.1 %", "NO")],
           console=Console(file=buf, width=80))
    rows = [line for line in buf.getvalue().splitlines() if "20.19" in line]
    assert rows and rows[0].rstrip().endswith("NO │")
    assert "grid-converged" in buf.getvalue()


def test_a_table_whose_least_widths_fit_but_rich_overshoots_is_printed_whole():
    # `aeroplate correlate campaign` (the synthetic quick campaign) in an 80-column pipe:
    # the columns' least widths fit (73), but rich's collapse drew the table 85 wide and
    # cropped it, cutting the theory RMS column ("0.08671" as "0.08")
    import io

    from rich.console import Console

    from aeroplate.cli import _table
    buf = io.StringIO()
    _table("theory beside test", ["run", "kind", "U (m/s)", "peak f test (Hz)",
                                  "peak f theory (Hz)", "RMS test (m/s)", "RMS theory (m/s)"],
           [("H-U15-f4-a0", "harmonic", "15.0", "8.01", "4.01", "0.2189", "0.08671"),
            ("H-U12.5-f15-a2", "harmonic", "12.5", "15.03", "15.03", "0.1034", "0.1")],
           console=Console(file=buf, width=80))
    rows = [line.rstrip() for line in buf.getvalue().splitlines() if "H-U" in line]
    assert len(rows) == 2 and all(row.endswith("│") for row in rows), rows
    assert "0.08671 │" in rows[0]


def test_a_stop_signal_swallowed_by_a_gc_callback_is_delivered_again(monkeypatch):
    # a SIGTERM whose KeyboardInterrupt landed in distributed.gc's garbage-collector
    # callback was swallowed as unraisable, and the sweep ran on to its end
    import gc
    import signal
    import sys
    import time

    from aeroplate import cli
    got = []
    monkeypatch.setitem(cli._STATE, "terminated", True)
    monkeypatch.setattr(sys, "unraisablehook", cli._unraisable_stop(sys.unraisablehook))
    raised = []

    def callback(phase, info):
        if not raised:
            raised.append(phase)
            raise KeyboardInterrupt  # what the CLI's SIGTERM handler raises

    previous = signal.signal(signal.SIGTERM, lambda signum, frame: got.append(signum))
    gc.callbacks.append(callback)
    try:
        gc.collect()
        for _ in range(1000):  # the handler runs again 50 ms later
            if got:
                break
            time.sleep(0.001)
    finally:
        gc.callbacks.remove(callback)
        signal.signal(signal.SIGTERM, previous)
    assert raised and got == [signal.SIGTERM]


def test_flags_show_no_value_placeholder_in_help(capsys, monkeypatch):
    # typer printed '<bool>' after every on/off flag and --help, as if they took a value
    import click
    import typer

    from aeroplate.cli import app
    monkeypatch.setenv("COLUMNS", "160")
    root = typer.main.get_command(app)

    def commands(group, prefix=()):
        for name, cmd in group.commands.items():
            if isinstance(cmd, click.Group):
                yield from commands(cmd, prefix + (name,))
            else:
                yield prefix + (name,)

    seen = 0
    for path in [()] + list(commands(root)):
        assert main([*path, "--help"]) == 0
        for line in capsys.readouterr().out.splitlines():
            assert "<bool>" not in line, (path, line)  # --help included
            seen += "--json" in line
    assert seen >= 10


def test_the_sweep_progress_bar_counts_points_on_a_terminal(monkeypatch):
    # On a terminal the sweep's bar stayed at 0/None: only its label was updated
    from aeroplate import cli
    monkeypatch.setattr(cli.sys.stderr, "isatty", lambda: True)
    monkeypatch.setitem(cli._STATE, "quiet", False)
    with cli.Progress("sweep") as progress:
        assert progress.bar is not None
        progress.advance(3, 12, "3/12 points, ETA 9 s (U=10)")
        task = progress.bar.tasks[0]
        assert (task.completed, task.total) == (3, 12)
        assert task.description == "sweep: 3/12 points, ETA 9 s (U=10)"


def test_a_harmonic_balance_curve_cut_short_exits_1_with_its_points(default_model, capsys,
                                                                      tmp_path):
    # The step limit stops the continuation short of 14 Hz: a stopped computation (exit 1)
    # whose points are printed and written, with where and why it stopped and what to try.
    nc = tmp_path / "hb.nc"
    assert main(["frequency-response", "--speed", "20", "--alpha0-deg", "0",
                 "--frequencies", "10:14:1", "--method", "hb", "--case", STUDY,
                 "--harmonics", "5", "--max-steps", "8", "--out", str(nc), "--json"]) == 1
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert (data["status"], data["completed"], data["steps"]) == ("stopped", False, 8)
    assert len(data["points"]) == 9 and data["points"][-1]["frequency_hz"] < 14.0
    assert "step limit" in data["message"] and "--max-steps" in data["message"]
    assert data["harmonics"] == 5
    lines = err.strip().splitlines()
    assert lines[-1].startswith("stopped: ") and "written" in lines[-1]
    import xarray as xr
    with xr.open_dataset(nc) as ds:
        assert ds.sizes["point"] == 9 and ds.attrs["completed"] == 0


def test_harmonic_balance_shows_its_progress_and_takes_its_options(default_model, capsys):
    # Without --quiet and piped (not a terminal), the continuation reports every 25 steps
    # the H, the frequency reached and the folds; --step 0.05 (half the default first step)
    # and the 0.1-Hz --frequencies step (which bounds the step in frequency) need more steps
    # than the default's 10-14 Hz curve.
    assert main(["frequency-response", "--speed", "20", "--alpha0-deg", "0",
                 "--frequencies", "10:14:1", "--method", "hb", "--case", STUDY,
                 "--harmonics", "5", "--json"]) == 0
    coarse = json.loads(capsys.readouterr().out)
    assert main(["frequency-response", "--speed", "20", "--alpha0-deg", "0",
                 "--frequencies", "10:14:0.1", "--method", "hb", "--case", STUDY,
                 "--harmonics", "5", "--step", "0.05", "--json"]) == 0
    out, err = capsys.readouterr()
    fine = json.loads(out)
    assert fine["completed"] and fine["steps"] > coarse["steps"]
    assert np.max(np.diff([p["frequency_hz"] for p in fine["points"]])) <= 0.1 + 1e-9
    assert "25/2000 H = 5: " in err and " Hz, " in err


def test_harmonic_balance_without_its_stability(default_model, capsys):
    # --stability-method none: the same curve (the stability does not steer the
    # continuation), with every point's verdict and the method null rather than a label
    # that was never computed; an unknown method is refused naming the three.
    argv = ["frequency-response", "--speed", "20", "--alpha0-deg", "0", "--frequencies",
            "10:14:1", "--method", "hb", "--case", STUDY, "--harmonics", "5", "--json"]
    assert main(argv) == 0
    labelled = json.loads(capsys.readouterr().out)
    assert main([*argv, "--stability-method", "none"]) == 0
    bare = json.loads(capsys.readouterr().out)
    assert [p["frequency_hz"] for p in bare["points"]] == \
        [p["frequency_hz"] for p in labelled["points"]]
    assert {p["stable"] for p in labelled["points"]} <= {True, False}
    assert all(p["stable"] is None for p in bare["points"])
    assert labelled["stability_method"] == "monodromy" and bare["stability_method"] is None
    assert main([*argv, "--stability-method", "eigen"]) == 2
    err = capsys.readouterr().err
    assert "--stability-method" in err and "'none'" in err and "eigen" in err
    # the LCO branch likewise: from its onset in 36-40 m/s, without verdicts
    assert main(["--quiet", "lco-map", "--alpha0-deg", "0", "--speeds", "36:40:1", "--method",
                 "hb", "--case", STUDY, "--stability-method", "none", "--json"]) == 0
    branch = json.loads(capsys.readouterr().out)
    assert 36.0 < branch["onset_speed_m_s"] < 40.0 and branch["points"]
    assert branch["stability_method"] is None
    assert all(p["stable"] is None for p in branch["points"])


@pytest.mark.parametrize("option, value", [("--harmonics", "0"), ("--max-steps", "0"),
                                           ("--max-folds", "-1"), ("--step", "0"),
                                           ("--max-harmonics", "99")])
def test_harmonic_balance_options_are_checked(option, value, capsys):
    assert main(["frequency-response", "--speed", "20", "--alpha0-deg", "0", "--frequencies",
                 "10:14:1", "--method", "hb", option, value]) == 2
    err = capsys.readouterr().err
    assert option in err and value in err
