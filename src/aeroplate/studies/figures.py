"""The reference studies F2-F10 (docs/model.md section 10) as a table of pure functions.

``FIGURES = {"F2": figure_f2, ...}``: each takes :class:`StudySettings` and
returns a :class:`Figure` (its data as an xarray Dataset, the matplotlib figure
and the summary rows).  Runs shared by figure pairs (F5/F6, F7/F8, F9/F10) are
memoized by their arguments, so the second figure of a pair costs nothing.
Drawing is in :mod:`aeroplate.plots.figures`.

Theory gust amplitude 0.75 deg.  Configuration: on the reference grid the
published lattice with quarter-chord loads carries a spurious high-mode
instability (mode 8, about 93 Hz, unstable from 7-8 m/s; it moves with the
grid and vanishes with element-centre loads, docs/limits.md), and the
reference ROM rule ("slowest") keeps only far-wake modes.  A weakly unstable
artifact grows without bound over the long runs of a frequency stepping, so by
default the studies run the reference case with element-centre loads and the
ROM rule that excludes the far-wake cluster (within 2 % of the full order).
``as_published=True`` runs the case exactly as given.  Every output records
which configuration produced it.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from ..aeroelastic import CoupledSystem
from ..analyses.branches import track_branches
from ..analyses.flutter import flutter_scan
from ..analyses.harmonic_balance import frequency_responses_hb
from ..analyses.lco_map import lco_map
from ..analyses.simulation import simulate
from ..case import Case
from ..errors import AeroplateError
from ..gusts import Harmonic, NoGust, Sweep
from ..model import build, variant_model
from ..results import axis_label
from ..runtime import blas_limited, stage
from ..plots import figures as draw
from ..results import model_labels, provenance
from ..signals import amplitude_spectrum
from ..analyses.response import frequency_responses, responses_vs_speed, sweep_responses

GUST_DEG = 0.75
HB_STOP_HZ = 25.0  # F3's harmonic-balance curves run from 2 Hz to here
QUICK_HARMONICS = 5  # F3's harmonic-balance curves in a quick run (the full run applies the
# convergence criterion of aeroplate.analyses.harmonic_balance: up to 15 at 30 m/s)
ALPHAS = (0.0, 1.0, 2.0)
EXCLUDING = "slowest-excluding-wake-relaxation"


PUBLISHED_CONFIGURATION = "case as given (published reference configuration)"
"""The configuration sentence of a run with ``as_published``."""


def study_case(case: Case, as_published: bool = False) -> tuple[Case, str]:
    """The case the studies run, and a sentence saying which configuration it is."""
    if as_published:
        return case, PUBLISHED_CONFIGURATION
    c = dataclasses.replace(
        case, lattice=dataclasses.replace(case.lattice, load_point="centre"),
        rom=dataclasses.replace(case.rom, selection=EXCLUDING))
    return c, ("case with element-centre loads and ROM rule 'slowest-excluding-wake-relaxation' "
               "(removes the quarter-chord high-mode artifact; ROM within 2 % of full order)")


@dataclass(frozen=True)
class StudySettings:
    """What a reference figure depends on: the case (as TOML), quick or full, configuration.

    Hashable, so that runs shared between figures are memoized by it.
    """

    case_toml: str
    quick: bool
    configuration: str

    @classmethod
    def of(cls, case: Case, quick: bool = False, as_published: bool = False) -> "StudySettings":
        run_case, text = study_case(case, as_published)
        return cls(run_case.to_toml(), bool(quick), text)

    @property
    def case(self) -> Case:
        return _case(self.case_toml)


@dataclass(frozen=True, eq=False)
class Figure:
    """A computed reference figure: its data, its drawing and its summary rows."""

    name: str
    data: object          # xarray.Dataset
    figure: object        # matplotlib Figure
    rows: tuple[tuple[str, str, str], ...]


@functools.lru_cache(maxsize=8)
def _case(toml: str) -> Case:
    return Case.from_toml_string(toml)


@functools.lru_cache(maxsize=8)
def study_system(case_toml: str) -> CoupledSystem:
    """The ROM system the studies march (memoized by the case)."""
    return build(_case(case_toml)).system("rom")


UNITS = {
    "speed": "m/s", "first_physical_onset_speed": "m/s", "rms_velocity": "m/s",
    "tip_velocity": "m/s", "velocity_fft_amplitude": "m/s",
    "frequency": "Hz", "gust_frequency": "Hz", "fft_frequency": "Hz",
    "instantaneous_frequency": "Hz", "dominant_frequency": "Hz",
    "first_physical_onset_frequency": "Hz",
    "alpha0": "deg", "alpha0_deg": "deg", "gust_angle_deg": "deg",
    "time": "s", "tip_deflection": "m",
}
"""Units of the reference figures' variables and coordinates, by name (a name not here
and not in :data:`RATIOS` is text, an index or a flag)."""

RATIOS = {
    "rms_up": "tip RMS deflection / plate thickness h, stepping up in frequency",
    "rms_down": "tip RMS deflection / plate thickness h, stepping down in frequency",
    "rms_deflection_over_thickness": "tip RMS deflection / plate thickness h",
    "tip_rms_over_thickness": "limit-cycle tip RMS deflection / plate thickness h",
}
"""The dimensionless variables (units "1"), with what they are the ratio of."""


_SWEEP = "in the 0-40 Hz gust sweep over 2.8 s"
_TIME_SERIES = {"time": "time from the start of the run",
                "tip_deflection": "tip deflection (z at the tip)",
                "instantaneous_frequency": "instantaneous frequency of the gust sweep",
                "sweep": "the sweep: its direction, alpha0 (deg) and gust onset"}
LONG_NAMES = {
    "F2": {"alpha0": "steady angle of attack",
           "alpha0_deg": "steady angle of attack of the boundary",
           "speed": "airspeed of the boundary: an eigenvalue crossing |z| = 1 in the scan",
           "frequency": "frequency of the eigenvalue crossing |z| = 1",
           "kind": "onset (|z| rises through 1) or recovery (falls through 1)",
           "branch": "mode group of the crossing eigenvalue",
           "dominant_modes": "structural modes that dominate the crossing eigenvalue",
           "resolved_by_time_step": "the time step resolves the dominant modes (1) or not (0)",
           "first_physical_onset_speed":
               "first onset of a physical tracked branch (NaN: none in 5-45 m/s)",
           "first_physical_onset_frequency":
               "frequency at the first onset of a physical tracked branch"},
    "F2L": {"alpha0_deg": "steady angle of attack", "speed": "airspeed, marched up",
            "frequency": "limit-cycle frequency",
            "status": "settled, decayed, not settled, diverged or static lost",
            "flutter_onset_speed": "lowest flutter onset of the largest-|z| scan (F2's)"},
    "F3": {"speed": "airspeed", "alpha0_deg": "steady angle of attack",
           "frequency": "gust frequency",
           "settled_up": "1 where the run stepping up settled (its RMS a steady response)",
           "settled_down": "1 where the run stepping down settled (its RMS a steady response)"},
    "F4": {"time": "time from the static state (gust on at t = 0)",
           **{f"tip_deflection_{f}hz": f"tip deflection history, harmonic gust {f} Hz"
              for f in (4, 10)},
           "tip_deflection_0hz": "tip deflection history, no gust"},
    "F5": {"gust_frequency": "harmonic gust frequency", "alpha0_deg": "steady angle of attack",
           "speed": "airspeed", "settled": "1 where the run settled (its RMS a steady response)"},
    "F6": {"gust_frequency": "harmonic gust frequency", "alpha0_deg": "steady angle of attack",
           "speed": "airspeed", "rms_velocity": "tip RMS velocity about the mean",
           "settled": "1 where the run settled (its RMS a steady response)"},
    "F7": {**_TIME_SERIES, "tip_velocity": "tip velocity",
           "gust_angle_deg": "gust angle of attack"},
    "F8": _TIME_SERIES,
    "F9": {"alpha0_deg": "steady angle of attack", "speed": "airspeed",
           "fft_frequency": "frequency of the spectrum",
           "velocity_fft_amplitude": f"amplitude spectrum of the tip velocity {_SWEEP}"},
    "F10": {"alpha0_deg": "steady angle of attack", "speed": "airspeed",
            "dominant_frequency": f"peak above 1 Hz of the tip-velocity spectrum {_SWEEP}"},
}
"""What each variable and coordinate of each reference figure's data is (its
``long_name``), by figure and name: the same name can mean different things in two
figures (F2's ``speed`` is a boundary's, F3's ``frequency`` the gust's)."""


def _units(ds, long_names):
    """Give every variable and coordinate named in UNITS or RATIOS its units attribute, and
    each named in ``long_names`` (or RATIOS) its ``long_name``."""
    for name in ds.variables:
        attrs = ds[name].attrs
        base = "tip_deflection" if str(name).startswith("tip_deflection_") else name
        if "units" not in attrs and base in UNITS:
            attrs["units"] = UNITS[base]
        elif base in RATIOS:
            attrs.setdefault("units", "1")
            attrs.setdefault("long_name", RATIOS[base])
        if name in long_names:
            attrs.setdefault("long_name", long_names[name])
    return ds


def _figure(name: str, settings: StudySettings, ds, description: str, drawing,
            rows) -> Figure:
    """Figure ``name``: its dataset ``ds`` given the units and long names of LONG_NAMES[name]
    and the run's provenance, its drawing and summary rows."""
    system = study_system(settings.case_toml)
    ds = _units(ds, LONG_NAMES[name])
    ds.attrs = provenance(settings.case, model_labels(system), description=description,
                          configuration=settings.configuration, quick=settings.quick)
    return Figure(name, ds, drawing, tuple(rows))


# ----------------------------------------------------------------------------- F2

@blas_limited
def figure_f2(settings: StudySettings) -> Figure:
    """Flutter boundaries (speed, frequency) against alpha0 in 0-2 deg, one curve per
    tracked branch (artifacts dashed), beside today's largest-|z| boundaries."""
    import xarray as xr
    system = study_system(settings.case_toml)
    alphas = np.round(np.arange(0.0, 2.001, 0.25 if settings.quick else 0.1), 10)
    speeds = np.arange(5.0, 45.01, 1.0 if settings.quick else 0.5)
    scans = [flutter_scan(system, a, speeds) for a in alphas]
    tracked = [track_branches(system, a, speeds, build=variant_model, refine=True)
               for a in alphas]
    rows = [(sc.alpha0_deg, b) for sc in scans for b in sc.boundaries]
    ds = xr.Dataset({
        "alpha0_deg": ("boundary", [r[0] for r in rows]),
        "speed": ("boundary", [r[1].speed for r in rows], {"units": "m/s"}),
        "frequency": ("boundary", [r[1].frequency_hz for r in rows], {"units": "Hz"}),
        "kind": ("boundary", [r[1].kind for r in rows]),
        "branch": ("boundary", [r[1].branch for r in rows]),
        "dominant_modes": ("boundary", [",".join(map(str, r[1].dominant_modes)) for r in rows]),
        "resolved_by_time_step": ("boundary", [int(r[1].dominant_modes_resolved) for r in rows]),
    })
    ds["first_physical_onset_speed"] = ("alpha0", [
        np.nan if t.first_physical_onset is None else t.first_physical_onset["speed_m_s"]
        for t in tracked], {"units": "m/s"})
    ds["first_physical_onset_frequency"] = ("alpha0", [
        np.nan if t.first_physical_onset is None else t.first_physical_onset["frequency_hz"]
        for t in tracked], {"units": "Hz"})
    ds = ds.assign_coords(alpha0=alphas)
    summary = []
    for sc, t in zip(scans, tracked):
        f = t.first_physical_onset
        txt = ("first physical onset " + ("none in 5-45 m/s" if f is None else
               f"{f['speed_m_s']:.1f} m/s {f['frequency_hz']:.1f} Hz (modes "
               f"{','.join(map(str, f['dominant_modes']))})"))
        arts = [f"{u:.1f}" for b in t.branches if b.artifact
                for u in b.to_dict()["onsets_m_s"]]
        if arts:
            txt += "; artifact onsets " + ", ".join(arts) + " m/s"
        low = t.unstable_at_lowest_speed
        if low:
            modes = ",".join(str((u.dominant_modes or ("?",))[0]) for u in low)
            txt += (f"; UNSTABLE at {low[0].speed_m_s:g} m/s already ({len(low)} branch(es), "
                    f"modes {modes}): onsets below the scan")
        summary.append(("F2", f"alpha0 = {sc.alpha0_deg:g} deg", txt))
    return _figure("F2", settings, ds, "flutter boundaries vs alpha0",
                   draw.draw_f2_branches(tracked, f"F2: {system.aero.describe()}"), summary)


@blas_limited
def figure_f2l(settings: StudySettings) -> Figure:
    """LCO amplitude over (airspeed, alpha0) beside F2: the free response marched up in
    speed at each alpha0 from the previous end state (:mod:`aeroplate.analyses.lco_map`)."""
    import xarray as xr
    system = study_system(settings.case_toml)
    alphas = (0.0, 1.0, 2.0) if settings.quick else tuple(np.arange(0.0, 2.01, 0.5))
    speeds = np.arange(30.0, 45.01, 1.5 if settings.quick else 0.5)
    maps = [lco_map(system, a, speeds, "up") for a in alphas]
    # the flutter boundaries the figure is drawn beside: F2's largest-|z| scan at each alpha0
    onset_grid = np.arange(5.0, 45.01, 1.0 if settings.quick else 0.5)
    onsets, families = {}, {}
    for a in alphas:
        found = sorted((b.speed, b.branch) for b in
                       flutter_scan(system, a, onset_grid).boundaries if b.kind == "onset")
        onsets[float(a)] = found[0][0] if found else None
        families[float(a)] = found[0][1] if found else None
    rms = np.array([[np.nan if p.tip_rms_over_thickness is None else p.tip_rms_over_thickness
                     for p in m.points] for m in maps])
    freq = np.array([[np.nan if p.frequency_hz is None else p.frequency_hz for p in m.points]
                     for m in maps])
    status = np.array([[p.status for p in m.points] for m in maps])
    ds = xr.Dataset({"tip_rms_over_thickness": (("alpha0_deg", "speed"), rms),
                     "frequency": (("alpha0_deg", "speed"), freq, {"units": "Hz"}),
                     "status": (("alpha0_deg", "speed"), status),
                     "flutter_onset_speed": ("alpha0_deg", [
                         np.nan if onsets[float(a)] is None else onsets[float(a)]
                         for a in alphas], {"units": "m/s"})},
                    coords={"alpha0_deg": list(alphas), "speed": ("speed", speeds,
                                                                  {"units": "m/s"})})
    summary = []
    for m in maps:
        lco = [p for p in m.points if p.status == "settled" and p.tip_rms_over_thickness
               and p.tip_rms_over_thickness > 1e-3]
        txt = ("no limit cycle in 30-45 m/s" if not lco else
               f"LCO from {lco[0].speed:.1f} m/s ({lco[0].tip_rms_over_thickness:.3f} h, "
               f"{lco[0].frequency_hz:.1f} Hz) to {lco[-1].tip_rms_over_thickness:.3f} h at "
               f"{lco[-1].speed:.1f} m/s")
        u = onsets[float(m.alpha0_deg)]
        txt += ("; no flutter onset in 5-45 m/s (F2 scan)" if u is None else
                f"; flutter onset {u:.1f} m/s ({families[float(m.alpha0_deg)]}, F2 scan)")
        summary.append(("F2L", f"alpha0 = {m.alpha0_deg:g} deg", txt))
    return _figure("F2L", settings, ds, "LCO amplitude over airspeed and alpha0",
                   draw.draw_lco_amplitude_map(maps, {a: None if u is None else
                                                      (u, families[a])
                                                      for a, u in onsets.items()}),
                   summary)


# ----------------------------------------------------------------------------- F3

def largest_jump(frequency, rms) -> tuple[float, float]:
    """Midpoint frequency and size of the largest RMS change between neighbouring steps
    (the step from the static point f = 0 is no jump)."""
    keep = np.asarray(frequency) > 0
    y, f = np.asarray(rms)[keep], np.asarray(frequency)[keep]
    d = np.abs(np.diff(y))
    if d.size == 0 or not np.isfinite(d).any():
        return float("nan"), float("nan")
    k = int(np.nanargmax(d))
    return float(0.5 * (f[k] + f[k + 1])), float(d[k])


def fold_list(frequencies_hz) -> str:
    """Fold frequencies to 0.01 Hz, or to 0.00001 Hz where neighbours would print alike (a
    fold pair of a tiny loop: 12.00, 12.00 read as one fold given twice).

    >>> fold_list([12.44009, 12.38756])
    '12.44, 12.39'
    >>> fold_list([11.999877, 11.999751, 14.93])
    '11.99988, 11.99975, 14.93'
    """
    short = [f"{f:.2f}" for f in frequencies_hz]
    return ", ".join(f"{f:.5f}" if (i > 0 and short[i - 1] == t) or
                     (i + 1 < len(short) and short[i + 1] == t) else t
                     for i, (f, t) in enumerate(zip(frequencies_hz, short)))


def _unsettled_note(up, dn) -> str:
    """'; not settled: 12 Hz (up), 14, 16 Hz (down)', or '' when every run settled."""
    bad = [f"{', '.join(f'{f:g}' for f in r.unsettled_hz)} Hz ({r.direction})"
           for r in (up, dn) if r.unsettled_hz]
    return "; not settled: " + ", ".join(bad) if bad else ""


class _Cancelled(Exception):
    """Raised in a background computation that its caller no longer waits for."""


def _beside(background, foreground):
    """(background(progress), foreground()): the first on a helper thread while the second
    runs on this one.

    F3's harmonic-balance continuation is bound by the interpreter lock; its frequency
    steppings are a compiled batched march that releases it: side by side they share the
    cores instead of taking turns.  The march stays on this thread, where a Ctrl-C stops
    it at once (:mod:`aeroplate.aeroelastic.interruptible`).  ``background`` is given a
    progress callback that it calls as it goes (the continuation: every 25 steps); once
    this thread fails (an error, Ctrl-C) the callback raises, so the helper stops at its
    next call, and the failure is raised here.
    """
    import contextvars
    import threading
    from concurrent.futures import ThreadPoolExecutor

    stop = threading.Event()

    def progress(*_):
        if stop.is_set():
            raise _Cancelled

    pool = ThreadPoolExecutor(max_workers=1)
    try:  # in this thread's context: its stage reporter tells the helper's stages too
        future = pool.submit(contextvars.copy_context().run, background, progress)
        ahead = foreground()
        return future.result(), ahead
    finally:
        stop.set()
        pool.shutdown(wait=True)


@blas_limited
def figure_f3(settings: StudySettings) -> Figure:
    """Tip RMS against gust frequency 0-40 Hz, stepping up and down, at 10/20/30 m/s."""
    import xarray as xr
    system = study_system(settings.case_toml)
    freqs = np.arange(0.0, 40.01, 2.0 if settings.quick else 1.0)
    dur = 2.0 if settings.quick else 3.0
    speeds = (10.0, 20.0, 30.0)
    curves, periodic, sets, summary = {}, {}, [], []
    conditions = [(U, a, d) for U in speeds for a in ALPHAS for d in ("up", "down")]
    # the periodic curves by harmonic balance around the resonances, each continued while
    # the last one's stability runs (the quick run draws them at alpha0 = 0 only, where the
    # jump is, with H = 5 fixed instead of the convergence criterion and without stability)
    hb_conditions = [(U, a) for U in speeds for a in ALPHAS if not settings.quick or a == 0.0]

    def continued(progress):
        return frequency_responses_hb(
            system, hb_conditions, 2.0, HB_STOP_HZ, amplitude_deg=GUST_DEG,
            n_harmonics=QUICK_HARMONICS if settings.quick else None,
            stability=not settings.quick, progress=progress)

    def steppings():
        with stage(f"{len(conditions)} frequency steppings of {freqs.size} runs"):
            return frequency_responses(system, conditions, freqs, GUST_DEG, dur)  # batched

    hb_list, stepping = _beside(continued, steppings)
    stepped = iter(stepping)
    hb_curves = dict(zip(hb_conditions, hb_list))
    for U in speeds:
        for a in ALPHAS:
            up, dn = next(stepped), next(stepped)
            curves[(U, a)] = (up, dn)
            hb = hb_curves.get((U, a))
            if isinstance(hb, AeroplateError):
                summary.append(("F3", f"U = {U:g} m/s, alpha0 = {a:g} deg",
                                f"harmonic balance failed: {hb}"))
            elif hb is not None:
                periodic[(U, a)] = hb
            jump = largest_jump(up.frequency, np.where(up.settled,
                                                       up.rms_deflection_over_thickness, np.nan))
            hb = periodic.get((U, a))
            hb_text = "" if hb is None else (
                f"; HB (H = {hb.harmonics}{', fixed: quick' if settings.quick else ''}) peak "
                f"{hb.peak_frequency_hz:.2f} Hz, folds " +
                (fold_list([f for f, _ in hb.folds]) or "none") +
                ("" if abs(hb.frequency_hz[-1] - HB_STOP_HZ) < 1e-6 else
                 f" (stopped short of {HB_STOP_HZ:g} Hz: {hb.message})"))
            summary.append(("F3", f"U = {U:g} m/s, alpha0 = {a:g} deg",
                            f"peak {up.peak_frequency_hz:.1f} Hz (up) / "
                            f"{dn.peak_frequency_hz:.1f} Hz (down), max w_rms/h "
                            f"{up.peak_rms_over_thickness:.3f} (settled runs)"
                            + _unsettled_note(up, dn) + f"; largest step "
                            f"change {jump[1]:.3f} h at {jump[0]:.1f} Hz" + hb_text))
            sets.append(xr.Dataset({
                "rms_up": ("frequency", up.rms_deflection_over_thickness),
                "rms_down": ("frequency", dn.rms_deflection_over_thickness[::-1]),
                "settled_up": ("frequency", up.settled.astype(np.int8), {"units": "1"}),
                "settled_down": ("frequency", dn.settled[::-1].astype(np.int8),
                                 {"units": "1"})},
                coords={"frequency": freqs}).expand_dims(speed=[U], alpha0_deg=[a]))
    ds = xr.combine_by_coords(sets)
    return _figure("F3", settings, ds, "tip RMS / h vs gust frequency, up and down",
                   draw.draw_f3(curves, speeds, ALPHAS, periodic), summary)


# ----------------------------------------------------------------------------- F4

def _at_rest_or_growing(w: np.ndarray, h: float) -> str:
    """Without a gust the run starts at the static state: a stable system stays there to
    the static solve's residual, an unstable one departs from it, growing from round-off
    (too small for w_rms/h to show).  Says which, from the largest departure |w - w(0)| in
    the last quarter of the run against that in its first half (growing: more than 2x).
    ``w`` is the tip deflection history (m), ``h`` the plate thickness (m); a history with
    a non-finite value has left the static state (it does not read as at rest)."""
    w = np.asarray(w, dtype=float)
    if w.size == 0:
        return "; no history"
    if not np.all(np.isfinite(w)):
        return ("; departing from the static state: the history is not finite (from "
                f"sample {int(np.argmin(np.isfinite(w)))} on): unstable here")
    dev = np.abs(w - w[0]) / h
    n = dev.size
    first, last = dev[:max(1, n // 2)].max(), dev[3 * n // 4:].max()
    growth = last / first if first > 0 else (np.inf if last > 0 else 1.0)
    if growth > 2.0:
        return (f"; departing from the static state, growing x{growth:.3g} from the first "
                f"half to the last quarter of the run (to {last:.2g} h): unstable here")
    return f"; at rest at the static state (largest departure {dev.max():.2g} h)"


@blas_limited
def figure_f4(settings: StudySettings) -> Figure:
    """Tip histories and FFTs at 30 m/s, alpha0 = 1 deg, gust 0, 4, 10 Hz."""
    import xarray as xr
    system = study_system(settings.case_toml)
    h = system.structure.thickness
    runs, data, summary = {}, {}, []
    for f in (0.0, 4.0, 10.0):
        gust = Harmonic(amplitude_deg=GUST_DEG, frequency=f) if f > 0 else NoGust()
        r = simulate(system, 30.0, 1.0, gust, 2.0 if settings.quick else 4.0)
        w, _ = r.sensors["tip"]
        runs[f] = (r, amplitude_spectrum(w[r.steady_from:], r.dt))
        data[f"tip_deflection_{int(f)}hz"] = ("time", w)
        summary.append(("F4", f"U = 30 m/s, alpha0 = 1 deg, gust {f:g} Hz",
                        f"mean {r.tip.mean_deflection_m / h:.3f} h, w_rms/h "
                        f"{r.tip.rms_deflection_over_thickness:.4f}, dominant "
                        f"{r.tip.dominant_frequency_hz if f > 0 else 0.0:.2f} Hz"
                        + (_at_rest_or_growing(w, h) if f == 0 else
                           "" if r.settled else " (not settled in the run: the statistics "
                           "are of a response still changing)")))
    ds = xr.Dataset(data, coords={"time": r.time})
    return _figure("F4", settings, ds, "tip histories at 30 m/s, 1 deg", draw.draw_f4(runs, h),
                   summary)


# ----------------------------------------------------------------------------- F5/F6

@functools.lru_cache(maxsize=8)
def _speed_responses(settings: StudySettings) -> dict:
    """The F5/F6 speed scans {(gust Hz, alpha0): SpeedResponse}, batched runs."""
    speeds = np.arange(5.0, 35.01, 2.5 if settings.quick else 1.0)
    conditions = [(f, a) for f in (10.0, 20.0) for a in ALPHAS]
    scans = responses_vs_speed(study_system(settings.case_toml), conditions, speeds, GUST_DEG,
                               2.0 if settings.quick else 3.0)
    return dict(zip(conditions, scans))


def _vs_speed(settings: StudySettings, name: str, variable: str, label: str,
              headline: str) -> Figure:
    """``headline.format(value)`` names the largest value with its quantity and units."""
    import xarray as xr
    responses, sets, summary = {}, [], []
    for f in (10.0, 20.0):
        for a in ALPHAS:
            r = _speed_responses(settings)[(f, a)]
            responses[(f, a)] = r
            y = getattr(r, variable)
            u_max, y_max = r.settled_max(variable)  # a maximum is a settled run's
            end = " (the highest speed scanned)" if u_max == r.speed[-1] else ""
            text = (f"max {headline.format(y_max)} at {u_max:.1f} m/s{end} (settled runs)"
                    if np.isfinite(y_max) else "no run settled: no maximum")
            if r.unsettled_speeds:
                text += "; not settled: " + ", ".join(f"{u:g}" for u in r.unsettled_speeds) \
                    + " m/s"
            summary.append((name, f"gust {f:g} Hz, alpha0 = {a:g} deg", text))
            sets.append(xr.Dataset({variable: ("speed", y),
                                    "settled": ("speed", r.settled_mask().astype(np.int8),
                                                {"units": "1"})}, coords={"speed": r.speed})
                        .expand_dims(gust_frequency=[f], alpha0_deg=[a]))
    ds = xr.combine_by_coords(sets)
    return _figure(name, settings, ds, f"{label} vs airspeed",
                   draw.draw_vs_speed(name, responses, variable, label), summary)


@blas_limited
def figure_f5(settings: StudySettings) -> Figure:
    """Tip w_rms / h against airspeed at gust 10 and 20 Hz, alpha0 = 0, 1, 2 deg."""
    return _vs_speed(settings, "F5", "rms_deflection_over_thickness",
                     axis_label("rms_deflection_over_thickness"),
                     "w_rms/h {:.4g}")


@blas_limited
def figure_f6(settings: StudySettings) -> Figure:
    """Tip velocity RMS against airspeed at gust 10 and 20 Hz, alpha0 = 0, 1, 2 deg."""
    return _vs_speed(settings, "F6", "rms_velocity", axis_label("rms_velocity"),
                     "tip velocity RMS {:.4g} m/s")


# ----------------------------------------------------------------------------- F7/F8

def _sweep(direction: str, onset: float = 0.0) -> Sweep:
    f1, f2 = (0.0, 40.0) if direction == "up" else (40.0, 0.0)
    return Sweep(amplitude_deg=GUST_DEG, f_start=f1, f_end=f2, duration=2.8, onset=onset)


@functools.lru_cache(maxsize=8)
def _sweeps(settings: StudySettings) -> dict:
    system = study_system(settings.case_toml)
    cases = {"up, 1 deg": (1.0, _sweep("up")), "down, 1 deg": (1.0, _sweep("down")),
             "up, 0 deg": (0.0, _sweep("up")),
             "up, 2 deg (on at 1.2 s)": (2.0, _sweep("up", onset=1.2))}
    return dict(zip(cases, _all_or_raise(sweep_responses(
        system, [(20.0, a, sw) for a, sw in cases.values()]))))


def _all_or_raise(results: list) -> list:
    """The results of a batch, or the first run's error (the figure cannot be drawn)."""
    for r in results:
        if isinstance(r, AeroplateError):
            raise r
    return results


def _sweep_dataset(sweeps: dict, variables):
    import xarray as xr
    return xr.concat([r.to_xarray()[list(variables)].drop_attrs() for r in sweeps.values()],
                     dim="sweep", join="outer").assign_coords(sweep=list(sweeps))


@blas_limited
def figure_f7(settings: StudySettings) -> Figure:
    """Tip velocity in 0-40 Hz sweeps over 2.8 s at 20 m/s."""
    sw = _sweeps(settings)
    summary = []
    for k, r in sw.items():
        i = int(np.argmax(np.abs(r.tip_velocity)))
        summary.append(("F7", f"sweep {k}, U = 20 m/s",
                        f"largest tip velocity at t = {r.time[i]:.2f} s (gust "
                        f"{r.instantaneous_frequency[i]:.1f} Hz)"))
    ds = _sweep_dataset(sw, ("tip_deflection", "tip_velocity", "gust_angle_deg",
                             "instantaneous_frequency"))
    return _figure("F7", settings, ds, "sweep responses at 20 m/s", draw.draw_f7(sw), summary)


@blas_limited
def figure_f8(settings: StudySettings) -> Figure:
    """Sweep response against the instantaneous gust frequency."""
    sw = _sweeps(settings)
    h = study_system(settings.case_toml).structure.thickness
    summary = []
    for k, r in sw.items():
        w = r.tip_deflection
        i = int(np.argmax(np.abs(w - w.mean())))
        summary.append(("F8", f"sweep {k}", f"peak |w - mean| = {abs(w[i] - w.mean()) / h:.3f} h"
                        f" at gust {r.instantaneous_frequency[i]:.1f} Hz"))
    ds = _sweep_dataset(sw, ("tip_deflection", "instantaneous_frequency"))
    return _figure("F8", settings, ds, "sweep response vs instantaneous frequency",
                   draw.draw_f8(sw, h), summary)


# ----------------------------------------------------------------------------- F9/F10

@functools.lru_cache(maxsize=8)
def _sweep_speeds(settings: StudySettings):
    system = study_system(settings.case_toml)
    speeds = np.arange(10.0, 35.01, 5.0 if settings.quick else 2.5)
    keys = [(a, U) for a in ALPHAS for U in speeds]
    res = dict(zip(keys, _all_or_raise(sweep_responses(
        system, [(U, a, _sweep("up")) for a, U in keys]))))
    return speeds, res


@blas_limited
def figure_f9(settings: StudySettings) -> Figure:
    """FFT of the 0-40 Hz sweep responses at several airspeeds."""
    import xarray as xr
    speeds, res = _sweep_speeds(settings)
    shown = speeds[::max(1, len(speeds) // 4)]
    arr = np.array([[res[(a, U)].velocity_fft_amplitude for U in speeds] for a in ALPHAS])
    ds = xr.Dataset({"velocity_fft_amplitude": (("alpha0_deg", "speed", "fft_frequency"), arr)},
                    coords={"alpha0_deg": list(ALPHAS), "speed": speeds,
                            "fft_frequency": res[(ALPHAS[0], speeds[0])].fft_frequency})
    summary = tuple(("F9", f"alpha0 = {a:g} deg", "spectra at " + ", ".join(
        f"{U:g} m/s" for U in shown)) for a in ALPHAS)
    return _figure("F9", settings, ds, "sweep response spectra",
                   draw.draw_f9(res, ALPHAS, shown), summary)


@blas_limited
def figure_f10(settings: StudySettings) -> Figure:
    """Dominant response frequency in the sweep against airspeed."""
    import xarray as xr
    speeds, res = _sweep_speeds(settings)
    dom = np.array([[res[(a, U)].dominant_frequency_hz for U in speeds] for a in ALPHAS])
    summary = tuple(("F10", f"alpha0 = {a:g} deg", "dominant " + ", ".join(
        f"{f:.1f}" for f in dom[k]) + f" Hz at U = {speeds[0]:g}..{speeds[-1]:g} m/s")
        for k, a in enumerate(ALPHAS))
    ds = xr.Dataset({"dominant_frequency": (("alpha0_deg", "speed"), dom)},
                    coords={"alpha0_deg": list(ALPHAS), "speed": speeds})
    return _figure("F10", settings, ds, "dominant sweep frequency vs airspeed",
                   draw.draw_f10(speeds, dom, ALPHAS), summary)


FIGURES = {"F2": figure_f2, "F2L": figure_f2l, "F3": figure_f3, "F4": figure_f4, "F5": figure_f5,
           "F6": figure_f6, "F7": figure_f7, "F8": figure_f8, "F9": figure_f9,
           "F10": figure_f10}
"""The reference figures, by name."""

SHARED_RUNS = (("F5", "F6"), ("F7", "F8"), ("F9", "F10"))
"""Figures drawn from the same memoized runs: computed in one process, in this order."""
