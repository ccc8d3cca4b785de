"""The AGARD 445.6 weakened wing (model 3): published data and its cases (docs/validation.md).

Sources (docs/validation.md lists them with what each gives):

- E. C. Yates, "AGARD standard aeroelastic configurations for dynamic response I: wing
  445.6", AGARD-R-765 (1988) and NASA TM-100492 (1987): geometry, finite-element modes and
  frequencies, ground-vibration frequencies, the flutter tests in air.
- The other codes' results at the same test points, from their own publications or
  repositories (doublet lattice with p-k, FLAAP validation report; source-doublet panel
  method SDPMflut).

The flutter speed index is V_f / (b_s omega_alpha sqrt(mu)) with b_s the root semichord,
omega_alpha = 2 pi 38.1 Hz (the measured second, torsion-like mode, 239.3 rad/s) and mu the
wing mass over the mass of air in the frustum of a cone that encloses it (root and tip
chords as diameters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

INCH = 0.0254  # m

ROOT_CHORD = 21.996 * INCH
TIP_CHORD = 14.496 * INCH
SEMI_SPAN = 30.0 * INCH
TIP_LEADING_EDGE_X = 31.866 * INCH
LEADING_EDGE_SWEEP_DEG = math.degrees(math.atan(TIP_LEADING_EDGE_X / SEMI_SPAN))
TRAILING_EDGE_SWEEP_DEG = math.degrees(math.atan(
    (TIP_LEADING_EDGE_X + TIP_CHORD - ROOT_CHORD) / SEMI_SPAN))
#: Maximum thickness of the NACA 65A004 root section (4 % of the root chord), m.
ROOT_THICKNESS = 0.04 * ROOT_CHORD

ROOT_SEMICHORD = 0.2794  # b_s, m
OMEGA_ALPHA = 239.3  # rad/s, 2 pi x 38.1 Hz
FRUSTUM_VOLUME = 0.13044  # m^3

#: Yates's finite-element frequencies (Hz) of the modes in the table, and the test's.
FE_FREQUENCIES_HZ = (9.5992, 38.165, 48.348, 91.545)
MEASURED_FREQUENCIES_HZ = (9.60, 38.10, 50.70, 98.50)

MODE_TABLE = "agard445_yates_modes.csv"

#: NACA 65A004 half-thickness t / 2c at x / c (Yates 1987; 4 % thick at 40-45 % chord).
NACA_65A004_X_C = (0.0, 0.005, 0.0075, 0.0125, 0.025, 0.05, 0.075, 0.10, 0.15, 0.20, 0.25,
                   0.30, 0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.65, 0.70, 0.75, 0.80, 0.85,
                   0.90, 0.95, 1.0)
NACA_65A004_T_C = tuple(v / 100 for v in (
    0.0, 0.304, 0.368, 0.469, 0.647, 0.875, 1.059, 1.213, 1.459, 1.645, 1.789, 1.892, 1.962,
    1.997, 1.996, 1.954, 1.868, 1.743, 1.586, 1.402, 1.195, 0.967, 0.729, 0.49, 0.25, 0.0))

#: The equivalent-plate material of most later studies (Kolonay 1996): laminated mahogany,
#: axis 1 (the grain) at 45 deg sweep, as the sources give it (they call it the mid-chord
#: line; the wing's quarter-chord line is at 45 deg, its mid-chord line at 43.1 deg).
KOLONAY = dict(E1=3.1511e9, E2=0.4162e9, G12=0.4392e9, nu12=0.31, density=381.98)
GRAIN_AXIS_DEG = 45.0


@dataclass(frozen=True)
class TestPoint:
    """A flutter test in air (Yates 1987)."""

    mach: float
    density: float  # kg/m^3
    speed: float  # m/s, the flutter speed
    mass_ratio: float
    flutter_speed_index: float
    frequency_ratio: float


TEST_POINTS = {
    0.499: TestPoint(0.499, 0.42776, 172.46, 33.465, 0.4459, 0.5353),
    0.678: TestPoint(0.678, 0.20821, 231.37, 68.753, 0.4174, 0.4722),
}


@dataclass(frozen=True)
class PeerResult:
    """Another code's flutter result at a test point (None: not published)."""

    code: str
    mach: float
    flutter_speed_index: float
    frequency_ratio: float | None


PEERS = (
    PeerResult("doublet lattice + p-k, measured frequencies (FLAAP)", 0.499, 0.4512, 0.603),
    PeerResult("doublet lattice + p-k, measured frequencies (FLAAP)", 0.678, 0.4313, None),
    PeerResult("doublet lattice + p-k, own plate FE frequencies (FLAAP)", 0.499, 0.4750, None),
    PeerResult("doublet lattice + p-k, own plate FE frequencies (FLAAP)", 0.678, 0.4537, None),
    PeerResult("source-doublet panel method + FE plate modes (SDPMflut)", 0.499, 0.4636, 0.580),
    PeerResult("source-doublet panel method + FE plate modes (SDPMflut)", 0.678, 0.4382, None),
)


def flutter_speed_index(speed: float, mass_ratio: float) -> float:
    """V_f / (b_s omega_alpha sqrt(mu)) of a flutter speed (m/s)."""
    return speed / (ROOT_SEMICHORD * OMEGA_ALPHA * math.sqrt(mass_ratio))


def frequency_ratio(frequency_hz: float) -> float:
    """omega_f / omega_alpha of a flutter frequency (Hz)."""
    return 2 * math.pi * frequency_hz / OMEGA_ALPHA


def implied_wing_mass(point: TestPoint) -> float:
    """The wing mass (kg) the test's mass ratio implies: mu rho V_frustum."""
    return point.mass_ratio * point.density * FRUSTUM_VOLUME


def peer_errors(mach: float, quantity: str) -> list[float]:
    """Relative errors of the other codes against the test at a Mach number."""
    test = getattr(TEST_POINTS[mach], quantity)
    return [getattr(p, quantity) / test - 1.0 for p in PEERS
            if p.mach == mach and getattr(p, quantity) is not None]


def mode_table_path() -> str:
    """Path of the packaged table of Yates's modes (inches, unit mass in lbf-s^2/in)."""
    return str(resources.files(__package__) / MODE_TABLE)


def measured_modes_case(mach: float = 0.499, chordwise: int = 10, spanwise: int = 12,
                        total_rows: int = 40):
    """The AGARD 445.6 wing with Yates's finite-element modes imported, at a test point.

    The case of ``examples/cases/agard445-measured-modes.toml`` (at Mach 0.499); the
    lattice of km x kn elements with a wake of ``total_rows - km`` rows.
    """
    from ..case import Air, Case, Damping, Geometry, Lattice, ModelChoices, Modes
    point = TEST_POINTS[mach]
    geometry = Geometry(planform="trapezoid", root_chord=ROOT_CHORD, semi_span=SEMI_SPAN,
                        leading_edge_sweep_deg=LEADING_EDGE_SWEEP_DEG,
                        trailing_edge_sweep_deg=TRAILING_EDGE_SWEEP_DEG,
                        thickness=ROOT_THICKNESS, clamp_start_c=0.2, clamp_end_c=0.8)
    modes = Modes(n_bending=4, source="file", file=mode_table_path(),
                  frequencies_hz=FE_FREQUENCIES_HZ, generalized_masses=(1.0,) * 4,
                  mass_unit="lbf s^2/in")
    return Case(geometry=geometry, modes=modes, damping=Damping(zeta_1=0.0),
                air=Air(density=point.density, mach=point.mach),
                lattice=Lattice(chordwise_elements=chordwise, spanwise_elements=spanwise,
                                total_rows=total_rows),
                model=ModelChoices(choices="recommended"))


def plate_case(mach: float = 0.499, chordwise: int = 10, spanwise: int = 12,
               total_rows: int = 40, mesh_level: int = 3, n_bending: int = 10):
    """The AGARD 445.6 wing with the package's own plate model: the orthotropic mahogany
    of Kolonay (1996) along the 45-deg grain, the NACA 65A004 thickness scaled with the
    local chord, the root clamped from 20 to 80 % of its chord (``examples/cases/agard445.toml``
    at Mach 0.499)."""
    from ..case import (Air, Case, Damping, FiniteElements, Geometry, Lattice, Material,
                        ModelChoices, Modes)
    point = TEST_POINTS[mach]
    geometry = Geometry(planform="trapezoid", root_chord=ROOT_CHORD, semi_span=SEMI_SPAN,
                        leading_edge_sweep_deg=LEADING_EDGE_SWEEP_DEG,
                        trailing_edge_sweep_deg=TRAILING_EDGE_SWEEP_DEG,
                        thickness=ROOT_THICKNESS, clamp_start_c=0.2, clamp_end_c=0.8,
                        half_thickness_x_c=NACA_65A004_X_C,
                        half_thickness_t_c=NACA_65A004_T_C)
    material = Material(youngs_modulus="orthotropic", axis_1_deg=GRAIN_AXIS_DEG, **KOLONAY)
    return Case(geometry=geometry, material=material, fe=FiniteElements(mesh_level=mesh_level),
                modes=Modes(n_bending=n_bending), damping=Damping(zeta_1=0.0),
                air=Air(density=point.density, mach=point.mach),
                lattice=Lattice(chordwise_elements=chordwise, spanwise_elements=spanwise,
                                total_rows=total_rows),
                model=ModelChoices(choices="recommended"))


def plate_mass(structure, case) -> float:
    """The plate's own mass (kg): the integral of rho h over its mesh."""
    import numpy as np
    import skfem
    mesh = skfem.MeshTri(np.ascontiguousarray(structure.mesh_points),
                         np.ascontiguousarray(structure.mesh_triangles))

    @skfem.Functional
    def mass(w):
        return case.material.density * case.geometry.thickness_at(w.x[0], w.x[1])

    return float(mass.assemble(skfem.CellBasis(mesh, skfem.ElementTriP1(), intorder=4)))
