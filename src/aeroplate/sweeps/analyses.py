"""The analyses a sweep can run, their point parameters, settings and per-point outputs.

Each kind of :data:`ANALYSES` says which point parameters it takes as axes
(``U``, ``alpha0_deg``, ``gust.frequency_hz``, ``gust.amplitude_deg``), its
settings (with defaults, checked by :mod:`aeroplate.inputs`), and its
outputs: scalars per point, or short vectors over an extra dimension that
the settings fix (the boundaries of a flutter scan, the frequencies of a
frequency response, the speeds of an LCO map).  :func:`evaluate` runs one
point through the library (the analyses of :mod:`aeroplate.analyses` and
:func:`aeroplate.analyses.response.frequency_response`) and returns its
outputs as plain floats, with ``status`` 1 (done) or 2 (failed: the error
message, and the partial result where the analysis keeps one).

==================  ==========================  ===============================================
analysis            point axes                  outputs
==================  ==========================  ===============================================
static              U, alpha0_deg               tip_deflection_m, tip_deflection_over_thickness
stability           U, alpha0_deg               max_abs_eigenvalue, critical_frequency_hz,
                                                critical_damping_ratio, stable
flutter             alpha0_deg (speeds set)     first onset / recovery speed and frequency,
                                                first physical onset, every boundary
simulate            U, alpha0_deg, gust.*       tip rms_deflection_over_thickness,
                                                rms_velocity_m_s, dominant_frequency_hz,
                                                velocity_peak_frequency_hz, mean
frequency-response  U, alpha0_deg,              peak_frequency_hz, max rms, rms per frequency
                    gust.amplitude_deg
lco-map             alpha0_deg (speeds set)     rms / h and frequency per speed
==================  ==========================  ===============================================

Every analysis also takes case fields as axes (``modes.n_inplane``, ...).
Booleans are stored as floats (1.0 true, 0.0 false, NaN not computed).
"""

from __future__ import annotations

import difflib
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import inputs
from ..errors import CaseError
from ..runtime import blas_limited

STATUS_PENDING, STATUS_DONE, STATUS_FAILED = 0, 1, 2


@dataclass(frozen=True)
class PointParameter:
    """A point parameter that can be an axis: its check, units and default."""

    name: str
    check: Callable[[Any, str], float]
    units: str
    default: float | None
    positive: bool = False


POINT_PARAMETERS: dict[str, PointParameter] = {
    "U": PointParameter("U", inputs.speed, "m/s", None, positive=True),
    "alpha0_deg": PointParameter("alpha0_deg", inputs.alpha0_deg, "deg", 0.0),
    "gust.frequency_hz": PointParameter("gust.frequency_hz", inputs.frequency_hz, "Hz",
                                        10.0),
    "gust.amplitude_deg": PointParameter("gust.amplitude_deg", inputs.amplitude_deg, "deg",
                                         0.75),
}


@dataclass(frozen=True)
class Output:
    """One output variable: name, units, meaning, and an extra dimension (or None)."""

    name: str
    units: str
    long_name: str
    dim: str | None = None


# -- setting checks -----------------------------------------------------------------------

def _choice(options):
    def check(value, name):
        if value not in options:
            raise CaseError(f"{name} must be one of {', '.join(map(repr, options))}; got "
                            f"{value!r}")
        return value
    return check


def _bool(value, name):
    if not isinstance(value, bool):
        raise CaseError(f"{name} must be true or false; got {value!r}")
    return value


def _positive_int(high):
    def check(value, name):
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= high:
            raise CaseError(f"{name} must be an integer within [1, {high}]; got {value!r}")
        return value
    return check


def _positive(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= 0:
        raise CaseError(f"{name} must be a finite number > 0; got {value!r}")
    return float(value)


def _non_negative(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value < 0:
        raise CaseError(f"{name} must be a finite number >= 0; got {value!r}")
    return float(value)


def _at_least_one(value, name):
    """A count of periods: a finite number >= 1."""
    v = _positive(value, name)
    if v < 1:
        raise CaseError(f"{name} must be at least 1 (whole periods of the response); got "
                        f"{value!r}")
    return v


def _past_the_probe(value, name):
    """lco-map's time per speed (s): a duration longer than the period probe before the
    settling windows (:data:`aeroplate.analyses.lco_map.PROBE_S`)."""
    from ..analyses.lco_map import PROBE_S
    v = inputs.duration(value, name)
    if not v > PROBE_S:
        raise CaseError(f"{name} must exceed the {PROBE_S:g} s marched first at each speed to "
                        f"estimate the response period (the settling windows follow it); got "
                        f"{value!r} s")
    return v


def _optional(check):
    def run(value, name):
        return None if value is None else check(value, name)
    return run


def _values(each, positive: bool, ascending: bool = True, at_least: int = 1):
    """A grid setting: 'start:stop:step', {start, stop, step} or a list, each value checked,
    of at least ``at_least`` points."""
    def check(value, name):
        if isinstance(value, str):
            pts = [float(v) for v in inputs.parse_range(value, name, positive, each=each)]
        elif isinstance(value, dict):
            if sorted(value) != ["start", "step", "stop"]:
                raise CaseError(f"{name} as a table must have exactly the keys start, stop, "
                                f"step; got {value!r}")
            text = ":".join(repr(value[k]) for k in ("start", "stop", "step"))
            pts = [float(v) for v in inputs.parse_range(text, name, positive, each=each)]
        elif isinstance(value, list) and value:
            pts = [each(v, f"{name}[{i}]") for i, v in enumerate(value)]
        else:
            raise CaseError(f"{name} must be a 'start:stop:step' string, a {{start, stop, "
                            f"step}} table or a non-empty list; got {value!r}")
        if len(set(pts)) != len(pts):
            raise CaseError(f"{name} lists a value twice; got {value!r}")
        if ascending and pts != sorted(pts):
            raise CaseError(f"{name} must be ascending; got {value!r}")
        if len(pts) < at_least:
            raise CaseError(f"{name} must give at least {at_least} points; got {value!r}")
        return pts
    return check


_REQUIRED = object()
_AERO = ("aero", "rom", _choice(("rom", "full")))


@dataclass(frozen=True)
class AnalysisKind:
    """One analysis of a sweep.

    Attributes
    ----------
    name : as written in the spec
    parameters : the point parameters it takes (each an axis, a setting or its default)
    settings : (name, default, check) of each setting (default ``_REQUIRED``: must be given)
    outputs : settings -> the output variables
    extra : settings -> {extra dimension: coordinate values}
    run : (model, parameters, settings) -> (values, error message) of one point
    """

    name: str
    parameters: tuple[str, ...]
    settings: tuple
    outputs: Callable[[dict], list[Output]]
    extra: Callable[[dict], dict]
    run: Callable

    def check_settings(self, table: Any) -> dict:
        """The settings with defaults filled in; CaseError on an unknown or bad one."""
        if not isinstance(table, dict):
            raise CaseError(f"[settings] must be a table; got {table!r}")
        known = {s[0]: s for s in self.settings}
        for p in self.parameters:
            known[p] = (p, POINT_PARAMETERS[p].default, POINT_PARAMETERS[p].check)
        if "gust.frequency_hz" in known or "gust.amplitude_deg" in known:
            known["gust"] = None  # a [settings.gust] table is read below
        out: dict[str, Any] = {}
        flat = dict(table)
        gust = flat.pop("gust", None)
        if gust is not None:
            if "gust" not in known or not isinstance(gust, dict):
                raise CaseError(f"settings.gust is not a setting of analysis {self.name!r}"
                                if "gust" not in known else
                                f"settings.gust must be a table; got {gust!r}")
            for k, v in gust.items():
                if f"gust.{k}" in flat:
                    raise CaseError(f"settings.gust.{k} is given twice (as \"gust.{k}\" and "
                                    f"in settings.gust); give it once")
                flat[f"gust.{k}"] = v
        for key, value in flat.items():
            if key not in known or known[key] is None:
                valid = [k for k in known if known[k] is not None]
                close = difflib.get_close_matches(key, valid, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else \
                    f"; the settings of {self.name!r} are {', '.join(valid)}"
                raise CaseError(f"unknown setting settings.{key} for analysis "
                                f"{self.name!r}{hint}")
            out[key] = known[key][2](value, f"settings.{key}")
        for key, spec in known.items():
            if spec is None or key in out or key in self.parameters:
                continue
            if spec[1] is _REQUIRED:
                raise CaseError(f"settings.{key} is required by analysis {self.name!r}")
            if spec[1] is not None:
                out[key] = spec[1]
        return out


# -- the model of a case, memoized per worker process -----------------------------------

@functools.lru_cache(maxsize=8)
def model_for(case_toml: str):
    """The built model of a case TOML (memoized per process: a worker builds a case once)."""
    from ..case import Case
    from ..model import build
    return build(Case.from_toml_string(case_toml))


def _system(model, settings, nonlinear: bool = True):
    return model.system(settings.get("aero", "rom"), nonlinear=nonlinear)


def _nan_if_none(v) -> float:
    return float("nan") if v is None else float(v)


# -- static -------------------------------------------------------------------------------

def _run_static(model, p, st):
    eq = _system(model, st, st["nonlinear"]).static(p["U"], p["alpha0_deg"])
    return {"tip_deflection_m": eq.tip_deflection,
            "tip_deflection_over_thickness": eq.tip_deflection_over_thickness,
            "newton_iterations": float(eq.iterations)}, ""


_STATIC_OUT = [Output("tip_deflection_m", "m", "static tip deflection"),
               Output("tip_deflection_over_thickness", "1", "static tip deflection / h"),
               Output("newton_iterations", "1", "Newton iterations")]


# -- stability ----------------------------------------------------------------------------

def _run_stability(model, p, st):
    from ..analyses.flutter import stability
    sp = stability(_system(model, st), p["U"], p["alpha0_deg"])
    return {"max_abs_eigenvalue": sp.max_abs_eigenvalue,
            "critical_frequency_hz": sp.critical_frequency_hz,
            "critical_damping_ratio": sp.critical_damping_ratio,
            "stable": float(sp.stable),
            "critical_lead_mode": float(sp.dominant_modes[0]) if sp.dominant_modes else math.nan,
            "static_tip_deflection_over_thickness": sp.static.tip_deflection_over_thickness}, ""


_STABILITY_OUT = [
    Output("max_abs_eigenvalue", "1", "largest |z| of the linearized step"),
    Output("critical_frequency_hz", "Hz", "frequency of the largest |z|"),
    Output("critical_damping_ratio", "1", "damping ratio of the largest |z|"),
    Output("stable", "1", "1 stable (all |z| < 1), 0 unstable"),
    Output("critical_lead_mode", "1", "natural mode (1-based) leading the critical eigenvector"),
    Output("static_tip_deflection_over_thickness", "1", "static tip deflection / h")]


# -- flutter (a speed scan per point) -----------------------------------------------------

def _run_flutter(model, p, st):
    from ..analyses.branches import track_branches
    system = _system(model, st)
    scan = track_branches(system, p["alpha0_deg"], st["speeds"], classify=st["classify"],
                          build=model_for_case)
    n = st["max_boundaries"]
    crossings = sorted(((c, b) for b in scan.branches for c in b.crossings),
                       key=lambda cb: cb[0].speed)
    out = {k: np.full(n, np.nan) for k in ("boundary_speed_m_s", "boundary_frequency_hz",
                                           "boundary_kind", "boundary_artifact",
                                           "boundary_lead_mode")}
    for i, (c, b) in enumerate(crossings[:n]):
        out["boundary_speed_m_s"][i] = c.speed
        out["boundary_frequency_hz"][i] = c.frequency_hz
        out["boundary_kind"][i] = 1.0 if c.kind == "onset" else -1.0
        if st["classify"] and c.kind == "onset":
            onsets = [x for x in b.crossings if x.kind == "onset"]
            j = onsets.index(c)
            if j < len(b.onset_artifact):
                out["boundary_artifact"][i] = float(b.onset_artifact[j])
        out["boundary_lead_mode"][i] = c.dominant_modes[0] if c.dominant_modes else np.nan
    onsets = [c for c, _ in crossings if c.kind == "onset"]
    recov = [c for c, _ in crossings if c.kind == "recovery"]
    first = onsets[0] if onsets else None
    after = [c for c in recov if first is not None and c.speed > first.speed]
    phys = scan.first_physical_onset if st["classify"] else None
    # A branch already unstable at the lowest speed has its onset below the scan: no
    # crossing locates it, so the onsets above say nothing of it; count it, and give the
    # frequency and leading mode of the most unstable one.
    low = scan.unstable_at_lowest_speed
    worst = low[0] if low else None
    vals = {"first_onset_speed_m_s": _nan_if_none(first and first.speed),
            "first_onset_frequency_hz": _nan_if_none(first and first.frequency_hz),
            "first_recovery_speed_m_s": _nan_if_none(after[0].speed if after else None),
            "first_recovery_frequency_hz": _nan_if_none(after[0].frequency_hz if after else None),
            "first_physical_onset_speed_m_s": _nan_if_none(phys and phys["speed_m_s"]),
            "first_physical_onset_frequency_hz": _nan_if_none(phys and phys["frequency_hz"]),
            "n_onsets": float(len(onsets)), "n_recoveries": float(len(recov)),
            "n_unstable_at_lowest_speed": float(len(low)),
            "unstable_at_lowest_speed_frequency_hz": _nan_if_none(worst and worst.frequency_hz),
            "unstable_at_lowest_speed_lead_mode": _nan_if_none(
                worst and (worst.dominant_modes or (None,))[0]),
            "static_lost_from_speed_m_s": _nan_if_none(scan.static_lost_from), **out}
    error = ""
    if len(crossings) > n:
        error = (f"{len(crossings)} boundaries, only the first {n} stored "
                 f"(raise settings.max_boundaries)")
    return vals, error  # a note on a done point, not a failure


def model_for_case(case):
    """``build(case)`` for the branch classification, memoized per worker process."""
    return model_for(case.to_toml())


def _flutter_out(st):
    scalars = [
        Output("first_onset_speed_m_s", "m/s", "lowest onset (any branch)"),
        Output("first_onset_frequency_hz", "Hz", "frequency at the lowest onset"),
        Output("first_recovery_speed_m_s", "m/s", "first recovery above the lowest onset"),
        Output("first_recovery_frequency_hz", "Hz", "frequency at that recovery"),
        Output("first_physical_onset_speed_m_s", "m/s",
               "lowest onset judged physical (settings.classify)"),
        Output("first_physical_onset_frequency_hz", "Hz", "its frequency"),
        Output("n_onsets", "1", "onsets found over the speeds"),
        Output("n_recoveries", "1", "recoveries found over the speeds"),
        Output("n_unstable_at_lowest_speed", "1",
               "branches already unstable at the lowest speed (onset below the scan)"),
        Output("unstable_at_lowest_speed_frequency_hz", "Hz",
               "frequency of the most unstable of them at the lowest speed"),
        Output("unstable_at_lowest_speed_lead_mode", "1",
               "natural mode (1-based) leading it at the lowest speed"),
        Output("static_lost_from_speed_m_s", "m/s", "static equilibrium lost from (NaN: never)")]
    d = "boundary"
    return scalars + [
        Output("boundary_speed_m_s", "m/s", "every |z| = 1 crossing, by speed", d),
        Output("boundary_frequency_hz", "Hz", "its frequency", d),
        Output("boundary_kind", "1", "+1 onset, -1 recovery", d),
        Output("boundary_artifact", "1", "onset judged a discretization artifact (1) or "
                                         "physical (0); NaN unclassified", d),
        Output("boundary_lead_mode", "1", "natural mode leading the crossing", d)]


# -- simulate -----------------------------------------------------------------------------

def _gust(p, st):
    from ..gusts import Harmonic, NoGust, Sweep
    kind = st["gust.kind"]
    amp = p["gust.amplitude_deg"]
    if kind == "none":
        return NoGust()
    if kind == "harmonic":
        f = p["gust.frequency_hz"]
        return Harmonic(amplitude_deg=amp, frequency=f) if f > 0 else NoGust()
    return Sweep(amplitude_deg=amp, f_start=st["gust.f_start_hz"], f_end=st["gust.f_end_hz"],
                 duration=st["gust.sweep_duration"])


def _run_simulate(model, p, st):
    """A run that stops early (Newton fails, the state runs away) keeps what it computed,
    as ``aeroplate simulate`` does: its statistics up to ``simulated_s``, failed, with
    the reason."""
    from ..analyses.simulation import simulate
    system = _system(model, st, st["nonlinear"])
    r = simulate(system, p["U"], p["alpha0_deg"], _gust(p, st), st["duration"],
                 transient_s=st.get("transient_s"), keep_partial=True)
    return _simulate_values(r, st)


def _simulate_values(r, st):
    """The outputs of a simulate point from its SimulationResult: (values, error[, failed])."""
    from ..analyses.response import velocity_spectrum_peak
    t = r.tip
    vals = {"rms_deflection_over_thickness": t.rms_deflection_over_thickness,
            "rms_velocity_m_s": t.rms_velocity_m_s,
            "dominant_frequency_hz": t.dominant_frequency_hz,
            "mean_deflection_m": t.mean_deflection_m, "settled": float(r.settled),
            "simulated_s": r.simulated_s}
    v = r.sensors["tip"][1][r.steady_from:]
    vals["velocity_peak_frequency_hz"] = (velocity_spectrum_peak(v, r.dt)[2] if v.size >= 4
                                          else math.nan)
    if not r.completed:
        return vals, f"stopped at {r.simulated_s:.4g} s of {st['duration']:g} s: {r.message}", \
            True
    return vals, ""


_SIMULATE_OUT = [
    Output("rms_deflection_over_thickness", "1", "tip RMS deflection about the mean / h"),
    Output("rms_velocity_m_s", "m/s", "tip RMS velocity"),
    Output("dominant_frequency_hz", "Hz", "dominant frequency of the tip"),
    Output("mean_deflection_m", "m", "tip mean deflection"),
    Output("velocity_peak_frequency_hz", "Hz",
           "peak at or above 1 Hz of the tip-velocity spectrum up to 60 Hz (the F9/F10 rule; "
           "over the whole run with transient_s = 0)"),
    Output("settled", "1", "the steady-window rule held (1) or not (0)"),
    Output("simulated_s", "s", "time simulated (the duration, or less where the run "
           "stopped early: a failed point keeps what it computed)")]


# -- frequency response -------------------------------------------------------------------

def _run_frequency_response(model, p, st):
    from ..analyses.response import frequency_response
    r = frequency_response(_system(model, st), p["U"], p["alpha0_deg"], st["frequencies"],
                           st["direction"], p["gust.amplitude_deg"], st["duration"],
                           st.get("first_duration"))
    order = np.argsort(r.frequency, kind="stable")  # stored ascending whatever the direction
    rms = np.asarray(r.rms_deflection_over_thickness)[order]
    computed = np.isfinite(rms)
    # the peak and the maximum are those of the settled runs (docs/reproducibility.md)
    vals = {"peak_frequency_hz": r.peak_frequency_hz,
            "max_rms_deflection_over_thickness": r.peak_rms_over_thickness,
            "rms_deflection_over_thickness": rms,
            "rms_velocity_m_s": np.asarray(r.rms_velocity)[order],
            "dominant_frequency_hz": np.asarray(r.dominant_frequency)[order],
            "settled": np.where(computed, np.asarray(r.settled, float)[order], np.nan)}
    if r.stopped:
        return vals, r.stopped, True
    return vals, ""


def _fr_out(st):
    d = "frequency_hz"
    return [Output("peak_frequency_hz", "Hz",
                   "gust frequency of the largest tip RMS of the settled runs"),
            Output("max_rms_deflection_over_thickness", "1",
                   "largest tip RMS / h of the settled runs"),
            Output("rms_deflection_over_thickness", "1", "tip RMS / h per gust frequency", d),
            Output("rms_velocity_m_s", "m/s", "tip RMS velocity per gust frequency", d),
            Output("dominant_frequency_hz", "Hz", "dominant tip frequency per gust frequency",
                   d),
            Output("settled", "1", "1 where the run settled, 0 where not (not a steady "
                   "response: no peak is read from it), NaN not computed", d)]


# -- LCO map ------------------------------------------------------------------------------

LCO_STATUS = {"settled": 1.0, "decayed": 2.0, "not settled": 3.0, "diverged": 4.0,
              "static lost": 5.0}


def _run_lco_map(model, p, st):
    from ..analyses.lco_map import lco_map
    m = lco_map(_system(model, st), p["alpha0_deg"], st["speeds"] if st["direction"] == "up"
                else st["speeds"][::-1], st["direction"], max_duration=st["max_duration"],
                window_periods=st["window_periods"], settle_tol=st["settle_tol"])
    speeds = list(st["speeds"])
    out = {k: np.full(len(speeds), np.nan) for k in ("lco_rms_over_thickness",
                                                     "lco_frequency_hz", "lco_status")}
    for pt in m.points:
        i = speeds.index(pt.speed)
        out["lco_rms_over_thickness"][i] = _nan_if_none(pt.tip_rms_over_thickness)
        out["lco_frequency_hz"][i] = _nan_if_none(pt.frequency_hz)
        out["lco_status"][i] = LCO_STATUS.get(pt.status, math.nan)
    return out, ""


def _lco_out(st):
    d = "lco_speed_m_s"
    return [Output("lco_rms_over_thickness", "1", "tip RMS / h over the last window", d),
            Output("lco_frequency_hz", "Hz", "dominant frequency over the last window", d),
            Output("lco_status", "1", "1 settled, 2 decayed, 3 not settled, 4 diverged, "
                                      "5 static lost", d)]


def _none(st):
    return {}


_GRID_SPEEDS = _values(inputs.speed, True)
_SCAN_SPEEDS = _values(inputs.speed, True, at_least=2)  # a flutter scan brackets
_GRID_FREQ = _values(inputs.frequency_hz, False)

ANALYSES: dict[str, AnalysisKind] = {
    "static": AnalysisKind("static", ("U", "alpha0_deg"),
                           (_AERO, ("nonlinear", True, _bool)),
                           lambda st: _STATIC_OUT, _none, _run_static),
    "stability": AnalysisKind("stability", ("U", "alpha0_deg"), (_AERO,),
                              lambda st: _STABILITY_OUT, _none, _run_stability),
    "flutter": AnalysisKind(
        "flutter", ("alpha0_deg",),
        (_AERO, ("speeds", _REQUIRED, _SCAN_SPEEDS), ("classify", False, _bool),
         ("max_boundaries", 8, _positive_int(100))),
        _flutter_out, lambda st: {"boundary": list(range(st["max_boundaries"]))},
        _run_flutter),
    "simulate": AnalysisKind(
        "simulate", ("U", "alpha0_deg", "gust.frequency_hz", "gust.amplitude_deg"),
        (_AERO, ("nonlinear", True, _bool),
         ("duration", 2.0, inputs.duration),
         ("transient_s", None, _optional(_non_negative)),
         ("gust.kind", "harmonic", _choice(("harmonic", "sweep", "none"))),
         ("gust.f_start_hz", 0.0, inputs.frequency_hz),
         ("gust.f_end_hz", 40.0, inputs.frequency_hz),
         ("gust.sweep_duration", 2.8, inputs.duration)),
        lambda st: _SIMULATE_OUT, _none, _run_simulate),
    "frequency-response": AnalysisKind(
        "frequency-response", ("U", "alpha0_deg", "gust.amplitude_deg"),
        (_AERO, ("frequencies", _REQUIRED, _GRID_FREQ),
         ("direction", "up", _choice(("up", "down"))),
         ("duration", 3.0, inputs.duration),
         ("first_duration", None, _optional(inputs.duration))),
        _fr_out, lambda st: {"frequency_hz": list(st["frequencies"])},
        _run_frequency_response),
    "lco-map": AnalysisKind(
        "lco-map", ("alpha0_deg",),
        (_AERO, ("speeds", _REQUIRED, _GRID_SPEEDS),
         ("direction", "up", _choice(("up", "down"))),
         ("max_duration", 8.0, _past_the_probe),
         ("window_periods", 10.0, _at_least_one), ("settle_tol", 0.01, _positive)),
        _lco_out, lambda st: {"lco_speed_m_s": list(st["speeds"])}, _run_lco_map),
}


@blas_limited
def evaluate(analysis: str, case_toml: str, parameters: dict, settings: dict) -> dict:
    """Run one point: {"values": {output: float or list}, "status": 1 or 2, "error": str,
    "build_s": s, "compute_s": s} (the wall time of getting the model, which is a build only
    for a worker's first point of a case variant, and of the analysis; they feed the ETA).

    Any exception of the point is caught and recorded (status 2, ``"Type: message"``)
    so that a failing point does not stop the sweep; an analysis that keeps a
    partial result (a frequency stepping that stopped) returns it with status 2.
    """
    import time
    kind = ANALYSES[analysis]
    t0 = time.perf_counter()
    try:
        model = model_for(case_toml)
        t1 = time.perf_counter()
        out = kind.run(model, parameters, settings)
    except Exception as exc:  # noqa: BLE001 - a failing point is data, not a stop
        return _failed(exc)
    return _packed(out, {"build_s": t1 - t0, "compute_s": time.perf_counter() - t1})


def _failed(exc: Exception) -> dict:
    return {"values": {}, "status": STATUS_FAILED, "error": f"{type(exc).__name__}: {exc}"}


def _packed(out, timing: dict) -> dict:
    """A point's record from an analysis's (values, error[, failed])."""
    values, error = out[0], out[1]
    failed = len(out) > 2 and out[2]
    clean = {}
    for k, v in values.items():
        a = np.asarray(v, dtype=float)
        clean[k] = float(a) if a.ndim == 0 else [float(x) for x in a]
    return {"values": clean, "status": STATUS_FAILED if failed else STATUS_DONE,
            "error": error, **timing}


def evaluate_block(analysis: str, case_toml: str, parameter_list: list,
                   settings: dict) -> list[dict]:
    """Run the points of one case variant: the records :func:`evaluate` gives for each.

    ``simulate`` points run together in the batched march (``simulate_batch``, whose runs
    are bit-identical to ``simulate``'s), about twice as fast as one at a time; a run the
    batch reports as failed is run again alone, so that it keeps what it computed as
    :func:`evaluate` has it.  The other analyses run one point after another.
    """
    import time

    def one_by_one():
        return [evaluate(analysis, case_toml, p, settings) for p in parameter_list]
    if analysis != "simulate" or len(parameter_list) < 2:
        return one_by_one()
    from ..analyses.simulation import simulate_batch
    st = settings
    t0 = time.perf_counter()
    try:
        model = model_for(case_toml)
        system = _system(model, st, st["nonlinear"])
        runs = [(p["U"], p["alpha0_deg"], _gust(p, st), st["duration"])
                for p in parameter_list]
        t1 = time.perf_counter()
        kept = simulate_batch(system, runs, transient_s=st.get("transient_s"),
                              keep=lambda i, r: _simulate_values(r, st))
    except Exception:  # noqa: BLE001 - each point alone then says why, as evaluate has it
        return one_by_one()
    each = (time.perf_counter() - t1) / len(runs)
    out = []
    for k, (p, r) in enumerate(zip(parameter_list, kept)):
        if isinstance(r, Exception):
            out.append(evaluate(analysis, case_toml, p, settings))
        else:
            out.append(_packed(r, {"build_s": (t1 - t0) if k == 0 else 0.0,
                                   "compute_s": each}))
    return out
