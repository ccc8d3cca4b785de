"""Orthotropic material and thickness varying over the planform.

References (none produced by the package):
- an isotropic material written as an orthotropic one (E1 = E2 = E, G12 = E / 2(1 + nu),
  nu12 = nu) at any axis angle is the isotropic plate: the same frequencies to round-off;
- Euler-Bernoulli beam theory for a long clamped strip (span L = 16 c): first bending
  f = (1.8751^2 / 2 pi L^2) sqrt(E_span h^2 / 12 rho), E_span the modulus along the span
  (E1 with axis 1 spanwise, E2 with it chordwise);
- Vlasov torsion of a thin strip with the root's warping restrained (solved in this
  file), which tends to St Venant's f = (h / 2 L c) sqrt(G12 / rho) for long strips;
- a thickness table constant in x/c on a rectangle is a uniform plate.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aeroplate.case import Case, FiniteElements, Geometry, Material, Modes
from aeroplate.errors import CaseError
from aeroplate.structure import build_structure


def strip(material, n_bending=3, level=0, base=8, span_ratio=16.0, **geometry):
    g = Geometry(planform="trapezoid", root_chord=0.05, semi_span=0.05 * span_ratio,
                 thickness=0.001, clamp_start_c=0.0, clamp_end_c=1.0, **geometry)
    return Case(geometry=g, material=material,
                fe=FiniteElements(mesh_level=level, base_divisions=base, grading=0),
                modes=Modes(n_bending=n_bending, n_inplane=4, condensation="full"))


E, NU, RHO = 70e9, 0.3, 2700.0


def test_rotated_isotropic_material_is_the_isotropic_plate():
    iso = Material(youngs_modulus=E, poisson_ratio=NU, density=RHO)
    base = build_structure(strip(iso, n_bending=4, span_ratio=3.0)).frequencies_hz
    for angle in (0.0, 30.0, 90.0):
        ortho = Material(youngs_modulus="orthotropic", E1=E, E2=E, G12=E / (2 * (1 + NU)),
                         nu12=NU, axis_1_deg=angle, density=RHO)
        f = build_structure(strip(ortho, n_bending=4, span_ratio=3.0)).frequencies_hz
        assert f == pytest.approx(base, rel=1e-9), angle


@pytest.mark.parametrize("axis_1_deg, span_modulus", [(90.0, 40e9), (0.0, 10e9)])
def test_orthotropic_strip_bending_against_beam_theory(axis_1_deg, span_modulus):
    # E1 = 40 GPa, E2 = 10 GPa: the first bending frequency follows the modulus along the
    # span.  Tolerance 2 %: beam theory neglects the plate's factor (1 - nu12 nu21)^-1/2
    # (0.6 % here) and the clamp's restraint of the anticlastic curvature; the Morley mesh
    # (8 x 128) is converged to 0.3 % for this mode.
    mat = Material(youngs_modulus="orthotropic", E1=40e9, E2=10e9, G12=5e9, nu12=0.3,
                   axis_1_deg=axis_1_deg, density=RHO)
    case = strip(mat)
    L, h = case.geometry.semi_span, case.geometry.thickness
    beam = 1.8751**2 / (2 * math.pi * L**2) * math.sqrt(span_modulus * h**2 / (12 * RHO))
    f = build_structure(case).frequencies_hz
    assert f[0] == pytest.approx(beam, rel=0.02)


def vlasov_torsion_hz(G, E, rho, c, h, L):
    """First torsion frequency of a clamped-free strip with restrained warping at the root.

    Vlasov: E Gamma t'''' - G J t'' = rho I_p omega^2 t; t = t' = 0 at the root, t'' = 0
    and G J t' - E Gamma t''' = 0 at the tip; the flat strip's J = c h^3 / 3,
    Gamma = c^3 h^3 / 144, I_p = c^3 h / 12.
    """
    from scipy.optimize import brentq
    a, b, m = G * c * h**3 / 3, E * c**3 * h**3 / 144, rho * c**3 * h / 12

    def det(omega):
        d = math.sqrt(a * a + 4 * b * m * omega**2)
        al, be = math.sqrt((d + a) / (2 * b)), math.sqrt((d - a) / (2 * b))

        def rows(y):  # derivatives 0..3 of e^{-al y}, e^{al (y - L)}, cos(be y), sin(be y)
            e1, e2 = math.exp(-al * y), math.exp(al * (y - L))
            return [[(-al) ** k * e1, al**k * e2,
                     be**k * math.cos(be * y + k * math.pi / 2),
                     be**k * math.sin(be * y + k * math.pi / 2)] for k in range(4)]
        r0, rL = rows(0.0), rows(L)
        M = np.array([r0[0], r0[1], rL[2], [a * rL[1][j] - b * rL[3][j] for j in range(4)]])
        return np.linalg.det(M / np.abs(M).max(axis=1, keepdims=True))

    st_venant = math.pi / (2 * L) * math.sqrt(a / m)
    grid = np.linspace(0.95, 1.4, 91) * st_venant
    vals = [det(w) for w in grid]
    k = next(i for i in range(90) if vals[i] * vals[i + 1] < 0)
    return brentq(det, grid[k], grid[k + 1]) / (2 * math.pi)


def test_orthotropic_strip_torsion_follows_the_shear_modulus():
    # The first torsion mode of the strip against the torsion of a thin strip with the
    # root's warping restrained (Vlasov, solved above): with E_span / G12 = 20 the restraint
    # raises it about 4 % above St Venant's.  2 %: the plate's free anticlastic bending and
    # (1 - nu12 nu21) are outside the strip theory; the mesh is converged to 0.1 %.  The
    # frequency's rise with G12 follows the same theory (0.5 %).
    def torsion(G12):
        mat = Material(youngs_modulus="orthotropic", E1=40e9, E2=10e9, G12=G12, nu12=0.3,
                       axis_1_deg=90.0, density=RHO)
        case = strip(mat, n_bending=6)
        s = build_structure(case)
        pts = np.array([[0.0, 0.05], [case.geometry.semi_span] * 2])
        tip = s.shapes(pts).value  # leading and trailing tip corners
        k = int(np.argmax(np.abs(tip[0] - tip[1]) / (np.abs(tip[0] + tip[1]) + 1e-30)))
        return s.frequencies_hz[k], case
    # G12 = 2 GPa puts the torsion (10.8 Hz) between the second and third bending modes
    # (6.1 and 17.0 Hz), and 8 GPa (21.5 Hz) between the third and fourth: no mixing
    f, case = torsion(2e9)
    L, c, h = case.geometry.semi_span, case.geometry.root_chord, case.geometry.thickness
    v2, v8 = (vlasov_torsion_hz(G, 40e9, RHO, c, h, L) for G in (2e9, 8e9))
    assert f == pytest.approx(v2, rel=0.02)
    assert torsion(8e9)[0] / f == pytest.approx(v8 / v2, rel=0.005)


def test_uniform_thickness_table_is_the_uniform_plate():
    iso = Material(youngs_modulus=E, poisson_ratio=NU, density=RHO)
    base = build_structure(strip(iso, n_bending=4, span_ratio=3.0)).frequencies_hz
    t2c = 0.001 / (2 * 0.05)  # h / 2c of the uniform plate
    table = build_structure(strip(iso, n_bending=4, span_ratio=3.0,
                                  half_thickness_x_c=[0.0, 1.0],
                                  half_thickness_t_c=[t2c, t2c])).frequencies_hz
    assert table == pytest.approx(base, rel=1e-9)


def test_varying_thickness_converges_with_the_mesh():
    # A smooth table (an elliptic section on a 1 % floor) on a rectangle: the frequencies
    # at mesh levels 0, 1, 2 converge at the Morley element's second order (observed order
    # >= 1.5, measured 1.8-1.9), and the error left at level 2, by Richardson, is below 1 %
    # (measured 0.2-0.4 %).
    iso = Material(youngs_modulus=E, poisson_ratio=NU, density=RHO)
    xc = np.linspace(0.0, 1.0, 11)
    t2c = 0.02 * np.sqrt(np.clip(xc * (1 - xc), 0, None)) + 0.001
    fs = [build_structure(strip(iso, n_bending=3, span_ratio=2.0, level=level, base=6,
                                half_thickness_x_c=list(xc),
                                half_thickness_t_c=list(t2c))).frequencies_hz
          for level in (0, 1, 2)]
    d1, d2 = np.abs(fs[1] - fs[0]), np.abs(fs[2] - fs[1])
    order = np.log2(d1 / d2)
    assert np.all(order >= 1.5), (fs, order)
    assert np.all(d2 / (2**order - 1) / fs[2] < 0.01), (fs, order)


def test_mesh_convergence_of_an_orthotropic_plate_with_a_thickness_table():
    # `aeroplate modes --convergence` on such a case: the frequencies at each mesh level
    # are the model build's at that level (the same plate section; before, it assumed an
    # isotropic modulus and failed on "orthotropic").
    from aeroplate.structure.calibration import frequency_convergence
    mat = Material(youngs_modulus="orthotropic", E1=40e9, E2=10e9, G12=5e9, nu12=0.3,
                   axis_1_deg=30.0, density=RHO)
    xc = [0.0, 0.5, 1.0]
    kw = dict(n_bending=3, span_ratio=2.0, base=6, half_thickness_x_c=xc,
              half_thickness_t_c=[0.004, 0.012, 0.004])
    conv = frequency_convergence(strip(mat, **kw), levels=(0, 1, 2), n_modes=3)
    for row, level in zip(conv.frequencies_hz, (0, 1, 2)):
        built = build_structure(strip(mat, level=level, **kw)).frequencies_hz
        assert row == pytest.approx(built, rel=1e-9), level


def test_orthotropic_and_table_fields_are_checked():
    with pytest.raises(CaseError, match="material.E2 .*orthotropic"):
        Material(youngs_modulus="orthotropic", E1=40e9, G12=5e9, nu12=0.3)
    with pytest.raises(CaseError, match="material.E1 applies to youngs_modulus = 'orthotropic'"):
        Material(youngs_modulus=70e9, E1=40e9)
    with pytest.raises(CaseError, match="nu12"):  # nu12^2 < E1 / E2 for a positive energy
        Material(youngs_modulus="orthotropic", E1=10e9, E2=40e9, G12=5e9, nu12=0.6)
    with pytest.raises(CaseError, match="half_thickness_t_c"):
        Geometry(planform="trapezoid", root_chord=0.1, semi_span=0.3,
                 half_thickness_x_c=[0.0, 0.5, 1.0], half_thickness_t_c=[0.01, 0.02])
    with pytest.raises(CaseError, match="half_thickness_x_c must run from 0 to 1"):
        Geometry(planform="trapezoid", root_chord=0.1, semi_span=0.3,
                 half_thickness_x_c=[0.1, 1.0], half_thickness_t_c=[0.01, 0.02])


def test_orthotropic_case_reads_back_from_its_file():
    mat = Material(youngs_modulus="orthotropic", E1=3.1511e9, E2=0.4162e9, G12=0.4392e9,
                   nu12=0.31, axis_1_deg=45.0, density=381.98)
    case = dataclasses.replace(strip(mat, half_thickness_x_c=[0.0, 0.4, 1.0],
                                     half_thickness_t_c=[0.0, 0.02, 0.0]))
    back = Case.from_toml_string(case.to_toml())
    assert back == case


def test_modes_of_an_orthotropic_case_print_its_moduli(tmp_path, capsys, _isolated_cache):
    # `aeroplate modes` states the material it used: E1, E2, G12, nu12 and the axis for an
    # orthotropic plate, not an isotropic E and the unused Poisson ratio.
    from aeroplate.cli import main
    mat = Material(youngs_modulus="orthotropic", E1=40e9, E2=10e9, G12=5e9, nu12=0.3,
                   axis_1_deg=30.0, density=RHO)
    path = tmp_path / "ortho.toml"
    path.write_text(strip(mat, span_ratio=2.0, base=6).to_toml())
    assert main(["--quiet", "modes", "--case", str(path)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("orthotropic: E1 = 40.0000 GPa, E2 = 10.0000 GPa, G12 = 5.0000 GPa,"
                           " nu12 = 0.3, axis 1 at 30.0 deg, rho_m = 2700.0 kg/m^3"), line


def test_root_load_inertia_follows_the_thickness_table():
    # The gust-envelope and turbulence root loads integrate rho_m h W_k over the plate:
    # with a table, h(x, y).  A uniform table gives the uniform plate's integrals (1e-12);
    # one twice as thick gives twice them on the same modes (the integrals are linear in m).
    from aeroplate.analyses.random_response import inertia_integrals
    iso = Material(youngs_modulus=E, poisson_ratio=NU, density=RHO)
    t2c = 0.001 / (2 * 0.05)
    case = strip(iso, n_bending=3, span_ratio=3.0, half_thickness_x_c=[0.0, 1.0],
                 half_thickness_t_c=[t2c, t2c])
    s = build_structure(case)
    plain = inertia_integrals(s)
    table = inertia_integrals(s, case.geometry.thickness_at)
    double = inertia_integrals(s, lambda x, y: 2 * case.geometry.thickness_at(x, y))
    for a, b, c in zip(plain, table, double):
        assert np.allclose(b, a, rtol=1e-12, atol=0) and np.allclose(c, 2 * a, rtol=1e-12,
                                                                     atol=0)
