"""Steady vortex lattice: lift slope and centre of pressure of rigid planforms.

References (none produced by this package):
- an independent lifting-surface computation written here: vortex rings on
  strips divided into equal chordwise panels between the local leading and
  trailing edges (a different discretization of the same lifting-surface
  problem), Richardson-extrapolated;
- R. T. Jones, NACA Report 835 (1946), slender-wing theory: dC_L/dalpha -> pi A / 2
  as the aspect ratio A -> 0 (pointed wings);
- Prandtl's lifting line, exact as A -> infinity: the lift slope of the root
  section of a very long rectangular wing tends to the 2-D value 2 pi;
- compressibility: the Prandtl-Glauert (Goethert) rule of linearized subsonic flow, exact
  for the steady loads of a thin wing: the lift slope at Mach M is that of the wing
  stretched streamwise by 1 / beta, divided by beta (beta = sqrt(1 - M^2)); in 2-D,
  2 pi / beta.  And the Helmbold-DATCOM formula (USAF DATCOM 4.1.3.2), whose Mach
  dependence is that rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroplate import Case
from aeroplate.aero import build_lattice, steady_aerodynamics
from aeroplate.case import Lattice
from aeroplate.geometry import Planform

DELTA = Case.default().geometry.planform_shape()


def lift_slope(planform, km, kn=None, wall_image=True, leading_edge="trimmed"):
    settings = Lattice(chordwise_elements=km, spanwise_elements=kn or km, total_rows=km + 4,
                       wall_image=wall_image, leading_edge=leading_edge,
                       load_point="quarter-chord")
    return steady_aerodynamics(build_lattice(planform, settings), planform, 1.0)


def ring_vlm_lift_slope(planform: Planform, m: int, n: int, wall_image: bool) -> float:
    """Independent steady lifting-surface solution (vortex rings, equal chordwise panels)."""
    c, b = planform.root_chord, planform.semi_span
    ye = np.linspace(0, b, n + 1)
    panels = []
    for j in range(n):
        ya, yb = ye[j], ye[j + 1]
        xa, xb = float(planform.leading_edge_x(ya)), float(planform.leading_edge_x(yb))
        ta, tb = float(planform.trailing_edge_x(ya)), float(planform.trailing_edge_x(yb))
        for i in range(m):
            # panel corners on the local chord lines at the strip edges
            fa = lambda k, x0=xa, x1=ta: x0 + (x1 - x0) * k / m
            fb = lambda k, x0=xb, x1=tb: x0 + (x1 - x0) * k / m
            q = 0.25
            ring = [(fa(i + q), ya), (fb(i + q), yb), (fb(i + 1 + q), yb), (fa(i + 1 + q), ya)]
            if i == m - 1:  # trailing ring extends far downstream (steady wake)
                ring[2], ring[3] = (c + 200 * c, yb), (c + 200 * c, ya)
            cp = (0.5 * (fa(i + 0.75) + fb(i + 0.75)), 0.5 * (ya + yb))
            panels.append((ring, cp, (fa(i + 1) - fa(i) + fb(i + 1) - fb(i)) / 2 * (yb - ya)))
    P = np.array([p[1] for p in panels])

    def seg(P, A, B):
        r1, r2 = P - A, P - B
        cz = r1[:, 0] * r2[:, 1] - r1[:, 1] * r2[:, 0]
        r0 = B - A
        f = r0 @ (r1 / np.linalg.norm(r1, axis=1)[:, None]).T - r0 @ (
            r2 / np.linalg.norm(r2, axis=1)[:, None]).T
        # on the extension of a segment's line the induced velocity is zero
        return np.divide(f, 4 * np.pi * cz, out=np.zeros_like(f), where=np.abs(cz) > 1e-14)

    K = np.zeros((len(P), len(P)))
    for k, (ring, _, _) in enumerate(panels):
        R = np.array(ring)
        for image in ([1, -1] if wall_image else [1]):
            Pi = P * np.array([1, image])
            sign = 1.0
            for a in range(4):
                A_, B_ = R[a], R[(a + 1) % 4]
                if np.hypot(*(B_ - A_)) > 1e-12 * c:  # rings collapse at the delta tip
                    K[:, k] += sign * seg(Pi, A_, B_)
    G = np.linalg.solve(K, -np.ones(len(P)))
    # lift = rho U sum over spanwise segments = rho U sum of the trailing-edge ring per strip
    Gs = G.reshape(n, m)[:, -1]
    return float(2 * (Gs * np.diff(ye)).sum() / planform.area)


def richardson(values):
    """Limit and observed order from three values at halving grid sizes."""
    d1, d2 = values[1] - values[0], values[2] - values[1]
    order = math.log2(d1 / d2)
    return values[2] + d2 / (2**order - 1), order


@pytest.mark.parametrize("wall_image", [True, False])
def test_delta_lift_slope_converges_to_an_independent_lifting_surface_solution(wall_image):
    # Our lattice at km = kn = 10, 20, 40 (trimmed leading-edge elements) and the ring
    # lattice at 8, 16, 32, each Richardson-extrapolated with its observed order.  Both
    # discretize the same lifting-surface problem; 1 % covers the extrapolations
    # (measured: 0.1 % with the wall image, 0.05 % without).
    ours = richardson([lift_slope(DELTA, k, wall_image=wall_image).lift_slope_per_rad
                       for k in (10, 20, 40)])
    ring = richardson([ring_vlm_lift_slope(DELTA, k, k, wall_image) for k in (8, 16, 32)])
    assert 0.7 < ours[1] < 1.6, ours  # first-order convergence of the lattice
    assert ours[0] == pytest.approx(ring[0], rel=0.01), (ours, ring)


def test_reference_grid_errors_of_the_leading_edge_treatments():
    # docs/limits.md: at km = 15, full leading-edge elements give a lift slope about 7 %
    # above the converged value, trimmed ones about 1 %.
    limit = lift_slope(DELTA, 80).lift_slope_per_rad
    full = lift_slope(DELTA, 15, leading_edge="full").lift_slope_per_rad / limit - 1
    trimmed = lift_slope(DELTA, 15).lift_slope_per_rad / limit - 1
    assert 0.04 < full < 0.10 and 0.0 < trimmed < 0.02, (full, trimmed)


def test_wall_image_raises_lift_and_moves_the_centre_of_pressure_forward():
    with_image = lift_slope(DELTA, 20)
    without = lift_slope(DELTA, 20, wall_image=False)
    assert with_image.lift_slope_per_rad > 1.3 * without.lift_slope_per_rad
    assert with_image.center_of_pressure_x_over_c < without.center_of_pressure_x_over_c


@pytest.mark.parametrize("sweep", [80.0, 84.0, 87.0])
def test_slender_delta_tends_to_jones_slender_wing_theory(sweep):
    # Jones (1946): dC_L/dalpha = pi A / 2 for A -> 0.  The lattice ratio must tend to 1
    # as the wing becomes slender; at A = 0.2 (87 deg) the finite-A correction is ~5 %.
    pf = Planform(1.0, 1.0 / math.tan(math.radians(sweep)), sweep)
    A = 4 * pf.semi_span**2 / (2 * pf.area)
    res = lift_slope(pf, 40, kn=10)
    ratio = res.lift_slope_per_rad / (math.pi * A / 2)
    assert 0.85 < ratio < 1.02, ratio


def test_slender_limit_is_approached_monotonically():
    # Lift slope ratio to pi A / 2 and the centre of pressure both tend to the
    # slender-wing values (1 and 2/3 of the root chord) as the sweep grows.
    ratios, xcp = [], []
    for sweep in (76.0, 80.0, 84.0, 87.0):
        pf = Planform(1.0, 1.0 / math.tan(math.radians(sweep)), sweep)
        A = 4 * pf.semi_span**2 / (2 * pf.area)
        res = lift_slope(pf, 40, kn=10)
        ratios.append(res.lift_slope_per_rad / (math.pi * A / 2))
        xcp.append(res.center_of_pressure_x_over_c)
    assert np.all(np.diff(ratios) > 0), ratios
    assert np.all(np.diff(xcp) > 0) and abs(xcp[-1] - 2 / 3) < 0.02, xcp


def test_long_rectangle_root_section_tends_to_two_pi():
    # Lifting-line limit: the root section (with the wall image, the mid-span of a wing
    # of span 2b) of a very long rectangle carries the 2-D lift slope 2 pi.
    pf = Planform(1.0, 100.0, 0.0)
    settings = Lattice(chordwise_elements=6, spanwise_elements=10, total_rows=8,
                       load_point="quarter-chord")
    res = steady_aerodynamics(build_lattice(pf, settings), pf, 1.0)
    lattice = build_lattice(pf, settings)
    root = lattice.layout.strip == 0
    section_cl = res.element_pressure_coefficient[root] @ lattice.layout.area[root] / (
        lattice.layout.dy * 1.0) / math.radians(1.0)
    assert section_cl == pytest.approx(2 * math.pi, rel=0.01)


def test_positive_incidence_gives_positive_lift_at_the_quarter_chord_in_2d():
    pf = Planform(1.0, 100.0, 0.0)
    settings = Lattice(chordwise_elements=8, spanwise_elements=10, total_rows=10,
                       load_point="quarter-chord")
    res = steady_aerodynamics(build_lattice(pf, settings), pf, 2.0)
    assert res.lift_coefficient > 0
    # Thin-aerofoil theory: centre of pressure at the quarter chord.
    assert res.center_of_pressure_x_over_c == pytest.approx(0.25, abs=0.01)


# -- a swept trailing edge, and compressibility ------------------------------------------

AGARD = Planform(0.5587, 0.762, 46.7276, 39.0835)  # the AGARD 445.6 planform (m, deg)


def test_swept_trailing_edge_planform_geometry():
    # tip chord c - b (tan L_le - tan L_te) = 0.3682 m, the published 14.496 in
    assert AGARD.tip_chord == pytest.approx(14.496 * 0.0254, rel=1e-4)
    assert AGARD.tip_trailing_edge_x == pytest.approx((31.866 + 14.496) * 0.0254, rel=1e-4)
    assert AGARD.area == pytest.approx(0.5 * (0.5587 + 0.3682) * 0.762, rel=1e-4)
    assert AGARD.contains([[1.17], [0.762]])[0] and not AGARD.contains([[1.19], [0.762]])[0]


def test_swept_trailing_edge_lattice_converges_to_the_independent_ring_lattice():
    # The chordwise layout of a swept trailing edge (km equal elements between the local
    # edges of each strip) against the ring lattice on the same planform, both
    # Richardson-extrapolated from three grids; 1 % covers the two extrapolations, as for
    # the delta above.
    ours = richardson([lift_slope(AGARD, k, int(1.2 * k)).lift_slope_per_rad
                       for k in (5, 10, 20)])
    ring = richardson([ring_vlm_lift_slope(AGARD, k, int(1.2 * k), True) for k in (5, 10, 20)])
    assert ours[0] == pytest.approx(ring[0], rel=0.01), (ours, ring)


def test_chordwise_layout_reproduces_the_grid_layout_on_a_rectangle():
    # On a rectangle both layouts put km equal elements on every strip: a trailing-edge
    # sweep of 1e-9 deg takes the chordwise code path and must give the same lift.
    grid = lift_slope(Planform(0.2, 0.5, 0.0), 8, 10).lift_slope_per_rad
    chordwise = lift_slope(Planform(0.2, 0.5, 0.0, 1e-9), 8, 10).lift_slope_per_rad
    assert chordwise == pytest.approx(grid, rel=1e-8)


def compressible_lift_slope(planform, km, kn, mach):
    settings = Lattice(chordwise_elements=km, spanwise_elements=kn, total_rows=km + 4,
                       load_point="quarter-chord")
    return steady_aerodynamics(build_lattice(planform, settings, mach), planform,
                               1.0).lift_slope_per_rad


@pytest.mark.parametrize("mach", [0.3, 0.5, 0.7])
def test_prandtl_glauert_is_the_stretched_incompressible_wing(mach):
    # Goethert's rule on the same discretization: the lattice at Mach M on a planform
    # equals, to round-off, the incompressible lattice on the planform stretched by
    # 1 / beta (chord c / beta, sweeps' tangents / beta), divided by beta, with the lift
    # coefficient taken on the stretched area.
    beta = math.sqrt(1 - mach**2)
    tan_le, tan_te = AGARD.tan_sweep / beta, AGARD.tan_trailing_sweep / beta
    stretched = Planform(AGARD.root_chord / beta, AGARD.semi_span,
                         math.degrees(math.atan(tan_le)), math.degrees(math.atan(tan_te)))
    compressible = compressible_lift_slope(AGARD, 6, 8, mach)
    incompressible = compressible_lift_slope(stretched, 6, 8, 0.0)
    assert compressible == pytest.approx(incompressible / beta, rel=1e-9)


def test_prandtl_glauert_lift_rise_in_two_dimensions():
    # The root section of a very long rectangle (lifting-line limit, as above): its lift
    # slope rises by 1 / beta; the finite span changes the ratio by well below 1 %.
    pf = Planform(1.0, 100.0, 0.0)
    settings = Lattice(chordwise_elements=6, spanwise_elements=10, total_rows=8,
                       load_point="quarter-chord")

    def root_section(mach):
        lattice = build_lattice(pf, settings, mach)
        res = steady_aerodynamics(lattice, pf, 1.0)
        root = lattice.layout.strip == 0
        return res.element_pressure_coefficient[root] @ lattice.layout.area[root]

    assert root_section(0.6) / root_section(0.0) == pytest.approx(1 / 0.8, rel=0.005)


def test_compressible_lift_rise_of_the_agard_wing_against_datcom():
    # Helmbold-DATCOM: C_La = 2 pi A / (2 + sqrt(A^2 beta^2 (1 + tan^2 L_c/2 / beta^2) + 4)),
    # A = 3.29 (the full wing), mid-chord sweep 43.1 deg.  The ratio C_La(0.5) / C_La(0)
    # removes the formula's incompressible fit error; what is left is the lattice's own
    # finite-aspect-ratio effect, measured below 1 % (tolerance 2 %).
    from aeroplate.validation import datcom_lift_slope
    A = 2 * AGARD.semi_span**2 / AGARD.area
    tan_mid = (AGARD.tan_sweep + AGARD.tan_trailing_sweep) / 2
    ratio = compressible_lift_slope(AGARD, 8, 10, 0.5) / compressible_lift_slope(AGARD, 8, 10,
                                                                                  0.0)
    expected = datcom_lift_slope(A, tan_mid, 0.5) / datcom_lift_slope(A, tan_mid)
    assert ratio == pytest.approx(expected, rel=0.02)
    assert ratio > 1.0


def test_mach_above_the_subsonic_range_is_refused():
    from aeroplate.case import Air
    from aeroplate.errors import CaseError
    with pytest.raises(CaseError, match=r"air\.mach must be within \[0, 0\.7\].*transonic"):
        Air(mach=0.75)
