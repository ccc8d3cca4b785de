"""Correlation with measurements: campaign format, gust identification, spectra, end to end.

References used (none produced by the code under test):
- test signals built here in closed form, or by aeroplate.gusts (TwoHarmonic, Sweep), an
  independent implementation of the gust laws;
- the least-squares amplitude of a sinusoid in white noise sigma has standard deviation
  sigma sqrt(2 / N) (e.g. Kay, "Fundamentals of Statistical Signal Processing:
  Estimation Theory", 1993, example 5.2 / the Cramer-Rao bound of a sinusoid's amplitude);
- the Hann window's coherent gain is 0.5 and its worst scalloping loss 1.42 dB
  (Harris, "On the use of windows for harmonic analysis with the discrete Fourier
  transform", Proc. IEEE 66, 1978, table 1);
- scipy.signal.welch for the averaged PSD.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from aeroplate.errors import CaseError
from aeroplate.gusts import Sweep, TwoHarmonic
from aeroplate.measured import (
    correlate_campaign,
    fit_envelope,
    harmonic_theory_gust,
    identify_harmonics,
    identify_sweep,
    load_campaign,
    sweep_theory_gust,
    synthesize_campaign,
)
from aeroplate.measured.campaign import write_csv, write_netcdf
from aeroplate.measured.identify import Harmonics, SweepIdentification
from aeroplate.measured.spectra import averaged_psd
from aeroplate.measured.synthesize import (
    HARMONIC_RATE_HZ,
    HARMONIC_RECORD_S,
    PROBE_NOISE_DEG,
    VIBROMETER_NOISE_M_S,
    GustGenerator,
)

FS = HARMONIC_RATE_HZ
N = int(HARMONIC_RECORD_S * FS)


def _two_harmonic_record(f, a1, a2, phi1, phi2, noise, seed, offset=0.15):
    rng = np.random.default_rng(seed)
    t = np.arange(N) / FS
    x = (offset + a1 * np.sin(2 * np.pi * f * t + np.radians(phi1))
         + a2 * np.sin(4 * np.pi * f * t + np.radians(phi2)) + noise * rng.standard_normal(N))
    return t, x


def _phase_error(a, b):
    return (a - b + 180.0) % 360.0 - 180.0


# ----------------------------------------------------------------------------- identification

@pytest.mark.parametrize("method", ["lsq", "fft"])
def test_harmonics_recovered_within_1_percent_and_2_deg_at_the_stated_noise(method):
    # The synthetic campaign's probe: 0.05 deg white noise, 3 s at 2048 Hz (N = 6144).
    # Amplitude std sigma sqrt(2/N) = 0.0009 deg: 0.3 % of the smallest second harmonic
    # used here (0.3 deg), so 1 % is > 3 std; phase std 0.0009/0.3 rad = 0.17 deg << 2 deg.
    # The frequency is 0.3 % off nominal (the generator's motor error): without the
    # refinement the phase would drift by 2 pi 0.3 % f T = 49 deg at 15 Hz.
    gen = GustGenerator()
    rng = np.random.default_rng(7)
    worst_a, worst_p = 0.0, 0.0
    for f_nom in (4.0, 8.5, 15.0, 30.0):
        f = f_nom * 1.003
        a1 = float(gen.first_amplitude_deg(f_nom, 10.0))
        a2 = float(gen.second_amplitude_deg(f_nom, 10.0))
        phi1, phi2 = rng.uniform(-180, 180, 2)
        t, x = _two_harmonic_record(f, a1, a2, phi1, phi2, PROBE_NOISE_DEG, seed=int(f_nom * 10))
        h = identify_harmonics(t, x, f_nom, method=method)
        for got, want in zip(h.amplitudes, (a1, a2)):
            worst_a = max(worst_a, abs(got / want - 1))
        for got, want in zip(h.phases_deg, (phi1, phi2)):
            worst_p = max(worst_p, abs(_phase_error(got, want)))
        assert abs(h.frequency_hz / f - 1) < 1e-4
    assert worst_a < 0.01
    assert worst_p < 2.0


def test_least_squares_amplitude_scatter_matches_sigma_sqrt_2_over_n():
    # Kay (1993): std of the LS amplitude = sigma sqrt(2 / N).  Over 40 records the
    # sample std must lie within the chi-square 99.9 % band of its expectation
    # (40 samples: ratio within about [0.6, 1.45]).
    errors = []
    for seed in range(40):
        t, x = _two_harmonic_record(15.0, 2.0, 0.5, 30.0, -40.0, PROBE_NOISE_DEG, seed=seed)
        errors.append(identify_harmonics(t, x, 15.0, refine=False).amplitudes[0] - 2.0)
    ratio = np.std(errors) / (PROBE_NOISE_DEG * math.sqrt(2.0 / N))
    assert 0.6 < ratio < 1.45


def test_fft_amplitude_correction_removes_the_hann_scalloping_loss():
    # A tone half a bin off: the Hann spectrum at the nearest bin loses 1.42 dB
    # (Harris 1978); the DTFT at the refined frequency divided by the coherent gain 0.5
    # gives the amplitude back (to the window's negative-frequency leakage, < 1e-4 here).
    n = 4096
    t = np.arange(n) / 1024.0
    f = (60 + 0.5) / (n / 1024.0)
    x = 1.3 * np.sin(2 * np.pi * f * t + 0.4)
    w = np.hanning(n)
    bin_amplitude = 2 * np.max(np.abs(np.fft.rfft(x * w))) / w.sum()
    assert abs(20 * np.log10(bin_amplitude / 1.3) + 1.42) < 0.02
    h = identify_harmonics(t, x, f * 1.001, n_harmonics=1, method="fft")
    assert abs(h.amplitudes[0] / 1.3 - 1) < 1e-4
    assert abs(_phase_error(h.phases_deg[0], math.degrees(0.4))) < 0.05


def test_degree_four_envelope_reproduces_a_quartic_and_lowers_its_degree():
    f = np.linspace(2, 40, 9)
    quartic = 1.0 + 0.05 * f - 2e-3 * f**2 + 3e-5 * f**3 - 2e-7 * f**4
    env = fit_envelope(f, quartic, "frequency")
    assert env.degree == 4
    assert np.allclose(env.amplitude_deg(f), quartic, rtol=0, atol=1e-12)
    few = fit_envelope([10.0, 15.0, 20.0], [1.0, 1.5, 1.2], "speed")
    assert few.degree == 2
    with pytest.raises(CaseError, match="against"):
        fit_envelope(f, quartic, "time")


def test_campaign_envelopes_drive_two_harmonic_gusts_at_f_and_2f():
    # Envelopes fitted to the generator's law (quadratic in f, so a degree-4 fit is exact)
    # must give TwoHarmonic the first harmonic at f and the second at 2 f (TwoHarmonic
    # evaluates its second envelope at twice the gust frequency).
    from aeroplate.measured.campaign import Run
    from aeroplate.measured.correlate import _envelope_amplitudes, campaign_envelopes

    gen = GustGenerator()
    pairs = []
    for f in (4.0, 8.5, 12.0, 15.0, 20.0, 30.0):
        a = (float(gen.first_amplitude_deg(f, 15.0)), float(gen.second_amplitude_deg(f, 15.0)))
        run = Run(id=f"r{f}", kind="harmonic", speed_m_s=15.0, alpha0_deg=0.0,
                  sample_rate_hz=FS, file=None, channels={}, time=np.zeros(1),
                  gust_angle_deg=np.zeros(1), gust_frequency_hz=f)
        pairs.append((run, Harmonics(f, f, a, (0.0, 0.0), 0.0, 0.0, "lsq", N, 3.0)))
    envs = campaign_envelopes(pairs)
    assert set(envs) == {"first_vs_frequency_U15", "second_vs_frequency_U15"}
    amps = _envelope_amplitudes(pairs[2][0], envs)
    gust = TwoHarmonic(amplitude_deg=amps[0], second_amplitude_deg=amps[1], frequency=12.0)
    s = np.arange(4096) / 4096.0
    h = identify_harmonics(s, gust.angle_deg(s, 15.0), 12.0, refine=False)
    assert np.allclose(h.amplitudes, [gen.first_amplitude_deg(12.0, 15.0),
                                      gen.second_amplitude_deg(12.0, 15.0)], rtol=1e-9)


def test_sweep_start_and_envelope_recovered():
    # A record made with aeroplate.gusts.Sweep (repeat, dead time 0.3 s of 3 s, 0-40 Hz),
    # with a quadratic-in-frequency envelope, started at an arbitrary point of its cycle.
    fs = 51200 / 30.0
    t = np.arange(int(4 * 3.0 * fs)) / fs
    gen = GustGenerator()
    env = gen.first_envelope(25.0)
    start = 1.234
    sweep = Sweep(amplitude_deg=env, f_start=0.0, f_end=40.0, duration=3.0, repeat=True,
                  dead_time=0.3)
    rng = np.random.default_rng(3)
    x = 0.15 + sweep.angle_deg(t - start + 3.0) + PROBE_NOISE_DEG * rng.standard_normal(t.size)
    si = identify_sweep(t, x, 0.0, 40.0, 3.0, 0.3)
    assert abs(si.start_s - start) < 1e-4           # a fraction of the 0.59 ms sample interval
    f = np.linspace(2.0, 40.0, 50)
    assert np.max(np.abs(si.envelope.amplitude_deg(f) / env.amplitude_deg(f) - 1)) < 0.01


def test_theory_gusts_are_in_phase_with_the_record():
    # The apex gust of the theory, seen at the probe x_p at theory time t_m + warmup, must
    # be the identified probe gust at record time t_m (frozen gust: alpha(x, t) = A(t - x/U)).
    h = Harmonics(15.02, 15.0, (2.46, 0.58), (123.0, -77.0), 0.15, 0.0, "lsq", N, 3.0)
    xp, U = -0.15, 24.5
    gust, warmup = harmonic_theory_gust(h, xp, U, 3.0)
    assert isinstance(gust, TwoHarmonic) and warmup >= 3.0
    tm = np.linspace(0, 1, 777)
    assert np.allclose(gust.angle_deg(tm + warmup - xp / U, U), h.evaluate(tm) - 0.15,
                       atol=1e-9)
    env = GustGenerator().first_envelope(U)
    si = SweepIdentification(0.77, env, 0.0, 40.0, 3.0, 0.3, 0.15, 0.0)
    sweep, warmup = sweep_theory_gust(si, xp, U, 3.0)
    assert isinstance(sweep, Sweep) and sweep.repeat and warmup >= 3.0
    tm = np.linspace(0, 9, 5001)
    assert np.allclose(sweep.angle_deg(tm + warmup - xp / U, U), si.evaluate(tm) - 0.15,
                       atol=1e-9)


# ----------------------------------------------------------------------------- spectra

@pytest.mark.parametrize("overlap", [0, 256])
def test_period_averaged_psd_equals_scipy_welch(overlap):
    from scipy.signal import welch

    rng = np.random.default_rng(11)
    fs = 51200 / 30.0
    x = np.sin(2 * np.pi * 9.7 * np.arange(6000) / fs) + 0.3 * rng.standard_normal(6000)
    L = 1024
    f, p, n = averaged_psd(x, fs, L, overlap=overlap)
    fw, pw = welch(x, fs=fs, window="hann", nperseg=L, noverlap=overlap, detrend="constant",
                   scaling="density")
    assert n == (6000 - L) // (L - overlap) + 1
    assert np.allclose(f, fw) and np.allclose(p, pw, rtol=1e-12, atol=0)
    # aligned to a start index: the same as welch on the record from that index
    f2, p2, _ = averaged_psd(x, fs, L, start=333, n_segments=3)
    assert np.allclose(p2, welch(x[333:333 + 3 * L], fs=fs, window="hann", nperseg=L,
                                 noverlap=0)[1], rtol=1e-12, atol=0)


# ----------------------------------------------------------------------------- campaign format

def _write_campaign(root, series_name="r1.csv", unit="mm/s", t=None, rows=None, extra="",
                    run_extra="", fmt="csv"):
    fs = 1024.0
    if t is None:
        t = np.arange(2048) / fs
    g = 1.5 * np.sin(2 * np.pi * 8.0 * t)
    v = 200.0 * np.cos(2 * np.pi * 8.0 * t)
    (root / "series").mkdir(parents=True, exist_ok=True)
    cols = rows if rows is not None else {"t": t, "alpha": g, "vel": v}
    if fmt == "csv":
        write_csv(root / "series" / series_name, cols)
    else:
        write_netcdf(root / "series" / series_name, cols, {"t": "s", "alpha": "deg",
                                                           "vel": unit}, "t")
    (root / "campaign.toml").write_text(f"""
[campaign]
name = "hand-made"
{extra}
[channels.time]
column = "t"
unit = "s"
[channels.gust_angle]
column = "alpha"
unit = "deg"
position_m = [-0.1, 0.2, 0.0]
[channels.velocity]
column = "vel"
unit = "{unit}"
position_m = [0.381, 0.381]

[[runs]]
id = "run-1"
kind = "harmonic"
speed_m_s = 15.0
alpha0_deg = 1.0
gust_frequency_hz = 8.0
sample_rate_hz = {fs}
file = "series/{series_name}"
{run_extra}
""")
    return root


def test_campaign_loads_csv_and_netcdf_and_converts_units(tmp_path):
    c = load_campaign(_write_campaign(tmp_path / "a"))
    r = c.run("run-1")
    assert r.kind == "harmonic" and r.speed_m_s == 15.0 and r.probe_x_m == -0.1
    assert np.isclose(np.max(r.velocity_m_s), 0.2)           # 200 mm/s
    assert not r.time.flags.writeable
    c2 = load_campaign(_write_campaign(tmp_path / "b", "r1.nc", fmt="nc"))
    assert np.allclose(c2.runs[0].velocity_m_s, r.velocity_m_s)


def test_campaign_files_with_a_byte_order_mark_read_as_without(tmp_path):
    # A spreadsheet's "CSV UTF-8" export starts with a byte-order mark: it had become part
    # of the first column's name ('\ufefft', so channel 'time' was missing); the manifest
    # was read in the locale's encoding.
    plain = load_campaign(_write_campaign(tmp_path / "a"))
    root = _write_campaign(tmp_path / "b")
    for name in ("campaign.toml", "series/r1.csv"):
        f = root / name
        f.write_bytes(b"\xef\xbb\xbf" + f.read_bytes())
    marked = load_campaign(root)
    assert np.array_equal(marked.runs[0].velocity_m_s, plain.runs[0].velocity_m_s)
    assert np.array_equal(marked.runs[0].time, plain.runs[0].time)
    (root / "campaign.toml").write_bytes(b"\xff\xfe" + "[campaign]".encode("utf-16-le"))
    with pytest.raises(CaseError, match=r"campaign manifest .* is not UTF-8 text: byte 0xff"):
        load_campaign(root)


def test_campaign_loads_uff58(tmp_path):
    pytest.importorskip("pyuff")
    from aeroplate.measured.campaign import write_uff58

    root = _write_campaign(tmp_path, "r1.uff", rows={"t": np.arange(16) / 1024.0,
                                                     "alpha": np.zeros(16), "vel": np.zeros(16)})
    t = np.arange(2048) / 1024.0
    write_uff58(root / "series" / "r1.uff", {"t": t, "alpha": np.sin(t), "vel": 1e3 * np.cos(t)},
                {"t": "s", "alpha": "deg", "vel": "mm/s"}, "t")
    r = load_campaign(root).runs[0]
    assert np.allclose(r.velocity_m_s, np.cos(t)) and np.allclose(r.gust_angle_deg, np.sin(t))


@pytest.mark.parametrize("change, fragments", [
    ("missing-file", ["run 'run-1'", "file", "missing"]),
    ("length-unit", ["channels.velocity.unit", "'mm' is a length unit", "velocity"]),
    ("unknown-unit", ["channels.velocity.unit", "unknown unit 'furlong/s'"]),
    ("gap", ["r1.csv", "run 'run-1'", "channels.time", "gap in time"]),
    ("not-monotonic", ["r1.csv", "run 'run-1'", "not strictly increasing"]),
    ("rate", ["r1.csv", "run 'run-1'", "sample_rate_hz = 1024", "does not match"]),
    ("missing-column", ["r1.csv", "run 'run-1'", "channel 'velocity'", "'vel'", "missing"]),
    ("unknown-key", ["run 'run-1'", "unknown key 'gust_frequncy_hz'", "gust_frequency_hz"]),
    ("nc-units", ["r1.nc", "'vel'", "units 'm/s' in the file", "'mm/s'"]),
    ("duplicate", ["'run-1' appears twice"]),
])
def test_bad_campaigns_give_clear_errors(tmp_path, change, fragments):
    t = np.arange(2048) / 1024.0
    kw = {}
    if change == "missing-file":
        _write_campaign(tmp_path)
        (tmp_path / "series" / "r1.csv").unlink()
    elif change == "length-unit":
        _write_campaign(tmp_path, unit="mm")
    elif change == "unknown-unit":
        _write_campaign(tmp_path, unit="furlong/s")
    elif change == "gap":
        _write_campaign(tmp_path, t=np.delete(t, np.arange(700, 720)))
    elif change == "not-monotonic":
        tt = t.copy()
        tt[[500, 501]] = tt[[501, 500]]
        _write_campaign(tmp_path, t=tt)
    elif change == "rate":
        _write_campaign(tmp_path, t=np.arange(2048) / 1000.0)
    elif change == "missing-column":
        _write_campaign(tmp_path, rows={"t": t, "alpha": np.sin(t)})
    elif change == "unknown-key":
        _write_campaign(tmp_path, run_extra="gust_frequncy_hz = 3.0")
    elif change == "nc-units":
        root = _write_campaign(tmp_path, "r1.nc", fmt="nc", unit="m/s")
        text = (root / "campaign.toml").read_text().replace('unit = "m/s"', 'unit = "mm/s"')
        (root / "campaign.toml").write_text(text)
    elif change == "duplicate":
        root = _write_campaign(tmp_path)
        text = (root / "campaign.toml").read_text()
        (root / "campaign.toml").write_text(text + text[text.index("[[runs]]"):])
    with pytest.raises(CaseError) as info:
        load_campaign(tmp_path, **kw)
    for frag in fragments:
        assert frag in str(info.value), (frag, str(info.value))


# ----------------------------------------------------------------------------- end to end

def _tiny_plan():
    return [
        {"id": "H-a", "kind": "harmonic", "speed_m_s": 20.0, "alpha0_deg": 1.0,
         "gust_frequency_hz": 8.5},
        {"id": "H-b", "kind": "harmonic", "speed_m_s": 20.0, "alpha0_deg": 1.0,
         "gust_frequency_hz": 20.0},
        {"id": "S", "kind": "sweep", "speed_m_s": 25.0, "alpha0_deg": 2.0, "f_start_hz": 0.0,
         "f_end_hz": 40.0, "period_s": 3.0, "dead_time_s": 0.3, "periods": 3},
    ]


@pytest.fixture(scope="module")
def study_model(default_model):
    # the study lattice and ROM of the synthetic campaign on the default structure (the
    # condensation is left as built: a new structure would cost a rebuild)
    import aeroplate

    c = default_model.case
    case = dataclasses.replace(
        c, lattice=dataclasses.replace(c.lattice, load_point="centre"),
        rom=dataclasses.replace(c.rom, selection="slowest-excluding-wake-relaxation"))
    return aeroplate.build(case)


def test_same_model_correlates_with_its_synthetic_campaign_to_the_noise(tmp_path, study_model,
                                                                        written_figures):
    manifest = synthesize_campaign(tmp_path / "campaign", case=study_model, plan=_tiny_plan())
    camp = load_campaign(manifest.parent)
    assert camp.synthetic and "SYNTHETIC" in manifest.read_text()
    corr = correlate_campaign(manifest.parent, tmp_path / "report", case=study_model)
    # the figure rules of docs/figures.md on the figure objects the writer was given
    written_figures.check("correlate")
    d = json.loads(json.dumps(corr.to_dict()))
    required = {"id", "kind", "speed_m_s", "alpha0_deg", "gust_harmonics_deg",
                "truth_gust_harmonics_deg", "measured_peak_frequency_hz",
                "theory_peak_frequency_hz", "measured_rms_velocity_m_s",
                "theory_rms_velocity_m_s"}
    assert [r["id"] for r in d["runs"]] == ["H-a", "H-b", "S"]
    for r in d["runs"]:
        assert required <= set(r)
        # identification within the issue's 1 % and 2 deg (see the noise argument above)
        assert abs(r["gust_amplitude_errors"][0]) < 0.01
        if r["kind"] == "harmonic":
            assert abs(r["gust_amplitude_errors"][1]) < 0.01
            assert max(abs(p) for p in r["gust_phase_errors_deg"]) < 2.0
        else:
            assert abs(r["sweep_start_error_s"]) < 1e-3
        # Harmonic runs: theory minus test is the vibrometer's white noise, its RMS sigma to
        # the sampling scatter sigma / sqrt(2 N) (< 1 %), plus the identification's effect
        # (amplitude 0.3 %, phase 0.2 deg of a response below 0.5 m/s: < 0.002 m/s in
        # quadrature, i.e. < 2 % of sigma); 15 % covers both.  Sweep: passing the
        # resonance the nonlinear response jumps, and there it is about 13 times as
        # sensitive to the gust amplitude as elsewhere (a 0.05 % larger envelope changed
        # the theory by 0.0064 m/s RMS at 25 m/s, alpha0 = 2 deg, measured while writing
        # this test), so the 0.05-0.1 % envelope error adds up to about 0.01 m/s: 2 sigma.
        bound = 0.15 if r["kind"] == "harmonic" else 1.0
        assert abs(r["residual_rms_m_s"] / VIBROMETER_NOISE_M_S - 1) < bound
        # RMS of test^2 = theory^2 + sigma^2: agree within sigma^2 / rms^2 + 1 %
        rms_m, rms_t = r["measured_rms_velocity_m_s"], r["theory_rms_velocity_m_s"]
        assert abs(rms_t / rms_m - 1) < (VIBROMETER_NOISE_M_S / rms_m) ** 2 + 0.01
        # same peak to a tenth of the frequency resolution of the spectrum used
        resolution = 1 / 3.0
        assert abs(r["theory_peak_frequency_hz"] - r["measured_peak_frequency_hz"]) < \
            0.1 * resolution
    names = set(d["figures"])
    for prefix in ("gust_sweep_", "run_", "psd_", "rms_vs_speed"):
        assert any(n.startswith(prefix) for n in names), prefix
    for n in names:
        assert (tmp_path / "report" / n).stat().st_size > 1000
    report = (tmp_path / "report" / "report.md").read_text()
    assert "SYNTHETIC CAMPAIGN" in report and "| H-a | harmonic |" in report


@pytest.mark.slow
def test_quick_synthetic_campaign_recovers_the_truth(tmp_path, study_model):
    # the whole quick campaign (15 runs), as the CLI writes it, correlated with its model
    manifest = synthesize_campaign(tmp_path / "c", quick=True, case=study_model)
    corr = correlate_campaign(manifest.parent, tmp_path / "r", case=study_model)
    for r in corr.to_dict()["runs"]:
        assert max(abs(e) for e in r["gust_amplitude_errors"] if e is not None) < 0.01
        if r["kind"] == "harmonic":
            assert max(abs(p) for p in r["gust_phase_errors_deg"]) < 2.0
        bound = 0.15 if r["kind"] == "harmonic" else 1.0     # as in the fast test above
        assert abs(r["residual_rms_m_s"] / VIBROMETER_NOISE_M_S - 1) < bound


def test_a_response_sensor_off_the_plate_is_refused_before_any_run_is_marched(
        default_model, tmp_path, monkeypatch):
    # The manifest alone cannot know the planform (it is the case's); correlate checks every
    # run's sensor against the model's plate first.  It had marched the run and then failed.
    from aeroplate.measured import correlate

    root = _write_campaign(tmp_path / "c")
    text = (root / "campaign.toml").read_text().replace("position_m = [0.381, 0.381]",
                                                        "position_m = [1.0, 0.1]")
    (root / "campaign.toml").write_text(text)

    def no_march(*args, **kwargs):
        raise AssertionError("a run was marched")

    monkeypatch.setattr(correlate, "theory_response", no_march)
    with pytest.raises(CaseError, match=r"run 'run-1': channels\.velocity\.position_m = "
                                        r"\[1, 0\.1\] m lies off the plate"):
        correlate.correlate_campaign(root, tmp_path / "report", case=default_model)
    assert not (tmp_path / "report" / "report.md").exists()
