"""The sweep specification (SPEC.toml): the analysis, its axes, the case and the settings.

A specification names one analysis and the axes it is swept over; every
point of the sweep is one combination of axis values (the Cartesian product,
in the order the axes are written)::

    analysis = "static"              # static, stability, flutter, simulate,
                                     # frequency-response, lco-map
    [axes]
    U = "10:20:5"                    # m/s: start:stop:step (stop included on the grid)
    alpha0_deg = [0.0, 1.0]          # or a list
    "modes.n_inplane" = {start = 5, stop = 10, step = 5}   # a case field

    [case]                           # the base case: a file and/or inline overrides
    path = "wing.toml"               # relative to the spec file
    lattice = {load_point = "quarter-chord"}

    [variants]                       # optional: named case variants, one axis "variant"
    reference = {}
    poisson_0_40 = {material = {poisson_ratio = 0.40}}

    [settings]                       # the analysis settings (see ANALYSES)
    aero = "rom"

Several sweeps over the same case and variants go in one file as
``[studies.NAME]`` tables, each with its own ``analysis``, ``axes`` and
``settings`` (:class:`StudySet`); the store then has one group per study.

Axis names are ``U`` (airspeed, m/s), ``alpha0_deg``, the gust parameters
``gust.frequency_hz`` and ``gust.amplitude_deg``, and case fields written
``section.key`` (``modes.n_inplane``, ``lattice.load_point``, ...).  Which
axes an analysis takes, its settings and its outputs are in
:data:`aeroplate.sweeps.analyses.ANALYSES`.  A point parameter that is not an
axis is taken from ``[settings]`` (``U = 20.0``) or its default.

Everything is checked by :func:`load_spec` before anything runs: a bad key,
value or axis raises :class:`~aeroplate.errors.CaseError` naming it, the value
received and what was expected, and every case variant (each combination of
the case-field axes and ``[variants]``) is built as a :class:`~aeroplate.Case`
so that a bad variant is refused up front.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import inputs
from ..case import Case
from ..errors import CaseError
from .analyses import ANALYSES, POINT_PARAMETERS, AnalysisKind

TOP_KEYS = ("analysis", "axes", "case", "variants", "settings", "description", "studies")
STUDY_KEYS = ("analysis", "axes", "settings", "description")
MAX_SPEC_BYTES = 1_000_000
#: Most points in one sweep (each is at least one model solve).
MAX_POINTS = 1_000_000
VARIANT_AXIS = "variant"


@dataclass(frozen=True)
class Axis:
    """One sweep axis.

    Attributes
    ----------
    name : the axis name as written (``U``, ``alpha0_deg``, ``modes.n_inplane``, ``variant``)
    values : the values, in order (floats, or the case field's type)
    kind : ``"point"`` (U, alpha0, gust: a point parameter), ``"case"`` (a case field)
        or ``"variant"`` (the names of ``[variants]``)
    units : the units of the values ("" when none)
    """

    name: str
    values: tuple
    kind: str
    units: str = ""

    @property
    def size(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification (see the module docstring for the format).

    Attributes
    ----------
    analysis : the analysis name (``"flutter"`` or ``"stability"``, ...)
    axes : the axes, in order; the sweep is their Cartesian product
    case : the base case
    variants : {name: case TOML} of ``[variants]`` (empty when none)
    settings : the analysis settings, defaults filled in (a frozen tuple of items)
    text : the specification's TOML text, as read
    source : where it came from (a path or ``"<string>"``)
    """

    analysis: str
    axes: tuple[Axis, ...]
    case: Case
    variants: tuple[tuple[str, str], ...]
    settings: tuple[tuple[str, Any], ...]
    text: str
    source: str = "<string>"

    @property
    def kind(self) -> AnalysisKind:
        return ANALYSES[self.analysis]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.size for a in self.axes)

    @property
    def n_points(self) -> int:
        return int(math.prod(self.shape))

    def settings_dict(self) -> dict[str, Any]:
        return copy.deepcopy(dict(self.settings))

    def points(self):
        """Every point as (index tuple, {axis name: value}), in C order of the axes."""
        ranges = [range(a.size) for a in self.axes]
        for idx in itertools.product(*ranges):
            yield idx, {a.name: a.values[i] for a, i in zip(self.axes, idx)}

    def case_toml(self, values: dict[str, Any]) -> str:
        """The case TOML of a point (its case-field and variant axis values applied)."""
        return _variant_case(self, values).to_toml()

    def parameters(self, values: dict[str, Any]) -> dict[str, float]:
        """The point parameters (U, alpha0_deg, gust.*) of a point: axis, setting or default."""
        st = dict(self.settings)
        out = {}
        for name in self.kind.parameters:
            out[name] = values.get(name, st.get(name, POINT_PARAMETERS[name].default))
        return out


@dataclass(frozen=True)
class StudySet:
    """Several sweeps sharing one base case and ``[variants]``: ``[studies.NAME]`` tables.

    Each study is a :class:`SweepSpec` of its own analysis, axes and settings; the
    store holds one zarr group per study (``xarray.open_zarr(STORE, group=NAME)``).

    Attributes
    ----------
    studies : (name, SweepSpec) in the order written
    text, source : the specification's TOML text and where it came from
    """

    studies: tuple[tuple[str, SweepSpec], ...]
    text: str
    source: str = "<string>"

    @property
    def n_points(self) -> int:
        return sum(sp.n_points for _, sp in self.studies)


def _show(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _suggest(key: str, valid) -> str:
    close = difflib.get_close_matches(str(key), list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else \
        f"; expected one of {', '.join(map(repr, valid))}"


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _case_dict(case: Case, governed: bool = False) -> dict:
    """The case as its file reads; ``governed`` adds the fields its ``[model] choices``
    give (not written in the file, but fields an axis may sweep)."""
    data = tomllib.loads(case.to_toml())
    if governed:
        from ..case import CHOICE_SETS
        full = case.to_dict()
        for path in CHOICE_SETS[case.model.choices]:
            section, key = path.split(".")
            data.setdefault(section, {})[key] = full[section][key]
    return data


def _variant_case(spec: SweepSpec, values: dict[str, Any]) -> Case:
    data = _case_dict(spec.case)
    variants = dict(spec.variants)
    if VARIANT_AXIS in values:
        data = _case_dict(Case.from_toml_string(variants[values[VARIANT_AXIS]]))
    for a in spec.axes:
        if a.kind == "case":
            section, key = a.name.split(".", 1)
            data = _merge(data, {section: {key: values[a.name]}})
    return Case.from_dict(data)


# -- axes ---------------------------------------------------------------------------------

def _grid(name: str, value: Any, positive: bool, each) -> list:
    where = f"axes.{name}"
    if isinstance(value, str):
        return [float(v) for v in inputs.parse_range(value, where, positive, each=each)]
    if isinstance(value, dict):
        keys = ("start", "stop", "step")
        extra = [k for k in value if k not in keys]
        if extra or any(k not in value for k in keys):
            raise CaseError(f"{where} as a table must have exactly the keys start, stop, step; "
                            f"got {_show(value)}")
        parts = []
        for k in keys:
            v = value[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise CaseError(f"{where}.{k} must be a finite number; got {_show(v)}")
            parts.append(repr(float(v)))
        return [float(v) for v in inputs.parse_range(":".join(parts), where, positive,
                                                         each=each)]
    if isinstance(value, list):
        if not value:
            raise CaseError(f"{where} must be a non-empty list, a 'start:stop:step' string or "
                            f"a {{start, stop, step}} table; got []")
        return list(value)
    raise CaseError(f"{where} must be a list, a 'start:stop:step' string or a "
                    f"{{start, stop, step}} table; got {_show(value)}")


GRID_KEYS = frozenset(("start", "stop", "step"))


def _dotted_axes(table: dict) -> dict:
    """[axes] with dotted keys written unquoted read as written: TOML makes
    ``gust.frequency_hz = [...]`` the table {gust: {frequency_hz: [...]}}, which is the
    axis "gust.frequency_hz" (a {start, stop, step} table stays one axis's grid)."""
    out: dict = {}

    def put(name, value):
        if name in out:  # "gust.frequency_hz" = [...] and gust.frequency_hz = [...] together
            raise CaseError(f"axes.{name} is given twice (quoted and unquoted); give it once")
        out[name] = value

    for name, value in table.items():
        if isinstance(value, dict) and value and name not in POINT_PARAMETERS and \
                not set(value) & GRID_KEYS:
            for key, inner in value.items():
                put(f"{name}.{key}", inner)
        else:
            put(name, value)
    return out


def _point_axis(name: str, value: Any) -> Axis:
    p = POINT_PARAMETERS[name]
    check = p.check
    values = _grid(name, value, p.positive, check)
    out = []
    for i, v in enumerate(values):
        out.append(check(v, f"axes.{name}[{i}]"))
    return Axis(name, tuple(out), "point", p.units)


def _case_axis(name: str, value: Any, base: Case) -> Axis:
    section, _, key = name.partition(".")
    data = _case_dict(base, governed=True)
    if section not in data or not key:
        raise CaseError(f"axes.{name}: unknown axis; axes are U, alpha0_deg, gust.frequency_hz, "
                        f"gust.amplitude_deg, or a case field written section.key with a "
                        f"section among {', '.join(data)}")
    current = data[section].get(key, None)
    if key not in data[section]:
        raise CaseError(f"axes.{name}: unknown case field {section}.{key}"
                        f"{_suggest(key, list(data[section]))}")
    if isinstance(current, dict):
        raise CaseError(f"axes.{name}: {section}.{key} is a table, not a field that can be "
                        f"swept")
    numeric = isinstance(current, (int, float)) and not isinstance(current, bool)
    values = _grid(name, value, False, None) if numeric or isinstance(value, list) else None
    if values is None:
        hint = (" (a 'start:stop:step' range is for a numeric field; this one is "
                f"{current!r} in the base case: list the values)" if isinstance(value, str)
                else "")
        raise CaseError(f"axes.{name} must be a list of values for {section}.{key}{hint}; "
                        f"got {_show(value)}")
    kinds = {type(v) for v in values}
    if len(kinds) > 1 and not kinds <= {int, float}:
        raise CaseError(f"axes.{name} must hold values of one type; got {_show(value)}")
    if isinstance(current, int) and not isinstance(current, bool):
        fixed = []
        for i, v in enumerate(values):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            fixed.append(v)
        values = fixed
    if isinstance(current, float):  # [1, 2] of a float field is [1.0, 2.0]: one coordinate
        values = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v  # type
                  for v in values]                                                  # and key
    if any(isinstance(v, (list, dict)) for v in values):
        raise CaseError(f"axes.{name} must hold scalar values; got {_show(value)}")
    from ..case import FIELD_RANGES
    field = FIELD_RANGES.get(name)
    return Axis(name, tuple(values), "case", field.unit if field is not None else "")


def _unique(axis: Axis) -> None:
    seen = set()
    for v in axis.values:
        if v in seen:
            raise CaseError(f"axes.{axis.name} has the value {v!r} twice; an axis lists each "
                            f"value once")
        seen.add(v)


# -- the specification ------------------------------------------------------------------

def _base_case(table: Any, base_dir: Path | None) -> Case:
    if not isinstance(table, dict):
        raise CaseError(f"[case] must be a table (a path and/or section overrides); got "
                        f"{_show(table)}")
    table = dict(table)
    path = table.pop("path", None)
    if path is not None:
        if not isinstance(path, str) or not path:
            raise CaseError(f"case.path must be the path of a case file; got {_show(path)}")
        p = Path(path)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        case = Case.from_toml(p)
    else:
        case = Case.default()
    if not table:
        return case
    try:
        return Case.from_dict(_merge(_case_dict(case), table))
    except CaseError as exc:
        raise CaseError(f"[case]: {exc}") from None


def _check_description(table: dict, where: str) -> None:
    if "description" in table and not isinstance(table["description"], str):
        raise CaseError(f"{where} must be a text; got {_show(table['description'])}")


def _variants(table: Any, base: Case) -> tuple[tuple[str, str], ...]:
    if not isinstance(table, dict) or not table:
        raise CaseError(f"[variants] must be a non-empty table of name = {{overrides}}; got "
                        f"{_show(table)}")
    out = []
    for name, over in table.items():
        if not _BARE_NAME(name):  # a coordinate value: "" or "a b" would be unselectable
            raise CaseError(f"variants: a variant name must be letters, digits, _ or -; got "
                            f"{name!r}")
        if not isinstance(over, dict):
            raise CaseError(f"variants.{name} must be a table of case overrides, e.g. "
                            f"{{modes = {{n_inplane = 5}}}}; got {_show(over)}")
        try:
            case = Case.from_dict(_merge(_case_dict(base), over))
        except CaseError as exc:
            raise CaseError(f"variants.{name}: {exc}") from None
        out.append((str(name), case.to_toml()))
    return tuple(out)


def parse_spec(text: str, source: str = "<string>", base_dir: str | Path | None = None,
               ) -> "SweepSpec | StudySet":
    """Parse and validate a specification's TOML text (see the module docstring).

    Parameters
    ----------
    text : the TOML text
    source : its name in messages (a path)
    base_dir : the directory relative case paths are resolved against

    Raises
    ------
    CaseError
        Naming the key, the value received and what was expected, for a bad
        analysis, axis, setting or case variant (every variant is checked).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{source} is not valid TOML: {exc}") from None
    try:
        return _from_dict(data, text, source, None if base_dir is None else Path(base_dir))
    except CaseError as exc:
        if source == "<string>":
            raise
        raise CaseError(f"{source}: {exc}") from None


def _from_dict(data: dict, text: str, source: str, base_dir: Path | None,
               ) -> "SweepSpec | StudySet":
    for key in data:
        if key not in TOP_KEYS:
            raise CaseError(f"unknown key {key!r} in the sweep spec{_suggest(key, TOP_KEYS)}")
    _check_description(data, "description")
    if "studies" in data:
        return _studies(data, text, source, base_dir)
    if "analysis" not in data:
        raise CaseError(f"the sweep spec must name its analysis: analysis = one of "
                        f"{', '.join(map(repr, ANALYSES))}")
    analysis = data["analysis"]
    if not isinstance(analysis, str) or analysis not in ANALYSES:  # a list is unhashable
        raise CaseError(f"analysis must be one of {', '.join(map(repr, ANALYSES))}; got "
                        f"{_show(analysis)}")
    kind = ANALYSES[analysis]
    base = _base_case(data.get("case", {}), base_dir)
    variants = _variants(data["variants"], base) if "variants" in data else ()
    axes_table = data.get("axes", {})
    if not isinstance(axes_table, dict):
        raise CaseError(f"[axes] must be a table of axis = values; got {_show(axes_table)}")
    axes_table = _dotted_axes(axes_table)
    if not axes_table and not variants:
        raise CaseError("the sweep spec has no [axes] (and no [variants]): nothing to sweep")
    axes = []
    for name, value in axes_table.items():
        if name == VARIANT_AXIS:
            raise CaseError("axes.variant: the variant axis is made from [variants], not "
                            "written in [axes]")
        if name in POINT_PARAMETERS:
            if name not in kind.parameters:
                raise CaseError(f"axes.{name}: analysis {analysis!r} does not take {name} as an "
                                f"axis; its point axes are "
                                f"{', '.join(kind.parameters) or 'none'} and case fields")
            axis = _point_axis(name, value)
        elif name in ("speed", "alpha0", "frequency_hz", "amplitude_deg", "gust_frequency_hz"):
            raise CaseError(f"axes.{name}: unknown axis"
                            f"{_suggest(name, list(POINT_PARAMETERS))}")
        else:
            axis = _case_axis(name, value, base)
        _unique(axis)
        axes.append(axis)
    if variants:
        axes.insert(0, Axis(VARIANT_AXIS, tuple(n for n, _ in variants), "variant"))
    settings = kind.check_settings(data.get("settings", {}))
    _check_applies(analysis, axes_table, data.get("settings", {}), settings)
    _check_unused_axes(axes_table, settings)
    _check_inplane_axis(axes_table, base, variants)
    _check_variants_against_axes(data.get("variants", {}), axes_table)
    spec = SweepSpec(analysis, tuple(axes), base, variants, tuple(settings.items()), text, source)
    if spec.n_points > MAX_POINTS:
        raise CaseError(f"the sweep has {spec.n_points} points ({' x '.join(map(str, spec.shape))}"
                        f"); at most {MAX_POINTS}")
    for name in kind.parameters:  # a parameter that is neither an axis nor set: its default
        if name in settings and name in axes_table:
            raise CaseError(f"settings.{name} and axes.{name} are both given; give one")
        if name not in settings and name not in axes_table and \
                POINT_PARAMETERS[name].default is None:
            raise CaseError(f"analysis {analysis!r} needs {name}: give it as an axis "
                            f"(axes.{name} = ...) or a setting (settings.{name} = ...)")
    _check_case_variants(spec)
    return spec


# what each gust parameter applies to (the others leave the points unchanged)
_GUST_APPLIES = {"gust.frequency_hz": ("harmonic",), "gust.amplitude_deg": ("harmonic", "sweep"),
                 "gust.f_start_hz": ("sweep",), "gust.f_end_hz": ("sweep",),
                 "gust.sweep_duration": ("sweep",)}


def _check_applies(analysis: str, axes_table: dict, raw: Any, settings: dict) -> None:
    """Refuse an axis or setting that would leave every point the same, and a steady
    window (transient_s) that leaves nothing of the run."""
    if analysis != "simulate":
        return
    given = set()
    if isinstance(raw, dict):
        given = {k for k in raw if k.startswith("gust.")}
        if isinstance(raw.get("gust"), dict):
            given |= {f"gust.{k}" for k in raw["gust"]}
    kind = settings["gust.kind"]
    for name, kinds in _GUST_APPLIES.items():
        if kind in kinds:
            continue
        where = f"axes.{name}" if name in axes_table else \
            f"settings.{name}" if name in given else None
        if where is not None:
            raise CaseError(f"{where} applies to gust.kind {' or '.join(map(repr, kinds))}; "
                            f"settings.gust.kind is {kind!r}, so every point would be the "
                            f"same (remove it, or set the gust kind)")
    transient = settings.get("transient_s")
    if transient is not None and transient >= settings["duration"]:
        raise CaseError(f"settings.transient_s must be shorter than settings.duration "
                        f"({settings['duration']:g} s): the response after it is what is "
                        f"measured; got {transient:g}")


# case fields a setting leaves unused: (setting, its value, what the fields are, the fields)
_UNUSED_BY = (("aero", "full", "the ROM aerodynamics", ("rom.",)),
              ("nonlinear", False, "the von Karman condensation",
               ("modes.n_inplane", "modes.condensation")))


def _check_unused_axes(axes_table: dict, settings: dict) -> None:
    """Refuse a case-field axis that the settings leave unused, every point the same: a rom.*
    axis with the full-order aerodynamics, an in-plane condensation axis of a linear run."""
    for key, value, what, fields in _UNUSED_BY:
        if key not in settings or settings[key] != value:
            continue
        for name in axes_table:
            if any(name == f or f.endswith(".") and name.startswith(f) for f in fields):
                shown = "true" if value is True else "false" if value is False else f'"{value}"'
                raise CaseError(f"axes.{name} applies to {what}; settings.{key} is {shown}, "
                                f"which does not use it, so every point would be the same "
                                f"(remove the axis, or change settings.{key})")


def _check_inplane_axis(axes_table: dict, base: Case, variants) -> None:
    """Refuse a modes.n_inplane axis where every case condenses with the full in-plane
    stiffness (modes.condensation = "full" uses no in-plane modes): every point the same."""
    if "modes.n_inplane" not in axes_table or "modes.condensation" in axes_table:
        return
    cases = [Case.from_toml_string(t) for _, t in variants] or [base]
    if all(c.modes.condensation == "full" for c in cases):
        raise CaseError('axes.modes.n_inplane applies to modes.condensation = "inplane-modes"; '
                        'the case has modes.condensation = "full" (the full in-plane '
                        'stiffness, no in-plane modes), so every point would be the same '
                        '(remove the axis, or sweep modes.condensation too)')


def _check_variants_against_axes(variants: Any, axes_table: dict) -> None:
    """Refuse a [variants] override of a case field that is also an axis (one would win)."""
    if not isinstance(variants, dict):
        return
    for vname, over in variants.items():
        if not isinstance(over, dict):
            continue
        for section, fields in over.items():
            for key in (fields if isinstance(fields, dict) else {}):
                field = f"{section}.{key}"
                if field in axes_table:
                    raise CaseError(f"variants.{vname} sets {field}, which is also an axis "
                                    f"(axes.{field}); give it in one place")


def _studies(data: dict, text: str, source: str, base_dir: Path | None) -> StudySet:
    studies = data["studies"]
    for key in ("analysis", "axes", "settings"):
        if key in data:
            raise CaseError(f"a spec with [studies] gives {key} inside each study "
                            f"([studies.NAME.{key}]), not at the top level")
    if not isinstance(studies, dict) or not studies:
        raise CaseError(f"[studies] must be a non-empty table of [studies.NAME] tables; got "
                        f"{_show(studies)}")
    out = []
    for name, body in studies.items():
        if not isinstance(body, dict):
            raise CaseError(f"studies.{name} must be a table (analysis, axes, settings); got "
                            f"{_show(body)}")
        if not _BARE_NAME(name):
            raise CaseError(f"studies.{name}: a study name must be letters, digits, _ or -; "
                            f"got {name!r}")
        _check_description(body, f"studies.{name}.description")
        for key in body:
            if key not in STUDY_KEYS:
                raise CaseError(f"unknown key studies.{name}.{key}{_suggest(key, STUDY_KEYS)}")
        sub = {k: v for k, v in data.items() if k in ("case", "variants")} | body
        try:
            out.append((str(name), _from_dict(sub, text, source, base_dir)))
        except CaseError as exc:
            raise CaseError(f"studies.{name}: {exc}") from None
    total = sum(sp.n_points for _, sp in out)
    if total > MAX_POINTS:
        raise CaseError(f"the studies have {total} points together "
                        f"({' + '.join(str(sp.n_points) for _, sp in out)}); at most {MAX_POINTS}")
    return StudySet(tuple(out), text, source)


def _BARE_NAME(name: str) -> bool:
    return bool(name) and all(ch.isalnum() or ch in "_-" for ch in name)


def _check_case_variants(spec: SweepSpec) -> None:
    """Build every combination of the case axes (and variants) as a Case, up front, and
    check the run durations of the settings against each one's time step."""
    case_axes = [a for a in spec.axes if a.kind in ("case", "variant")]
    for combo in itertools.product(*(a.values for a in case_axes)):
        values = {a.name: v for a, v in zip(case_axes, combo)}
        shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
        try:
            case = _variant_case(spec, values)
        except CaseError as exc:
            raise CaseError(f"case variant {shown}: {exc}") from None
        _check_durations(spec, case, f" (case variant {shown})" if shown else "")


# the settings of an analysis that are run durations, each of at least one time step
_RUN_DURATIONS = {"simulate": ("duration",), "frequency-response": ("duration", "first_duration")}


def _check_durations(spec: SweepSpec, case: Case, where: str) -> None:
    """A run duration shorter than one time step dt = dx / U at the sweep's lowest speed
    (dx = c / km of the case's lattice) would fail every such point: refused up front."""
    from ..conventions import n_steps
    st = dict(spec.settings)
    names = [n for n in _RUN_DURATIONS.get(spec.analysis, ()) if st.get(n)]
    if not names:
        return
    speeds = next((a.values for a in spec.axes if a.name == "U"), None)
    u = min(speeds) if speeds is not None else spec.parameters({})["U"]
    dt = case.geometry.root_chord / case.lattice.chordwise_elements / u
    for n in names:
        try:
            n_steps(st[n], dt)  # the march's own rule
        except CaseError:
            raise CaseError(f"settings.{n} must cover at least one time step: dt = dx / U = "
                            f"{dt:.3g} s at U = {u:g} m/s{where}; got {st[n]:g} s") from None


def load_spec(spec: "SweepSpec | StudySet | str | Path") -> "SweepSpec | StudySet":
    """A SweepSpec (or a StudySet, for ``[studies]``) from a spec object (returned as
    is), a path to SPEC.toml, or its text.

    A string that names an existing file, or ends in ``.toml``, is read as a path;
    any other string is the TOML text itself.
    """
    if isinstance(spec, (SweepSpec, StudySet)):
        return spec
    if isinstance(spec, Path) or (isinstance(spec, str) and "\n" not in spec
                                  and (spec.endswith(".toml") or Path(spec).is_file())):
        p = Path(spec)
        try:
            raw = p.read_bytes()[:MAX_SPEC_BYTES + 1]
        except OSError as exc:
            raise CaseError(f"cannot read sweep spec {str(p)!r}: "
                            f"{exc.strerror or type(exc).__name__}") from None
        if len(raw) > MAX_SPEC_BYTES:
            raise CaseError(f"sweep spec {str(p)!r} is larger than {MAX_SPEC_BYTES} bytes")
        try:
            text = raw.decode("utf-8-sig")  # a byte-order mark (some Windows editors) dropped
        except UnicodeDecodeError:
            raise CaseError(f"sweep spec {str(p)!r} is not UTF-8 text") from None
        return parse_spec(text, f"sweep spec {str(p)!r}", p.parent)
    if isinstance(spec, str):
        return parse_spec(spec)
    raise CaseError(f"a sweep spec must be a SweepSpec, a path or TOML text; got "
                    f"{type(spec).__name__}")


def axis_coordinate(axis: Axis) -> np.ndarray:
    """The axis values as a coordinate array (float, int, bool or str)."""
    vals = list(axis.values)
    if all(isinstance(v, bool) for v in vals):
        return np.array(vals, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return np.array(vals, dtype=np.int64)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return np.array(vals, dtype=float)
    return np.array([str(v) for v in vals], dtype=object)
