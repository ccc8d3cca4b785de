"""A wind-tunnel measurement campaign: the manifest ``campaign.toml`` and its series files.

A campaign is a folder holding ``campaign.toml`` and one series file per run.
The manifest lists the runs (harmonic gusts at a nominal frequency, or repeated
linear sweeps), their conditions (airspeed, incidence, sample rate), the
channels (column, unit and sensor position of the time, the gust-angle probe
and the tip vibrometer) and the file of each run.  Campaign-wide channel
settings sit in ``[channels]``; a run may override any of their keys in its own
``[runs.channels.NAME]`` table.  Series files are CSV (the dialects of lab software
detected), NetCDF 3 or 4 (``.nc``) or UFF-58 (``.uff``/``.unv``, read with the optional
``pyuff``; a channel's dataset selected by id1 and, where needed, node, direction or id2):
:mod:`aeroplate.measured.readers`.  The format is described with a full example in
``docs/measurements.md``.

:func:`load_campaign` reads and validates everything before any analysis: the
manifest's keys, kinds, conditions, units (known and of the right kind: an
angle for the probe, a velocity for the vibrometer...), the files (present,
readable, holding the named channels), and the time column (finite, strictly
increasing, consistent with the declared sample rate, without gaps).  Every
problem is a :class:`aeroplate.errors.CaseError` that names the file, the run id
and the field.  Loaded series are in SI units (time s, velocity m/s, deflection
m, acceleration m/s^2) and degrees for the gust angle; an acceleration alone is integrated
to a velocity (:func:`integrate_acceleration`).  Each run keeps what it read, what the file
held that no channel uses, and how the file was read, for the report.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..errors import CaseError
from .readers import (ARTICLE, UNITS, normalise_unit, read_csv, read_netcdf,  # noqa: F401
                      read_uff, select_uff, time_resolution, unit_dimension, unit_factor)

MANIFEST = "campaign.toml"
FORMAT_VERSION = 1
KINDS = ("harmonic", "sweep")
SERIES_FORMATS = {".csv": "csv", ".nc": "netcdf", ".uff": "uff58", ".unv": "uff58"}

CHANNELS = {"time": "time", "gust_angle": "angle", "velocity": "velocity",
            "deflection": "length", "acceleration": "acceleration"}
"""Channel names and the dimension of each."""

RESPONSE_CHANNELS = ("velocity", "deflection", "acceleration")

_CAMPAIGN_KEYS = ("name", "description", "synthetic", "format_version")
_CHANNEL_KEYS = ("column", "unit", "position_m", "uff_node", "uff_direction", "uff_id2")
_RUN_KEYS = {
    "common": ("id", "kind", "speed_m_s", "alpha0_deg", "sample_rate_hz", "file", "channels",
               "notes"),
    "harmonic": ("gust_frequency_hz",),
    "sweep": ("f_start_hz", "f_end_hz", "period_s", "dead_time_s"),
}
_TOP_KEYS = ("campaign", "channels", "runs", "truth")

# Sampling checks: the rate of the record (its span over n - 1 intervals) may differ from
# sample_rate_hz by this fraction, or by what the time column's resolution implies when that
# is more (a column rounded to 6 decimals, epoch seconds); a single interval may differ by
# JITTER_TOLERANCE (plus that resolution) before it is called irregular, and one longer
# than GAP_FACTOR intervals is a gap.
RATE_TOLERANCE = 1e-4
JITTER_TOLERANCE = 0.25
GAP_FACTOR = 1.5


def _suggest(key: str, valid) -> str:
    close = difflib.get_close_matches(key, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else f"; valid keys: {', '.join(valid)}"


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Channel:
    """One channel of a run: its column in the file, its unit and its sensor position (m)."""

    name: str
    column: str
    unit: str
    position_m: tuple[float, ...] | None = None
    uff_node: int | None = None
    uff_direction: int | None = None
    uff_id2: str | None = None

    @property
    def dimension(self) -> str:
        return CHANNELS[self.name]

    @property
    def selectors(self) -> dict[str, Any]:
        """What selects this channel's UFF dataset besides its id1 (``column``)."""
        return {"uff_node": self.uff_node, "uff_direction": self.uff_direction,
                "uff_id2": self.uff_id2}

    def to_dict(self) -> dict[str, Any]:
        out = {"column": self.column, "unit": self.unit}
        if self.position_m is not None:
            out["position_m"] = list(self.position_m)
        out.update({k: v for k, v in self.selectors.items() if v is not None})
        return out


@dataclass(frozen=True)
class Run:
    """A loaded, validated run.

    Attributes
    ----------
    id, kind : run identifier and ``"harmonic"`` or ``"sweep"``
    speed_m_s, alpha0_deg : airspeed (m/s) and incidence (deg)
    sample_rate_hz : declared sample rate (Hz), checked against the time column
    gust_frequency_hz : nominal gust frequency of a harmonic run (Hz), else None
    f_start_hz, f_end_hz, period_s, dead_time_s : sweep parameters of a sweep run, else None
    file : the series file (absolute path)
    channels : {name: Channel}
    time : (n,) s, as recorded
    gust_angle_deg : (n,) probe gust angle (deg)
    velocity_m_s, deflection_m : (n,) vibrometer channels (None when not recorded); the
        velocity integrated from an accelerometer when the run records acceleration
    acceleration_m_s2 : (n,) accelerometer channel as recorded (None when not recorded)
    read : what was read, one line per channel (column, unit and where the unit came from)
    ignored : columns or datasets of the file no channel uses
    reading_notes : how the file was read (a dialect, an encoding, an integration)
    """

    id: str
    kind: str
    speed_m_s: float
    alpha0_deg: float
    sample_rate_hz: float
    file: Path
    channels: Mapping[str, Channel]
    time: np.ndarray
    gust_angle_deg: np.ndarray
    velocity_m_s: np.ndarray | None = None
    deflection_m: np.ndarray | None = None
    gust_frequency_hz: float | None = None
    f_start_hz: float | None = None
    f_end_hz: float | None = None
    period_s: float | None = None
    dead_time_s: float | None = None
    notes: str = ""
    acceleration_m_s2: np.ndarray | None = None
    read: tuple[str, ...] = ()
    ignored: tuple[str, ...] = ()
    reading_notes: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        return float(self.time[-1] - self.time[0])

    @property
    def probe_x_m(self) -> float:
        """Streamwise position of the gust probe from the apex (m; negative upstream)."""
        pos = self.channels["gust_angle"].position_m
        return 0.0 if pos is None else float(pos[0])

    @property
    def response_name(self) -> str:
        """The channel compared with the theory: velocity when recorded, else deflection."""
        return "velocity" if self.velocity_m_s is not None else "deflection"

    @property
    def response(self) -> np.ndarray:
        return self.velocity_m_s if self.velocity_m_s is not None else self.deflection_m

    @property
    def response_position_m(self) -> tuple[float, float]:
        name = self.response_name
        if name not in self.channels:  # a velocity integrated from an accelerometer
            name = "acceleration"
        pos = self.channels[name].position_m
        return (float(pos[0]), float(pos[1]))

    def describe(self) -> str:
        if self.kind == "harmonic":
            gust = f"harmonic {self.gust_frequency_hz:g} Hz"
        else:
            gust = (f"sweep {self.f_start_hz:g}-{self.f_end_hz:g} Hz, period {self.period_s:g} s, "
                    f"dead time {self.dead_time_s:g} s")
        return f"{self.id}: U = {self.speed_m_s:g} m/s, alpha0 = {self.alpha0_deg:g} deg, {gust}"


@dataclass(frozen=True)
class Campaign:
    """A loaded campaign: its folder, description, runs and (for synthetic ones) the truth."""

    path: Path
    name: str
    description: str
    synthetic: bool
    runs: tuple[Run, ...]
    truth: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    def run(self, run_id: str) -> Run:
        for r in self.runs:
            if r.id == run_id:
                return r
        raise CaseError(f"campaign {self.name!r} has no run {run_id!r}; runs: "
                        f"{', '.join(r.id for r in self.runs)}")

    def truth_for(self, run_id: str) -> Mapping[str, Any] | None:
        """The ``[[truth.runs]]`` entry of a run (None without truth)."""
        for entry in self.truth.get("runs", ()):
            if entry.get("id") == run_id:
                return entry
        return None


# ----------------------------------------------------------------------------- manifest

def _number(value, where: str, *, low=-math.inf, high=math.inf, low_open=False,
            high_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CaseError(f"{where} must be a finite number; got {value!r}")
    v = float(value)
    bad_low = v <= low if low_open else v < low
    bad_high = v >= high if high_open else v > high
    if bad_low or bad_high:
        lo = "(" if low_open else "["
        hi = ")" if high_open else "]"
        raise CaseError(f"{where} must be in {lo}{low:g}, {high:g}{hi}; got {value!r}")
    return v


def _channels(spec: Any, base: Mapping[str, Mapping[str, Any]], where: str) -> dict[str, dict]:
    if spec is None:
        spec = {}
    if not isinstance(spec, dict):
        raise CaseError(f"{where} must be a table of channels; got {spec!r}")
    merged: dict[str, dict] = {k: dict(v) for k, v in base.items()}
    for name, body in spec.items():
        if name not in CHANNELS:
            raise CaseError(f"{where}: unknown channel {name!r}{_suggest(name, CHANNELS)}")
        if not isinstance(body, dict):
            raise CaseError(f"{where}.{name} must be a table (column, unit, position_m); "
                            f"got {body!r}")
        for key in body:
            if key not in _CHANNEL_KEYS:
                raise CaseError(f"{where}.{name}: unknown key {key!r}"
                                f"{_suggest(key, _CHANNEL_KEYS)}")
        merged.setdefault(name, {}).update(body)
    return merged


def _channel(name: str, body: Mapping[str, Any], where: str) -> Channel:
    w = f"{where}.{name}"
    column = body.get("column", name)
    if not isinstance(column, str) or not column:
        raise CaseError(f"{w}.column must be a non-empty string; got {column!r}")
    if "unit" not in body:
        raise CaseError(f"{w}.unit is missing; expected a {CHANNELS[name]} unit, one of "
                        f"{', '.join(UNITS[CHANNELS[name]])}")
    unit = body["unit"]
    if not isinstance(unit, str):
        raise CaseError(f"{w}.unit must be a string; got {unit!r}")
    unit_factor(unit, CHANNELS[name], f"{w}.unit")
    pos = body.get("position_m")
    if pos is not None:
        if (not isinstance(pos, list) or len(pos) not in (2, 3)
                or not all(isinstance(p, (int, float)) and not isinstance(p, bool)
                           and math.isfinite(p) for p in pos)):
            raise CaseError(f"{w}.position_m must be [x, y] or [x, y, z] in m; got {pos!r}")
        pos = tuple(float(p) for p in pos)
    if name in RESPONSE_CHANNELS and pos is None:
        raise CaseError(f"{w}.position_m is missing: the theory needs the sensor's [x, y] (m)")
    sel = {}
    for key in ("uff_node", "uff_direction"):
        v = body.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
            raise CaseError(f"{w}.{key} must be a whole number (the UFF dataset's response "
                            f"{key[4:]}); got {v!r}")
        sel[key] = v
    if body.get("uff_id2") is not None and not isinstance(body["uff_id2"], str):
        raise CaseError(f"{w}.uff_id2 must be a string (the UFF dataset's second ID line); "
                        f"got {body['uff_id2']!r}")
    return Channel(name=name, column=column, unit=unit, position_m=pos,
                   uff_id2=body.get("uff_id2"), **sel)


def _run_spec(raw: Any, k: int, channels: Mapping[str, Mapping], source: str) -> dict[str, Any]:
    where0 = f"{source}: runs[{k}]"
    if not isinstance(raw, dict):
        raise CaseError(f"{where0} must be a table; got {raw!r}")
    rid = raw.get("id")
    if not isinstance(rid, str) or not rid.strip():
        raise CaseError(f"{where0}.id must be a non-empty string; got {rid!r}")
    where = f"{source}: run {rid!r}"
    kind = raw.get("kind")
    if kind not in KINDS:
        raise CaseError(f"{where}: kind must be one of {', '.join(KINDS)}; got {kind!r}")
    valid = _RUN_KEYS["common"] + _RUN_KEYS[kind]
    for key in raw:
        if key not in valid:
            raise CaseError(f"{where}: unknown key {key!r} for a {kind} run{_suggest(key, valid)}")
    for key in valid:
        if key not in raw and key not in ("channels", "notes"):
            raise CaseError(f"{where}: {key} is missing")
    spec = {"id": rid, "kind": kind,
            "speed_m_s": _number(raw["speed_m_s"], f"{where}: speed_m_s", low=0, high=1000,
                                 low_open=True),
            "alpha0_deg": _number(raw["alpha0_deg"], f"{where}: alpha0_deg", low=-90, high=90),
            "sample_rate_hz": _number(raw["sample_rate_hz"], f"{where}: sample_rate_hz", low=0,
                                      low_open=True),
            "notes": str(raw.get("notes", ""))}
    if kind == "harmonic":
        spec["gust_frequency_hz"] = _number(raw["gust_frequency_hz"],
                                            f"{where}: gust_frequency_hz", low=0, low_open=True)
        if spec["gust_frequency_hz"] >= spec["sample_rate_hz"] / 4:
            raise CaseError(f"{where}: gust_frequency_hz = {spec['gust_frequency_hz']:g} needs "
                            f"sample_rate_hz above four times it (two harmonics below Nyquist); "
                            f"got {spec['sample_rate_hz']:g}")
    else:
        spec["f_start_hz"] = _number(raw["f_start_hz"], f"{where}: f_start_hz", low=0)
        spec["f_end_hz"] = _number(raw["f_end_hz"], f"{where}: f_end_hz", low=0)
        spec["period_s"] = _number(raw["period_s"], f"{where}: period_s", low=0, low_open=True)
        spec["dead_time_s"] = _number(raw["dead_time_s"], f"{where}: dead_time_s", low=0,
                                      high=spec["period_s"], high_open=True)
        if spec["f_start_hz"] == spec["f_end_hz"]:
            raise CaseError(f"{where}: f_start_hz and f_end_hz are equal ({spec['f_start_hz']:g});"
                            " a sweep needs two different frequencies (use kind = 'harmonic')")
        if max(spec["f_start_hz"], spec["f_end_hz"]) >= spec["sample_rate_hz"] / 2:
            top = max(spec["f_start_hz"], spec["f_end_hz"])
            raise CaseError(f"{where}: the sweep reaches {top:g}"
                            f" Hz, above the Nyquist frequency of sample_rate_hz = "
                            f"{spec['sample_rate_hz']:g}")
    fname = raw["file"]
    if not isinstance(fname, str) or not fname:
        raise CaseError(f"{where}: file must be a file name; got {fname!r}")
    if Path(fname).suffix.lower() not in SERIES_FORMATS:
        raise CaseError(f"{where}: file {fname!r} has an unknown format; expected one of "
                        f"{', '.join(SERIES_FORMATS)}")
    spec["file"] = fname
    merged = _channels(raw.get("channels"), channels, f"{where}: channels")
    for name in ("time", "gust_angle"):
        if name not in merged:
            raise CaseError(f"{where}: channel {name!r} is not described (add [channels.{name}] "
                            f"or [runs.channels.{name}] with column and unit)")
    if not any(n in merged for n in RESPONSE_CHANNELS):
        raise CaseError(f"{where}: no response channel; describe 'velocity', 'deflection' or "
                        f"'acceleration'")
    spec["channels"] = {name: _channel(name, body, f"{where}: channels")
                        for name, body in merged.items()}
    return spec


def read_manifest(path: str | Path) -> dict[str, Any]:
    """Parse and validate ``campaign.toml`` (no series are read); returns a plain dict."""
    from ..inputs import input_path
    p = input_path(path, "a campaign folder path")
    if p.is_dir():
        p = p / MANIFEST
    source = str(p)
    try:  # UTF-8 whatever the locale; a byte-order mark (some Windows editors) dropped
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise CaseError(f"cannot read the campaign manifest {source!r}: "
                        f"{exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise CaseError(f"the campaign manifest {source!r} is not UTF-8 text: byte "
                        f"0x{exc.object[exc.start]:02x} at offset {exc.start}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{source} is not valid TOML: {exc}") from None
    for key in data:
        if key not in _TOP_KEYS:
            raise CaseError(f"{source}: unknown table [{key}]{_suggest(key, _TOP_KEYS)}")
    head = data.get("campaign", {})
    if not isinstance(head, dict):
        raise CaseError(f"{source}: [campaign] must be a table")
    for key in head:
        if key not in _CAMPAIGN_KEYS:
            raise CaseError(f"{source}: [campaign] unknown key {key!r}"
                            f"{_suggest(key, _CAMPAIGN_KEYS)}")
    version = head.get("format_version", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise CaseError(f"{source}: [campaign] format_version = {version!r} is not supported; "
                        f"expected {FORMAT_VERSION}")
    synthetic = head.get("synthetic", False)
    if not isinstance(synthetic, bool):
        raise CaseError(f"{source}: [campaign] synthetic must be true or false; got {synthetic!r}")
    base = data.get("channels", {})
    base = _channels(base, {}, f"{source}: [channels]")
    runs = data.get("runs")
    if not isinstance(runs, list) or not runs:
        raise CaseError(f"{source}: no runs; add one [[runs]] table per run")
    specs = [_run_spec(r, k, base, source) for k, r in enumerate(runs)]
    seen: set[str] = set()
    for s in specs:
        if s["id"] in seen:
            raise CaseError(f"{source}: run id {s['id']!r} appears twice; ids must be unique")
        seen.add(s["id"])
    truth = data.get("truth", {})
    if not isinstance(truth, dict):
        raise CaseError(f"{source}: [truth] must be a table")
    return {"path": p, "name": str(head.get("name", p.parent.name)),
            "description": str(head.get("description", "")), "synthetic": synthetic,
            "runs": specs, "truth": truth}


# ----------------------------------------------------------------------------- series files

def check_time(time: np.ndarray, sample_rate_hz: float, where: str) -> None:
    """Validate a time column (s): finite, strictly increasing, uniform at the declared rate.

    The rate of the record is its span over its n - 1 intervals, checked against
    ``sample_rate_hz`` to :data:`RATE_TOLERANCE` or to what the column's resolution implies
    (:func:`aeroplate.measured.readers.time_resolution`: 6 decimals, ms to 3, epoch seconds).
    """
    t = np.asarray(time, dtype=float)
    if t.size < 8:
        raise CaseError(f"{where}: only {t.size} samples; a run needs at least 8")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise CaseError(f"{where}: time is not finite at sample {bad[0]}")
    d = np.diff(t)
    nonmono = np.flatnonzero(d <= 0)
    if nonmono.size:
        i = int(nonmono[0])
        raise CaseError(f"{where}: time is not strictly increasing at sample {i + 1} "
                        f"(t = {t[i]:.6g} s then {t[i + 1]:.6g} s)")
    dt = 1.0 / sample_rate_hz
    span = float(t[-1] - t[0])
    resolution = time_resolution(t)
    gaps = np.flatnonzero(d > GAP_FACTOR * dt + 2 * resolution)
    if gaps.size:
        i = int(gaps[0])
        raise CaseError(f"{where}: gap in time of {d[i]:.6g} s (about {d[i] / dt - 1:.0f} missing "
                        f"samples) after t = {t[i]:.6g} s; expected samples every {dt:.6g} s")
    rate = (t.size - 1) / span
    tolerance = max(RATE_TOLERANCE, 4 * resolution / span)
    if abs(rate / sample_rate_hz - 1.0) > tolerance:
        raise CaseError(f"{where}: sample_rate_hz = {sample_rate_hz:g} does not match the time "
                        f"column: {t.size} samples over {span:.6g} s are {rate:.6g} Hz "
                        f"(tolerance {tolerance:.2g}, the column's resolution "
                        f"{resolution:.2g} s)")
    irregular = np.flatnonzero(np.abs(d - dt) > JITTER_TOLERANCE * dt + 2 * resolution)
    if irregular.size:
        i = int(irregular[0])
        raise CaseError(f"{where}: irregular sampling: interval {d[i]:.6g} s after t = "
                        f"{t[i]:.6g} s; expected {dt:.6g} s within {JITTER_TOLERANCE:.0%}")


def _check_unit(file_unit: str | None, ch: Channel, kind: str, column: str,
                where: str) -> bool:
    """Whether the file states the channel's unit; refused when it states another."""
    if file_unit is None or file_unit.strip() in ("", "NONE"):
        return False
    if unit_dimension(file_unit) != ch.dimension:
        raise CaseError(f"{where}: {kind} {column!r} has units {file_unit!r} in the file, "
                        f"which is not {ARTICLE[ch.dimension]} {ch.dimension} unit "
                        f"(channels.{ch.name}.unit = {ch.unit!r} in the manifest)")
    if not math.isclose(unit_factor(file_unit, ch.dimension, where),
                        unit_factor(ch.unit, ch.dimension, where), rel_tol=1e-12):
        raise CaseError(f"{where}: {kind} {column!r} has units {file_unit!r} in the file but "
                        f"channels.{ch.name}.unit = {ch.unit!r} in the manifest; correct the "
                        f"one that is wrong")
    return True


def _uff_columns(path: Path, channels: Mapping[str, Channel], where: str):
    sets = read_uff(path, where)
    chosen = {name: select_uff(sets, ch.column, ch.selectors, where, name)
              for name, ch in channels.items() if name != "time"}
    names = list(chosen)
    first = chosen[names[0]]

    def rate(x):
        return (x.size - 1) / (x[-1] - x[0]) if x.size > 1 else float("nan")
    for name in names[1:]:
        x = chosen[name].x
        if x.shape != first.x.shape or np.max(np.abs(x - first.x)) > 1e-9 * max(
                1.0, abs(float(first.x[-1]))):
            raise CaseError(f"{where}: channels {names[0]!r} ({first.x.size} samples at "
                            f"{rate(first.x):.5g} Hz) and {name!r} ({x.size} samples at "
                            f"{rate(x):.5g} Hz) are on different time bases; resample them "
                            f"to one before (the campaign compares them sample by sample)")
    columns = {name: ds.data for name, ds in chosen.items()}
    columns["time"] = first.x
    units = {name: (ds.unit, "dataset", ds.id1) for name, ds in chosen.items()}
    used = {id(ds) for ds in chosen.values()}
    ignored = [s.label() for s in sets if id(s) not in used]
    return columns, units, ignored, []


def _table_columns(path: Path, fmt: str, channels: Mapping[str, Channel], where: str):
    series = read_csv(path, where) if fmt == "csv" else read_netcdf(path, where)
    kind = "column" if fmt == "csv" else "variable"
    columns, units = {}, {}
    for name, ch in channels.items():
        if ch.column in series.duplicates:
            at = series.duplicates[ch.column]
            raise CaseError(f"{where}: channel {name!r}: the header names column "
                            f"{ch.column!r} {len(at)} times (columns "
                            f"{', '.join(map(str, at))}); rename all but one")
        if ch.column not in series.columns:
            raise CaseError(f"{where}: channel {name!r} (column {ch.column!r}) is missing from the"
                            f" file; its columns are {', '.join(series.columns) or 'none'}")
        columns[name] = series.columns[ch.column]
        units[name] = (series.units.get(ch.column), kind, ch.column)
    used = {ch.column for ch in channels.values()}
    ignored = [c for c in series.columns if c not in used]
    ignored += [f"{c} (named {len(at)} times)" for c, at in series.duplicates.items()
                if c not in used]
    return columns, units, ignored, list(series.notes)


def integrate_acceleration(a: np.ndarray, sample_rate_hz: float,
                           high_pass_hz: float) -> np.ndarray:
    """Velocity (m/s) from an acceleration (m/s^2), band-limited: the trapezoidal integral,
    its straight-line trend removed, then a zero-phase 2nd-order Butterworth high-pass at
    ``high_pass_hz`` (scipy.signal.sosfiltfilt: amplitude about 1 - (f_c / f)^4 above it, run
    forward and back, no phase), which takes out the integration's unknown start and the
    sensor's drift."""
    from scipy.integrate import cumulative_trapezoid
    from scipy.signal import butter, sosfiltfilt
    a = np.asarray(a, dtype=float)
    v = cumulative_trapezoid(a - a.mean(), dx=1.0 / sample_rate_hz, initial=0.0)
    i = np.arange(v.size)
    v = v - np.polyval(np.polyfit(i, v, 1), i)
    sos = butter(2, high_pass_hz / (0.5 * sample_rate_hz), btype="highpass", output="sos")
    return sosfiltfilt(sos, v)


def _high_pass_hz(spec: Mapping[str, Any]) -> float:
    """The integration's high-pass: a tenth of the gust frequency (0.01 % at it), or 0.5 Hz
    for a sweep (0.4 % at 2 Hz)."""
    if spec["kind"] == "harmonic":
        return 0.1 * spec["gust_frequency_hz"]
    return 0.5


def _load_run(spec: Mapping[str, Any], root: Path, source: str) -> Run:
    rid = spec["id"]
    path = (root / spec["file"]).resolve()
    where = f"{spec['file']} (run {rid!r})"
    if not path.is_file():
        raise CaseError(f"{source}: run {rid!r}: file {spec['file']!r} is missing "
                        f"(looked for {path})")
    channels = spec["channels"]
    fmt = SERIES_FORMATS[path.suffix.lower()]
    if fmt == "uff58":
        columns, units, ignored, notes = _uff_columns(path, channels, where)
    else:
        columns, units, ignored, notes = _table_columns(path, fmt, channels, where)
    data, read = {}, []
    for name, ch in channels.items():
        values = np.asarray(columns[name], dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise CaseError(f"{where}: channel {name!r} (column {ch.column!r}) is not finite at "
                            f"sample {bad[0]}")
        file_unit, kind, column = units.get(name, (None, "abscissa", "x"))
        stated = _check_unit(file_unit, ch, kind, column, where)
        data[name] = values * unit_factor(ch.unit, ch.dimension, f"{where}: channels.{name}.unit")
        read.append(f"{name}: {kind} {column!r} in {ch.unit}"
                    f"{' (the file states it too)' if stated else ''}")
    n = data["time"].size
    for name, values in data.items():
        if values.size != n:
            raise CaseError(f"{where}: channel {name!r} has {values.size} samples, time has {n}")
    check_time(data["time"], spec["sample_rate_hz"], f"{where}: channels.time")
    duration = data["time"][-1] - data["time"][0]
    if spec["kind"] == "harmonic" and duration * spec["gust_frequency_hz"] < 4:
        raise CaseError(f"{where}: the record ({duration:.3g} s) holds fewer than four gust "
                        f"periods at gust_frequency_hz = {spec['gust_frequency_hz']:g}")
    if spec["kind"] == "sweep" and duration < 2 * spec["period_s"]:
        raise CaseError(f"{where}: the record ({duration:.3g} s) is shorter than two sweep "
                        f"periods (period_s = {spec['period_s']:g})")
    if "acceleration" in data and "velocity" not in data and "deflection" not in data:
        fc = _high_pass_hz(spec)
        data["velocity"] = integrate_acceleration(data["acceleration"], spec["sample_rate_hz"],
                                                  fc)
        notes.append(f"velocity integrated from the acceleration: trapezoidal integral, trend "
                     f"removed, zero-phase 2nd-order Butterworth high-pass at {fc:g} Hz")
    if "velocity" in data:  # a unit the file does not state, wrong by 1000: caught here
        peak = float(np.max(np.abs(data["velocity"] - np.mean(data["velocity"]))))
        if peak > spec["speed_m_s"]:
            raise CaseError(f"{where}: implausible velocity: the sensor's peak "
                            f"{peak:.4g} m/s exceeds the airspeed {spec['speed_m_s']:g} m/s; "
                            f"check channels.velocity.unit = "
                            f"{channels['velocity'].unit if 'velocity' in channels else 'm/s^2'!r}"
                            f" (mm/s read as m/s?)")
    kw = {k: spec[k] for k in ("gust_frequency_hz", "f_start_hz", "f_end_hz", "period_s",
                               "dead_time_s") if k in spec}
    return Run(id=rid, kind=spec["kind"], speed_m_s=spec["speed_m_s"],
               alpha0_deg=spec["alpha0_deg"], sample_rate_hz=spec["sample_rate_hz"], file=path,
               channels=MappingProxyType(dict(channels)), time=_frozen(data["time"]),
               gust_angle_deg=_frozen(data["gust_angle"]),
               velocity_m_s=_frozen(data["velocity"]) if "velocity" in data else None,
               deflection_m=_frozen(data["deflection"]) if "deflection" in data else None,
               acceleration_m_s2=_frozen(data["acceleration"]) if "acceleration" in data
               else None, read=tuple(read), ignored=tuple(ignored),
               reading_notes=tuple(notes), notes=spec["notes"], **kw)


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign folder (or its ``campaign.toml``).

    Raises
    ------
    CaseError
        On any problem of the manifest or of a series file; the message names the
        file, the run id and the field.

    Examples
    --------
    >>> import tempfile
    >>> from aeroplate.measured import load_campaign
    >>> load_campaign(tempfile.mkdtemp())            # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    aeroplate.errors.CaseError: cannot read the campaign manifest ...
    """
    m = read_manifest(path)
    root = m["path"].parent
    source = str(m["path"])
    runs = tuple(_load_run(spec, root, source) for spec in m["runs"])
    return Campaign(path=root, name=m["name"], description=m["description"],
                    synthetic=m["synthetic"], runs=runs, truth=MappingProxyType(m["truth"]))


# ----------------------------------------------------------------------------- writing

def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write a file atomically (its folder made first), through :mod:`aeroplate.storage`."""
    from ..storage import write_bytes
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return write_bytes(p, data)


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray], comments=()) -> Path:
    """A CSV series file: optional '#' comment lines, a header, then rows (atomic write)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    lines = [f"# {c}" for c in comments] + [",".join(names)]
    body = "\n".join(",".join(f"{v:.10g}" for v in row) for row in data)
    return atomic_write_text(path, "\n".join(lines) + "\n" + body + "\n")


def write_netcdf(path: str | Path, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
                 time_column: str, attrs: Mapping[str, Any] | None = None) -> Path:
    """A NetCDF series file: the time column as coordinate, the others as variables."""
    import xarray as xr

    t = np.asarray(columns[time_column], dtype=float)
    data = {k: (time_column, np.asarray(v, dtype=float), {"units": units[k]})
            for k, v in columns.items() if k != time_column}
    ds = xr.Dataset(data, coords={time_column: (time_column, t, {"units": units[time_column]})},
                    attrs=dict(attrs or {}))
    from ..storage import write_netcdf as write
    return write(path, ds)


def write_uff58(path: str | Path, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
                time_column: str) -> Path:
    """A UFF-58 file (binary): one dataset per channel, even abscissa (needs pyuff)."""
    import pyuff

    from ..storage import write_atomically
    t = np.asarray(columns[time_column], dtype=float)
    sets = []
    for k, (name, v) in enumerate((n, v) for n, v in columns.items() if n != time_column):
        sets.append(pyuff.prepare_58(
            binary=1, func_type=1, rsp_node=k + 1, rsp_dir=3, ref_node=0, ref_dir=0,
            data=np.asarray(v, dtype=float), x=t, id1=name, abscissa_spacing=1,
            abscissa_spec_data_type=17, ordinate_spec_data_type=0, orddenom_spec_data_type=0,
            z_axis_spec_data_type=0, abscissa_axis_units_lab=units[time_column],
            ordinate_axis_units_lab=units[name]))
    # into the temporary file the writer made (empty): "add" writes every set
    return write_atomically(path, lambda tmp: pyuff.UFF(str(tmp)).write_sets(sets, mode="add"))


def manifest_toml(document: Mapping[str, Any], header: str = "") -> str:
    """Serialise a manifest (tables of scalars, nested tables, arrays of tables) with the
    package's one TOML writer."""
    from .._toml import dumps
    return dumps(dict(document), header=header)

