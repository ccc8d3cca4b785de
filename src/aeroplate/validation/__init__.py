"""The validation suite: the package against tests, other codes and analytic results.

:func:`validation` computes every row of docs/validation.md; ``aeroplate validation``
prints and writes it.  Each row names its reference, what kind of reference it is
(``"test"``, ``"other code"``, ``"analytic"``), the tolerance and why that tolerance.

Rows:

- ``default-wing-modes``: the default (reference-work) model's plate frequencies against
  the ground-vibration test of the Duke delta wing (mode 1 is calibrated to the published
  finite-element value, so it is not a check and is left out);
- ``default-wing-lift-slope``: the rigid delta's lift slope on the reference grid against
  the grid limit of the same lattice equations;
- ``agard445-lift-slope``, ``agard445-lift-slope-compressibility``: the AGARD 445.6
  planform's incompressible lift slope (grid limit) and its Prandtl-Glauert rise at
  Mach 0.499 against the Helmbold-DATCOM lifting-surface formula;
- ``agard445-plate-modes``: the package's own plate model of the wing (orthotropic
  mahogany, NACA 65A004 thickness) against Yates's finite-element frequencies;
- ``agard445-measured-modes-M0.499``, ``-M0.678`` and ``agard445-plate-M0.499``,
  ``-M0.678``: flutter speed index and frequency ratio with Yates's finite-element modes
  imported, and with the own plate's modes, against the wind-tunnel test, with the
  tolerance the established codes reach at the same point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import agard445


@dataclass(frozen=True)
class ValidationRow:
    """One comparison: a computed ``value`` against a ``reference``.

    ``relative_error`` = value / reference - 1; ``passed``: |relative_error| <= tolerance.
    """

    name: str
    quantity: str
    value: float
    reference: float
    reference_kind: str
    tolerance: float
    source: str
    why: str

    @property
    def relative_error(self) -> float:
        return self.value / self.reference - 1.0

    @property
    def passed(self) -> bool:
        return abs(self.relative_error) <= self.tolerance

    def to_dict(self) -> dict:
        return {"name": self.name, "quantity": self.quantity, "value": self.value,
                "reference": self.reference, "reference_kind": self.reference_kind,
                "relative_error": self.relative_error, "tolerance": self.tolerance,
                "passed": self.passed, "source": self.source, "why": self.why}


@dataclass(frozen=True)
class Sensitivity:
    """A flutter result of an AGARD case on another lattice or aerodynamic model."""

    name: str
    lattice: str
    aero: str
    flutter_speed_m_s: float
    flutter_speed_index: float
    frequency_ratio: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class ValidationReport:
    """The rows, the sensitivities (full run only) and the flutter results behind them."""

    cases: tuple[ValidationRow, ...]
    sensitivity: tuple[Sensitivity, ...]
    quick: bool
    notes: tuple[str, ...] = ()
    flutter: dict = field(default_factory=dict, compare=False)  # name -> FlutterResult

    def to_dict(self) -> dict:
        from .._version import __version__
        return {"cases": [r.to_dict() for r in self.cases],
                "passed": sum(r.passed for r in self.cases), "total": len(self.cases),
                "sensitivity": [s.to_dict() for s in self.sensitivity],
                "quick": self.quick, "notes": list(self.notes),
                "package_version": __version__}


DEFAULT_MODES_TOLERANCE = 0.05
DEFAULT_MODES_WHY = ("the reference work's own finite-element model misses the test by up to "
                     "4.0 % (mode 3); 5 % allows that model error plus 1 % of mesh error")
LIFT_SLOPE_TOLERANCE = 0.05
LIFT_SLOPE_WHY = ("the Helmbold-DATCOM formula is exact in the 2-D and slender-wing limits "
                  "and a semi-empirical fit between them; lifting-surface solutions of "
                  "straight-tapered wings lie within a few per cent of it")
DATCOM = ("Helmbold-Diederich lifting-surface formula as in USAF DATCOM 4.1.3.2 with "
          "kappa = 1: C_La = 2 pi A / (2 + sqrt(A^2 beta^2 (1 + tan^2 L_c/2 / beta^2) + 4))")
YATES = "Yates, NASA TM-100492 (1987) / AGARD-R-765 (1988): flutter test in air"


def datcom_lift_slope(aspect_ratio: float, tan_half_chord_sweep: float,
                      mach: float = 0.0) -> float:
    """Lift slope (per rad) of a straight-tapered wing by the Helmbold-DATCOM formula."""
    b2 = 1.0 - mach * mach
    A = aspect_ratio
    return 2 * math.pi * A / (2 + math.sqrt(A * A * (b2 + tan_half_chord_sweep**2) + 4))


def _onset(result):
    """(speed, frequency) of the first physical flutter onset of a study's first angle: the
    tracked branches' (artifacts excluded), or None."""
    first = result.branches[0].first_physical_onset if result.branches else None
    return None if first is None else (first["speed_m_s"], first["frequency_hz"])


AGARD_CASES = (("measured-modes", agard445.measured_modes_case),
               ("plate", agard445.plate_case))


def _agard_rows(quick: bool, progress):
    rows, sens, flutter, notes = [], [], {}, []
    for kind, make in AGARD_CASES:
        r, s, f, n = _agard_flutter_rows(kind, make, quick, progress)
        rows, sens, notes = rows + r, sens + s, notes + n
        flutter.update(f)
    return rows, sens, flutter, notes


def _plate_mode_rows(progress):
    from ..model import build
    if progress is not None:
        progress.note("AGARD 445.6: the own plate model's modes")
    f = build(agard445.plate_case(), warn=False).structure.frequencies_hz
    return [ValidationRow(
        "agard445-plate-modes", f"frequency_hz_mode_{k + 1}", float(f[k]), ref,
        "other code", AGARD_MODES_TOLERANCE, "Yates's finite-element model of the wing "
        "(NASA TM-100492)", AGARD_MODES_WHY) for k, ref in enumerate(agard445.FE_FREQUENCIES_HZ)]


AGARD_MODES_TOLERANCE = 0.075
AGARD_MODES_WHY = ("Yates's own finite-element model misses the ground-vibration test by up "
                   "to 7.1 % (mode 4); an equivalent plate (Kolonay's moduli, the NACA 65A004 "
                   "thickness) is a model of the same wood of that accuracy, not a copy of "
                   "Yates's")


def _agard_flutter_rows(kind, make, quick: bool, progress):
    from ..model import build
    rows, sens, flutter, notes = [], [], {}, []
    lattices = [(10, 12, 40)] if quick else [(10, 12, 40), (15, 18, 60)]
    for mach, point in agard445.TEST_POINTS.items():
        name = f"agard445-{kind}-M{mach:.3f}"
        low = 0.8 * point.speed
        speeds = [low + 2.0 * k for k in range(int(0.4 * point.speed / 2.0) + 1)]
        for i, (km, kn, total) in enumerate(lattices):
            case = make(mach, km, kn, total)
            model = build(case, warn=False)
            for aero in (("rom",) if quick or i else ("rom", "full")):
                if progress is not None:
                    progress.note(f"{name}: flutter, {km} x {kn} lattice, {aero}")
                result = model.flutter(0.0, speeds=speeds, aero=aero)
                onset = _onset(result)
                if onset is None:
                    notes.append(f"{name} ({km} x {kn}, {aero}): no flutter onset between "
                                 f"{speeds[0]:.0f} and {speeds[-1]:.0f} m/s")
                    continue
                U, f = onset
                index = agard445.flutter_speed_index(U, point.mass_ratio)
                ratio = agard445.frequency_ratio(f)
                if i == 0 and aero == "rom":
                    flutter[name] = result
                    for quantity, value, test in (
                            ("flutter_speed_index", index, point.flutter_speed_index),
                            ("frequency_ratio", ratio, point.frequency_ratio)):
                        peers = agard445.peer_errors(mach, quantity) or \
                            agard445.peer_errors(0.499, quantity)
                        tol = max(abs(e) for e in peers)
                        where = "" if agard445.peer_errors(mach, quantity) else \
                            " (no peer frequency published at this Mach: those at 0.499)"
                        rows.append(ValidationRow(
                            name, quantity, value, test, "test", tol, YATES,
                            f"as close to the test as the established codes: their errors "
                            f"{', '.join(f'{100 * e:+.1f} %' for e in peers)}{where}"))
                else:
                    sens.append(Sensitivity(name, f"{km} x {kn}, {total - km} wake rows", aero,
                                            U, index, ratio))
    if kind == "measured-modes":
        m = agard445.implied_wing_mass(agard445.TEST_POINTS[0.499])
        notes.append(f"AGARD 445.6: the test's mass ratio implies a wing mass of {m:.3f} kg; "
                     f"the imported modes carry their own mass normalization (Yates's "
                     f"model), so the mass ratio enters only the speed index, as published")
    else:
        m = agard445.plate_mass(build(make(), warn=False).structure, make())
        gap = m / agard445.implied_wing_mass(agard445.TEST_POINTS[0.499]) - 1
        notes.append(f"AGARD 445.6 plate model: its own mass is {m:.3f} kg (density 381.98 "
                     f"kg/m^3 times the NACA 65A004 volume), {100 * gap:+.1f} % from the mass "
                     f"the test's mass ratio implies; the modes are the plate's, the speed "
                     f"index uses the test's mass ratio, as published")
    return rows, sens, flutter, notes


def _lift_rows():
    from ..aero.vlm import lift_convergence
    from ..case import Case, Lattice
    from ..aero.report import steady_report
    rows = []
    report = steady_report(Case.default(), 1.0)
    rows.append(ValidationRow(
        "default-wing-lift-slope", "lift_slope_per_rad", report.steady.lift_slope_per_rad,
        report.convergence.converged_lift_slope_per_rad, "analytic", 0.08,
        "grid limit (Richardson) of the same lattice equations on km, 2 km, 4 km",
        "the reference grid keeps its cut leading-edge elements whole, which adds lift: "
        "its known grid error is +6.9 % (docs/reference-case.md); a larger error is a "
        "regression of the lattice"))
    case = agard445.measured_modes_case()
    pf = case.geometry.planform_shape()
    settings = Lattice(chordwise_elements=8, spanwise_elements=10, total_rows=10,
                       load_point="quarter-chord")
    aspect = 2 * pf.semi_span**2 / pf.area  # full wing: (2 b)^2 / (2 S)
    tan_mid = (pf.tan_sweep + pf.tan_trailing_sweep) / 2
    slope = {m: lift_convergence(pf, settings, m).converged_lift_slope_per_rad
             for m in (0.0, 0.499)}
    rows.append(ValidationRow(
        "agard445-lift-slope", "lift_slope_per_rad", slope[0.0],
        datcom_lift_slope(aspect, tan_mid), "analytic", LIFT_SLOPE_TOLERANCE, DATCOM,
        LIFT_SLOPE_WHY))
    rows.append(ValidationRow(
        "agard445-lift-slope-compressibility", "lift_slope_ratio_M0.499", slope[0.499] /
        slope[0.0], datcom_lift_slope(aspect, tan_mid, 0.499) / datcom_lift_slope(
            aspect, tan_mid), "analytic", 0.02, DATCOM,
        "the formula's Mach dependence is the Prandtl-Glauert (Goethert) rule itself; the "
        "ratio removes its incompressible fit error, leaving that of the lattice's finite "
        "aspect-ratio effect (about 1 %)"))
    return rows


def _default_mode_rows():
    from ..case import Case
    from ..model import build
    from ..reference import EXPERIMENT_FREQUENCIES_HZ
    f = build(Case.default(), warn=False).structure.frequencies_hz
    return [ValidationRow(
        "default-wing-modes", f"frequency_hz_mode_{k + 1}", float(f[k]),
        EXPERIMENT_FREQUENCIES_HZ[k], "test", DEFAULT_MODES_TOLERANCE,
        "ground-vibration test of the Duke delta wing (docs/reference-case.md)",
        DEFAULT_MODES_WHY) for k in range(1, min(len(EXPERIMENT_FREQUENCIES_HZ), f.size))]


def validation(quick: bool = False, progress=None) -> ValidationReport:
    """Run the validation suite (``quick``: the case lattices only, the ROM only)."""
    if progress is not None:
        progress.note("default wing: modes against the ground-vibration test")
    rows = _default_mode_rows()
    if progress is not None:
        progress.note("rigid lift slopes and their grid limits")
    rows += _lift_rows()
    rows += _plate_mode_rows(progress)
    agard, sens, flutter, notes = _agard_rows(quick, progress)
    return ValidationReport(tuple(rows + agard), tuple(sens), quick, tuple(notes), flutter)
