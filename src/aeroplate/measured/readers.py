"""Series files as other labs write them: CSV dialects, NetCDF 3 and 4, UFF-58; units.

Every reader returns a :class:`Series`: the columns by name, the unit each column states in
the file (when it does), the names it holds that a channel may select, and notes on how it
was read (a dialect detected, an encoding, timestamps converted).  Nothing is dropped
silently: what the campaign does not use is listed by :mod:`aeroplate.measured.campaign`.

Units are matched case-insensitively and by their common spellings (``DEG``, ``°``,
``m/sec``, ``M/S``, ``m s-1``, ``m/s^2``, ``g``): :func:`unit_factor`.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import CaseError

# Units: factor to the internal unit of each dimension (s, deg, m/s, m, m/s^2).  The gust
# angle is kept in degrees, the package's interface unit for angles.
STANDARD_GRAVITY = 9.80665  # m/s^2
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi, "mrad": 0.18 / math.pi},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6, "in/s": 0.0254},
    "length": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "in": 0.0254},
    "acceleration": {"m/s^2": 1.0, "mm/s^2": 1e-3, "g": STANDARD_GRAVITY, "in/s^2": 0.0254},
}
#: Other spellings of the units above (matched after lower-casing and removing spaces
#: around "/"): as lab software writes them.
UNIT_ALIASES = {
    "sec": "s", "second": "s", "seconds": "s", "msec": "ms", "\u00b5s": "us", "usec": "us",
    "degree": "deg", "degrees": "deg", "\u00b0": "deg", "deg.": "deg", "radian": "rad",
    "radians": "rad",
    "m s-1": "m/s", "m s^-1": "m/s", "m.s-1": "m/s", "m/sec": "m/s", "mps": "m/s",
    "mm s-1": "mm/s", "mm s^-1": "mm/s", "mm/sec": "mm/s", "\u00b5m/s": "um/s",
    "in/sec": "in/s", "ips": "in/s",
    "meter": "m", "metre": "m", "meters": "m", "metres": "m", "\u00b5m": "um",
    "m/s2": "m/s^2", "m/s**2": "m/s^2", "m s-2": "m/s^2", "m s^-2": "m/s^2", "m/s/s": "m/s^2",
    "m/sec^2": "m/s^2", "m/sec2": "m/s^2", "mm/s2": "mm/s^2", "in/s2": "in/s^2",
    "gn": "g", "g0": "g", "g's": "g",
}
ARTICLE = {"time": "a", "angle": "an", "velocity": "a", "length": "a", "acceleration": "an"}


def normalise_unit(unit: str) -> str:
    """Canonical spelling of a unit name ('M/S', 'm/sec' -> 'm/s'); unknown ones as given."""
    text = str(unit).strip()
    key = re.sub(r"\s*/\s*", "/", text.lower())
    if key in UNIT_ALIASES:
        return UNIT_ALIASES[key]
    for table in UNITS.values():
        for name in table:
            if key == name.lower():
                return name
    return text


def unit_dimension(unit: str) -> str | None:
    """The dimension of a unit (``"velocity"`` ...), or None when it is not known."""
    name = normalise_unit(unit)
    return next((d for d, table in UNITS.items() if name in table), None)


def unit_factor(unit: str, dimension: str, where: str) -> float:
    """Factor converting ``unit`` to the internal unit of ``dimension``; CaseError if it cannot.

    Parameters
    ----------
    unit : unit name as written (e.g. ``"mm/s"``, ``"MM/SEC"``)
    dimension : ``"time"``, ``"angle"``, ``"velocity"``, ``"length"`` or ``"acceleration"``
    where : prefix for the error message (file, run and field)
    """
    name = normalise_unit(unit)
    table = UNITS[dimension]
    if name in table:
        return table[name]
    other = unit_dimension(name)
    if other is not None:
        raise CaseError(f"{where}: unit {unit!r} is {ARTICLE[other]} {other} unit; expected "
                        f"{ARTICLE[dimension]} {dimension} unit, one of {', '.join(table)}")
    raise CaseError(f"{where}: unknown unit {unit!r}; expected {ARTICLE[dimension]} "
                    f"{dimension} unit, one of {', '.join(table)}")


@dataclass(frozen=True)
class Series:
    """The columns of a series file.

    Attributes
    ----------
    columns : {name: values}, raw (no unit applied)
    units : {name: unit} where the file states one
    notes : how the file was read
    duplicates : {name: [column positions, 1-based]} of names the header repeats
    """

    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    duplicates: dict[str, list[int]] = field(default_factory=dict)


# ----------------------------------------------------------------------------- CSV

_HEADER_UNIT = re.compile(r"^(?P<name>.*?)\s*(?:\[(?P<b>[^\]]*)\]|\((?P<p>[^)]*)\))\s*$")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _split_header(name: str) -> tuple[str, str | None]:
    m = _HEADER_UNIT.match(name.strip())
    if not m:
        return name.strip(), None
    unit = (m.group("b") if m.group("b") is not None else m.group("p")).strip()
    return m.group("name").strip(), unit or None


def _decode(raw: bytes, where: str) -> tuple[str, list[str]]:
    try:
        return raw.decode("utf-8-sig"), []
    except UnicodeDecodeError as exc:
        try:  # a Windows export: the degree sign and micro sign of cp1252
            return raw.decode("cp1252"), ["read as cp1252 text (not UTF-8)"]
        except UnicodeDecodeError:
            raise CaseError(f"{where}: the file is not UTF-8 text: byte "
                            f"0x{exc.object[exc.start]:02x} at offset {exc.start}") from None


def _delimiter(lines: list[str]) -> str:
    """The delimiter that splits every sampled line into the same number (> 1) of fields."""
    best, best_n = ",", 0
    for d in (",", ";", "\t"):
        counts = {len(next(csv.reader([ln], delimiter=d))) for ln in lines}
        if len(counts) == 1 and (n := counts.pop()) > 1 and n > best_n:
            best, best_n = d, n
    return best


def _timestamps(values: list[str]) -> np.ndarray | None:
    """Seconds from the first of ISO-8601 timestamps, or None when they are not."""
    try:
        t = np.array([np.datetime64(v.strip().replace(" ", "T", 1).rstrip("Z")) for v in values])
    except ValueError:
        return None
    return (t - t[0]) / np.timedelta64(1, "ns") * 1e-9


def read_csv(path: Path, where: str) -> Series:
    """A CSV series: ',', ';' or tab delimited, decimal point or comma, an optional units row
    under the header or units in the header (``name [unit]``), a trailing delimiter, the
    ``# `` header of numpy.savetxt, UTF-8 or cp1252, ISO timestamps."""
    text, notes = _decode(path.read_bytes(), where)
    raw_lines = [ln for ln in text.splitlines()]
    comments = [ln for ln in raw_lines if ln.lstrip().startswith("#")]
    lines = [ln for ln in raw_lines if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise CaseError(f"{where}: the file is empty (expected a header line and rows)")
    sample = lines[:6]
    d = _delimiter(sample)
    rows = [next(csv.reader([ln], delimiter=d)) for ln in lines]
    if all(r and r[-1].strip() == "" for r in rows):  # a trailing delimiter on every line
        rows = [r[:-1] for r in rows]
        notes.append("a trailing delimiter dropped")
    if d != ",":
        notes.append({";": "semicolon", "\t": "tab"}[d] + "-delimited")
    header = [h.strip() for h in rows[0]]
    body = rows[1:]
    if all(_is_number(h.replace(",", ".")) for h in header):
        # numpy.savetxt writes its header as a "# " comment: take the last comment line
        # that splits like the data
        named = [c.lstrip()[1:].strip() for c in comments]
        named = [next(csv.reader([c], delimiter=d)) for c in named if c]
        fits = [c for c in named if len([x for x in c if x.strip()]) == len(header)]
        if not fits:
            raise CaseError(f"{where}: the first line has no column names; expected a header "
                            f"line such as 'time,gust_angle,tip_velocity'")
        header, body = [h.strip() for h in fits[-1] if h.strip()], rows
        notes.append("column names from the '# ' header comment (numpy.savetxt)")
    if not body:
        raise CaseError(f"{where}: the file has a header but no data rows")
    split = [_split_header(h) for h in header]
    names = [s[0] for s in split]
    units = {s[0]: s[1] for s in split if s[1]}
    if units:
        notes.append("units from the header (name [unit])")
    first = [v.strip() for v in body[0]]
    if len(first) == len(names) and any(v and not _is_number(v.replace(",", "."))
                                        for v in first) and \
            all(v == "" or unit_dimension(v.strip("[]()")) is not None for v in first):
        units.update({n: v.strip("[]()") for n, v in zip(names, first) if v})
        body = body[1:]
        notes.append("units from the row under the header")
    decimal_comma = d != "," and any("," in v for v in body[0])
    if decimal_comma:
        notes.append("decimal comma")
    n = len(names)
    columns: dict[str, np.ndarray] = {}
    duplicates = {name for name in names if names.count(name) > 1}
    values = np.empty((len(body), n))
    stamps: dict[int, list[str]] = {}
    for i, row in enumerate(body):
        if len(row) != n:
            raise CaseError(f"{where}: data line {i + 1} has {len(row)} values; the header "
                            f"has {n} columns ({_dialect_hint(d, row)})")
        for j, v in enumerate(row):
            s = v.strip().replace(",", ".") if decimal_comma else v.strip()
            try:
                values[i, j] = float(s)
            except ValueError:
                if i == 0 or j in stamps:
                    stamps.setdefault(j, []).append(v)
                    values[i, j] = np.nan
                    continue
                raise CaseError(f"{where}: data line {i + 1} holds a value that is not a "
                                f"number: {v!r} in column {names[j]!r} "
                                f"({_dialect_hint(d, row)})") from None
    for j, texts in stamps.items():
        seconds = _timestamps(texts) if len(texts) == len(body) else None
        if seconds is None:
            bad = texts[0]
            raise CaseError(f"{where}: column {names[j]!r} holds a value that is neither a "
                            f"number nor an ISO-8601 timestamp: {bad!r}")
        values[:, j] = seconds
        notes.append(f"column {names[j]!r}: ISO timestamps, in s from the first")
    for j, name in enumerate(names):
        if name not in duplicates:
            columns[name] = values[:, j]
    dup = {name: [j + 1 for j, x in enumerate(names) if x == name] for name in duplicates}
    return Series(columns, units, notes=tuple(notes), duplicates=dup)


def _dialect_hint(d: str, row: list[str]) -> str:
    joined = d.join(row)
    if d == "," and ";" in joined:
        return "the file looks semicolon-delimited with a decimal comma: check the export"
    return f"read as {'comma' if d == ',' else 'semicolon' if d == ';' else 'tab'}-delimited"


# ----------------------------------------------------------------------------- NetCDF

def read_netcdf(path: Path, where: str) -> Series:
    """A NetCDF 4 (HDF5) or NetCDF 3 classic file: its one-dimensional variables."""
    import xarray as xr

    head = path.read_bytes()[:4]
    engine, notes = "h5netcdf", []
    if head[:3] == b"CDF":  # NetCDF 3 classic or 64-bit offset: scipy's reader
        engine, notes = "scipy", ["NetCDF 3 (classic) file"]
    try:
        ds = xr.open_dataset(path, engine=engine)
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad file
        raise CaseError(f"{where}: cannot read the NetCDF file: {exc}") from None
    with ds:
        columns, units = {}, {}
        for name in list(ds.variables):
            var = ds[name]
            if var.ndim != 1:
                continue
            columns[str(name)] = np.asarray(var.values, dtype=float)
            if var.attrs.get("units") is not None:
                units[str(name)] = str(var.attrs["units"])
    return Series(columns, units, notes=tuple(notes))


# ----------------------------------------------------------------------------- UFF-58

#: UFF-58 function types and abscissa data types that are a time response.
UFF_TIME_FUNCTION = 1
UFF_FUNCTIONS = {0: "general or unknown", 1: "time response", 2: "auto spectrum",
                 3: "cross spectrum", 4: "frequency response function", 5: "transmissibility",
                 6: "coherence", 7: "auto correlation", 8: "cross correlation",
                 9: "power spectral density", 12: "spectrum"}
UFF_TIME_ABSCISSA = (0, 17)  # unknown, time


@dataclass(frozen=True)
class UffSet:
    """One dataset 58 of a universal file, with what selects it."""

    index: int
    id1: str
    id2: str
    node: int
    direction: int
    x: np.ndarray
    data: np.ndarray
    unit: str

    def label(self) -> str:
        return (f"dataset {self.index + 1} (id1 {self.id1!r}, node {self.node}, direction "
                f"{self.direction}, id2 {self.id2!r})")


def _truncated(path: Path) -> bool:
    tail = path.read_bytes()[-256:].rstrip()
    return not tail.endswith(b"-1")


def read_uff(path: Path, where: str) -> list[UffSet]:
    """The datasets 58 of a universal file (every one a time response)."""
    try:
        import pyuff
    except ImportError:
        raise CaseError(f"{where}: reading UFF-58 files needs the optional package pyuff "
                        f"(pip install 'aeroplate[uff]')") from None
    if _truncated(path):
        raise CaseError(f"{where}: the universal file is truncated: its last dataset has no "
                        f"closing '-1' line (a copy cut short?)")
    import warnings
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:  # noqa: BLE001
        raise CaseError(f"{where}: cannot read the UFF file: {exc}") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    out = []
    for k, s in enumerate(sets):
        if s.get("type") != 58:
            continue
        func = int(s.get("func_type", 0) or 0)
        absc = int(s.get("abscissa_spec_data_type", 0) or 0)
        data = np.asarray(s["data"])
        if func not in (0, UFF_TIME_FUNCTION) or absc not in UFF_TIME_ABSCISSA or \
                np.iscomplexobj(data):
            what = UFF_FUNCTIONS.get(func, f"function type {func}")
            raise CaseError(f"{where}: dataset {k + 1} (id1 {str(s.get('id1', '')).strip()!r}) "
                            f"holds a {what} (function type {func}, abscissa data type "
                            f"{absc}{', complex data' if np.iscomplexobj(data) else ''}); a "
                            f"campaign reads time responses only (function type 1, abscissa "
                            f"type 17)")
        out.append(UffSet(k, str(s.get("id1", "")).strip(), str(s.get("id2", "")).strip(),
                          int(s.get("rsp_node", 0) or 0), int(s.get("rsp_dir", 0) or 0),
                          np.asarray(s["x"], dtype=float), data.astype(float),
                          str(s.get("ordinate_axis_units_lab", "")).strip()))
    if not out:
        raise CaseError(f"{where}: no UFF dataset 58 (function at nodal DOF) in the file")
    return out


def select_uff(sets: list[UffSet], column: str, selectors: Mapping[str, Any],
               where: str, channel: str) -> UffSet:
    """The one dataset of a channel: id1 = ``column`` and the selectors given
    (``uff_node``, ``uff_direction``, ``uff_id2``); refused when none or several match."""
    match = [s for s in sets if s.id1 == column]
    if selectors.get("uff_node") is not None:
        match = [s for s in match if s.node == int(selectors["uff_node"])]
    if selectors.get("uff_direction") is not None:
        match = [s for s in match if s.direction == int(selectors["uff_direction"])]
    if selectors.get("uff_id2") is not None:
        match = [s for s in match if s.id2 == str(selectors["uff_id2"])]
    if not match:
        have = "; ".join(s.label() for s in sets)
        raise CaseError(f"{where}: channel {channel!r} (id1 {column!r}"
                        f"{_selectors_text(selectors)}) is not in the file; it holds {have}")
    if len(match) > 1:
        raise CaseError(f"{where}: channel {channel!r}: {len(match)} datasets match id1 "
                        f"{column!r}{_selectors_text(selectors)}: "
                        f"{'; '.join(s.label() for s in match)}; select one with "
                        f"channels.{channel}.uff_node, uff_direction or uff_id2")
    return match[0]


def _selectors_text(selectors: Mapping[str, Any]) -> str:
    given = [f"{k[4:]} {v!r}" for k, v in selectors.items() if v is not None]
    return f", {', '.join(given)}" if given else ""


# ----------------------------------------------------------------------------- time

def time_resolution(t: np.ndarray) -> float:
    """The resolution a time column was written with (s): the 99th percentile of its
    intervals' departures from their median, so that one gap does not count.  A column
    rounded to 6 decimals gives 1e-6 s, one of epoch seconds the float64 spacing there
    (2.4e-7 s in 2026), a column of exact multiples 0."""
    d = np.diff(np.asarray(t, dtype=float))
    return float(np.percentile(np.abs(d - np.median(d)), 99))
