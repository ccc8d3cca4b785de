"""Measured data as other labs write them: every file here is written by pyuff, pandas,
numpy or xarray directly, never by the package's writers.

The truth each is built from: a harmonic run at 2048 Hz, 4 s, gust angle
2.46 sin(2 pi 8 t + 0.3) + 0.58 sin(2 pi 16 t + 1.1) deg, tip velocity 0.572 cos(2 pi 8 t) m/s
(RMS 0.572 / sqrt 2).  What is accepted must read back to it: the gust's harmonic
amplitudes within 0.1 % (the identification's error on a noise-free record of whole
periods is round-off; 0.1 % is the issue's bar for a read right), the response RMS to 1e-6
(exact but for the file's printed digits).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroplate.errors import CaseError
from aeroplate.measured import load_campaign
from aeroplate.measured.correlate import identify_run

FS, T = 2048.0, 4.0
A1, A2, F = 2.46, 0.58, 8.0
V = 0.572


def truth(n=int(FS * T)):
    t = np.arange(n) / FS
    g = A1 * np.sin(2 * np.pi * F * t + 0.3) + A2 * np.sin(2 * np.pi * 2 * F * t + 1.1)
    v = V * np.cos(2 * np.pi * F * t)
    return t, g, v


def manifest(root, file, time=("t", "s"), gust=("alpha", "deg"), response=("vel", "m/s"),
             response_channel="velocity", extra_channels="", rate=FS):
    (root / "campaign.toml").write_text(f"""
[campaign]
name = "lab"
[channels.time]
column = "{time[0]}"
unit = "{time[1]}"
[channels.gust_angle]
column = "{gust[0]}"
unit = "{gust[1]}"
position_m = [-0.1, 0.2, 0.0]
{extra_channels}
[channels.{response_channel}]
column = "{response[0]}"
unit = "{response[1]}"
position_m = [0.381, 0.381]

[[runs]]
id = "r1"
kind = "harmonic"
speed_m_s = 15.0
alpha0_deg = 1.0
gust_frequency_hz = {F}
sample_rate_hz = {rate}
file = "{file}"
""", encoding="utf-8")
    return root


def assert_read_right(root, response_factor=1.0):
    run = load_campaign(root).runs[0]
    h = identify_run(run)
    assert h.amplitudes[0] == pytest.approx(A1, rel=1e-3)
    assert h.amplitudes[1] == pytest.approx(A2, rel=1e-3)
    rms = float(np.sqrt(np.mean(run.response**2)))
    assert rms == pytest.approx(V / math.sqrt(2) * response_factor, rel=1e-5)
    return run


# ----------------------------------------------------------------------------- CSV (pandas)

def frame(**extra):
    pd = pytest.importorskip("pandas")
    t, g, v = truth()
    return pd.DataFrame({"t": t, "alpha": g, "vel": v, **extra})


def test_csv_dialects_that_lab_software_writes(tmp_path):
    df = frame()
    cases = {
        "semicolon-decimal-comma": dict(sep=";", decimal=","),
        "tab": dict(sep="\t"),
    }
    for name, kw in cases.items():
        root = tmp_path / name
        root.mkdir()
        df.to_csv(root / "r1.csv", index=False, float_format="%.10g", **kw)
        run = assert_read_right(manifest(root, "r1.csv"))
        assert any("delimited" in n for n in run.reading_notes), run.reading_notes
    # a units row under the header, and a trailing delimiter on every line
    root = tmp_path / "units-row"
    root.mkdir()
    text = df.to_csv(index=False, float_format="%.10g", lineterminator="\n").splitlines()
    lines = [text[0] + ",", "s,deg,m/s,"] + [ln + "," for ln in text[1:]]
    (root / "r1.csv").write_text("\n".join(lines) + "\n")
    run = assert_read_right(manifest(root, "r1.csv"))
    assert "units from the row under the header" in run.reading_notes
    assert "a trailing delimiter dropped" in run.reading_notes


def test_numpy_savetxt_header_and_cp1252_text(tmp_path):
    t, g, v = truth()
    root = tmp_path / "savetxt"
    root.mkdir()
    np.savetxt(root / "r1.csv", np.column_stack([t, g, v]), delimiter=",",
               header="t,alpha,vel", fmt="%.10g")  # header written as "# t,alpha,vel"
    assert_read_right(manifest(root, "r1.csv"))
    root = tmp_path / "cp1252"
    root.mkdir()
    rows = "\n".join(f"{a:.10g},{b:.10g},{c:.10g}" for a, b, c in zip(t, g, v))
    (root / "r1.csv").write_bytes(("t [s],alpha [\u00b0],vel [m/s]\n" + rows).encode("cp1252"))
    run = assert_read_right(manifest(root, "r1.csv"))
    assert "read as cp1252 text (not UTF-8)" in run.reading_notes


def test_iso_timestamps_as_the_time_column(tmp_path):
    pd = pytest.importorskip("pandas")
    t, g, v = truth()
    stamps = pd.Timestamp("2026-03-14T09:30:00") + pd.to_timedelta(t, unit="s")
    df = pd.DataFrame({"t": stamps.strftime("%Y-%m-%dT%H:%M:%S.%f"), "alpha": g, "vel": v})
    root = tmp_path / "iso"
    root.mkdir()
    df.to_csv(root / "r1.csv", index=False, float_format="%.10g")
    run = assert_read_right(manifest(root, "r1.csv"))
    assert run.time[0] == 0.0 and run.time[-1] == pytest.approx(t[-1], abs=1e-6)


@pytest.mark.parametrize("how", ["6-decimals", "ms-3-decimals", "epoch"])
def test_quantised_time_columns_pass_the_rate_check(tmp_path, how):
    # The case: 2048 Hz rounded to 6 decimals has a median interval of 0.000488 s
    # (2049.18 Hz); the rate is now the span over n - 1 intervals, to the tolerance the
    # column's resolution implies.
    t, g, v = truth()
    pd = pytest.importorskip("pandas")
    col, unit = {"6-decimals": (np.round(t, 6), "s"),
                 "ms-3-decimals": (np.round(t * 1e3, 3), "ms"),
                 "epoch": (1.78e9 + t, "s")}[how]
    df = pd.DataFrame({"t": col, "alpha": g, "vel": v})
    root = tmp_path / how
    root.mkdir()
    df.to_csv(root / "r1.csv", index=False, float_format="%.17g")
    assert_read_right(manifest(root, "r1.csv", time=("t", unit)))
    # a wrong declared rate is still refused, naming the rate the record has
    manifest(root, "r1.csv", time=("t", unit), rate=2000.0)
    with pytest.raises(CaseError, match=r"sample_rate_hz = 2000 does not match .* 2048 Hz"):
        load_campaign(root)


def test_duplicate_csv_columns_are_refused_naming_both(tmp_path):
    t, g, v = truth()
    root = tmp_path / "dup"
    root.mkdir()
    rows = "\n".join(f"{a:.10g},{b:.10g},{c:.10g},{0.5 * c:.10g}" for a, b, c in zip(t, g, v))
    (root / "r1.csv").write_text("t,alpha,vel,vel\n" + rows)
    with pytest.raises(CaseError, match=r"names column 'vel' 2 times \(columns 3, 4\)"):
        load_campaign(manifest(root, "r1.csv"))


def test_csv_header_units_are_checked_and_extra_columns_listed(tmp_path):
    df = frame(strain=np.zeros(int(FS * T)))
    df = df.rename(columns={"vel": "vel [mm/s]"})
    df["vel [mm/s]"] *= 1e3
    root = tmp_path / "units"
    root.mkdir()
    df.to_csv(root / "r1.csv", index=False, float_format="%.10g")
    with pytest.raises(CaseError, match=r"column 'vel' has units 'mm/s' in the file but "
                                        r"channels.velocity.unit = 'm/s'"):
        load_campaign(manifest(root, "r1.csv"))
    run = assert_read_right(manifest(root, "r1.csv", response=("vel", "MM/SEC")))
    assert run.ignored == ("strain",)
    assert any(r.startswith("velocity: column 'vel'") and "file states it too" in r
               for r in run.read)


def test_unit_spellings_and_the_message_article(tmp_path):
    from aeroplate.measured.campaign import unit_factor
    for spelling, dim, factor in (("DEG", "angle", 1.0), ("\u00b0", "angle", 1.0),
                                  ("m/sec", "velocity", 1.0), ("M/S", "velocity", 1.0),
                                  ("g", "acceleration", 9.80665), ("m/s2", "acceleration", 1.0)):
        assert unit_factor(spelling, dim, "x") == factor
    with pytest.raises(CaseError, match="expected an angle unit"):
        unit_factor("m/s", "angle", "x")


# ----------------------------------------------------------------------------- NetCDF

def test_netcdf3_classic_written_by_xarray_reads(tmp_path):
    xr = pytest.importorskip("xarray")
    t, g, v = truth()
    ds = xr.Dataset({"alpha": ("t", g, {"units": "degree"}), "vel": ("t", v, {"units": "m s-1"})},
                    coords={"t": ("t", t, {"units": "s"})})
    root = tmp_path / "nc3"
    root.mkdir()
    ds.to_netcdf(root / "r1.nc", format="NETCDF3_CLASSIC", engine="scipy")
    run = assert_read_right(manifest(root, "r1.nc"))
    assert "NetCDF 3 (classic) file" in run.reading_notes


# ----------------------------------------------------------------------------- UFF-58 (pyuff)

def uff_set(pyuff, name, data, x, node=1, direction=3, unit="", id2=None, even=True, **kw):
    args = dict(binary=0, func_type=1, rsp_node=node, rsp_dir=direction, ref_node=0,
                ref_dir=0, data=data, x=x, abscissa_spacing=1 if even else 0,
                abscissa_spec_data_type=17, ordinate_spec_data_type=0,
                orddenom_spec_data_type=0, z_axis_spec_data_type=0,
                abscissa_axis_units_lab="s", ordinate_axis_units_lab=unit)
    if name is not None:
        args["id1"] = name
    if id2 is not None:
        args["id2"] = id2
    args.update(kw)
    return pyuff.prepare_58(**args)


def test_uff_datasets_with_one_id1_are_refused_or_selected_by_node(tmp_path):
    # pyuff's default id1 is "NONE": a gust probe on node 1 and the vibrometer on node 2,
    # both "NONE".  Keyed by id1 alone the later overwrote the earlier (the velocity was
    # taken as the gust).  Now refused naming both; selected by node, read right.
    pyuff = pytest.importorskip("pyuff")
    t, g, v = truth()
    root = tmp_path / "uff"
    root.mkdir()
    pyuff.UFF(str(root / "r1.uff")).write_sets(
        [uff_set(pyuff, None, g, t, node=1, unit="deg"),
         uff_set(pyuff, None, v, t, node=2, unit="m/s"),
         uff_set(pyuff, None, 0 * v, t, node=3, unit="m/s")], mode="add")
    manifest(root, "r1.uff", gust=("NONE", "deg"), response=("NONE", "m/s"))
    with pytest.raises(CaseError, match=r"3 datasets match id1 'NONE'.*dataset 1 .*node 1.*"
                                        r"dataset 2 .*node 2.*uff_node"):
        load_campaign(root)
    text = (root / "campaign.toml").read_text()
    text = text.replace('position_m = [-0.1, 0.2, 0.0]', 'position_m = [-0.1, 0.2, 0.0]\n'
                        'uff_node = 1').replace('position_m = [0.381, 0.381]',
                                                'position_m = [0.381, 0.381]\nuff_node = 2')
    (root / "campaign.toml").write_text(text)
    run = assert_read_right(root)
    assert len(run.ignored) == 1 and "node 3" in run.ignored[0]


def test_uneven_abscissa_ascii_uff_and_upper_case_units(tmp_path):
    # pyuff's uneven-abscissa ASCII form stores every time value (to its print precision):
    # refused before by the median-interval rate check.  Its label "DEG" now matches "deg".
    pyuff = pytest.importorskip("pyuff")
    t, g, v = truth()
    root = tmp_path / "uneven"
    root.mkdir()
    pyuff.UFF(str(root / "r1.uff")).write_sets(
        [uff_set(pyuff, "alpha", g, t, unit="DEG", even=False),
         uff_set(pyuff, "vel", v, t, node=2, unit="M/S", even=False)], mode="add")
    assert_read_right(manifest(root, "r1.uff"))


def test_uff_channels_at_different_rates_are_refused_naming_both(tmp_path):
    pyuff = pytest.importorskip("pyuff")
    t, g, v = truth()
    t2 = np.arange(2 * t.size) / (2 * FS)
    root = tmp_path / "rates"
    root.mkdir()
    pyuff.UFF(str(root / "r1.uff")).write_sets(
        [uff_set(pyuff, "alpha", g, t), uff_set(pyuff, "vel", np.interp(t2, t, v), t2, node=2)],
        mode="add")
    with pytest.raises(CaseError, match=r"'gust_angle' \(8192 samples at 2048 Hz\) and "
                                        r"'velocity' \(16384 samples at 4096 Hz\)"):
        load_campaign(manifest(root, "r1.uff"))


def test_truncated_uff_and_a_frequency_response_are_named(tmp_path):
    pyuff = pytest.importorskip("pyuff")
    t, g, v = truth()
    root = tmp_path / "cut"
    root.mkdir()
    pyuff.UFF(str(root / "whole.uff")).write_sets(
        [uff_set(pyuff, "alpha", g, t), uff_set(pyuff, "vel", v, t, node=2)], mode="add")
    data = (root / "whole.uff").read_bytes()
    (root / "r1.uff").write_bytes(data[:int(len(data) * 0.8)])
    with pytest.raises(CaseError, match="truncated"):
        load_campaign(manifest(root, "r1.uff"))
    f = np.arange(1, 101) * 0.25
    pyuff.UFF(str(root / "frf.uff")).write_sets(
        [uff_set(pyuff, "alpha", g, t),
         uff_set(pyuff, "vel", np.exp(1j * f), f, node=2, func_type=4,
                 abscissa_spec_data_type=18)], mode="add")
    with pytest.raises(CaseError, match=r"holds a frequency response function \(function "
                                        r"type 4, abscissa data type 18, complex data\)"):
        load_campaign(manifest(root, "frf.uff"))


# ----------------------------------------------------------------------------- acceleration

@pytest.mark.parametrize("unit, factor", [("m/s^2", 1.0), ("g", 1 / 9.80665)])
def test_an_accelerometer_is_integrated_to_the_velocity(tmp_path, unit, factor):
    # a = dv/dt = -0.572 omega sin(omega t); the band-limited integral must give the
    # velocity's RMS to 0.5 % (the high-pass at f / 10 passes the gust frequency to 1e-4;
    # the filter's start-up at the record's ends is the rest)
    pd = pytest.importorskip("pandas")
    t, g, v = truth()
    a = -V * 2 * np.pi * F * np.sin(2 * np.pi * F * t) * factor
    root = tmp_path / unit.replace("/", "_").replace("^", "")
    root.mkdir()
    pd.DataFrame({"t": t, "alpha": g, "acc": a}).to_csv(root / "r1.csv", index=False,
                                                        float_format="%.12g")
    run = load_campaign(manifest(root, "r1.csv", response=("acc", unit),
                                 response_channel="acceleration")).runs[0]
    assert run.response_name == "velocity" and run.response_position_m == (0.381, 0.381)
    inner = slice(int(0.1 * t.size), int(0.9 * t.size))
    assert np.sqrt(np.mean(run.velocity_m_s[inner] ** 2)) == pytest.approx(V / math.sqrt(2),
                                                                           rel=0.005)
    assert any("integrated from the acceleration" in n for n in run.reading_notes)


def test_the_report_lists_what_was_read_and_ignored(tmp_path):
    from aeroplate.measured.correlate import data_read_lines
    df = frame(strain=np.zeros(int(FS * T)))
    root = tmp_path / "report"
    root.mkdir()
    df.to_csv(root / "r1.csv", index=False, sep=";", decimal=",", float_format="%.10g")
    campaign = load_campaign(manifest(root, "r1.csv"))
    text = "\n".join(data_read_lines(campaign.runs))
    assert "## Data read" in text and "| strain |" in text
    assert "velocity: column 'vel' in m/s" in text and "semicolon-delimited" in text
    assert "decimal comma" in text


def test_an_implausible_velocity_is_refused(tmp_path):
    # The 571.6 m/s tip RMS: a file in mm/s without a unit label, the manifest in
    # m/s.  A tip moving faster than the airspeed is no measurement: refused, naming the unit.
    df = frame()
    df["vel"] *= 1e3
    root = tmp_path / "mm"
    root.mkdir()
    df.to_csv(root / "r1.csv", index=False, float_format="%.10g")
    with pytest.raises(CaseError, match=r"implausible velocity.*572 m/s exceeds the airspeed "
                                        r"15 m/s.*channels.velocity.unit = 'm/s'"):
        load_campaign(manifest(root, "r1.csv"))
