"""Modes imported from a table: another code's (or a test's) mode shapes on the lattice.

A case with ``[modes] source = "file"`` takes its structural model from a CSV table of
points x modes, or a universal file (UFF 15/2411 nodes and 55 normal modes), instead of the
plate finite elements (docs/imported-modes.md):

    point, x_in, y_in, mode1_dz_in, mode2_dz_in, ...

The vertical deflection of each mode is known at the table's points only; the lattice
needs values and streamwise slopes at its own points.  They come from a thin-plate
spline through the points (the surface spline of Harder and Desmarais, the "infinite
plate spline" of NASTRAN and ZAERO):

    w(x, y) = a0 + a1 x + a2 y + sum_i c_i r_i^2 ln r_i,   r_i = |(x, y) - p_i|,

interpolating every point exactly, with sum c_i = sum c_i x_i = sum c_i y_i = 0.  Its
slope is analytic: d(r^2 ln r)/dx = (x - x_i)(2 ln r + 1).  How well it represents the
modes between the points is measured, not assumed: the spline is fitted again with every
k-th point held back and its error at those points reported.

The modes are normalized as the table states: sum M phi_k^2 = m_k (the generalized
masses, in the case's mass unit times the table's length unit squared); the package's
mass-normalized shapes are then W_k = phi_k / sqrt(m_k M_unit), m kg^-0.5 per the
package's convention (the length unit cancels in a mass normalization).

Imported modes carry no von Karman coefficients (no in-plane field, no stiffness
matrix): they serve the linear analyses only, and a nonlinear one is refused by name.
"""

from __future__ import annotations

import csv
import hashlib
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._arrays import readonly as _readonly
from ..case import LENGTH_UNITS, MASS_UNITS  # noqa: F401  (the case's choices)
from ..errors import CaseError
from .modal import ModalDynamics, ModeShapes, as_points


NONLINEAR_REFUSAL = ("imported modes carry no von Karman coefficients (no in-plane field or "
                     "stiffness matrix): a case with [modes] source = \"file\" serves the "
                     "linear analyses only (static and flutter with nonlinear = false)")

_UNIT = re.compile(r"^(?P<name>.*?)(?:\s*\[(?P<b>[^\]]+)\]|_(?P<s>m|mm|cm|in|ft))$")


@dataclass(frozen=True)
class ModeTable:
    """A table of mode deflections read from a file, in SI units.

    Attributes
    ----------
    points : (2, n_points) x, y of the table's points, m
    deflections : (n_points, n_modes) vertical deflection phi as tabulated (file units)
    names : the mode columns' names
    length_unit : the unit of the table's lengths
    sha256 : digest of the file's bytes (the cache key of what is built from it)
    """

    points: np.ndarray
    deflections: np.ndarray
    names: tuple[str, ...]
    length_unit: str
    sha256: str


def _split_unit(name: str, path: str) -> tuple[str, str | None]:
    m = _UNIT.match(name.strip())
    if not m:
        return name.strip(), None
    unit = (m.group("b") or m.group("s")).strip()
    if unit not in LENGTH_UNITS:
        raise CaseError(f"{path}: column {name!r} states the unit {unit!r}; expected a length "
                        f"unit ({', '.join(LENGTH_UNITS)})")
    return m.group("name").strip(), unit


def read_mode_table(path: str | Path, length_unit: str | None = None) -> ModeTable:
    """Read a CSV mode table: an optional point-id column, x and y, then one column per mode.

    Units come from the column names (``x_in``, ``x [mm]``) or, where the names state none,
    from ``length_unit``; a name that disagrees with ``length_unit`` is refused.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise CaseError(f"modes.file {str(p)!r} cannot be read: "
                        f"{exc.strerror or type(exc).__name__}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CaseError(f"modes.file {str(p)!r} is not UTF-8 text (byte "
                        f"0x{raw[exc.start]:02x} at offset {exc.start})") from None
    rows = [r for r in csv.reader(io.StringIO(text))
            if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 4:
        raise CaseError(f"modes.file {str(p)!r} needs a header row and at least 3 points; got "
                        f"{len(rows)} rows")
    header = [h.strip() for h in rows[0]]
    split = [_split_unit(h, f"modes.file {str(p)!r}") for h in header]
    bare = [s[0].lower() for s in split]
    start = 1 if bare[0] in ("point", "id", "node", "grid") else 0
    if bare[start:start + 2] != ["x", "y"]:
        raise CaseError(f"modes.file {str(p)!r}: the columns must be [point,] x, y, then one "
                        f"per mode; got {', '.join(header)}")
    mode_cols = list(range(start + 2, len(header)))
    if not mode_cols:
        raise CaseError(f"modes.file {str(p)!r} has no mode columns after x and y")
    units = {s[1] for s in split[start:] if s[1] is not None}
    if length_unit is not None:
        units.add(length_unit)
    if len(units) > 1:
        raise CaseError(f"modes.file {str(p)!r}: the lengths must share one unit (the case "
                        f"and the column names state {', '.join(sorted(units))})")
    if not units:
        raise CaseError(f"modes.file {str(p)!r} states no length unit: name the columns "
                        f"x_m, y_m, ... or x [mm], ..., or give modes.length_unit")
    unit = units.pop()
    try:
        data = np.array([[float(v) for v in r[start:]] for r in rows[1:]], dtype=float)
    except ValueError as exc:
        raise CaseError(f"modes.file {str(p)!r}: {exc}") from None
    if data.ndim != 2 or data.shape[1] != len(header) - start:
        raise CaseError(f"modes.file {str(p)!r}: every row needs {len(header)} values")
    if not np.all(np.isfinite(data)):
        raise CaseError(f"modes.file {str(p)!r} holds a value that is not a finite number")
    xy = data[:, :2].T * LENGTH_UNITS[unit]
    if np.unique(np.round(xy / max(np.ptp(xy), 1e-300), 12), axis=1).shape[1] != xy.shape[1]:
        raise CaseError(f"modes.file {str(p)!r} lists a point twice")
    return ModeTable(_readonly(xy), _readonly(data[:, 2:]),
                     tuple(split[i][0] for i in mode_cols), unit,
                     hashlib.sha256(raw).hexdigest())


UFF_SUFFIXES = (".uff", ".unv")


@dataclass(frozen=True)
class FileModes:
    """Modes read from a file that states their frequencies and generalized masses (UFF)."""

    table: ModeTable
    frequencies_hz: tuple[float, ...]
    generalized_masses: tuple[float, ...] | None  # None: the file states none (0)


def read_uff_modes(path: str | Path, length_unit: str | None = None) -> FileModes:
    """Normal modes from a universal file: nodes from dataset 15 or 2411, one dataset 55
    (analysis type 2, normal mode) per mode, its z translation (r3) the deflection, its
    frequency and modal mass; lengths in the unit of dataset 164 (divided by its length
    factor to metres) or ``length_unit``."""
    p = Path(path)
    try:
        import pyuff
    except ImportError:
        raise CaseError(f"modes.file {str(p)!r} is a universal file: reading it needs pyuff "
                        f"(pip install 'aeroplate[uff]')") from None
    if not p.is_file():
        raise CaseError(f"modes.file {str(p)!r} cannot be read: no such file")
    try:
        sets = pyuff.UFF(str(p)).read_sets()
    except Exception as exc:  # pyuff raises bare Exceptions for malformed files
        raise CaseError(f"modes.file {str(p)!r} is not a readable universal file: "
                        f"{exc}") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    nodes = [d for d in sets if d.get("type") in (15, 2411)]
    modes = [d for d in sets if d.get("type") == 55]
    if not nodes:
        raise CaseError(f"modes.file {str(p)!r} has no node coordinates (dataset 15 or 2411)")
    other = sorted({int(d.get("analysis_type", -1)) for d in modes} - {2})
    if other:
        raise CaseError(f"modes.file {str(p)!r}: dataset 55 of analysis type "
                        f"{', '.join(map(str, other))}; only normal modes (type 2) are read")
    if not modes:
        raise CaseError(f"modes.file {str(p)!r} has no normal modes (dataset 55, analysis "
                        f"type 2)")
    numbers = [int(d["mode_n"]) for d in modes]
    if len(set(numbers)) != len(numbers):
        raise CaseError(f"modes.file {str(p)!r} lists a mode number twice: {numbers}")
    modes = [modes[i] for i in np.argsort(numbers)]
    coords = {}
    for d in nodes:
        for n, x, y in zip(d["node_nums"], d["x"], d["y"]):
            coords[int(n)] = (float(x), float(y))
    units = [d for d in sets if d.get("type") == 164]
    if units and length_unit is not None and not np.isclose(
            1.0 / float(units[0]["length"]), LENGTH_UNITS[length_unit], rtol=1e-4):
        raise CaseError(f"modes.length_unit = {length_unit!r} disagrees with the file's "
                        f"dataset 164 (length factor {float(units[0]['length']):g} per m)")
    if units and length_unit is None:
        scale = 1.0 / float(units[0]["length"])
        unit = f"1/{float(units[0]['length']):g} m (dataset 164)"
    elif length_unit is not None:
        scale, unit = LENGTH_UNITS[length_unit], length_unit
    else:
        raise CaseError(f"modes.file {str(p)!r} states no units (no dataset 164): give "
                        f"modes.length_unit")
    ids = [int(n) for n in modes[0]["node_nums"]]
    missing = [n for n in ids if n not in coords]
    if missing:
        raise CaseError(f"modes.file {str(p)!r}: nodes {missing[:5]} of the modes have no "
                        f"coordinates in dataset 15/2411")
    W = np.zeros((len(ids), len(modes)))
    for k, d in enumerate(modes):
        if [int(n) for n in d["node_nums"]] != ids:
            raise CaseError(f"modes.file {str(p)!r}: mode {int(d['mode_n'])} is given at other "
                            f"nodes than mode {int(modes[0]['mode_n'])}")
        W[:, k] = np.asarray(d["r3"], dtype=float)
    xy = np.array([coords[n] for n in ids], dtype=float).T * scale
    table = ModeTable(_readonly(xy), _readonly(W),
                      tuple(f"mode{int(d['mode_n'])}" for d in modes), unit,
                      hashlib.sha256(p.read_bytes()).hexdigest())
    masses = [float(d.get("modal_m") or 0.0) for d in modes]
    return FileModes(table, tuple(float(d["freq"]) for d in modes),
                     tuple(masses) if min(masses) > 0 else None)


def _kernel(r: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(r > 0, r * r * np.log(np.where(r > 0, r, 1.0)), 0.0)


@dataclass(frozen=True, eq=False)
class SurfaceSpline:
    """The thin-plate spline through points (2, n) of values (n, m); lengths in m.

    Coordinates are scaled by ``scale`` (m) before the kernel, which only conditions the
    system: the interpolant is the same (r^2 ln r changes by a multiple of r^2, which the
    side conditions cancel).
    """

    points: np.ndarray
    weights: np.ndarray
    affine: np.ndarray
    scale: float

    @classmethod
    def fit(cls, points: np.ndarray, values: np.ndarray) -> "SurfaceSpline":
        p = np.asarray(points, dtype=float)
        scale = float(max(np.ptp(p[0]), np.ptp(p[1]), 1e-300))
        s = p / scale
        n = s.shape[1]
        r = np.hypot(s[0][:, None] - s[0][None, :], s[1][:, None] - s[1][None, :])
        P = np.vstack([np.ones(n), s[0], s[1]]).T
        A = np.zeros((n + 3, n + 3))
        A[:n, :n], A[:n, n:], A[n:, :n] = _kernel(r), P, P.T
        rhs = np.zeros((n + 3, np.shape(values)[1]))
        rhs[:n] = values
        try:
            sol = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:
            raise CaseError("the mode table's points are collinear: a surface spline needs "
                            "points spread over the planform") from None
        return cls(_readonly(s), _readonly(sol[:n]), _readonly(sol[n:]), scale)

    def evaluate(self, points) -> ModeShapes:
        """Values (n_points, m) and x-, y-slopes (per m) at points (2, n_points), m."""
        q = np.asarray(points, dtype=float) / self.scale
        dx = q[0][:, None] - self.points[0][None, :]
        dy = q[1][:, None] - self.points[1][None, :]
        r = np.hypot(dx, dy)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = np.where(r > 0, 2.0 * np.log(np.where(r > 0, r, 1.0)) + 1.0, 0.0)
        a = self.affine
        value = _kernel(r) @ self.weights + a[0] + q[0][:, None] * a[1] + q[1][:, None] * a[2]
        sx = (dx * g) @ self.weights + a[1]
        sy = (dy * g) @ self.weights + a[2]
        return ModeShapes(value, sx / self.scale, sy / self.scale)


def held_back_error(points: np.ndarray, values: np.ndarray, every: int = 7) -> np.ndarray:
    """Relative error (n_modes,) of the spline at every ``every``-th point, fitted without
    them: max |w_spline - w| / max |w| over the held-back points, per mode."""
    n = points.shape[1]
    held = np.zeros(n, dtype=bool)
    held[every // 2::every] = True
    fit = SurfaceSpline.fit(points[:, ~held], values[~held])
    err = np.abs(fit.evaluate(points[:, held]).value - values[held]).max(axis=0)
    return err / np.maximum(np.abs(values).max(axis=0), 1e-300)


@dataclass(frozen=True, eq=False)
class ImportedModes(ModalDynamics):
    """A structural model made of imported modes (the linear part of a StructuralModel).

    Attributes
    ----------
    omega : (n,) rad/s, the stated frequencies
    spline : the mass-normalized shapes W (m kg^-0.5) through the table's points
    table : the table read
    interpolation_error : (n,) relative spline error at held-back points
    thickness : m, the case's reference thickness (outputs in thicknesses h)
    zeta_1, damping_rule : modal damping as for the plate (docs/model.md section 2.3)
    generalized_masses : (n,) as stated, in ``mass_unit`` x length unit^2
    """

    omega: np.ndarray
    spline: SurfaceSpline
    table: ModeTable
    interpolation_error: np.ndarray
    thickness: float
    zeta_1: float
    damping_rule: str
    generalized_masses: np.ndarray
    mass_unit: str
    source: str = "file"
    condensation: str = "none"
    calibrated: bool = False
    build_seconds: float = 0.0

    nonlinear_capable = False

    @property
    def cubic(self):
        raise CaseError(NONLINEAR_REFUSAL)

    def report(self, case) -> dict:
        """The JSON form of ``aeroplate modes`` for imported modes."""
        from .._version import __version__
        return {"source": "file", "file": case.modes.file, "n_points": self.table.points.shape[1],
                "length_unit": self.table.length_unit,
                "frequencies_hz": [float(v) for v in self.frequencies_hz],
                "generalized_masses": [float(v) for v in self.generalized_masses],
                "mass_unit": self.mass_unit,
                "interpolation_error": [float(v) for v in self.interpolation_error],
                "damping_ratios": [float(v) for v in self.damping_ratios],
                "table_sha256": self.table.sha256, "warnings": list(case.warnings()),
                "package_version": __version__}

    def shapes(self, points) -> ModeShapes:
        """Mode shapes and slopes at points ((2, n) or (n, 2), m) from the surface spline."""
        return self.spline.evaluate(as_points(points))


def imported_modes(case) -> ImportedModes:
    """The structural model of a case whose modes come from a table."""
    md = case.modes
    stated_f, stated_m = None, None
    if Path(md.file).suffix.lower() in UFF_SUFFIXES:
        read = read_uff_modes(md.file, md.length_unit)
        table, stated_f, stated_m = read.table, read.frequencies_hz, read.generalized_masses
    else:
        table = read_mode_table(md.file, md.length_unit)
    n = md.n_bending
    if n > len(table.names):
        raise CaseError(f"modes.n_bending = {n}, but modes.file {md.file!r} holds "
                        f"{len(table.names)} modes ({', '.join(table.names)})")
    if md.frequencies_hz is None and stated_f is None:
        raise CaseError(f"modes.frequencies_hz must list the modes' frequencies: "
                        f"modes.file {md.file!r} states none")
    freqs = np.asarray(md.frequencies_hz if md.frequencies_hz is not None else stated_f,
                       dtype=float)
    if freqs.size != len(table.names):
        raise CaseError(f"modes.frequencies_hz must list one frequency per mode of the file "
                        f"({len(table.names)}: {', '.join(table.names)}); got {freqs.size}")
    given_m = md.generalized_masses if md.generalized_masses is not None else stated_m
    masses = np.asarray(given_m if given_m is not None else np.ones(freqs.size), dtype=float)
    if masses.size != freqs.size:
        raise CaseError(f"modes.generalized_masses must list one mass per mode "
                        f"({freqs.size}); got {masses.size}")
    W = table.deflections[:, :n] / np.sqrt(masses[:n] * MASS_UNITS[md.mass_unit])
    return ImportedModes(
        omega=_readonly(2 * np.pi * freqs[:n]), spline=SurfaceSpline.fit(table.points, W),
        table=table, interpolation_error=_readonly(held_back_error(table.points, W)),
        thickness=case.geometry.thickness, zeta_1=case.damping.zeta_1,
        damping_rule=case.damping.rule, generalized_masses=_readonly(masses[:n]),
        mass_unit=md.mass_unit)
