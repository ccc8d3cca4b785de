"""A wind-tunnel measurement campaign: the manifest ``campaign.toml`` and its series files.

A campaign is a folder holding ``campaign.toml`` and one series file per run.
The manifest lists the runs (harmonic gusts at a nominal frequency, or repeated
linear sweeps), their conditions (airspeed, incidence, sample rate), the
channels (column, unit and sensor position of the time, the gust-angle probe
and the tip vibrometer) and the file of each run.  Campaign-wide channel
settings sit in ``[channels]``; a run may override any of their keys in its own
``[runs.channels.NAME]`` table.  Series files are CSV with a header line,
NetCDF (``.nc``, read with xarray/h5netcdf) or UFF-58 (``.uff``/``.unv``, read
with the optional ``pyuff``).  The format is described with a full example in
``docs/measurements.md``.

:func:`load_campaign` reads and validates everything before any analysis: the
manifest's keys, kinds, conditions, units (known and of the right kind: an
angle for the probe, a velocity for the vibrometer...), the files (present,
readable, holding the named channels), and the time column (finite, strictly
increasing, consistent with the declared sample rate, without gaps).  Every
problem is a :class:`aeroplate.errors.CaseError` that names the file, the run id
and the field.  Loaded series are in SI units (time s, velocity m/s, deflection
m) and degrees for the gust angle.
"""

from __future__ import annotations

import csv
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..errors import CaseError

MANIFEST = "campaign.toml"
FORMAT_VERSION = 1
KINDS = ("harmonic", "sweep")
SERIES_FORMATS = {".csv": "csv", ".nc": "netcdf", ".uff": "uff58", ".unv": "uff58"}

# Units: factor to the internal unit of each dimension (s, deg, m/s, m).  The gust
# angle is kept in degrees, the package's interface unit for angles.
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi, "mrad": 0.18 / math.pi},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6, "in/s": 0.0254},
    "length": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "in": 0.0254},
}
_UNIT_ALIASES = {"sec": "s", "second": "s", "seconds": "s", "degree": "deg", "degrees": "deg",
                 "radian": "rad", "m s-1": "m/s", "m s^-1": "m/s", "m.s-1": "m/s",
                 "mm s-1": "mm/s", "mm s^-1": "mm/s", "\u00b5m": "um", "\u00b5m/s": "um/s",
                 "\u00b5s": "us", "meter": "m", "metre": "m"}

CHANNELS = {"time": "time", "gust_angle": "angle", "velocity": "velocity",
            "deflection": "length"}
"""Channel names and the dimension of each."""

RESPONSE_CHANNELS = ("velocity", "deflection")

_CAMPAIGN_KEYS = ("name", "description", "synthetic", "format_version")
_CHANNEL_KEYS = ("column", "unit", "position_m")
_RUN_KEYS = {
    "common": ("id", "kind", "speed_m_s", "alpha0_deg", "sample_rate_hz", "file", "channels",
               "notes"),
    "harmonic": ("gust_frequency_hz",),
    "sweep": ("f_start_hz", "f_end_hz", "period_s", "dead_time_s"),
}
_TOP_KEYS = ("campaign", "channels", "runs", "truth")

# Sampling checks: the median interval may differ from 1 / sample_rate_hz by this
# fraction (UFF-58 stores the increment with six significant digits); a single
# interval may differ by this fraction before it is called irregular, and one
# longer than GAP_FACTOR intervals is a gap.
RATE_TOLERANCE = 1e-4
JITTER_TOLERANCE = 0.25
GAP_FACTOR = 1.5


def _suggest(key: str, valid) -> str:
    close = difflib.get_close_matches(key, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else f"; valid keys: {', '.join(valid)}"


def normalise_unit(unit: str) -> str:
    """Canonical spelling of a unit name ('m s-1' -> 'm/s'); unknown names are returned as given."""
    text = str(unit).strip()
    return _UNIT_ALIASES.get(text.lower(), _UNIT_ALIASES.get(text, text))


def unit_factor(unit: str, dimension: str, where: str) -> float:
    """Factor converting ``unit`` to the internal unit of ``dimension``; CaseError if it cannot.

    Parameters
    ----------
    unit : unit name as written in the manifest (e.g. ``"mm/s"``)
    dimension : ``"time"``, ``"angle"``, ``"velocity"`` or ``"length"``
    where : prefix for the error message (file, run and field)
    """
    name = normalise_unit(unit)
    table = UNITS[dimension]
    if name in table:
        return table[name]
    for other, units in UNITS.items():
        if name in units:
            raise CaseError(f"{where}: unit {unit!r} is a {other} unit; expected a {dimension} "
                            f"unit, one of {', '.join(table)}")
    raise CaseError(f"{where}: unknown unit {unit!r}; expected a {dimension} unit, one of "
                    f"{', '.join(table)}")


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

    @property
    def dimension(self) -> str:
        return CHANNELS[self.name]

    def to_dict(self) -> dict[str, Any]:
        out = {"column": self.column, "unit": self.unit}
        if self.position_m is not None:
            out["position_m"] = list(self.position_m)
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
    velocity_m_s, deflection_m : (n,) vibrometer channels (None when not recorded)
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
        pos = self.channels[self.response_name].position_m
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
    return Channel(name=name, column=column, unit=unit, position_m=pos)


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
        raise CaseError(f"{where}: no response channel; describe 'velocity' or 'deflection'")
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

def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_csv(path: Path, where: str) -> dict[str, np.ndarray]:
    # UTF-8 whatever the locale; the byte-order mark of a spreadsheet's "CSV UTF-8" export
    # dropped (it had become part of the first column's name)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            lines = [(k + 1, row) for k, row in enumerate(csv.reader(fh))]
    except UnicodeDecodeError as exc:
        raise CaseError(f"{where}: the file is not UTF-8 text: byte "
                        f"0x{exc.object[exc.start]:02x} at offset {exc.start}") from None
    lines = [(k, row) for k, row in lines if row and not row[0].lstrip().startswith("#")]
    if not lines:
        raise CaseError(f"{where}: the file is empty (expected a header line and rows)")
    _, header = lines[0]
    header = [h.strip() for h in header]
    if all(_is_number(h) for h in header):
        raise CaseError(f"{where}: the first line has no column names; expected a header line "
                        f"such as 'time,gust_angle,tip_velocity'")
    body = lines[1:]
    if not body:
        raise CaseError(f"{where}: the file has a header but no data rows")
    values = np.empty((len(body), len(header)))
    for i, (lineno, row) in enumerate(body):
        if len(row) != len(header):
            raise CaseError(f"{where}: line {lineno} has {len(row)} values; the header has "
                            f"{len(header)} columns")
        try:
            values[i] = [float(v) for v in row]
        except ValueError:
            raise CaseError(f"{where}: line {lineno} holds a value that is not a number: "
                            f"{row!r}") from None
    return {name: values[:, j] for j, name in enumerate(header)}


def _read_netcdf(path: Path, where: str, channels: Mapping[str, Channel]) -> dict[str, np.ndarray]:
    import xarray as xr

    try:
        ds = xr.open_dataset(path, engine="h5netcdf")
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad file
        raise CaseError(f"{where}: cannot read the NetCDF file: {exc}") from None
    with ds:
        out = {}
        for name in list(ds.variables):
            var = ds[name]
            if var.ndim != 1:
                continue
            out[str(name)] = np.asarray(var.values, dtype=float)
            units = var.attrs.get("units")
            for ch in channels.values():
                if ch.column == name and units is not None and normalise_unit(units) != \
                        normalise_unit(ch.unit):
                    raise CaseError(f"{where}: variable {name!r} has units {units!r} in the "
                                    f"file but channels.{ch.name}.unit = {ch.unit!r} in the "
                                    f"manifest")
    return out


def _read_uff(path: Path, where: str, channels: Mapping[str, Channel]) -> dict[str, np.ndarray]:
    try:
        import pyuff
    except ImportError:
        raise CaseError(f"{where}: reading UFF-58 files needs the optional package pyuff "
                        f"(pip install pyuff)") from None
    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:  # noqa: BLE001
        raise CaseError(f"{where}: cannot read the UFF file: {exc}") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    out: dict[str, np.ndarray] = {}
    time = None
    for s in sets:
        if s.get("type") != 58:
            continue
        name = str(s.get("id1", "")).strip()
        x = np.asarray(s["x"], dtype=float)
        if time is None:
            time = x
        elif x.shape != time.shape or np.max(np.abs(x - time)) > 1e-9 * max(1.0, abs(x[-1])):
            raise CaseError(f"{where}: dataset {name!r} has another abscissa than the first; "
                            f"all channels of a run must share one time base")
        out[name] = np.asarray(s["data"], dtype=float)
        units = str(s.get("ordinate_axis_units_lab", "")).strip()
        for ch in channels.values():
            if ch.column == name and units not in ("", "NONE") and \
                    normalise_unit(units) != normalise_unit(ch.unit):
                raise CaseError(f"{where}: dataset {name!r} has units {units!r} in the file but "
                                f"channels.{ch.name}.unit = {ch.unit!r} in the manifest")
    if time is None:
        raise CaseError(f"{where}: no UFF dataset 58 (function at nodal DOF) in the file")
    tcol = channels["time"].column
    out.setdefault(tcol, time)
    return out


def read_series(path: str | Path, channels: Mapping[str, Channel],
                where: str = "") -> dict[str, np.ndarray]:
    """Raw columns of a series file, {column: values} (no units applied)."""
    p = Path(path)
    where = where or str(p)
    fmt = SERIES_FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise CaseError(f"{where}: unknown series format {p.suffix!r}; expected one of "
                        f"{', '.join(SERIES_FORMATS)}")
    if not p.is_file():
        raise CaseError(f"{where}: the series file is missing")
    if fmt == "csv":
        return _read_csv(p, where)
    if fmt == "netcdf":
        return _read_netcdf(p, where, channels)
    return _read_uff(p, where, channels)


def check_time(time: np.ndarray, sample_rate_hz: float, where: str) -> None:
    """Validate a time column (s): finite, strictly increasing, uniform at the declared rate."""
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
    median = float(np.median(d))
    if abs(median / dt - 1.0) > RATE_TOLERANCE:
        raise CaseError(f"{where}: sample_rate_hz = {sample_rate_hz:g} does not match the time "
                        f"column, whose median interval {median:.6g} s means "
                        f"{1.0 / median:.6g} Hz")
    gaps = np.flatnonzero(d > GAP_FACTOR * dt)
    if gaps.size:
        i = int(gaps[0])
        raise CaseError(f"{where}: gap in time of {d[i]:.6g} s (about {d[i] / dt - 1:.0f} missing "
                        f"samples) after t = {t[i]:.6g} s; expected samples every {dt:.6g} s")
    irregular = np.flatnonzero(np.abs(d / dt - 1.0) > JITTER_TOLERANCE)
    if irregular.size:
        i = int(irregular[0])
        raise CaseError(f"{where}: irregular sampling: interval {d[i]:.6g} s after t = "
                        f"{t[i]:.6g} s; expected {dt:.6g} s within {JITTER_TOLERANCE:.0%}")
    drift = abs((t[-1] - t[0]) - (t.size - 1) * dt)
    if drift > max(2 * dt, RATE_TOLERANCE * (t[-1] - t[0])):
        raise CaseError(f"{where}: the record spans {t[-1] - t[0]:.6g} s, but {t.size} samples "
                        f"at sample_rate_hz = {sample_rate_hz:g} span {(t.size - 1) * dt:.6g} s")


def _load_run(spec: Mapping[str, Any], root: Path, source: str) -> Run:
    rid = spec["id"]
    path = (root / spec["file"]).resolve()
    where = f"{spec['file']} (run {rid!r})"
    if not path.is_file():
        raise CaseError(f"{source}: run {rid!r}: file {spec['file']!r} is missing "
                        f"(looked for {path})")
    channels = spec["channels"]
    columns = read_series(path, channels, where)
    data = {}
    for name, ch in channels.items():
        if ch.column not in columns:
            raise CaseError(f"{where}: channel {name!r} (column {ch.column!r}) is missing from the"
                            f" file; its columns are {', '.join(columns) or 'none'}")
        values = np.asarray(columns[ch.column], dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise CaseError(f"{where}: channel {name!r} (column {ch.column!r}) is not finite at "
                            f"sample {bad[0]}")
        data[name] = values * unit_factor(ch.unit, ch.dimension, f"{where}: channels.{name}.unit")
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
    kw = {k: spec[k] for k in ("gust_frequency_hz", "f_start_hz", "f_end_hz", "period_s",
                               "dead_time_s") if k in spec}
    return Run(id=rid, kind=spec["kind"], speed_m_s=spec["speed_m_s"],
               alpha0_deg=spec["alpha0_deg"], sample_rate_hz=spec["sample_rate_hz"], file=path,
               channels=MappingProxyType(dict(channels)), time=_frozen(data["time"]),
               gust_angle_deg=_frozen(data["gust_angle"]),
               velocity_m_s=_frozen(data["velocity"]) if "velocity" in data else None,
               deflection_m=_frozen(data["deflection"]) if "deflection" in data else None,
               notes=spec["notes"], **kw)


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

