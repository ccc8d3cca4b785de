"""Theory beside test: every run of a campaign driven by its identified gust, compared and reported.

For each run of a campaign (:func:`aeroplate.measured.load_campaign`):

1. the probe's gust angle is identified (:mod:`aeroplate.measured.identify`):
   two harmonics for a harmonic run, the cycle start and degree-4 envelope for a
   repeated sweep; the harmonic amplitudes of all runs are fitted by degree-4
   least squares against frequency (at each airspeed with three or more
   frequencies) and against airspeed (at each gust frequency with three or more
   airspeeds);
2. the theory gust is built at the wing apex (``TwoHarmonic``, or a repeated
   ``Sweep`` with the identified envelope and dead time) and the model is marched
   from its static equilibrium over a warm-up (at least ``min_warmup_s``, chosen so
   that the theory is in phase with the record) plus the record;
3. the theory's response at the vibrometer position is interpolated (cubic spline)
   to the record's sample times and compared: time histories, Hann amplitude
   spectra (harmonic runs), PSDs averaged over whole sweep periods (sweep runs),
   RMS about the mean over the same window, the peak frequency and amplitude of
   each, the response harmonics at the gust frequency, and the coherence of test
   and theory (and of the measured gust and response).

:func:`correlate_campaign` writes the figures (PNG) and a markdown report into an
output folder; its result's ``to_dict()`` is JSON-ready.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import AeroplateError, CaseError
from .campaign import Campaign, Run, atomic_write_text, load_campaign
from .identify import (
    Envelope,
    Harmonics,
    SweepIdentification,
    fit_envelope,
    harmonic_theory_gust,
    harmonics_at,
    identify_harmonics,
    identify_sweep,
    sweep_theory_gust,
)
from .spectra import amplitude_spectrum, averaged_psd, coherence, peak, rms_about_mean
from ..runtime import blas_limited

GUST_SOURCES = ("run", "envelope")
MIN_WARMUP_S = 3.0
"""Default shortest warm-up (s) before the record: the first-mode transient
(zeta_1 omega_1 = 0.023 x 2 pi x 7.5 Hz = 1.08 /s in vacuo, more with the air) has
fallen below 4 % of its start before aerodynamic damping is counted."""


# ----------------------------------------------------------------------------- the model

def model_of(case):
    """A built model from a Case, a built model (returned as is), or None (the default case)."""
    from ..case import Case
    from ..model import build

    if case is None:
        return build(Case.default())
    if isinstance(case, Case):
        return build(case)
    if hasattr(case, "simulate") and hasattr(case, "case"):
        return case
    raise CaseError(f"case must be an aeroplate.Case, a built model or None; got "
                    f"{type(case).__name__}")


def describe_model(model) -> dict[str, Any]:
    """The settings that distinguish model variants (for reports and manifests)."""
    c = model.case
    return {"condensation": c.modes.condensation, "n_bending": c.modes.n_bending,
            "n_inplane": c.modes.n_inplane, "load_point": c.lattice.load_point,
            "leading_edge": c.lattice.leading_edge, "wall_image": c.lattice.wall_image,
            "chordwise_elements": c.lattice.chordwise_elements,
            "spanwise_elements": c.lattice.spanwise_elements,
            "rom_selection": c.rom.selection, "n_aero_modes": c.rom.n_aero_modes,
            "zeta_1": c.damping.zeta_1, "case_key": c.key()}


def _sensor_series(model, result, position, quantity: str) -> np.ndarray:
    """Theory deflection (m) or velocity (m/s) at a plate point from a simulation result."""
    x, y = float(position[0]), float(position[1])
    for name, point in model.case.geometry.sensors.items():
        if abs(point[0] - x) < 1e-6 and abs(point[1] - y) < 1e-6 and name in result.sensors:
            w, wd = result.sensors[name]
            return np.asarray(wd if quantity == "velocity" else w, dtype=float)
    shape = np.asarray(model.structure.shapes(np.array([[x], [y]])).value)[0]
    modal = result.v if quantity == "velocity" else result.q
    return np.asarray(modal, dtype=float) @ shape


def _check_positions(model, campaign) -> None:
    """Every run's response sensor lies on the model's plate: CaseError naming the run, its
    channel and the position otherwise (the manifest cannot check it alone, since the
    planform is the case's).  It was found only after that run's march."""
    for run in campaign.runs:
        x, y = run.response_position_m
        try:
            model.structure.shapes(np.array([[x], [y]]))
        except CaseError:
            raise CaseError(
                f"run {run.id!r}: channels.{run.response_name}.position_m = [{x:g}, {y:g}] m "
                f"lies off the plate of the theory model (root chord "
                f"{model.case.geometry.root_chord:g} m, semi-span "
                f"{model.case.geometry.semi_span:g} m, from the apex); expected a point on "
                "the planform") from None


def theory_response(model, run: Run, gust, warmup_s: float) -> np.ndarray:
    """The model's response at the run's vibrometer position on the run's sample times.

    Marches ``warmup_s + record`` from the static equilibrium at the run's (U, alpha0)
    and interpolates the response (cubic spline) to t = t_record + warmup_s.
    """
    from scipy.interpolate import CubicSpline

    t_rec = np.asarray(run.time) - run.time[0]
    duration = warmup_s + t_rec[-1] + 4.0 / run.sample_rate_hz
    res = model.simulate(speed=run.speed_m_s, alpha0_deg=run.alpha0_deg, gust=gust,
                         duration=duration)
    y = _sensor_series(model, res, run.response_position_m, run.response_name)
    t = np.asarray(res.time, dtype=float)
    if t[-1] < warmup_s + t_rec[-1]:
        raise CaseError(f"run {run.id!r}: the theory run ended at {t[-1]:.4g} s before the record "
                        f"({warmup_s + t_rec[-1]:.4g} s)")
    return CubicSpline(t, y)(t_rec + warmup_s)


# ----------------------------------------------------------------------------- results

@dataclass(frozen=True)
class RunCorrelation:
    """Theory beside test for one run.

    Arrays (read-only, on the record's sample times from its first sample): ``time`` (s),
    ``measured`` and ``theory`` (the response, m/s or m), ``measured_gust_deg`` (probe)
    and ``fitted_gust_deg`` (the identified gust at the probe).  ``metrics`` holds the
    scalar comparison (see :meth:`to_dict`).
    """

    run: Run
    gust: Harmonics | SweepIdentification
    theory_gust: Any
    warmup_s: float
    time: np.ndarray
    measured: np.ndarray
    theory: np.ndarray | None
    measured_gust_deg: np.ndarray
    fitted_gust_deg: np.ndarray
    metrics: dict
    truth: dict | None = None
    error: str | None = None

    def psd(self):
        """Period-averaged PSDs of test and theory (sweep runs): (f, measured, theory, n)."""
        return _sweep_psds(self)

    def spectra(self):
        """Hann amplitude spectra of test and theory: (f, measured, theory)."""
        fs = self.run.sample_rate_hz
        f, m = amplitude_spectrum(self.measured, fs)
        th = None if self.theory is None else amplitude_spectrum(self.theory, fs)[1]
        return f, m, th

    def to_dict(self) -> dict:
        return dict(self.metrics)


@dataclass(frozen=True)
class Correlation:
    """The correlation of a campaign with a model.

    Attributes
    ----------
    campaign : the loaded campaign
    runs : one RunCorrelation per run, in manifest order
    envelopes : fitted gust envelopes {name: Envelope}
    figures : paths of the figures written (relative to the output folder)
    report : path of the markdown report
    model : description of the theory model (:func:`describe_model`)
    settings : identification method, gust source, warm-up
    """

    campaign: Campaign
    runs: tuple[RunCorrelation, ...]
    envelopes: dict
    figures: tuple[str, ...]
    report: str | None
    model: dict
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"runs": [r.to_dict() for r in self.runs], "figures": list(self.figures),
                "report": self.report,
                "campaign": {"name": self.campaign.name, "path": str(self.campaign.path),
                             "synthetic": self.campaign.synthetic,
                             "description": self.campaign.description},
                "theory_model": dict(self.model),
                "truth_model": dict(self.campaign.truth.get("model", {})) or None,
                "envelopes": {k: v.to_dict() for k, v in self.envelopes.items()},
                "settings": dict(self.settings)}


def _frozen(a):
    if a is None:
        return None
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _f(x):
    return None if x is None else float(x)


# ----------------------------------------------------------------------------- comparisons

def sweep_segments(run: Run, sweep: SweepIdentification) -> tuple[int, int, int]:
    """(first index, samples per period, number of whole periods) aligned to the sweep start."""
    fs = run.sample_rate_hz
    L = int(round(sweep.period_s * fs))
    start = int(math.ceil(sweep.start_s * fs - 1e-9))
    n = (run.time.size - start) // L
    return start, L, n


def _sweep_psds(rc: RunCorrelation):
    start, L, n = sweep_segments(rc.run, rc.gust)
    fs = rc.run.sample_rate_hz
    f, pm, n = averaged_psd(rc.measured, fs, L, start=start, n_segments=n)
    pt = None if rc.theory is None else averaged_psd(rc.theory, fs, L, start=start,
                                                     n_segments=n)[1]
    return f, pm, pt, n


def _truth_errors(run: Run, gust, truth: dict | None) -> dict:
    if truth is None:
        return {}
    out: dict[str, Any] = {}
    if run.kind == "harmonic":
        ta = [float(a) for a in truth["amplitudes_deg"]]
        tp = [float(p) for p in truth["phases_deg"]]
        out["truth_gust_harmonics_deg"] = ta
        out["truth_gust_phases_deg"] = tp
        out["truth_gust_frequency_hz"] = float(truth["frequency_hz"])
        out["gust_amplitude_errors"] = [a / t - 1.0 for a, t in zip(gust.amplitudes, ta)]
        out["gust_phase_errors_deg"] = [((p - q + 180.0) % 360.0) - 180.0
                                        for p, q in zip(gust.phases_deg, tp)]
    else:
        out["truth_gust_harmonics_deg"] = [float(truth["mean_amplitude_deg"]), None]
        out["truth_sweep_start_s"] = float(truth["start_s"])
        env = Envelope(tuple(truth["envelope_coefficients"]), "frequency",
                       min(run.f_start_hz, run.f_end_hz), max(run.f_start_hz, run.f_end_hz), 4)
        f = np.linspace(env.x_min, env.x_max, 201)
        # relative error of the envelope where the gust is large enough to be identified
        keep = f >= env.x_min + 0.05 * (env.x_max - env.x_min)
        rel = gust.envelope.amplitude_deg(f[keep]) / env.amplitude_deg(f[keep]) - 1.0
        out["gust_envelope_max_error"] = float(np.max(np.abs(rel)))
        out["gust_amplitude_errors"] = [gust.mean_amplitude_deg / out["truth_gust_harmonics_deg"][0]
                                        - 1.0, None]
        out["sweep_start_error_s"] = float(((gust.start_s - out["truth_sweep_start_s"]
                                             + 0.5 * run.period_s) % run.period_s)
                                           - 0.5 * run.period_s)
    return out


def compare_run(run: Run, gust, theory: np.ndarray | None, truth: dict | None = None,
                theory_gust=None, warmup_s: float = 0.0, error: str | None = None
                ) -> RunCorrelation:
    """Scalar comparison of a run's response with the theory's (see :class:`RunCorrelation`)."""
    t = np.asarray(run.time) - run.time[0]
    fs = run.sample_rate_hz
    meas = np.asarray(run.response, dtype=float)
    unit = "m_s" if run.response_name == "velocity" else "m"
    m: dict[str, Any] = {"id": run.id, "kind": run.kind, "speed_m_s": run.speed_m_s,
                         "alpha0_deg": run.alpha0_deg, "response": run.response_name}
    if run.kind == "harmonic":
        m["gust_frequency_hz"] = run.gust_frequency_hz
        m["identified_gust_frequency_hz"] = gust.frequency_hz
        m["gust_harmonics_deg"] = list(gust.amplitudes)
        m["gust_phases_deg"] = list(gust.phases_deg)
        m["gust_relative_phase_deg"] = gust.relative_phase_deg
        m["gust_mean_deg"] = gust.mean
        m["gust_amplitude_std_deg"] = gust.amplitude_std()
        fitted = gust.evaluate(t)
    else:
        m["sweep"] = {"f_start_hz": run.f_start_hz, "f_end_hz": run.f_end_hz,
                      "period_s": run.period_s, "dead_time_s": run.dead_time_s}
        m["gust_harmonics_deg"] = [gust.mean_amplitude_deg, None]
        m["gust_envelope"] = gust.envelope.to_dict()
        m["sweep_start_s"] = gust.start_s
        m["gust_mean_deg"] = gust.mean_deg
        fitted = gust.evaluate(t)
    m["gust_residual_rms_deg"] = float(np.sqrt(np.mean((run.gust_angle_deg - fitted) ** 2)))
    m.update(_truth_errors(run, gust, truth))
    m["warmup_s"] = warmup_s
    m["theory_gust"] = repr(theory_gust) if theory_gust is not None else None
    m["theory_error"] = error

    th = theory
    if run.kind == "harmonic":
        f, am = amplitude_spectrum(meas, fs)
        band = (0.5 * gust.frequency_hz, min(fs / 2, 6.0 * gust.frequency_hz))
        pm = peak(f, am, band)
        pt = peak(f, amplitude_spectrum(th, fs)[1], band) if th is not None else (None, None)
        hm = harmonics_at(t, meas, gust.frequency_hz, 3)
        m["measured_response_harmonics_" + unit] = list(hm.amplitudes)
        if th is not None:
            ht = harmonics_at(t, th, gust.frequency_hz, 3)
            m["theory_response_harmonics_" + unit] = list(ht.amplitudes)
            m["response_phase_difference_deg"] = ((ht.phases_deg[0] - hm.phases_deg[0] + 180.0)
                                                  % 360.0) - 180.0
        nseg = max(8, t.size // 4)
        seg_f = gust.frequency_hz
        peak_kind = "amplitude_" + unit
    else:
        start, L, n = sweep_segments(run, gust)
        f, psd_m, _ = averaged_psd(meas, fs, L, start=start, n_segments=n)
        lo = max(min(run.f_start_hz, run.f_end_hz), 1.0)
        band = (lo, max(run.f_start_hz, run.f_end_hz))
        pm = peak(f, psd_m, band)
        pt = (peak(f, averaged_psd(th, fs, L, start=start, n_segments=n)[1], band)
              if th is not None else (None, None))
        m["psd_periods"] = n
        nseg = L
        seg_f = None
        peak_kind = "psd_" + ("m2_s2_hz" if unit == "m_s" else "m2_hz")
    # the response window: the whole record (harmonic) or the whole sweep periods
    if run.kind == "harmonic":
        window = slice(None)
    else:
        window = slice(start, start + n * L)
    rms_m = rms_about_mean(meas[window])
    rms_t = rms_about_mean(th[window]) if th is not None else None
    key = "velocity_m_s" if unit == "m_s" else "deflection_m"
    m["measured_peak_frequency_hz"] = pm[0]
    m["theory_peak_frequency_hz"] = pt[0]
    m["peak_frequency_difference_hz"] = None if pt[0] is None else pt[0] - pm[0]
    m["measured_peak_" + peak_kind] = pm[1]
    m["theory_peak_" + peak_kind] = pt[1]
    m["peak_relative_difference"] = None if pt[1] is None else pt[1] / pm[1] - 1.0
    m["measured_rms_" + key] = rms_m
    m["theory_rms_" + key] = rms_t
    if unit != "m_s":
        m["measured_rms_velocity_m_s"] = None
        m["theory_rms_velocity_m_s"] = None
    m["rms_relative_difference"] = None if rms_t is None else rms_t / rms_m - 1.0
    if th is not None:
        d = (meas - th)[window]
        m["residual_rms_" + unit] = rms_about_mean(d)
        fc, c = coherence(meas, th, fs, nseg)
        m["coherence_theory_test"] = _band_coherence(fc, c, seg_f, band)
    fc, c = coherence(run.gust_angle_deg, meas, fs, nseg)
    m["coherence_gust_response"] = _band_coherence(fc, c, seg_f, band)
    return RunCorrelation(run=run, gust=gust, theory_gust=theory_gust, warmup_s=warmup_s,
                          time=_frozen(t), measured=_frozen(meas), theory=_frozen(th),
                          measured_gust_deg=_frozen(run.gust_angle_deg),
                          fitted_gust_deg=_frozen(fitted), metrics=_plain(m),
                          truth=dict(truth) if truth is not None else None, error=error)


def _band_coherence(f, c, at, band):
    if at is not None:
        return float(c[int(np.argmin(np.abs(f - at)))])
    keep = (f >= band[0]) & (f <= band[1])
    return float(np.mean(c[keep])) if np.any(keep) else None


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


# ----------------------------------------------------------------------------- envelopes

def campaign_envelopes(runs_and_harmonics, degree: int = 4) -> dict[str, Envelope]:
    """Degree-4 envelopes of the harmonic runs' gust amplitudes.

    Against frequency at every airspeed with three or more distinct gust frequencies
    (the second harmonic against its own frequency 2 f), and against airspeed at every
    nominal gust frequency with three or more distinct airspeeds.  Keys:
    ``"first_vs_frequency_U15"``, ``"second_vs_speed_f8.5"``, ...
    """
    pairs = [(r, h) for r, h in runs_and_harmonics if r.kind == "harmonic"]
    out: dict[str, Envelope] = {}
    by_speed: dict[float, list] = {}
    by_freq: dict[float, list] = {}
    for r, h in pairs:
        by_speed.setdefault(round(r.speed_m_s, 3), []).append((r, h))
        by_freq.setdefault(round(r.gust_frequency_hz, 6), []).append((r, h))
    for U, group in sorted(by_speed.items()):
        fs = np.array([h.frequency_hz for _, h in group])
        if np.unique(np.round([r.gust_frequency_hz for r, _ in group], 6)).size < 3:
            continue
        for k, name in ((0, "first"), (1, "second")):
            amps = np.array([h.amplitudes[k] for _, h in group])
            out[f"{name}_vs_frequency_U{U:g}"] = fit_envelope(
                (k + 1) * fs, amps, "frequency", degree,
                label=f"{name} harmonic vs its frequency at U = {U:g} m/s")
    for f, group in sorted(by_freq.items()):
        Us = np.array([r.speed_m_s for r, _ in group])
        if np.unique(np.round(Us, 3)).size < 3:
            continue
        for k, name in ((0, "first"), (1, "second")):
            amps = np.array([h.amplitudes[k] for _, h in group])
            out[f"{name}_vs_speed_f{f:g}"] = fit_envelope(
                Us, amps, "speed", degree,
                label=f"{name} harmonic vs airspeed at {f:g} Hz")
    return out


def _envelope_amplitudes(run: Run, envelopes: dict[str, Envelope]):
    U, f = run.speed_m_s, run.gust_frequency_hz
    first = envelopes.get(f"first_vs_frequency_U{round(U, 3):g}")
    second = envelopes.get(f"second_vs_frequency_U{round(U, 3):g}")
    if first is None:
        first = envelopes.get(f"first_vs_speed_f{round(f, 6):g}")
        second = envelopes.get(f"second_vs_speed_f{round(f, 6):g}")
    return None if first is None else (first, second)


# ----------------------------------------------------------------------------- the campaign

def identify_run(run: Run, method: str = "lsq"):
    """The identified gust of a run: Harmonics (harmonic) or SweepIdentification (sweep)."""
    t = np.asarray(run.time) - run.time[0]
    if run.kind == "harmonic":
        return identify_harmonics(t, run.gust_angle_deg, run.gust_frequency_hz, 2, method=method)
    return identify_sweep(t, run.gust_angle_deg, run.f_start_hz, run.f_end_hz, run.period_s,
                          run.dead_time_s)


@blas_limited
def correlate_campaign(campaign_dir, out_dir, case=None, *, method: str = "lsq",
                       gust_source: str = "run", min_warmup_s: float = MIN_WARMUP_S,
                       figures: bool = True) -> Correlation:
    """Identify, run and compare every run of a campaign; write figures and a report.

    Parameters
    ----------
    campaign_dir : folder holding ``campaign.toml`` (or the manifest itself)
    out_dir : folder for the figures and ``report.md`` (created)
    case : the theory model: an :class:`aeroplate.Case`, a built model, or None for
        ``Case.default()``
    method : gust identification, ``"lsq"`` (least-squares sine fit) or ``"fft"``
    gust_source : ``"run"`` (each harmonic run driven by its own identified harmonics)
        or ``"envelope"`` (by the degree-4 envelopes at its frequency or airspeed, as
        in the reference work, where an envelope covers the run)
    min_warmup_s : shortest theory warm-up before the record (s)
    figures : draw the figures

    Returns
    -------
    Correlation (``to_dict()`` is JSON-ready)
    """
    if gust_source not in GUST_SOURCES:
        raise CaseError(f"gust_source must be one of {', '.join(GUST_SOURCES)}; got "
                        f"{gust_source!r}")
    if not min_warmup_s >= 0:
        raise CaseError(f"min_warmup_s must be >= 0 s; got {min_warmup_s!r}")
    campaign = load_campaign(campaign_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = model_of(case)
    _check_positions(model, campaign)  # before any run is marched
    gusts = [identify_run(r, method) for r in campaign.runs]
    envelopes = campaign_envelopes(list(zip(campaign.runs, gusts)))
    results = []
    for run, g in zip(campaign.runs, gusts):
        if run.kind == "harmonic":
            amps = _envelope_amplitudes(run, envelopes) if gust_source == "envelope" else None
            theory_gust, warmup = harmonic_theory_gust(g, run.probe_x_m, run.speed_m_s,
                                                       min_warmup_s, amps)
        else:
            theory_gust, warmup = sweep_theory_gust(g, run.probe_x_m, run.speed_m_s,
                                                    min_warmup_s)
        error = None
        try:
            th = theory_response(model, run, theory_gust, warmup)
        except AeroplateError as exc:   # divergence or no static equilibrium: report it
            th, error = None, f"{type(exc).__name__}: {exc}"
        truth = campaign.truth_for(run.id)
        results.append(compare_run(run, g, th, dict(truth) if truth else None, theory_gust,
                                   warmup, error))
    settings = {"method": method, "gust_source": gust_source, "min_warmup_s": min_warmup_s}
    corr = Correlation(campaign=campaign, runs=tuple(results), envelopes=envelopes, figures=(),
                       report=None, model=describe_model(model), settings=settings)
    paths: list[str] = []
    if figures:
        from .figures import draw_all

        paths = [str(p.relative_to(out)) for p in draw_all(corr, out)]
    corr = dataclasses.replace(corr, figures=tuple(paths))
    report = write_report(corr, out / "report.md")
    return dataclasses.replace(corr, report=str(report))


# ----------------------------------------------------------------------------- report

def _fmt(x, spec=".4g"):
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "-"
    return format(x, spec)


def _pct(x):
    return "-" if x is None else f"{100 * x:+.2f} %"


def data_read_lines(runs) -> list[str]:
    """The report's account of the files: per run, each channel read (column and unit),
    what the file held that no channel uses, and how it was read."""
    lines = ["## Data read", "", "| run | file | read | ignored | how |", "|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r.id} | {r.file.name} | {'; '.join(r.read)} | "
                     f"{'; '.join(r.ignored) or '-'} | {'; '.join(r.reading_notes) or '-'} |")
    return lines + [""]


def report_markdown(corr: Correlation) -> str:
    """The markdown report of a correlation (tables and figure links)."""
    c = corr.campaign
    lines = [f"# Correlation report: {c.name}", ""]
    if c.synthetic:
        lines += ["> **SYNTHETIC CAMPAIGN.** The \"measurements\" below were generated by a model",
                  "> (see *Truth*), not measured in a wind tunnel.", ""]
    if c.description:
        lines += [c.description, ""]
    lines += ["## Theory model", "", "| setting | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in corr.model.items()]
    lines += ["", f"Gust identification: `{corr.settings.get('method')}`; theory gusts from: "
              f"`{corr.settings.get('gust_source')}`; warm-up at least "
              f"{corr.settings.get('min_warmup_s')} s.", ""]
    truth_model = c.truth.get("model")
    if truth_model:
        lines += ["## Truth (synthetic campaign)", "", "| setting | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in truth_model.items() if k != "case_toml"]
        noise = c.truth.get("noise", {})
        if noise:
            lines += ["", "Noise: " + ", ".join(f"{k} = {v}" for k, v in noise.items())]
        lines += [""]

    lines += data_read_lines(c.runs)
    lines += ["## Gust identification", "",
              "| run | kind | U (m/s) | alpha0 (deg) | f (Hz) | A1 (deg) | A2 (deg) | "
              "phi12 (deg) | truth A1, A2 (deg) | error A1, A2 | phase error (deg) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in corr.runs:
        m = r.metrics
        a = m["gust_harmonics_deg"]
        ta = m.get("truth_gust_harmonics_deg")
        err = m.get("gust_amplitude_errors")
        perr = m.get("gust_phase_errors_deg")
        f = m.get("identified_gust_frequency_hz")
        f_txt = _fmt(f, ".5g") if f is not None else (
            f"{m['sweep']['f_start_hz']:g}-{m['sweep']['f_end_hz']:g} sweep")
        lines.append(
            f"| {m['id']} | {m['kind']} | {m['speed_m_s']:g} | {m['alpha0_deg']:g} | {f_txt} | "
            f"{_fmt(a[0])} | {_fmt(a[1])} | {_fmt(m.get('gust_relative_phase_deg'), '.1f')} | "
            f"{', '.join(_fmt(x) for x in ta) if ta else '-'} | "
            f"{', '.join(_pct(x) for x in err) if err else '-'} | "
            f"{', '.join(_fmt(x, '+.2f') for x in perr) if perr else '-'} |")
    lines += ["", "Sweep runs: A1 is the envelope averaged over the swept frequencies.", ""]
    if corr.envelopes:
        lines += ["### Degree-4 envelopes", "",
                  "| envelope | against | range | degree | coefficients (highest power first) | "
                  "residual (deg) |", "|---|---|---|---|---|---|"]
        for name, e in corr.envelopes.items():
            lines.append(f"| {name} | {e.against} | {e.x_min:g}-{e.x_max:g} | {e.degree} | "
                         f"{', '.join(f'{x:.5g}' for x in e.coefficients)} | "
                         f"{e.residual_rms_deg:.3g} |")
        lines += [""]

    lines += ["## Theory beside test", "",
              "| run | kind | U (m/s) | alpha0 (deg) | peak f test (Hz) | peak f theory (Hz) | "
              "diff (Hz) | peak test | peak theory | diff | RMS test | RMS theory | diff | "
              "coherence |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in corr.runs:
        m = r.metrics
        pk = [k for k in m if k.startswith("measured_peak_") and k != "measured_peak_frequency_hz"]
        pk = pk[0] if pk else None
        rms_key = "velocity_m_s" if m["response"] == "velocity" else "deflection_m"
        lines.append(
            f"| {m['id']} | {m['kind']} | {m['speed_m_s']:g} | {m['alpha0_deg']:g} | "
            f"{_fmt(m['measured_peak_frequency_hz'], '.3f')} | "
            f"{_fmt(m['theory_peak_frequency_hz'], '.3f')} | "
            f"{_fmt(m['peak_frequency_difference_hz'], '+.3f')} | "
            f"{_fmt(m.get(pk))} | "
            f"{_fmt(m.get(pk.replace('measured', 'theory')) if pk else None)} | "
            f"{_pct(m['peak_relative_difference'])} | {_fmt(m['measured_rms_' + rms_key])} | "
            f"{_fmt(m['theory_rms_' + rms_key])} | {_pct(m['rms_relative_difference'])} | "
            f"{_fmt(m.get('coherence_theory_test'), '.3f')} |")
    lines += ["", "Peaks: harmonic runs, the Hann amplitude spectrum (m/s); sweep runs, the PSD "
              "averaged over whole sweep periods ((m/s)^2/Hz).  RMS about the mean over the "
              "record (harmonic) or the whole sweep periods (sweep).  Coherence of test and "
              "theory at the gust frequency (harmonic) or averaged over the sweep band.", ""]
    failed = [r for r in corr.runs if r.error]
    if failed:
        lines += ["### Runs without a theory result", ""]
        lines += [f"- {r.run.id}: {r.error}" for r in failed]
        lines += [""]
    if corr.figures:
        lines += ["## Figures", ""]
        for p in corr.figures:
            lines += [f"![{p}]({p})", ""]
    return "\n".join(lines) + "\n"


def write_report(corr: Correlation, path) -> Path:
    """Write the markdown report atomically."""
    return atomic_write_text(path, report_markdown(corr))
