"""The model-choice sensitivity study read back from its store: headline tables and a figure.

``aeroplate sweep examples/sweeps/model_choices.toml --out STORE`` (or
``model_choices_study.toml``, the same study in the study configuration) writes four
sweeps over the ``variant`` axis (docs/sweeps.md): ``static`` (tip deflection at
U = 20 m/s, alpha0 = 1 deg), ``flutter`` (every stability boundary in 5-45 m/s at
alpha0 = 0, 1, 2 deg, classified physical or artifact), ``rms_peak`` (the U = 10 m/s
frequency stepping) and ``sweep_dominant`` (the U = 20 m/s 0-40 Hz sweep: the peak of the
tip-velocity spectrum of the whole run, the rule of F10).
:func:`read_model_choices` gathers them per variant; :func:`headline_table` and
:func:`boundary_table` write them as Markdown, and
:func:`aeroplate.plots.sweeps.model_choices_figure` draws them.

A point that failed is reported as failed, never as a value: the RMS peak of a frequency
stepping that stopped early (Newton's method failed as the response grew) is the peak of
a partial curve, so the tables show "stopped at f Hz" instead, and the figure leaves it
out.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..case import Case
from ..errors import CaseError

__all__ = ["Boundary", "ModelChoices", "VariantResult", "boundary_table", "headline_table",
           "read_model_choices"]

STUDIES = ("static", "flutter", "rms_peak", "sweep_dominant")
DONE = 1  # the store's status code of a finished point (0 pending, 2 failed)
PENDING = "not computed"  # the note of a point an interrupted run has not computed


@dataclass(frozen=True)
class Boundary:
    """One |z| = 1 crossing of a tracked branch.

    Attributes
    ----------
    speed_m_s : m/s
    frequency_hz : Hz
    onset : True for an onset, False for a recovery
    artifact : True / False for an onset judged a discretization artifact or physical,
        None for a recovery
    lead_mode : natural mode (1-based) leading the crossing
    """

    speed_m_s: float
    frequency_hz: float
    onset: bool
    artifact: bool | None
    lead_mode: int | None


@dataclass(frozen=True)
class VariantResult:
    """The headline results of one variant (NaN, or a note, where a point did not finish).

    Attributes
    ----------
    name : the variant's name in the spec
    static_tip_over_thickness : static tip deflection / h at the static study's (U, alpha0)
    static_note : "" when computed, else why not (:data:`PENDING` or the error text)
    boundaries : {alpha0 (deg): every boundary in the scanned speeds, by speed}
    first_onset : {alpha0: (speed m/s, frequency Hz)} of the first onset judged physical
        (of the first onset when the scan did not classify), NaN when none
    rms_peak_hz : {alpha0: gust frequency (Hz) of the largest tip RMS}, NaN when the
        stepping stopped early (see ``rms_peak_note``)
    rms_peak_note : {alpha0: the store's error text of a stepping that stopped, or ""}
    sweep_dominant_hz : {alpha0: dominant frequency (Hz) of the gust sweep: the peak at or
        above 1 Hz of the tip-velocity spectrum over the statistics window (the whole run
        with ``transient_s = 0``, as the spec sets: the rule of F9/F10)}, NaN when the run
        failed (see ``sweep_note``)
    sweep_note : {alpha0: the error text of a failed run, or ""}
    flutter_note : {alpha0: "" when the speed scan finished, else why not}
    flutter_remark : {alpha0: the note of a finished scan (e.g. "8 boundaries, only the first
        4 stored"), or ""}
    unstable_at_lowest : {alpha0: (count, frequency Hz, lead mode or None) of the branches
        already unstable at the scan's lowest speed (their onsets lie below the scan and are
        neither located nor classified); count 0 when none, NaN for a store without it}
    """

    name: str
    static_tip_over_thickness: float
    static_note: str
    boundaries: dict
    first_onset: dict
    rms_peak_hz: dict
    rms_peak_note: dict
    sweep_dominant_hz: dict
    sweep_note: dict
    flutter_note: dict
    flutter_remark: dict
    unstable_at_lowest: dict


@dataclass(frozen=True)
class ModelChoices:
    """The study read from one store.

    Attributes
    ----------
    store : path of the zarr store
    lowest_speed : the lowest speed of the flutter scans, m/s
    configuration : which configuration the base case is in (published or study)
    package_version : the version that wrote the store
    settings : {study: its settings as stored}
    classified : whether the flutter scans judged each onset physical or artifact
        (``settings.classify``); ``first_onset`` is then the first physical one
    variants : one :class:`VariantResult` per variant, in the spec's order
    """

    store: str
    lowest_speed: float
    configuration: str
    package_version: str
    settings: dict
    classified: bool
    variants: tuple

    def variant(self, name: str) -> VariantResult:
        for v in self.variants:
            if v.name == name:
                return v
        raise CaseError(f"variant {name!r} is not in the store; it has "
                        f"{', '.join(v.name for v in self.variants)}")


def configuration_of(case: Case) -> str:
    """'published' for the reference work's load point and ROM rule, else what differs."""
    load, rule = case.lattice.load_point, case.rom.selection
    if load == "quarter-chord" and rule == "slowest":
        return "published configuration (quarter-chord loads, ROM rule 'slowest')"
    return f"load point '{load}', ROM rule '{rule}'"


def _group(tree, name: str, store: str):
    try:
        return tree[name].to_dataset()
    except KeyError:
        raise CaseError(f"store {store!r} has no '{name}' sweep; a model-choice store has "
                        f"{', '.join(STUDIES)} (examples/sweeps/model_choices.toml)") from None


def _value(ds, variable: str, variant: str, **at) -> tuple[float, str]:
    """(value, "") at a done point; (NaN, why) otherwise: :data:`PENDING` for a point not
    computed yet (an interrupted run), the error text (or "failed") for a failed one."""
    point = dict(variant=variant, **at)
    status = int(ds.status.sel(**point))
    if status == DONE:
        return float(ds[variable].sel(**point)), ""
    if status == 0:
        return math.nan, PENDING
    return math.nan, str(ds.error.sel(**point).values) or "failed"


def _remark(ds, variant: str, **at) -> str:
    """The note a done point carries (e.g. a scan that stored only its first boundaries)."""
    point = dict(variant=variant, **at)
    return str(ds.error.sel(**point).values) if int(ds.status.sel(**point)) == DONE else ""


def _boundaries(ds, variant: str, alpha: float) -> tuple[Boundary, ...]:
    if int(ds.status.sel(variant=variant, alpha0_deg=alpha)) != DONE:
        return ()
    at = dict(variant=variant, alpha0_deg=alpha)
    speed = ds.boundary_speed_m_s.sel(**at).values
    out = []
    for i in np.flatnonzero(np.isfinite(speed)):
        kind = float(ds.boundary_kind.sel(**at).values[i])
        art = float(ds.boundary_artifact.sel(**at).values[i])
        mode = float(ds.boundary_lead_mode.sel(**at).values[i])
        out.append(Boundary(float(speed[i]), float(ds.boundary_frequency_hz.sel(**at).values[i]),
                            kind > 0, None if kind < 0 or math.isnan(art) else bool(art),
                            None if math.isnan(mode) else int(mode)))
    return tuple(sorted(out, key=lambda b: b.speed_m_s))


def _unstable_at_lowest(ds, variant: str, alpha: float) -> tuple:
    """(count, frequency, lead mode) of the branches unstable at the scan's lowest speed;
    (NaN, NaN, None) for a point not done or a store written before they were recorded."""
    if "n_unstable_at_lowest_speed" not in ds or \
            int(ds.status.sel(variant=variant, alpha0_deg=alpha)) != DONE:
        return math.nan, math.nan, None
    at = dict(variant=variant, alpha0_deg=alpha)
    n = float(ds.n_unstable_at_lowest_speed.sel(**at))
    f = float(ds.unstable_at_lowest_speed_frequency_hz.sel(**at))
    m = float(ds.unstable_at_lowest_speed_lead_mode.sel(**at))
    return n, f, None if math.isnan(m) else int(m)


def read_model_choices(store: str | Path) -> ModelChoices:
    """The model-choice study from its zarr store (written by ``aeroplate sweep``)."""
    import xarray as xr

    path = str(store)
    if not Path(path).is_dir():
        raise CaseError(f"store {path!r} does not exist; write it with aeroplate sweep "
                        "examples/sweeps/model_choices.toml --out STORE")
    tree = xr.open_datatree(path, engine="zarr")
    groups = {name: _group(tree, name, path) for name in STUDIES}
    names = [str(v) for v in groups["static"].variant.values]
    case = Case.from_toml_string(groups["static"].attrs["case_toml"])
    fl, rms, sw, st = groups["flutter"], groups["rms_peak"], groups["sweep_dominant"], \
        groups["static"]
    if "velocity_peak_frequency_hz" not in sw:
        raise CaseError(f"store {path!r} has no velocity_peak_frequency_hz in its sweep_dominant "
                        "sweep (written before aeroplate recorded it): run the spec again into "
                        "a new store")
    settings = {name: json.loads(groups[name].attrs.get("settings_json", "{}"))
                for name in STUDIES}
    classified = bool(settings["flutter"].get("classify", False))
    first_of = "first_physical_onset" if classified else "first_onset"
    variants = []
    for name in names:
        bounds = {float(a): _boundaries(fl, name, float(a)) for a in fl.alpha0_deg.values}
        first = {}
        for a in fl.alpha0_deg.values:
            s, _ = _value(fl, f"{first_of}_speed_m_s", name, alpha0_deg=a)
            f, _ = _value(fl, f"{first_of}_frequency_hz", name, alpha0_deg=a)
            first[float(a)] = (s, f)
        peak = {float(a): _value(rms, "peak_frequency_hz", name, alpha0_deg=a)
                for a in rms.alpha0_deg.values}
        dom = {float(a): _value(sw, "velocity_peak_frequency_hz", name, alpha0_deg=a)
               for a in sw.alpha0_deg.values}
        tip, tip_note = _value(st, "tip_deflection_over_thickness", name)
        variants.append(VariantResult(
            name=name, static_tip_over_thickness=tip, static_note=tip_note,
            boundaries=bounds, first_onset=first,
            rms_peak_hz={a: v for a, (v, _) in peak.items()},
            rms_peak_note={a: n for a, (_, n) in peak.items()},
            sweep_dominant_hz={a: v for a, (v, _) in dom.items()},
            sweep_note={a: n for a, (_, n) in dom.items()},
            flutter_note={float(a): _value(fl, "n_onsets", name, alpha0_deg=a)[1]
                          for a in fl.alpha0_deg.values},
            flutter_remark={float(a): _remark(fl, name, alpha0_deg=a)
                            for a in fl.alpha0_deg.values},
            unstable_at_lowest={float(a): _unstable_at_lowest(fl, name, float(a))
                                for a in fl.alpha0_deg.values}))
    speeds = settings["flutter"].get("speeds")
    lowest = float(speeds[0]) if isinstance(speeds, list) and speeds else math.nan
    return ModelChoices(path, lowest, configuration_of(case),
                        str(tree.attrs.get("package_version", "")), settings, classified,
                        tuple(variants))


def _num(x: float, digits: int = 1) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def _g(x) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) else "?"


def _cell(value: float, note: str, text) -> str:
    """A table cell: the value, "not computed" for a pending point, "failed" otherwise."""
    if not note:
        return text(value)
    if note == PENDING:
        return PENDING
    head = note.split(":", 1)[0].strip()
    return head if head.startswith("stopped at") else "failed"


def _unstable_below(mc: ModelChoices, v: VariantResult, alpha: float) -> bool:
    n = v.unstable_at_lowest.get(alpha, (math.nan,))[0]
    return math.isfinite(n) and n > 0


def _onset_cell(mc: ModelChoices, v: VariantResult, alpha: float, which: int) -> str:
    """The first onset's speed (``which`` 0) or frequency (1); "unstable at U" where a branch
    is unstable already at the scan's lowest speed U: the first onset is then below the scan,
    whatever the onsets found above it (its frequency: that branch's at U, in brackets)."""
    if not v.flutter_note[alpha] and _unstable_below(mc, v, alpha):
        if which == 0:
            return f"unstable at {_g(mc.lowest_speed)}"
        return f"({_num(v.unstable_at_lowest[alpha][1])})"
    return _cell(v.first_onset[alpha][which], v.flutter_note[alpha], _num)


def headline_table(mc: ModelChoices) -> str:
    """The headline results per variant, as a Markdown table ("-": none found, "failed":
    the point failed, "stopped at f Hz": the stepping stopped there, "not computed": a
    point the run has not reached, "unstable at U": a branch is unstable already at the
    scan's lowest speed U)."""
    v0 = mc.variants[0]
    fa = sorted(v0.first_onset)
    ra = sorted(v0.rms_peak_hz)
    sa = sorted(v0.sweep_dominant_hz)
    st = mc.settings["static"]
    f0 = fa[0]
    head = (f"| variant | static tip at {_g(st.get('U'))} m/s, {_g(st.get('alpha0_deg'))} deg "
            f"(`h`) | first {'physical ' if mc.classified else ''}onset"
            f"{'' if mc.classified else ' (not classified)'} at "
            f"{' / '.join(f'{a:g}' for a in fa)} deg (m/s) "
            f"| its frequency at {f0:g} deg (Hz) "
            f"| RMS peak at {_g(mc.settings['rms_peak'].get('U'))} m/s, "
            f"{' / '.join(f'{a:g}' for a in ra)} deg (Hz) "
            f"| sweep dominant at {_g(mc.settings['sweep_dominant'].get('U'))} m/s, "
            f"{' / '.join(f'{a:g}' for a in sa)} deg (Hz) |")
    lines = [head, "|---|---|---|---|---|---|"]
    for v in mc.variants:
        onsets = " / ".join(_onset_cell(mc, v, a, 0) for a in fa)
        freq = _onset_cell(mc, v, f0, 1)
        peaks = " / ".join(_cell(v.rms_peak_hz[a], v.rms_peak_note[a],
                                 # NaN of a done stepping: none of its runs settled
                                 lambda x: "none settled" if not math.isfinite(x) else f"{x:g}")
                           for a in ra)
        doms = " / ".join(_cell(v.sweep_dominant_hz[a], v.sweep_note[a], _num) for a in sa)
        tip = _cell(v.static_tip_over_thickness, v.static_note, lambda x: _num(x, 3))
        lines.append(f"| {v.name} | {tip} | {onsets} | {freq} | {peaks} | {doms} |")
    return "\n".join(lines) + "\n"


def _boundary_text(b: Boundary) -> str:
    kind = "on" if b.onset else "off"
    tag = " (artifact)" if b.artifact else ""
    mode = f", mode {b.lead_mode}" if b.lead_mode is not None else ""
    return f"{kind} {b.speed_m_s:.1f} m/s {b.frequency_hz:.1f} Hz{mode}{tag}"


def _below_text(mc: ModelChoices, v: VariantResult, alpha: float) -> str:
    n, f, mode = v.unstable_at_lowest[alpha]
    what = "1 branch" if n == 1 else f"{n:g} branches"
    lead = f", mode {mode}" if mode is not None else ""
    return (f"{what} unstable at {_g(mc.lowest_speed)} m/s (onset below the scan; the most "
            f"unstable {f:.1f} Hz{lead})")


def boundary_table(mc: ModelChoices) -> str:
    """Every stability boundary per variant and angle ('on' onset, 'off' recovery)."""
    alphas = sorted(mc.variants[0].boundaries)
    lines = ["| variant | " + " | ".join(f"alpha0 = {a:g} deg" for a in alphas) + " |",
             "|---|" + "---|" * len(alphas)]
    for v in mc.variants:
        cells = [_cell(math.nan, v.flutter_note[a], lambda _: "; ".join(
                     [_below_text(mc, v, a)] * _unstable_below(mc, v, a)
                     + [_boundary_text(b) for b in v.boundaries[a]]) or "none")
                 + (f" ({v.flutter_remark[a]})" if v.flutter_remark[a] else "")
                 for a in alphas]
        lines.append(f"| {v.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
