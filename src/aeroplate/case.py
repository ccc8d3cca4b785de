"""The case description: geometry, material, grids and settings (validated, frozen).

A :class:`Case` is a set of frozen sections.  ``Case.default()`` is the Duke
delta-wing wind-tunnel model of ``docs/reference-case.md``;
``Case.from_toml(path)`` reads a case file and ``case.to_toml()`` writes one,
which reads back to an equal case.  Every value is checked when the case is
made, against the plausible range in :data:`FIELD_RANGES` (each with its
reason) or the options in :data:`FIELD_CHOICES`: a bad value raises
:class:`~aeroplate.errors.CaseError` naming the field, the value and the
valid range, and an unknown key names the nearest valid one.  Variations come
from ``dataclasses.replace``.

The clamp and the sensor points are stored relative to the planform (x / c,
y / b), so that a case file whose ``root_chord`` is edited keeps its clamp at
the same fraction of the chord and its sensors at the same place on the wing.

SI units throughout; angles carry a ``_deg`` suffix, frequencies ``_hz``.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from . import _toml
from .errors import CaseError
from .geometry import ClampSegment, Planform, SensorPoints, lattice_wing_elements, root_clamp, \
    tan_deg

INCH = 0.0254

# Published values of the reference case, as exact decimal literals (15 * INCH
# and 3 / 32 * INCH carry binary rounding noise into the case files).
ROOT_CHORD = 0.381            # 15 in
THICKNESS = 0.00238125        # 3/32 in
CLAMP_START_C = 0.2           # clamp 0.2 c <= x <= 0.8 c (9 in, centred on the root chord)
CLAMP_END_C = 0.8

# The options of every choice field.  Other modules import these tuples.
PLANFORMS = ("delta", "trapezoid")
ELEMENTS = ("morley", "argyris")
CONDENSATIONS = ("inplane-modes", "full")
DAMPING_RULES = ("constant-decay", "constant-ratio")
LEADING_EDGE_TREATMENTS = ("full", "trimmed")
LOAD_POINTS = ("quarter-chord", "centre")
POTENTIAL_JUMPS = ("inclusive", "half-own")
AERO_MODE_SELECTIONS = ("slowest", "slowest-excluding-wake-relaxation", "participation")
MODEL_CHOICES = ("reference-work", "recommended")

#: What each named set of model choices (``[model] choices``) gives the fields it governs,
#: where the case does not set them itself.  "reference-work" is the published model of the
#: reference case (its 10-in-plane-mode condensation, quarter-chord loads and the "slowest"
#: ROM rule); "recommended" is what docs/limits.md and docs/model-choices.md measure as
#: converged or free of the lattice's artifact: the full in-plane stiffness, element-centre
#: loads, and the ROM rule that excludes the far-wake cluster.
CHOICE_SETS: dict[str, dict[str, str]] = {
    "reference-work": {"modes.condensation": "inplane-modes",
                       "lattice.load_point": "quarter-chord", "rom.selection": "slowest"},
    "recommended": {"modes.condensation": "full", "lattice.load_point": "centre",
                    "rom.selection": "slowest-excluding-wake-relaxation"},
}

#: Most lattice unknowns N (wing + wake elements).  The lattice and its Schur
#: form hold about nine dense N x N float arrays: 2.6 GB and about 2.5 min of
#: single-threaded Schur decomposition at N = 6000 (measured 1.0 GB and 33 s
#: at N = 3620; memory grows as N^2, time as N^3).
MAX_LATTICE_UNKNOWNS = 6000

#: Most element edges along the root chord, base_divisions * 2**mesh_level:
#: the default base of 10 at the finest level 5.
MAX_ROOT_DIVISIONS = 320

#: Most nested refinements around a clamp end, grading + mesh_level: the
#: smallest elements are then 2**-10 of their neighbours' size, and the plate
#: stiffness (condition ~ h^-4) would lose more digits beyond.
MAX_GRADING_LEVELS = 10

#: Largest case file read (bytes); the written default is about 2 kB.
MAX_CASE_FILE_BYTES = 1_000_000

#: Aspect b / c of the half wing: the structured mesh has round(n b / c)
#: spanwise divisions, and the lattice strips have width b / kn.
SPAN_RATIO = (0.05, 20.0)


class FieldRange(NamedTuple):
    """The plausible range of a numeric case field, with its reason.

    ``low``/``high`` are absolute bounds in ``unit``; some fields also have a
    bound relative to others, stated in ``reason`` and enforced on load.
    """

    low: float
    high: float
    unit: str
    reason: str
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def interval(self, low: float | None = None, high: float | None = None) -> str:
        lo = self.low if low is None else low
        hi = self.high if high is None else high
        text = (f"{'(' if self.low_open else '['}{lo:g}, {hi:g}{')' if self.high_open else ']'}")
        return f"{text} {self.unit}" if self.unit else text


def _r(low, high, unit, reason, **kw) -> FieldRange:
    return FieldRange(low, high, unit, reason, **kw)


def _n(low, high, reason) -> FieldRange:
    return FieldRange(low, high, "", reason, integer=True)


#: Plausible range of every numeric case field, keyed "section.key", with a
#: one-line reason.  Rendered in the documentation; enforced on load.
FIELD_RANGES: dict[str, FieldRange] = {
    "geometry.root_chord": _r(
        1e-3, 100.0, "m", "from a 1 mm flap to a 100 m wing; beyond, no plate wing"),
    "geometry.leading_edge_sweep_deg": _r(
        0.0, 80.0, "deg", "from the spanwise axis; steeper is a sliver the strips cannot resolve; "
        "a delta needs > 2.86 deg (semi-span <= 20 c) and > 0 for a finite span",
        high_open=True),
    "geometry.trailing_edge_sweep_deg": _r(
        -60.0, 80.0, "deg", "from the spanwise axis, positive aft (a trapezoid only; 0, the "
        "default, an unswept trailing edge); the tip chord must stay >= 0", high_open=True),
    "geometry.semi_span": _r(
        SPAN_RATIO[0], SPAN_RATIO[1], "root chords", "b / c; a trapezoid also needs "
        "b <= c / tan(sweep) (a tip chord >= 0); mesh and lattice sizes grow with b / c"),
    "geometry.thickness": _r(
        1e-5, 10.0, "m", "10 um foil up to the thin-plate limit h <= 0.1 min(c, b) "
        "(Kirchhoff theory, no transverse shear)", low_open=False),
    "geometry.half_thickness_x_c": _r(
        0.0, 1.0, "of the local chord", "stations of the half-thickness table, 0 to 1"),
    "geometry.half_thickness_t_c": _r(
        0.0, 0.05, "of the local chord", "half-thickness t / 2c; 0.05 is a 10 % thick "
        "section, the end of thin-plate theory"),
    "geometry.clamp_start_c": _r(
        0.0, 1.0, "of the root chord", "x / c of the clamp's front end on the root",
        high_open=True),
    "geometry.clamp_end_c": _r(
        0.0, 1.0, "of the root chord", "x / c of the clamp's rear end, > clamp_start_c; both "
        "ends on a root corner or at least one root element from it and from each other",
        low_open=True),
    "geometry.sensors.x_c": _r(0.0, 1.0, "of the root chord", "x / c of a sensor point"),
    "geometry.sensors.y_b": _r(
        0.0, 1.0, "of the semi-span", "y / b of a sensor point; the point must lie on the "
        "planform"),
    "material.youngs_modulus": _r(
        1e6, 1e12, "Pa", "1 MPa (soft rubber) to 1 TPa (about diamond)"),
    "material.calibration_frequency_hz": _r(
        0.1, 1000.0, "Hz", "first plate frequency: 0.1 Hz for a large soft wing, 1 kHz the "
        "frequency bound of the analyses"),
    "material.poisson_ratio": _r(
        -1.0, 0.5, "", "thermodynamic limits of an isotropic solid", low_open=True,
        high_open=True),
    "material.E1": _r(1e6, 1e12, "Pa", "modulus along axis 1 of an orthotropic material"),
    "material.E2": _r(1e6, 1e12, "Pa", "modulus across axis 1 (along axis 2)"),
    "material.G12": _r(1e6, 1e12, "Pa", "in-plane shear modulus"),
    "material.nu12": _r(
        -1.0, 1.0, "", "major Poisson ratio of an orthotropic material; also nu12^2 < "
        "E1 / E2", low_open=True, high_open=True),
    "material.axis_1_deg": _r(
        -90.0, 90.0, "deg", "axis 1 from the x axis towards y"),
    "material.density": _r(
        1.0, 30000.0, "kg/m^3", "from foams to beyond osmium (22 590 kg/m^3)"),
    "modes.frequencies_hz": _r(
        0.0, 1000.0, "Hz", "each imported mode's natural frequency; 1 kHz is the frequency "
        "bound of the analyses", low_open=True),
    "modes.generalized_masses": _r(
        0.0, 1e12, "mass_unit x length unit^2", "sum M phi^2 of each tabulated mode, "
        "positive", low_open=True),
    "damping.zeta_1": _r(
        0.0, 0.5, "", "structures damp a few percent (measured 0.023); 0.5 is already "
        "heavily damped"),
    "air.density": _r(
        0.01, 10.0, "kg/m^3", "air at 30 km altitude (0.018) to a tunnel pressurised to ~8 atm"),
    "air.mach": _r(
        0.0, 0.7, "", "Prandtl-Glauert correction of linearized subsonic flow; above about "
        "0.7 a thin wing's flow turns transonic (shocks), which no linear correction holds"),
    "fe.mesh_level": _n(
        0, 5, "each level has 4x the elements: level 3 builds in 6 s (0.8 GB), 4 in 40 s "
        "(3.2 GB), 5 in ~5 min (~14 GB, estimated), 6 would need ~55 GB"),
    "fe.base_divisions": _n(
        2, 80, "root-chord divisions at level 0; base_divisions * 2**mesh_level <= 320"),
    "fe.grading": _n(
        0, 8, "refinements around each clamp end at level 0; grading + mesh_level <= 10 (the "
        "smallest elements 2**-10 of their neighbours)"),
    "fe.grading_radius": _r(
        0.0, 1.0, "root chords", "radius of the outermost refinement disc", low_open=True),
    "modes.n_bending": _n(
        1, 60, "the cubic von Karman coefficients grow as n^4 (60^4 doubles = 100 MB)"),
    "modes.n_inplane": _n(
        1, 400, "Ritz basis of the condensation (reference: 10), from a sparse eigensolver "
        "whose cost grows with their number"),
    "lattice.chordwise_elements": _n(
        2, 200, "km, at least 2 rows on the wing, 200 is 13x the reference 15; and N = wing + "
        "wake elements <= 6000"),
    "lattice.spanwise_elements": _n(
        1, 200, "kn strips, 200 is 13x the reference 15; and N = wing + wake elements <= "
        "6000"),
    "lattice.total_rows": _n(
        4, MAX_LATTICE_UNKNOWNS, "kmm >= km + 2 (a wake of two rows or more); every wake row "
        "adds kn unknowns and a model needs N <= 6000 (dense N x N matrices)"),
    "lattice.wake_relaxation": _r(
        0.0, 1.0, "", "beta < 1: the last wake element forgets its circulation; beta >= 1 "
        "accumulates it without bound", low_open=True, high_open=True),
    "rom.n_aero_modes": _n(
        1, MAX_LATTICE_UNKNOWNS, "R_a, at most the lattice unknowns N (all modes: the full "
        "model)"),
}

#: Length units of an imported mode table (metres per unit).
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254, "ft": 0.3048}
#: Mass units of imported modes' generalized masses (kilograms per unit); lbf s^2/in is the
#: consistent mass unit of an inch-pound model (4.4482216152605 N s^2 / 0.0254 m).
MASS_UNITS = {"kg": 1.0, "g": 1e-3, "lbf s^2/in": 4.4482216152605 / 0.0254,
              "slug": 4.4482216152605 / 0.3048, "lbf s^2/ft": 4.4482216152605 / 0.3048}

#: Options of every choice field, keyed "section.key".
FIELD_CHOICES: dict[str, tuple] = {
    "model.choices": MODEL_CHOICES,
    "geometry.planform": PLANFORMS,
    "material.youngs_modulus": ("calibrate", "orthotropic"),  # or a modulus in Pa
    "fe.element": ELEMENTS,
    "modes.source": ("plate", "file"),
    "modes.mass_unit": tuple(MASS_UNITS),
    "modes.length_unit": tuple(LENGTH_UNITS),
    "modes.condensation": CONDENSATIONS,
    "damping.rule": DAMPING_RULES,
    "lattice.wall_image": (True, False),
    "lattice.leading_edge": LEADING_EDGE_TREATMENTS,
    "lattice.load_point": LOAD_POINTS,
    "lattice.potential_jump": POTENTIAL_JUMPS,
    "rom.selection": AERO_MODE_SELECTIONS,
}


# ----------------------------------------------------------------------------- checks

def _show(value: Any, limit: int = 60) -> str:
    """repr of a received value for a message: one line, at most ``limit`` characters."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 190:
        return f"an integer of {value.bit_length()} bits"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _number(path: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{path} must be a number; got {_show(value)} "
                        f"({type(value).__name__})")
    try:
        v = float(value)
    except OverflowError:
        raise CaseError(f"{path} must be a finite number; got an integer of "
                        f"{value.bit_length()} bits") from None
    if not math.isfinite(v):
        raise CaseError(f"{path} must be finite; got {_show(value)}")
    return v


def _ranged(path: str, value: Any, *, low: float | None = None, high: float | None = None,
            why: str | None = None, spec: str | None = None) -> float:
    """Check a real field against FIELD_RANGES[spec or path], with optional tighter bounds."""
    r = FIELD_RANGES[spec or path]
    v = _number(path, value)
    lo = r.low if low is None else low
    hi = r.high if high is None else high
    ok_low = v > lo if r.low_open else v >= lo
    ok_high = v < hi if r.high_open else v <= hi
    if not (ok_low and ok_high):
        raise CaseError(f"{path} must be within {r.interval(lo, hi)}; got {v!r} "
                        f"({why or r.reason})")
    return v


def _integer(path: str, value: Any, *, low: int | None = None, high: int | None = None,
             why: str | None = None) -> int:
    r = FIELD_RANGES[path]
    if isinstance(value, bool) or not isinstance(value, int):
        hint = "; pass int(value)" if type(value).__module__ == "numpy" else ""
        raise CaseError(f"{path} must be an integer; got {_show(value)} "
                        f"({type(value).__name__}{hint})")
    lo = int(r.low) if low is None else low
    hi = int(r.high) if high is None else high
    if not lo <= value <= hi:
        raise CaseError(f"{path} must be within [{lo}, {hi}]; got {_show(value)} "
                        f"({why or r.reason})")
    return value


def _choice(path: str, value: Any) -> Any:
    choices = FIELD_CHOICES[path]
    if isinstance(choices[0], bool):
        if not isinstance(value, bool):
            raise CaseError(f"{path} must be true or false; got {_show(value)}")
        return value
    if not isinstance(value, str) or value not in choices:
        raise CaseError(f"{path} must be one of {', '.join(map(repr, choices))}; "
                        f"got {_show(value)}")
    return value


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


def _chosen(section) -> frozenset[str]:
    """The fields of a section that the case's named model choices gave (not written by the
    case itself): a new case, e.g. from ``dataclasses.replace`` with other choices, derives
    them again.  Kept on the section instance, outside its fields (equality and the
    written file see only the values)."""
    return section.__dict__.get("_chosen", frozenset())


def _governed(path: str, value: Any) -> Any:
    """A field governed by ``[model] choices``: None to be derived by the Case, else checked
    against its options."""
    return value if value is None else _choice(path, value)


# ----------------------------------------------------------------------------- sections

def _relative_point(name: str, x_c: Any, y_b: Any, pf: Planform) -> tuple[float, float]:
    path = f"geometry.sensors.{_toml.key(name)}"
    xc = _ranged(f"{path}.x_c", x_c, spec="geometry.sensors.x_c",
                 high=max(1.0, pf.tip_trailing_edge_x / pf.root_chord))
    yb = _ranged(f"{path}.y_b", y_b, spec="geometry.sensors.y_b")
    c, b = pf.root_chord, pf.semi_span
    if not pf.contains([[xc * c], [yb * b]], tol=1e-9 * c)[0]:
        x_le = float(pf.leading_edge_x(yb * b)) / c
        raise CaseError(f"{path} must lie on the planform: at y_b = {yb!r} the leading edge is "
                        f"at x_c = {x_le:.6g}; got x_c = {xc!r}")
    return xc, yb


def _check_tip(path: str, xc: float, yb: float, shown: str, tip_xc: float = 1.0) -> None:
    if not (math.isclose(xc, tip_xc, abs_tol=1e-9) and math.isclose(yb, 1.0, abs_tol=1e-9)):
        raise CaseError(f"{path} is always the trailing-edge tip (x_c = {tip_xc:g}, y_b = 1); "
                        f"got {shown} (give your point another name)")


class _DerivedSpan(float):
    """The semi-span c / tan(sweep) of a delta: a float that replace() does not carry over."""

    __slots__ = ()

    def __repr__(self) -> str:
        return float.__repr__(self)


@dataclass(frozen=True, init=False)
class Geometry:
    """Planform, thickness, clamp and sensor points.

    Parameters
    ----------
    planform
        ``"delta"`` (zero tip chord, semi-span c / tan(sweep)) or
        ``"trapezoid"`` (give ``semi_span``; a zero sweep, its default, is a rectangle).
    root_chord
        Root chord c (m).
    leading_edge_sweep_deg
        Leading-edge sweep from the spanwise axis (deg).  Default: the reference wing's
        45 deg for a delta, 0 (a rectangle) for a trapezoid.
    semi_span
        Semi-span b (m); derived for a delta wing (and derived again by
        ``dataclasses.replace``, so that a new root chord or sweep changes it).
    thickness
        Plate thickness h (m).
    clamp_start_c
        Where the clamp of the root y = 0 starts, x / c: the root is clamped for
        clamp_start_c <= x / c <= clamp_end_c.
    clamp_end_c
        Where the clamp ends, x / c.
    sensor_points
        Named sensor points {name: (x / c, y / b)}, besides ``"tip"``.
    clamp_start, clamp_end
        The clamp ends in metres instead (keyword only; they win over
        ``clamp_start_c``/``clamp_end_c``, so that
        ``dataclasses.replace(g, clamp_end=0.3)`` works).
    sensors
        The sensor points {name: (x, y)} in metres instead of ``sensor_points``
        (keyword only; wins over it).
    half_thickness_x_c, half_thickness_t_c
        A symmetric section's half-thickness table (keyword only): t / 2c at x / c, from
        0 to 1, scaled with the local chord, so that h(x, y) = 2 (t/2c)(xi) chord(y) with
        xi = (x - x_le(y)) / chord(y) (linear between the table's points); bending
        stiffness follows h^3, membrane stiffness and mass h.  None (the default): the
        uniform ``thickness``, which remains the reference thickness of the outputs
        (tip deflections in h).
    trailing_edge_sweep_deg
        Trailing-edge sweep from the spanwise axis (deg, positive aft; keyword only): a
        trapezoid's trailing edge runs from (c, 0) to (c + b tan(sweep_te), b).  Default 0,
        an unswept trailing edge at x = c.

    Attributes
    ----------
    clamp_start, clamp_end : float
        The clamp ends x (m).
    sensors : SensorPoints
        Immutable {name: (x, y)} in m, always with ``"tip"`` = (c, b), the
        trailing-edge tip.

    Examples
    --------
    >>> g = Geometry(sensors={"mid": (0.3, 0.1)})
    >>> g.clamp_start_c, g.clamp_end_c, g.sensors["tip"]
    (0.2, 0.8, (0.381, 0.381))
    >>> g2 = dataclasses.replace(g, root_chord=0.762)   # clamp and sensors follow c
    >>> g2.clamp_end, g2.sensors["tip"]
    (0.6096, (0.762, 0.762))
    """

    planform: str = "delta"
    root_chord: float = ROOT_CHORD
    leading_edge_sweep_deg: float = 45.0
    semi_span: float | None = None
    thickness: float = THICKNESS
    clamp_start_c: float = CLAMP_START_C
    clamp_end_c: float = CLAMP_END_C
    sensor_points: SensorPoints = SensorPoints()
    trailing_edge_sweep_deg: float = 0.0
    half_thickness_x_c: tuple[float, ...] | None = None
    half_thickness_t_c: tuple[float, ...] | None = None

    def __init__(self, planform: str = "delta", root_chord: float = ROOT_CHORD,
                 leading_edge_sweep_deg: float | None = None, semi_span: float | None = None,
                 thickness: float = THICKNESS, *, clamp_start_c: float = CLAMP_START_C,
                 clamp_end_c: float = CLAMP_END_C, sensor_points=None,
                 clamp_start: float | None = None, clamp_end: float | None = None,
                 sensors=None, trailing_edge_sweep_deg: float = 0.0,
                 half_thickness_x_c=None, half_thickness_t_c=None) -> None:
        s = "geometry"
        _set(self, "planform", _choice(f"{s}.planform", planform))
        if leading_edge_sweep_deg is None:  # a generic default, not the delta's for a trapezoid
            leading_edge_sweep_deg = 45.0 if planform == "delta" else 0.0
        c = _ranged(f"{s}.root_chord", root_chord)
        _set(self, "root_chord", c)
        sweep_key = f"{s}.leading_edge_sweep_deg"
        if planform == "delta":
            sweep = _number(sweep_key, leading_edge_sweep_deg)
            low = math.degrees(math.atan(1.0 / SPAN_RATIO[1]))
            if not low <= sweep < FIELD_RANGES[sweep_key].high:
                raise CaseError(f"{sweep_key} of a delta must be within [{low:.4g}, "
                                f"{FIELD_RANGES[sweep_key].high:g}) deg (semi-span c / tan(sweep) "
                                f"<= {SPAN_RATIO[1]:g} c); got {sweep!r}")
            b = c / tan_deg(sweep)
            if b / c > SPAN_RATIO[1]:  # at the rounded lower bound
                raise CaseError(f"{sweep_key} of a delta gives a semi-span {b / c:.6g} c; at most "
                                f"{SPAN_RATIO[1]:g} c; got {sweep!r}")
            if isinstance(semi_span, _DerivedSpan):
                semi_span = None  # carried over by dataclasses.replace: derive it again
            if semi_span is not None and not math.isclose(
                    _number(f"{s}.semi_span", semi_span), b, rel_tol=1e-9):
                raise CaseError(f"geometry.semi_span of a delta planform is c / tan(sweep) = {b:g}"
                                f" m; got {_show(semi_span)} (omit it, or use planform = "
                                f"'trapezoid')")
        else:
            sweep = _ranged(sweep_key, leading_edge_sweep_deg)
            if semi_span is None:
                raise CaseError("geometry.semi_span is required for planform = 'trapezoid'")
            b = _number(f"{s}.semi_span", semi_span)
            ratio = FIELD_RANGES[f"{s}.semi_span"]
            te = _ranged(f"{s}.trailing_edge_sweep_deg", trailing_edge_sweep_deg)
            closing = tan_deg(sweep) - tan_deg(te)  # the chord shrinks by this per unit span
            if closing > 0 and b > c / closing:
                what = (f"c / tan(sweep) = {c / closing:g} m at leading_edge_sweep_deg = "
                        f"{sweep:g}" if te == 0.0 else
                        f"c / (tan(sweep) - tan(sweep_te)) = {c / closing:g} m at "
                        f"leading_edge_sweep_deg = {sweep:g} and trailing_edge_sweep_deg = "
                        f"{te:g}")
                raise CaseError(f"geometry.semi_span of a trapezoid must be <= {what} (a tip "
                                f"chord >= 0); got {b!r} m")
            if not ratio.low <= b / c <= ratio.high:
                raise CaseError(f"geometry.semi_span must be within [{ratio.low * c:g}, "
                                f"{ratio.high * c:g}] m ({ratio.low:g} to {ratio.high:g} root "
                                f"chords at root_chord = {c:g} m); got {b!r} m ({ratio.reason})")
        if planform == "delta":
            te = _number(f"{s}.trailing_edge_sweep_deg", trailing_edge_sweep_deg)
            if te != 0.0:
                raise CaseError(f"geometry.trailing_edge_sweep_deg applies to planform = "
                                f"'trapezoid'; a delta's trailing edge is unswept; got {te!r}")
        _set(self, "trailing_edge_sweep_deg", float(te))
        _set(self, "leading_edge_sweep_deg", sweep)
        _set(self, "semi_span", _DerivedSpan(b) if planform == "delta" else float(b))
        h_max = 0.1 * min(c, b)
        _set(self, "thickness", _ranged(f"{s}.thickness", thickness, high=h_max,
                                        why=f"thin plate: h <= 0.1 min(c, b) = {h_max:g} m"))

        if clamp_start is not None:
            x = _number(f"{s}.clamp_start", clamp_start)
            if not 0.0 <= x < c:
                raise CaseError(f"geometry.clamp_start must be within [0, {c:g}) m (the root "
                                f"chord); got {x!r}")
            clamp_start_c = x / c
        else:
            clamp_start_c = _ranged(f"{s}.clamp_start_c", clamp_start_c)
        if clamp_end is not None:
            x = _number(f"{s}.clamp_end", clamp_end)
            x0 = clamp_start_c * c
            if not x0 < x <= c:
                raise CaseError(f"geometry.clamp_end must be within ({x0:g}, {c:g}] m "
                                f"(clamp_start, root chord]; got {x!r}")
            clamp_end_c = x / c
        else:
            clamp_end_c = _ranged(f"{s}.clamp_end_c", clamp_end_c, low=clamp_start_c,
                                  why="behind clamp_start_c, on the root chord")
        _set(self, "half_thickness_x_c", None)
        _set(self, "half_thickness_t_c", None)
        if half_thickness_x_c is not None or half_thickness_t_c is not None:
            xs, ts = _thickness_table(half_thickness_x_c, half_thickness_t_c)
            _set(self, "half_thickness_x_c", xs)
            _set(self, "half_thickness_t_c", ts)
        _set(self, "clamp_start_c", float(clamp_start_c))
        _set(self, "clamp_end_c", float(clamp_end_c))

        pf = self.planform_shape()
        points: dict[str, tuple[float, float]] = {}
        if sensors is not None:
            for name, point in _items(sensors, "geometry.sensors"):
                xc, yb = _absolute_point(name, point, pf)
                if name == "tip":
                    _check_tip(f"{s}.sensors.tip", xc, yb, f"({xc * c:g}, {yb * b:g}) m",
                               pf.tip_trailing_edge_x / c)
                    continue
                points[name] = (xc, yb)
        elif sensor_points is not None:
            for name, point in _items(sensor_points, "geometry.sensor_points"):
                if not isinstance(point, (list, tuple)) or len(point) != 2:
                    raise CaseError(f"geometry.sensor_points.{_toml.key(name)} must be a point "
                                    f"(x / c, y / b); got {_show(point)}")
                xc, yb = _relative_point(name, point[0], point[1], pf)
                if name == "tip":
                    _check_tip(f"{s}.sensors.tip", xc, yb, f"({xc:g}, {yb:g})",
                               pf.tip_trailing_edge_x / c)
                    continue
                points[name] = (xc, yb)
        _set(self, "sensor_points", SensorPoints(points))
        absolute = {k: (xc * c, yb * b) for k, (xc, yb) in points.items()}
        absolute["tip"] = (pf.tip_trailing_edge_x, float(b))
        _set(self, "_sensors_m", SensorPoints(absolute))

    @property
    def clamp_start(self) -> float:
        """Front end of the clamp on the root, x (m)."""
        return self.clamp_start_c * self.root_chord

    @property
    def clamp_end(self) -> float:
        """Rear end of the clamp on the root, x (m)."""
        return self.clamp_end_c * self.root_chord

    @property
    def sensors(self) -> SensorPoints:
        """Immutable {name: (x, y)} in m; ``"tip"`` is the trailing-edge tip (c, b)."""
        return self.__dict__["_sensors_m"]

    @property
    def thickness_table(self) -> bool:
        """Whether the thickness varies over the planform (a half-thickness table)."""
        return self.half_thickness_x_c is not None

    def thickness_at(self, x, y):
        """Plate thickness h (m) at points (x, y) (m, arrays of any shape)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if not self.thickness_table:
            return np.full(np.broadcast(x, y).shape, float(self.thickness))
        pf = self.planform_shape()
        chord = pf.local_chord(y)
        xi = np.clip((x - pf.leading_edge_x(y)) / np.maximum(chord, 1e-300), 0.0, 1.0)
        return 2.0 * np.interp(xi, self.half_thickness_x_c, self.half_thickness_t_c) * chord

    def planform_shape(self) -> Planform:
        return Planform(float(self.root_chord), float(self.semi_span),
                        float(self.leading_edge_sweep_deg), float(self.trailing_edge_sweep_deg))

    def clamps(self) -> tuple[ClampSegment, ...]:
        return (root_clamp(self.clamp_start, self.clamp_end),)


def _thickness_table(xs: Any, ts: Any) -> tuple[tuple[float, ...], tuple[float, ...]]:
    s = "geometry.half_thickness"
    for name, v in (("x_c", xs), ("t_c", ts)):
        if not isinstance(v, (list, tuple)) or len(v) < 2:
            raise CaseError(f"{s}_{name} must be a list of at least 2 numbers (give both "
                            f"half_thickness_x_c and half_thickness_t_c); got {_show(v)}")
    if len(xs) != len(ts):
        raise CaseError(f"{s}_t_c must have one value per half_thickness_x_c ({len(xs)}); "
                        f"got {len(ts)}")
    x = tuple(_number(f"{s}_x_c[{i}]", v) for i, v in enumerate(xs))
    t = tuple(_ranged(f"{s}_t_c[{i}]", v, spec=f"{s}_t_c") for i, v in enumerate(ts))
    if x[0] != 0.0 or x[-1] != 1.0 or any(b <= a for a, b in zip(x, x[1:])):
        raise CaseError(f"{s}_x_c must run from 0 to 1, increasing; got {_show(list(xs))}")
    if max(t) <= 0.0:
        raise CaseError(f"{s}_t_c must have a positive value; got {_show(list(ts))}")
    return x, t


def _items(mapping: Any, path: str):
    if not hasattr(mapping, "items"):
        raise CaseError(f"{path} must be a table of name = point; got {_show(mapping)}")
    for name, point in mapping.items():
        if not isinstance(name, str):
            raise CaseError(f"{path} names must be strings; got {_show(name)}")
        yield name, point


def _absolute_point(name: str, point: Any, pf: Planform) -> tuple[float, float]:
    """(x / c, y / b) of a point [x, y] given in metres."""
    path = f"geometry.sensors.{_toml.key(name)}"
    if not isinstance(point, (list, tuple)) or len(point) != 2:
        raise CaseError(f"{path} must be a point [x, y] in m or {{x_c = ..., y_b = ...}}; "
                        f"got {_show(point)}")
    x = _number(f"{path}[0]", point[0])
    y = _number(f"{path}[1]", point[1])
    if not pf.contains([[x], [y]], tol=1e-9 * pf.root_chord)[0]:
        raise CaseError(f"{path} must lie on the planform; got ({x:g}, {y:g}) m")
    x_max = max(1.0, pf.tip_trailing_edge_x / pf.root_chord)
    return min(max(x / pf.root_chord, 0.0), x_max), min(max(y / pf.semi_span, 0.0), 1.0)


def orthotropic_voigt(E1: float, E2: float, G12: float, nu12: float,
                      axis_1_deg: float) -> np.ndarray:
    """Plane-stress matrix (Pa) for (eps_xx, eps_yy, gamma_xy) of an orthotropic lamina
    whose axis 1 lies at ``axis_1_deg`` from the x axis: Q in the material axes
    (Q11 = E1 / D, Q22 = E2 / D, Q12 = nu12 E2 / D, Q66 = G12, D = 1 - nu12 nu21,
    nu21 = nu12 E2 / E1), rotated as Qbar = T^-1 Q T^-T (Jones, Mechanics of Composite
    Materials, section 2.6)."""
    nu21 = nu12 * E2 / E1
    d = 1.0 - nu12 * nu21
    Q = np.array([[E1 / d, nu12 * E2 / d, 0.0], [nu12 * E2 / d, E2 / d, 0.0],
                  [0.0, 0.0, G12]])
    t = math.radians(axis_1_deg)
    c, s = math.cos(t), math.sin(t)
    # stress transformation x-y -> 1-2; Qbar = T^-1 Q R T R^-1 with engineering shear
    T = np.array([[c * c, s * s, 2 * c * s], [s * s, c * c, -2 * c * s],
                  [-c * s, c * s, c * c - s * s]])
    R = np.diag([1.0, 1.0, 2.0])
    return np.linalg.solve(T, Q @ R @ T @ np.linalg.inv(R))


@dataclass(frozen=True)
class Material:
    """Plate material.

    Parameters
    ----------
    youngs_modulus
        Young's modulus E (Pa), or ``"calibrate"``: E is chosen so that the
        first computed frequency equals ``calibration_frequency_hz``
        (frequencies scale with sqrt(E) at fixed density and Poisson ratio).
    calibration_frequency_hz
        Target first frequency for the calibration (Hz).
    poisson_ratio
        nu (assumed 0.35 for PMMA).
    density
        rho_m (kg/m^3, assumed 1180 for PMMA).
    E1, E2, G12, nu12
        With ``youngs_modulus = "orthotropic"``: the moduli along and across axis 1 (Pa),
        the in-plane shear modulus (Pa) and the major Poisson ratio of an orthotropic
        (e.g. wood, a laminate's equivalent plate) material; ``poisson_ratio`` is then
        unused.
    axis_1_deg
        The angle of axis 1 in the plane, deg from the x (streamwise) axis towards y.
    """

    youngs_modulus: float | str = "calibrate"
    calibration_frequency_hz: float = 7.47
    poisson_ratio: float = 0.35
    density: float = 1180.0
    E1: float | None = None
    E2: float | None = None
    G12: float | None = None
    nu12: float | None = None
    axis_1_deg: float = 0.0

    def __post_init__(self) -> None:
        s = "material"
        if isinstance(self.youngs_modulus, str):
            if self.youngs_modulus not in ("calibrate", "orthotropic"):
                raise CaseError(f"material.youngs_modulus must be a modulus in Pa, 'calibrate' or "
                                f"'orthotropic'; got {_show(self.youngs_modulus)}")
        else:
            _set(self, "youngs_modulus", _ranged(f"{s}.youngs_modulus", self.youngs_modulus))
        for name in ("calibration_frequency_hz", "poisson_ratio", "density"):
            _set(self, name, _ranged(f"{s}.{name}", getattr(self, name)))
        names = ("E1", "E2", "G12", "nu12")
        if not self.orthotropic:
            for name in (*names, "axis_1_deg"):
                if getattr(self, name) not in (None, 0.0):
                    raise CaseError(f"material.{name} applies to youngs_modulus = "
                                    f"'orthotropic'; got it with youngs_modulus = "
                                    f"{_show(self.youngs_modulus)}")
            return
        for name in names:
            if getattr(self, name) is None:
                raise CaseError(f"material.{name} is required for youngs_modulus = "
                                f"'orthotropic' (give E1, E2, G12, nu12 and axis_1_deg)")
            _set(self, name, _ranged(f"{s}.{name}", getattr(self, name)))
        _set(self, "axis_1_deg", _ranged(f"{s}.axis_1_deg", self.axis_1_deg))
        if self.nu12**2 >= self.E1 / self.E2:
            raise CaseError(f"material.nu12 must satisfy nu12^2 < E1 / E2 = "
                            f"{self.E1 / self.E2:.4g} (a positive strain energy); got "
                            f"{self.nu12!r}")

    @property
    def calibrate(self) -> bool:
        return self.youngs_modulus == "calibrate"

    @property
    def orthotropic(self) -> bool:
        return self.youngs_modulus == "orthotropic"

    def voigt(self) -> "np.ndarray":
        """The orthotropic plane-stress matrix in the x-y axes (Pa), for (eps_xx, eps_yy,
        gamma_xy) (:func:`orthotropic_voigt`)."""
        return orthotropic_voigt(self.E1, self.E2, self.G12, self.nu12, self.axis_1_deg)


@dataclass(frozen=True)
class FiniteElements:
    """Finite-element settings of the structural model.

    The mesh of level L has ``base_divisions * 2**L`` element edges along the
    root chord and ``grading + L`` nested refinements (halving radius, the
    outermost ``grading_radius`` root chords) around each clamp end, so every
    level halves the element size everywhere.

    Parameters
    ----------
    element
        ``"morley"`` (default; converges from below) or ``"argyris"`` (conforming,
        converges from above).
    mesh_level
        Refinement level L, 0-5 (default 3: 80 divisions, 6 grading levels).
    base_divisions
        Element edges along the root chord at level 0.
    grading
        Nested refinements around each clamp end at level 0.
    grading_radius
        Radius of the outermost refinement, in root chords.
    """

    element: str = "morley"
    mesh_level: int = 3
    base_divisions: int = 10
    grading: int = 3
    grading_radius: float = 0.1

    def __post_init__(self) -> None:
        s = "fe"
        _choice(f"{s}.element", self.element)
        level = _integer(f"{s}.mesh_level", self.mesh_level)
        base = _integer(f"{s}.base_divisions", self.base_divisions)
        if base * 2 ** level > MAX_ROOT_DIVISIONS:
            high = MAX_ROOT_DIVISIONS // 2**level
            raise CaseError(f"fe.base_divisions must be within [2, {high}]"
                            f" at fe.mesh_level = {level} (base_divisions * 2**mesh_level <= "
                            f"{MAX_ROOT_DIVISIONS} root divisions); got {base}")
        _integer(f"{s}.grading", self.grading, high=min(8, MAX_GRADING_LEVELS - level),
                 why=f"grading + mesh_level <= {MAX_GRADING_LEVELS}: the smallest elements "
                     f"2**-{MAX_GRADING_LEVELS} of their neighbours")
        _set(self, "grading_radius", _ranged(f"{s}.grading_radius", self.grading_radius))

    @property
    def root_divisions(self) -> int:
        return self.base_divisions * 2 ** self.mesh_level

    @property
    def grading_levels(self) -> int:
        return self.grading + self.mesh_level


@dataclass(frozen=True)
class Modes:
    """Modal truncation and the von Karman condensation.

    Parameters
    ----------
    n_bending
        Out-of-plane modes in the nonlinear equations (reference: 10).
    n_inplane
        In-plane modes used as the Ritz basis of the condensation (reference: 10).
    condensation
        ``"inplane-modes"`` (through ``n_inplane`` in-plane modes: the reference
        work's model, not a converged von Karman plate) or ``"full"`` (the full
        in-plane finite-element stiffness: the converged limit); None: the case's
        ``[model] choices`` give it (:data:`CHOICE_SETS`).
    source
        ``"plate"`` (the plate finite elements, the default) or ``"file"``: modes imported
        from the CSV table ``file`` (docs/imported-modes.md), for the linear analyses only;
        ``n_bending`` of its modes are used.
    file
        The mode table (a path relative to the case file is resolved against its folder).
    frequencies_hz
        The imported modes' natural frequencies, one per mode of the table (Hz); a
        universal file states its own (given here, they win).
    generalized_masses
        sum M phi_k^2 of each tabulated mode, in ``mass_unit`` x (length unit)^2; default
        the universal file's modal masses, else 1 (unit-mass modes).
    mass_unit
        The mass unit of ``generalized_masses``: ``"kg"``, ``"g"``, ``"lbf s^2/in"``,
        ``"slug"`` (= ``"lbf s^2/ft"``).
    length_unit
        The table's length unit when its column names do not state it (``"m"``, ``"mm"``,
        ``"cm"``, ``"in"``, ``"ft"``).
    """

    n_bending: int = 10
    n_inplane: int = 10
    condensation: str | None = None
    source: str = "plate"
    file: str | None = None
    frequencies_hz: tuple[float, ...] | None = None
    generalized_masses: tuple[float, ...] | None = None
    mass_unit: str = "kg"
    length_unit: str | None = None

    def __post_init__(self) -> None:
        _integer("modes.n_bending", self.n_bending)
        _integer("modes.n_inplane", self.n_inplane)
        _governed("modes.condensation", self.condensation)
        _choice("modes.source", self.source)
        _choice("modes.mass_unit", self.mass_unit)
        if self.length_unit is not None:
            _choice("modes.length_unit", self.length_unit)
        imported = ("file", "frequencies_hz", "generalized_masses", "length_unit")
        if self.source == "plate":
            given = [k for k in imported if getattr(self, k) is not None]
            if given:
                raise CaseError(f"modes.{given[0]} applies to modes.source = 'file' (imported "
                                f"modes); got it with source = 'plate'")
            return
        if not isinstance(self.file, str) or not self.file:
            raise CaseError(f"modes.file must name the mode table (a CSV file) for source = "
                            f"'file'; got {_show(self.file)}")
        states_them = Path(self.file).suffix.lower() in (".uff", ".unv")  # a universal file
        for name in ("frequencies_hz", "generalized_masses"):
            v = getattr(self, name)
            if v is None and (name == "generalized_masses" or states_them):
                continue
            if not isinstance(v, (list, tuple)) or not v:
                raise CaseError(f"modes.{name} must be a list of numbers, one per mode of the "
                                f"file; got {_show(v)}")
            _set(self, name, tuple(_ranged(f"modes.{name}[{i}]", x, spec=f"modes.{name}")
                                   for i, x in enumerate(v)))


@dataclass(frozen=True)
class Damping:
    """Modal viscous damping.

    Parameters
    ----------
    zeta_1
        First-mode damping ratio (measured: 0.023).
    rule
        ``"constant-decay"``: zeta_n omega_n = zeta_1 omega_1, so C = 2 zeta_1 omega_1 I
        (the reference work); ``"constant-ratio"``: zeta_n = zeta_1.
    """

    zeta_1: float = 0.023
    rule: str = "constant-decay"

    def __post_init__(self) -> None:
        _set(self, "zeta_1", _ranged("damping.zeta_1", self.zeta_1))
        _choice("damping.rule", self.rule)


@dataclass(frozen=True)
class Air:
    """Free stream.

    Parameters
    ----------
    density
        Air density rho (kg/m^3; assumed 1.225, sea level).
    mach
        Free-stream Mach number of the lattice's Prandtl-Glauert correction (0:
        incompressible, the default).  Linearized subsonic theory: exact for steady loads
        of a thin wing, quasi-steady for unsteady ones; refused above 0.7, where a thin
        wing's flow turns transonic (docs/model.md, compressibility).
    """

    density: float = 1.225
    mach: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "density", _ranged("air.density", self.density))
        _set(self, "mach", _ranged("air.mach", self.mach))


@dataclass(frozen=True)
class Lattice:
    """Vortex-lattice settings (``docs/model.md``, the lattice).

    The lattice has N = wing + kn (kmm - km) unknowns; the wing count depends
    on the planform, so :class:`Case` checks N <= :data:`MAX_LATTICE_UNKNOWNS`
    (the limit of a built model, whose aerodynamic eigenmodes need the dense
    Schur form).  A lattice alone, e.g. for a frequency response, may be larger.

    Parameters
    ----------
    chordwise_elements
        km: elements along the root chord; dx = c / km on wing and wake.
    spanwise_elements
        kn: strips; dy = b / kn.
    total_rows
        kmm: chordwise rows of wing plus wake (reference 50); at least km + 2.
    wake_relaxation
        beta < 1: the last wake element accumulates with this factor.
    wall_image
        Mirror image of the lattice in the root wall y = 0.
    leading_edge
        Elements cut by the leading edge: ``"full"`` or ``"trimmed"``.
    load_point
        ``"quarter-chord"`` (on the bound vortex) or ``"centre"`` of the element; None:
        the case's ``[model] choices`` give it.
    potential_jump
        ``"inclusive"`` (running sum up to and including the element) or
        ``"half-own"`` (half of the element's own bound circulation).
    """

    chordwise_elements: int = 15
    spanwise_elements: int = 15
    total_rows: int = 50
    wake_relaxation: float = 0.995
    wall_image: bool = True
    leading_edge: str = "full"
    load_point: str | None = None
    potential_jump: str = "inclusive"

    def __post_init__(self) -> None:
        s = "lattice"
        km = _integer(f"{s}.chordwise_elements", self.chordwise_elements)
        _integer(f"{s}.spanwise_elements", self.spanwise_elements)
        _integer(f"{s}.total_rows", self.total_rows, low=km + 2)
        _set(self, "wake_relaxation", _ranged(f"{s}.wake_relaxation", self.wake_relaxation))
        for name in ("wall_image", "leading_edge", "potential_jump"):
            _choice(f"{s}.{name}", getattr(self, name))
        _governed(f"{s}.load_point", self.load_point)

    def n_unknowns(self, planform: Planform) -> int:
        """N, the wing plus wake elements of this lattice on a planform."""
        kn, km = self.spanwise_elements, self.chordwise_elements
        return lattice_wing_elements(planform, km, kn) + kn * (self.total_rows - km)


@dataclass(frozen=True)
class ReducedOrder:
    """Aerodynamic reduced-order model (``docs/model.md``, the reduced order model).

    Parameters
    ----------
    n_aero_modes
        R_a retained aerodynamic eigenmodes (reference: 9), at most the lattice
        unknowns N (checked by :class:`Case`).
    selection
        Rule choosing them: ``"slowest"`` (largest |z|, the reference work),
        ``"slowest-excluding-wake-relaxation"`` or ``"participation"``; None: the case's
        ``[model] choices`` give it.
    """

    n_aero_modes: int = 9
    selection: str | None = None

    def __post_init__(self) -> None:
        _integer("rom.n_aero_modes", self.n_aero_modes)
        _governed("rom.selection", self.selection)


@dataclass(frozen=True)
class ModelChoices:
    """The named set of model choices of a case (``[model]``).

    Parameters
    ----------
    choices
        ``"reference-work"`` (the reference case's published model: the 10-in-plane-mode
        condensation, quarter-chord loads, the "slowest" ROM rule; the default case keeps
        it, to reproduce that work) or ``"recommended"`` (the converged and artifact-free
        choices: full condensation, element-centre loads, the ROM rule excluding the
        far-wake cluster; ``aeroplate case new`` writes it).  A field the case sets itself
        (``modes.condensation``, ``lattice.load_point``, ``rom.selection``) wins over it;
        :data:`CHOICE_SETS` lists what each gives.
    """

    choices: str = "reference-work"

    def __post_init__(self) -> None:
        _choice("model.choices", self.choices)


#: Material presets of ``aeroplate case new`` (``--material NAME``): typical handbook values,
#: with their sources in docs/reference-case.md; a measured material beats every one of them.
MATERIALS: dict[str, Material] = {
    # aluminium 6061-T6 (ASM Handbook vol. 2): E 68.9 GPa, nu 0.33, rho 2700 kg/m^3
    "aluminium": Material(youngs_modulus=68.9e9, poisson_ratio=0.33, density=2700.0),
    # plain carbon steel, AISI 1020 (ASM Handbook vol. 1): E 200 GPa, nu 0.29, rho 7870
    "steel": Material(youngs_modulus=200e9, poisson_ratio=0.29, density=7870.0),
    # PMMA (cast acrylic): the reference case's assumed nu and rho, E as calibrated there
    "pmma": Material(youngs_modulus=3.27e9, poisson_ratio=0.35, density=1180.0),
}

#: First-mode damping ratio ``aeroplate case new`` writes when none is given: a stated,
#: generic value for a clamped plate (the reference wing's measured 0.023 is its own).
GENERIC_ZETA_1 = 0.02


_SECTIONS: dict[str, type] = {
    "model": ModelChoices,
    "geometry": Geometry,
    "material": Material,
    "fe": FiniteElements,
    "modes": Modes,
    "damping": Damping,
    "air": Air,
    "lattice": Lattice,
    "rom": ReducedOrder,
}

# Comments of the written case file.  A value of the reference case is called
# published/assumed/measured only while it has that value: {key: (reference
# value, comment when equal, comment when changed)}.
_REFERENCE_NOTES: dict[str, tuple[Any, str, str]] = {
    "geometry.planform": ("delta", "published", ""),
    "geometry.root_chord": (ROOT_CHORD, "m (15 in, published)",
                            "m (changed from the published 15 in = 0.381 m)"),
    "geometry.leading_edge_sweep_deg": (45.0, "deg from the spanwise axis (published)",
                                        "deg from the spanwise axis (changed from the "
                                        "published 45)"),
    "geometry.thickness": (THICKNESS, "m (3/32 in, published)",
                           "m (changed from the published 3/32 in = 0.00238125 m)"),
    "geometry.clamp_start_c": (CLAMP_START_C, "x / root_chord (published)",
                               "x / root_chord (changed from the published 0.2)"),
    "geometry.clamp_end_c": (CLAMP_END_C, "x / root_chord (published)",
                             "x / root_chord (changed from the published 0.8)"),
    "material.calibration_frequency_hz": (7.47, "Hz, the published FE first frequency",
                                          "Hz (changed from the published 7.47)"),
    "material.poisson_ratio": (0.35, "assumed (typical PMMA)",
                               "changed from the assumed 0.35 (typical PMMA)"),
    "material.density": (1180.0, "kg/m^3, assumed (typical PMMA)",
                         "kg/m^3 (changed from the assumed 1180, typical PMMA)"),
    "damping.zeta_1": (0.023, "measured first-mode damping ratio",
                       "first-mode damping ratio (changed from the measured 0.023)"),
    "air.density": (1.225, "kg/m^3, assumed (sea level)",
                    "kg/m^3 (changed from the assumed 1.225, sea level)"),
    "modes.n_bending": (10, "the reference work's", ""),
    "modes.n_inplane": (10, "the reference work's", ""),
    "lattice.chordwise_elements": (15, "the reference work's", ""),
    "lattice.spanwise_elements": (15, "the reference work's", ""),
    "lattice.total_rows": (50, "rows of wing and wake (the reference work's)",
                           "rows of wing and wake"),
    "rom.n_aero_modes": (9, "the reference work's", ""),
    "modes.condensation": ("inplane-modes", "\"inplane-modes\" = the reference work's model; "
                           "\"full\" = converged",
                           "changed from the reference work's \"inplane-modes\"; \"full\" = "
                           "converged"),
    "lattice.wall_image": (True, "", "changed from the default true"),
    "lattice.leading_edge": ("full", "", "changed from the default \"full\""),
    "lattice.load_point": ("quarter-chord", "",
                           "changed from the default \"quarter-chord\" (on the bound vortex)"),
    "rom.selection": ("slowest", "", "changed from the default \"slowest\" (the reference "
                      "work's rule)"),
}

_FIXED_NOTES = {
    "model.choices": "\"reference-work\" or \"recommended\"; [modes], [lattice], [rom] override",
    "geometry.semi_span": "m",
    "geometry.sensors": "name = {x_c = x / c, y_b = y / b}; \"tip\" (1, 1) is implicit",
}


_NEW_WING_NOTES = {
    "geometry.root_chord": "m", "geometry.leading_edge_sweep_deg": "deg from the spanwise axis",
    "geometry.thickness": "m", "geometry.clamp_start_c": "x / root_chord",
    "geometry.clamp_end_c": "x / root_chord", "damping.zeta_1": "first-mode damping ratio",
    "air.density": "kg/m^3, assumed (sea level)", "lattice.total_rows": "rows of wing and wake",
}


def _comments(body: dict[str, dict[str, Any]], reference_wing: bool = True) -> dict[str, str]:
    """The comments of a written case: the reference case's published, assumed and measured
    values marked (and changes from them) for the reference wing; units alone otherwise."""
    out = dict(_FIXED_NOTES)
    if not reference_wing:
        out.update(_NEW_WING_NOTES)
    for path, (reference, same, changed) in _REFERENCE_NOTES.items():
        if not reference_wing and path not in CHOICE_SETS["reference-work"]:
            continue  # a new wing's file marks only where it keeps a reference-work choice
        section, name = path.split(".")
        value = body[section].get(name)
        if isinstance(reference, float) and isinstance(value, float):
            # to 12 digits: an old file's 0.0023812499999999997 is still 3/32 in
            equal = math.isclose(value, reference, rel_tol=1e-12)
        else:
            equal = value == reference and type(value) is type(reference)
        note = same if equal else changed
        if note:
            out[path] = note
    e = body["material"]["youngs_modulus"]
    out["material.youngs_modulus"] = ("Pa, or \"calibrate\" to calibration_frequency_hz"
                                      if e == "calibrate" else "Pa")
    if e == "orthotropic":
        out["material.youngs_modulus"] = "E1, E2, G12 (Pa), nu12 and axis_1_deg below"
        out.update({"material.E1": "Pa, along axis 1", "material.E2": "Pa, across it",
                    "material.G12": "Pa", "material.axis_1_deg": "axis 1 from the x axis",
                    "material.poisson_ratio": "unused (orthotropic)"})
    if not math.isclose(body["air"]["density"], 1.225):
        out["air.density"] = "kg/m^3"
    if "mach" in body["air"]:
        out["air.mach"] = "Prandtl-Glauert correction of the lattice"
    if "trailing_edge_sweep_deg" in body["geometry"]:
        out["geometry.trailing_edge_sweep_deg"] = "deg from the spanwise axis, positive aft"
    if "half_thickness_x_c" in body["geometry"]:
        out["geometry.half_thickness_x_c"] = "x / local chord"
        out["geometry.half_thickness_t_c"] = "t / 2c there; h = 2 (t/2c) chord(y)"
    if e != "calibrate":
        out["material.calibration_frequency_hz"] = "Hz (used only with youngs_modulus = " \
                                                   "\"calibrate\")"
        named = [k for k, m in MATERIALS.items() if Material(**body["material"]) == m]
        if named and not reference_wing:
            out["material.youngs_modulus"] = (f"Pa ({named[0]}: typical values, "
                                              f"docs/reference-case.md; measure yours)")
    return out


def _suggest(key: str, valid: list[str]) -> str:
    near = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    return f"; did you mean {near[0]!r}?" if near else f"; valid keys: {', '.join(valid)}"


def _sensor_from_toml(name: str, value: Any) -> tuple[str, Any]:
    """One [geometry.sensors] entry: ("relative", (x_c, y_b)) or ("absolute", [x, y])."""
    path = f"geometry.sensors.{_toml.key(name)}"
    if isinstance(value, dict):
        valid = ["x_c", "y_b"]
        for k in value:
            if k not in valid:
                raise CaseError(f"unknown key {path}.{_toml.key(k)}{_suggest(k, valid)}")
        missing = [k for k in valid if k not in value]
        if missing:
            raise CaseError(f"{path} needs {' and '.join(missing)}: write "
                            f"{_toml.key(name)} = {{x_c = x / root_chord, y_b = y / semi_span}}")
        return "relative", (value["x_c"], value["y_b"])
    if isinstance(value, list) and len(value) == 2:
        return "absolute", value
    raise CaseError(f"{path} must be {{x_c = x / root_chord, y_b = y / semi_span}} "
                    f"(or an absolute [x, y] in m); got {_show(value)}")


def _geometry_from_dict(data: dict[str, Any]) -> Geometry:
    kwargs = dict(data)
    for rel, absolute in (("clamp_start_c", "clamp_start"), ("clamp_end_c", "clamp_end")):
        if rel in kwargs and absolute in kwargs:
            raise CaseError(f"give geometry.{rel} (fraction of the root chord) or "
                            f"geometry.{absolute} (m), not both")
    sensors = kwargs.pop("sensors", None)
    if sensors is None:
        return Geometry(**kwargs)
    if not isinstance(sensors, dict):
        raise CaseError(f"geometry.sensors must be a table of name = {{x_c = ..., y_b = ...}}; "
                        f"got {_show(sensors)}")
    parsed = {name: _sensor_from_toml(name, v) for name, v in sensors.items()}
    # Build without sensors first: the points are checked against its planform.
    plain = Geometry(**kwargs)
    pf = plain.planform_shape()
    relative = {}
    for name, (kind, point) in parsed.items():
        if kind == "absolute":
            relative[name] = _absolute_point(name, point, pf)
        else:
            relative[name] = _relative_point(name, point[0], point[1], pf)
    return dataclasses.replace(plain, sensor_points=relative)


_GEOMETRY_KEYS = ["planform", "root_chord", "leading_edge_sweep_deg", "semi_span", "thickness",
                  "clamp_start_c", "clamp_end_c", "sensors", "trailing_edge_sweep_deg",
                  "half_thickness_x_c", "half_thickness_t_c", "clamp_start", "clamp_end"]


def _section_keys(cls: type) -> list[str]:
    """Keys of a section in a case file (for Geometry the first 11; then the legacy ones)."""
    return _GEOMETRY_KEYS if cls is Geometry else [f.name for f in dataclasses.fields(cls)]


def _section_from_dict(name: str, cls: type, data: Any):
    if not isinstance(data, dict):
        raise CaseError(f"[{name}] must be a table; got {_show(data)}")
    valid = _section_keys(cls)
    for key in data:
        if key not in valid:
            owners = [n for n, sc in _SECTIONS.items() if key in _section_keys(sc)]
            hint = (f"; it belongs in {' or '.join(f'[{n}]' for n in owners)}" if owners
                    else _suggest(str(key), valid[:11]))
            raise CaseError(f"unknown key {name}.{_toml.key(str(key))}{hint}")
    if cls is Geometry:
        return _geometry_from_dict(data)
    return cls(**data)


#: Keys a case writes only when they differ from their default: added after case files
#: existed, so that those files, and the cache keys of their models, stay as they were.
_OMITTED_AT_DEFAULT: dict[str, dict[str, Any]] = {
    "geometry": {"trailing_edge_sweep_deg": 0.0, "half_thickness_x_c": None,
                 "half_thickness_t_c": None},
    "material": {"E1": None, "E2": None, "G12": None, "nu12": None, "axis_1_deg": 0.0},
    "air": {"mach": 0.0},
    "modes": {"source": "plate", "file": None, "frequencies_hz": None,
              "generalized_masses": None, "mass_unit": "kg", "length_unit": None},
}


@dataclass(frozen=True)
class Case:
    """A complete, validated case description.  See the section classes for fields.

    Besides each section's own ranges, the case checks what depends on two
    sections: the lattice size N (wing + wake elements) on this planform,
    ``rom.n_aero_modes <= N``, and that the mesh resolves the clamp.
    """

    geometry: Geometry = field(default_factory=Geometry)
    material: Material = field(default_factory=Material)
    fe: FiniteElements = field(default_factory=FiniteElements)
    modes: Modes = field(default_factory=Modes)
    damping: Damping = field(default_factory=Damping)
    air: Air = field(default_factory=Air)
    lattice: Lattice = field(default_factory=Lattice)
    rom: ReducedOrder = field(default_factory=ReducedOrder)
    model: ModelChoices = field(default_factory=ModelChoices)

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise CaseError(f"Case.{name} must be a {cls.__name__}; "
                                f"got {type(getattr(self, name)).__name__}")
        for path, value in CHOICE_SETS[self.model.choices].items():
            section, name = path.split(".")  # what the case does not set, its choices give
            sec = getattr(self, section)
            if getattr(sec, name) is None or name in _chosen(sec):
                new = dataclasses.replace(sec, **{name: value})
                _set(new, "_chosen", _chosen(sec) | {name})
                _set(self, section, new)
        g, lat = self.geometry, self.lattice
        pf = g.planform_shape()
        n_wing = lattice_wing_elements(pf, lat.chordwise_elements, lat.spanwise_elements)
        n = lat.n_unknowns(pf)
        if n > MAX_LATTICE_UNKNOWNS:
            raise CaseError(
                f"lattice: chordwise_elements = {lat.chordwise_elements}, spanwise_elements = "
                f"{lat.spanwise_elements}, total_rows = {lat.total_rows} give N = {n_wing} wing "
                f"+ {n - n_wing} wake = {n} unknowns; at most {MAX_LATTICE_UNKNOWNS} (dense "
                f"N x N matrices, ~2.6 GB at the limit)")
        if self.rom.n_aero_modes > n:
            raise CaseError(f"rom.n_aero_modes must be within [1, {n}] (the lattice unknowns N);"
                            f" got {self.rom.n_aero_modes}")
        self._check_clamp_resolution()

    def _check_clamp_resolution(self) -> None:
        # The mesh moves the nearest root vertex onto each clamp end: an end less
        # than one element from a root corner would drag the corner, and two ends
        # within one element would share a vertex.
        g, fe = self.geometry, self.fe
        step = 1.0 / fe.root_divisions
        hint = (f"one root element is 1/{fe.root_divisions} of the chord at fe.mesh_level = "
                f"{fe.mesh_level}; raise fe.mesh_level or fe.base_divisions")
        for name, x in (("clamp_start_c", g.clamp_start_c), ("clamp_end_c", g.clamp_end_c)):
            for corner in (0.0, 1.0):
                if 0.0 < abs(x - corner) < step * (1 - 1e-9):
                    raise CaseError(f"geometry.{name} must be on the root corner x_c = "
                                    f"{corner:g} or at least one root element from it; got "
                                    f"{x!r} ({hint})")
        if g.clamp_end_c - g.clamp_start_c < step * (1 - 1e-9):
            raise CaseError(f"geometry.clamp_end_c - clamp_start_c must be at least one root "
                            f"element; got {g.clamp_start_c!r} to {g.clamp_end_c!r} ({hint})")

    @classmethod
    def default(cls) -> "Case":
        """The Duke delta-wing wind-tunnel model (``docs/reference-case.md``), with the
        reference work's model choices (it exists to reproduce that work)."""
        return cls()

    @classmethod
    def new(cls, planform: str = "trapezoid", root_chord: float = 0.1,
            semi_span: float | None = None, sweep_deg: float | None = None,
            thickness: float = 0.0015, clamp: tuple[float, float] = (0.0, 1.0),
            material: str | Material = "aluminium", zeta_1: float = GENERIC_ZETA_1) -> "Case":
        """A case for a new wing with the recommended model choices (``aeroplate case new``).

        ``planform`` "delta" or "trapezoid"; lengths in m; ``sweep_deg`` the leading-edge
        sweep (default 45 for a delta, 0 for a trapezoid: a rectangle); ``clamp`` the
        clamped part of the root as fractions of the root chord (default the whole root);
        ``material`` a preset of :data:`MATERIALS` or a :class:`Material`; ``zeta_1`` the
        first-mode damping ratio (default the generic :data:`GENERIC_ZETA_1`).  The grids
        are the defaults; ``[model] choices = "recommended"``.
        """
        if isinstance(material, str):
            if material not in MATERIALS:
                raise CaseError(f"material must be one of {', '.join(map(repr, MATERIALS))} "
                                f"or a Material; got {material!r}")
            material = MATERIALS[material]
        if not isinstance(material, Material):
            raise CaseError(f"material must be a preset name or a Material; got {material!r}")
        try:
            start, end = clamp
        except (TypeError, ValueError):
            raise CaseError(f"clamp must be (start, end) fractions of the root chord; got "
                            f"{clamp!r}") from None
        geometry = Geometry(planform, root_chord, sweep_deg, semi_span, thickness,
                            clamp_start_c=start, clamp_end_c=end)
        return cls(geometry=geometry, material=material, damping=Damping(zeta_1=zeta_1),
                   model=ModelChoices("recommended"))

    # -- the reference wing and what only it should inherit ----------------------------

    def is_reference_wing(self) -> bool:
        """The planform, chord, sweep, thickness and clamp of the reference case (its
        material, grids and model choices may differ: those are assumptions or models of
        the same wing)."""
        ref, g = Geometry(), self.geometry
        return all(math.isclose(float(getattr(g, k)), float(getattr(ref, k)), rel_tol=1e-12)
                   for k in ("root_chord", "leading_edge_sweep_deg", "semi_span", "thickness",
                             "clamp_start_c", "clamp_end_c")) and g.planform == ref.planform

    def reference_work_choices(self) -> dict[str, str]:
        """The fields of this case that hold the reference work's model choice where the
        recommended one differs ({"modes.condensation": "inplane-modes", ...})."""
        ref, rec = CHOICE_SETS["reference-work"], CHOICE_SETS["recommended"]
        out = {}
        for path, value in ref.items():
            section, name = path.split(".")
            if rec[path] != value and getattr(getattr(self, section), name) == value:
                out[path] = value
        return out

    def warnings(self) -> tuple[str, ...]:
        """What a wing other than the reference wing inherited from it: the reference work's
        model choices (docs/model-choices.md), the calibration to its 7.47-Hz first
        frequency, its measured damping (empty for the reference wing and for a new wing
        that gives its own: ``aeroplate case new`` writes them); and, for any wing, a
        choice whose results are not reproducible across machines (the "participation"
        ROM rule, docs/reproducibility.md)."""
        out = []
        if self.rom.selection == "participation":
            out.append("rom.selection = 'participation' ranks the aerodynamic eigenvalues by "
                       "residues that are ill-conditioned in the near-degenerate far-wake "
                       "cluster: the modes it keeps, and so every ROM result, can differ "
                       "between CPU kernels (docs/reproducibility.md); "
                       "'slowest-excluding-wake-relaxation' is the recommended rule")
        if self.is_reference_wing():
            return tuple(out)
        ref = self.reference_work_choices()
        if ref:
            named = ", ".join(f"{k} = {v!r}" for k, v in ref.items())
            out.append(f"this wing is not the reference wing but uses the reference work's "
                       f"model choices ({named}), which the docs measure as far too stiff and "
                       f"up to 40 % low on flutter (docs/model-choices.md, docs/limits.md); set "
                       f"[model] choices = \"recommended\" (aeroplate case new writes it)")
        m = self.material
        if m.calibrate and math.isclose(m.calibration_frequency_hz, 7.47) and \
                self.modes.source == "plate":  # imported modes do not use [material]
            out.append("material.youngs_modulus = 'calibrate' fits E to 7.47 Hz, the reference "
                       "wing's published first frequency, on another wing: give your "
                       "material's youngs_modulus in Pa (or your wing's measured first "
                       "frequency as calibration_frequency_hz)")
        if math.isclose(self.damping.zeta_1, 0.023):
            out.append("damping.zeta_1 = 0.023 is the reference wing's measured first-mode "
                       "damping ratio: give your wing's")
        return tuple(out)

    # -- dictionaries and TOML -------------------------------------------------------

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """JSON-ready {section: {key: value}}; sensors as {name: {"x_c", "y_b"}}."""
        out: dict[str, dict[str, Any]] = {}
        for name in _SECTIONS:
            section = getattr(self, name)
            body = {f.name: getattr(section, f.name) for f in dataclasses.fields(section)}
            for key, absent in _OMITTED_AT_DEFAULT.get(name, {}).items():
                if body.get(key) == absent:  # a key added later: files without it unchanged
                    del body[key]
            if name == "geometry":
                body["semi_span"] = float(body["semi_span"])
                body["sensors"] = {k: {"x_c": xc, "y_b": yb}
                                   for k, (xc, yb) in body.pop("sensor_points").items()}
            out[name] = body
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Case":
        """A case from {section: {key: value}} (the form of a case file; see to_dict)."""
        if not isinstance(data, dict):
            raise CaseError(f"a case must be a table of sections; got {type(data).__name__}")
        valid = list(_SECTIONS)
        for key, value in data.items():
            if key in _SECTIONS:
                continue
            shown = _toml.key(str(key))
            if not isinstance(value, dict):
                owners = [n for n, sc in _SECTIONS.items() if key in _section_keys(sc)]
                where = f"it belongs in {' or '.join(f'[{n}]' for n in owners)}" if owners else \
                    f"sections are {', '.join(f'[{n}]' for n in valid)}"
                raise CaseError(f"key {shown} is outside any section; {where}")
            raise CaseError(f"unknown section [{shown}]{_suggest(str(key), valid)}")
        return cls(**{name: _section_from_dict(name, sc, data.get(name, {}))
                      for name, sc in _SECTIONS.items()})

    def to_toml(self) -> str:
        """The case file: reads back (``from_toml_string``) to an equal case."""
        header = ("# aeroplate case file.  SI units; angles in degrees where the key ends in "
                  "_deg.\n"
                  "# The clamp and the sensor points are fractions of the root chord (x_c) and "
                  "the\n# semi-span (y_b): they follow an edited root_chord.")
        header += ("  Published, assumed and\n# measured values of the reference case are "
                   "marked: docs/reference-case.md.\n" if self.is_reference_wing() else "\n")
        if self.is_reference_wing() and self.model.choices == "reference-work":
            header += ("# This is the reference work's model of its wing (the reference case): "
                       "for a new wing\n# start from `aeroplate case new`, which writes the "
                       "recommended model choices.\n")
        header += "\n"
        body = self.to_dict()
        for path in CHOICE_SETS[self.model.choices]:  # the ones [model] gives: not written
            section, name = path.split(".")
            if name in _chosen(getattr(self, section)):
                body[section][name] = None
        if body["geometry"]["planform"] == "delta":
            body["geometry"]["semi_span"] = None
        body["geometry"]["sensors"] = {k: _toml.Inline(v)
                                       for k, v in body["geometry"]["sensors"].items()}
        return header + _toml.dumps(body, _comments(body, self.is_reference_wing()))

    @classmethod
    def from_toml_string(cls, text: str, source: str = "<string>") -> "Case":
        """A case from the text of a case file; ``source`` names it in messages."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"{source} is not valid TOML: {exc}") from None
        except (ValueError, RecursionError) as exc:  # e.g. an integer of > 4300 digits
            raise CaseError(f"{source} is not a readable TOML file: {exc}") from None
        if source == "<string>":
            return cls.from_dict(data)
        try:
            return cls.from_dict(data)
        except CaseError as exc:
            raise CaseError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> "Case":
        """Read a case file (UTF-8 TOML); every problem is a CaseError naming the file."""
        from .inputs import input_path
        p = input_path(path, "a case file path")
        try:
            with p.open("rb") as f:
                raw = f.read(MAX_CASE_FILE_BYTES + 1)  # bounded: /dev/zero is not a case file
        except OSError as exc:
            reason = exc.strerror or type(exc).__name__
            raise CaseError(f"cannot read case file {str(p)!r}: {reason}") from None
        if len(raw) > MAX_CASE_FILE_BYTES:
            raise CaseError(f"case file {str(p)!r} is larger than {MAX_CASE_FILE_BYTES} bytes; "
                            f"a case file is a few kB of TOML")
        try:
            text = raw.decode("utf-8-sig")  # a byte-order mark (some Windows editors) dropped
        except UnicodeDecodeError as exc:
            raise CaseError(f"case file {str(p)!r} is not UTF-8 text: byte "
                            f"0x{raw[exc.start]:02x} at offset {exc.start}") from None
        case = cls.from_toml_string(text, source=f"case file {str(p)!r}")
        table = case.modes.file
        if table is not None and not Path(table).is_absolute():  # relative to the case file
            modes = dataclasses.replace(case.modes, file=str((p.parent / table).resolve()))
            case = dataclasses.replace(case, modes=modes)
        return case

    @classmethod
    def validate_file(cls, path: str | Path) -> "Case":
        """Load and check a case file, returning the case (for ``aeroplate case validate``).

        Raises
        ------
        CaseError
            One line naming the file and the first problem: unreadable, not
            UTF-8, not TOML, an unknown key, or a value out of its range.
        """
        return cls.from_toml(path)

    # -- derived -----------------------------------------------------------------------

    def key(self, *sections: str) -> str:
        """A hash of the named sections (all when none), for caching derived data."""
        d = self.to_dict()
        chosen = {k: d[k] for k in (sections or tuple(_SECTIONS))}
        if "lattice" in chosen and "mach" in d["air"]:  # the lattice's compressibility
            chosen["lattice"] = {**chosen["lattice"], "mach": d["air"]["mach"]}
        if "modes" in chosen and self.modes.source == "file":  # the table's content
            try:
                digest = hashlib.sha256(Path(self.modes.file).read_bytes()).hexdigest()
            except OSError:
                digest = "unreadable"  # the build names the problem
            chosen["modes"] = {**chosen["modes"], "file_sha256": digest}
        return hashlib.sha256(json.dumps(chosen, sort_keys=True).encode()).hexdigest()[:20]
