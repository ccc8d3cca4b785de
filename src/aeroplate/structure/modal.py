"""The modal structural model of a case: linear modes, von Karman coefficients, damping.

Modal equations (mass-normalized modes, docs/model.md sections 2.2-2.3):

    q'' + C q' + diag(omega^2) q + F_N(q) = Q(t),   w(x, y, t) = sum_k q_k W_k(x, y)

``build_structure(case)`` is a pure function of the case; ``load_or_build``
adds the disk cache.
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass

import numpy as np
import skfem

from .._arrays import readonly as _readonly
from .. import cache
from ..case import Case
from ..errors import CaseError
from ..geometry import ClampSegment
from . import fe, vonkarman
from .mesh import MeshSpec, clamped_facets, graded_mesh
from ..runtime import blas_limited, stage

# Any positive modulus gives the same mode shapes; frequencies scale with sqrt(E).
_PROVISIONAL_MODULUS = 3.3e9


@dataclass(frozen=True)
class ModeShapes:
    """Mode shapes and slopes at points: arrays of shape (n_points, n_modes).

    ``value`` in m per unit modal coordinate (m kg^-0.5), ``dx`` and ``dy`` per metre.
    """

    value: np.ndarray
    dx: np.ndarray
    dy: np.ndarray


def as_points(points) -> np.ndarray:
    """Points as a (2, n) array (m), from (2, n), (n, 2) or one point (2,)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1:
        pts = pts[:, None]
    if pts.shape[0] != 2 and pts.shape[-1] == 2:
        pts = pts.T
    return pts


@dataclass(frozen=True)
class LinearModes:
    """Bending modes of a plate mesh at a given material.

    Attributes
    ----------
    omega : (n,) rad/s
    modes : (n_dofs, n) mass-normalized dof vectors
    """

    omega: np.ndarray
    modes: np.ndarray
    n_dofs: int

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2 * np.pi)


def plate_mesh(case: Case, clamps: tuple[ClampSegment, ...] | None = None,
               ) -> tuple[skfem.MeshTri, np.ndarray]:
    """The graded FE mesh of the case and its clamped boundary facets.

    ``clamps`` replaces the case's root clamp (e.g. a plate clamped on all edges).
    """
    g, f = case.geometry, case.fe
    clamps = g.clamps() if clamps is None else tuple(clamps)
    mesh = graded_mesh(g.planform_shape(), clamps,
                       MeshSpec(f.root_divisions, f.grading_levels, f.grading_radius))
    facets = clamped_facets(mesh, clamps, tol=1e-9 * g.root_chord)
    return mesh, facets


def bending_modes(mesh: skfem.MeshTri, facets: np.ndarray, element: str, youngs_modulus: float,
                  poisson_ratio: float, density: float, thickness: float, n_modes: int,
                  section: "PlateSection | None" = None) -> tuple[LinearModes, skfem.CellBasis]:
    """Lowest bending modes of the clamped plate (and the basis they live on).

    ``section``: an orthotropic material or a thickness varying over the planform (then
    ``youngs_modulus`` and ``poisson_ratio`` are unused, and ``thickness`` too)."""
    basis = fe.bending_basis(mesh, element)
    if section is not None:
        K = fe.bending_stiffness_voigt(basis, section.voigt, section.thickness)
        M = fe.mass(basis, section.mass_per_area)
    else:
        D = youngs_modulus * thickness**3 / (12 * (1 - poisson_ratio**2))
        K = fe.bending_stiffness(basis, D, poisson_ratio)
        M = fe.mass(basis, density * thickness)
    fixed = fe.bending_clamped_dofs(basis, facets, element, mesh)
    omega, phi = fe.generalized_modes(K, M, fe.free_dofs(basis.N, fixed), n_modes)
    phi = fe.sign_normalize(phi, np.asarray(basis.nodal_dofs[0]))
    return LinearModes(omega, phi, basis.N), basis


@dataclass(frozen=True, eq=False)
class PlateSection:
    """The plate's stiffness and mass where they are not one isotropic uniform plate.

    Attributes
    ----------
    voigt : (3, 3) plane-stress matrix in the x-y axes, Pa (orthotropic and rotated, or
        isotropic)
    thickness : h (m): a constant or a field ``h(x, y)`` of arrays
    density : kg/m^3
    """

    voigt: np.ndarray
    thickness: object
    density: float

    def mass_per_area(self, x, y):
        """rho h (kg/m^2) at points (m)."""
        h = self.thickness(x, y) if callable(self.thickness) else self.thickness
        return self.density * h

    def at(self, points: np.ndarray) -> np.ndarray:
        """h (m) at points of shape (2, ...)."""
        if callable(self.thickness):
            return self.thickness(points[0], points[1])
        return np.full(points.shape[1:], float(self.thickness))


def plate_section(case: Case, youngs_modulus: float) -> PlateSection | None:
    """The section of a case's plate, or None for an isotropic uniform plate (the
    classical forms, bit-for-bit those of every earlier case)."""
    g, mat = case.geometry, case.material
    if not mat.orthotropic and not g.thickness_table:
        return None
    C = mat.voigt() if mat.orthotropic else fe.plane_stress_voigt(youngs_modulus,
                                                                   mat.poisson_ratio)
    return PlateSection(C, g.thickness_at if g.thickness_table else g.thickness, mat.density)


class ModalDynamics:
    """The modal stiffness and damping of anything with ``omega`` (rad/s), ``zeta_1`` and
    ``damping_rule`` (docs/model.md section 2.3): the plate's modes and imported ones."""

    @property
    def n_modes(self) -> int:
        """The number of bending modes, n."""
        return self.omega.size

    @property
    def frequencies_hz(self) -> np.ndarray:
        """(n,) natural frequencies of the bending modes, Hz."""
        return self.omega / (2 * np.pi)

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """Modal stiffness diag(omega^2), s^-2."""
        return np.diag(self.omega**2)

    @property
    def damping_matrix(self) -> np.ndarray:
        """Modal damping C, s^-1: 2 zeta_1 omega_1 I (constant decay) or diag(2 zeta_1 omega_n)."""
        if self.damping_rule == "constant-decay":
            return 2 * self.zeta_1 * self.omega[0] * np.eye(self.n_modes)
        return np.diag(2 * self.zeta_1 * self.omega)

    @property
    def damping_ratios(self) -> np.ndarray:
        """(n,) modal damping ratios zeta_n of the damping rule."""
        return np.diag(self.damping_matrix) / (2 * self.omega)


@dataclass(frozen=True, eq=False)
class StructuralModel(ModalDynamics):
    """Linear modes and von Karman cubic stiffness of the plate of a case.

    Attributes
    ----------
    mesh_points : (2, n_vertices) m
    mesh_triangles : (3, n_elements)
    element : bending element name
    youngs_modulus : Pa (calibrated when the case asks for it)
    poisson_ratio : nu
    density : kg/m^3
    thickness : m
    omega : (n_bending,) rad/s
    modes : (n_bending_dofs, n_bending) mass-normalized bending dof vectors
    mode_integrals : (n_bending,) int W_k dA (m^3 kg^-0.5): the modal load of a unit
        uniform pressure
    inplane_omega : (n_inplane,) rad/s, in-plane vibration modes (none, shape (0,), under
        the full condensation, which does not use them)
    n_bending_dofs : int, bending degrees of freedom of the mesh
    n_inplane_dofs : int, in-plane degrees of freedom
    cubic_inplane_modes, cubic_full : the two condensations (docs/model.md section 2.2);
        ``cubic_inplane_modes`` is None when the case condenses fully (its in-plane modes
        are not solved)
    condensation : the one the case selects
    zeta_1 : the first mode's damping ratio (docs/model.md section 2.3)
    damping_rule : how the other modes' damping follows from it
    calibrated : whether E was calibrated to the first frequency
    build_seconds : wall time of the build that produced the data
    """

    mesh_points: np.ndarray
    mesh_triangles: np.ndarray
    element: str
    youngs_modulus: float
    poisson_ratio: float
    density: float
    thickness: float
    omega: np.ndarray
    modes: np.ndarray
    mode_integrals: np.ndarray
    inplane_omega: np.ndarray
    n_bending_dofs: int
    n_inplane_dofs: int
    cubic_inplane_modes: vonkarman.CubicStiffness | None
    cubic_full: vonkarman.CubicStiffness
    condensation: str
    zeta_1: float
    damping_rule: str
    calibrated: bool
    build_seconds: float = 0.0

    @property
    def inplane_frequencies_hz(self) -> np.ndarray:
        """(n_inplane,) natural frequencies of the in-plane modes, Hz ((0,) under the full
        condensation, which solves none)."""
        return self.inplane_omega / (2 * np.pi)

    @property
    def cubic(self) -> vonkarman.CubicStiffness:
        """The cubic stiffness of the selected condensation."""
        return self.cubic_full if self.condensation == "full" else self.cubic_inplane_modes

    @functools.cached_property
    def _evaluation_basis(self) -> skfem.CellBasis:
        mesh = skfem.MeshTri(np.ascontiguousarray(self.mesh_points),
                             np.ascontiguousarray(self.mesh_triangles))
        return skfem.CellBasis(mesh, fe.bending_element(self.element), intorder=1)

    def shapes(self, points) -> ModeShapes:
        """Mode shapes and their x- and y-slopes at points (shape (2, n) or (n, 2), m)."""
        ev = fe.point_evaluator(self._evaluation_basis, as_points(points))
        return ModeShapes(ev.value @ self.modes, ev.dx @ self.modes, ev.dy @ self.modes)

    def vertex_values(self) -> np.ndarray:
        """Mode shapes at the mesh vertices, (n_vertices, n_modes), for plotting."""
        return self.modes[np.asarray(self._evaluation_basis.nodal_dofs[0])]

    # -- serialisation for the disk cache ----------------------------------------------

    def to_arrays(self) -> dict[str, np.ndarray]:
        meta = {k: getattr(self, k) for k in (
            "element", "youngs_modulus", "poisson_ratio", "density", "thickness",
            "n_bending_dofs", "n_inplane_dofs", "condensation", "zeta_1", "damping_rule",
            "calibrated", "build_seconds")}
        out = {"meta": np.array(json.dumps(meta)), "mesh_points": self.mesh_points,
               "mesh_triangles": self.mesh_triangles, "omega": self.omega, "modes": self.modes,
               "mode_integrals": self.mode_integrals,
               "inplane_omega": self.inplane_omega}
        for name, cs in (("cubic_inplane_modes", self.cubic_inplane_modes),
                         ("cubic_full", self.cubic_full)):
            if cs is None:
                continue
            out[f"{name}.coefficients"] = cs.coefficients
            out[f"{name}.jacobian"] = cs.jacobian_coefficients
            out[f"{name}.n_inplane"] = np.array(cs.n_inplane_modes)
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> "StructuralModel":
        meta = json.loads(str(a["meta"]))
        n = a["omega"].size

        def cubic(name: str, condensation: str) -> vonkarman.CubicStiffness | None:
            # only a full-condensation entry lacks the in-plane-modes cubic; any other gap
            # is a damaged entry (KeyError: load_or_build rebuilds it)
            if f"{name}.coefficients" not in a and name == "cubic_inplane_modes" and \
                    meta["condensation"] == "full":
                return None
            return vonkarman.CubicStiffness(
                _readonly(vonkarman.monomial_index(n, 3)), _readonly(a[f"{name}.coefficients"]),
                _readonly(vonkarman.monomial_index(n, 2)), _readonly(a[f"{name}.jacobian"]),
                condensation, int(a[f"{name}.n_inplane"]))

        return cls(mesh_points=_readonly(a["mesh_points"]),
                   mesh_triangles=_readonly(a["mesh_triangles"]),
                   omega=_readonly(a["omega"]), modes=_readonly(a["modes"]),
                   mode_integrals=_readonly(a["mode_integrals"]),
                   inplane_omega=_readonly(a["inplane_omega"]),
                   cubic_inplane_modes=cubic("cubic_inplane_modes", "inplane-modes"),
                   cubic_full=cubic("cubic_full", "full"), **meta)


def resolve_modulus(case: Case, first_frequency_hz: float, provisional: float) -> float:
    """E of the case: as given, or calibrated so that f1 = calibration_frequency_hz.

    With density and Poisson ratio fixed, every frequency scales with sqrt(E).
    """
    mat = case.material
    if mat.orthotropic:
        return float(mat.E1)  # the matrix is given whole; E1 names its scale
    if not mat.calibrate:
        return float(mat.youngs_modulus)
    return provisional * (mat.calibration_frequency_hz / first_frequency_hz) ** 2


def first_modulus(material) -> float:
    """The modulus the bending modes are first solved with (Pa): the provisional one of a
    material to be calibrated, else the given E (E1 for an orthotropic material)."""
    if material.calibrate:
        return _PROVISIONAL_MODULUS
    return float(material.E1) if material.orthotropic else float(material.youngs_modulus)


@blas_limited
def build_structure(case: Case, clamps: tuple[ClampSegment, ...] | None = None,
                    ) -> StructuralModel:
    """Build the structural model of a case from scratch (no cache).

    ``clamps`` replaces the case's root clamp; the in-plane field is then held
    (u = v = 0) on the same segments.
    """
    t0 = time.perf_counter()
    g, mat, md = case.geometry, case.material, case.modes
    with stage("mesh"):
        mesh, facets = plate_mesh(case, clamps)
    E0 = first_modulus(mat)
    section = plate_section(case, E0)
    with stage(f"bending modes ({md.n_bending})"):
        lin, basis = bending_modes(mesh, facets, case.fe.element, E0, mat.poisson_ratio,
                                   mat.density, g.thickness, md.n_bending, section)
    E = resolve_modulus(case, lin.frequencies_hz[0], E0)
    omega = lin.omega * np.sqrt(E / E0)
    if section is not None:  # the calibrated modulus scales the whole matrix
        section = PlateSection(section.voigt * (E / E0), section.thickness, section.density)

    # the full condensation needs the in-plane stiffness's factors alone: the in-plane modes
    # belong to the other (the reference work's), solved only when the case selects it
    modal_condensation = md.condensation != "full"
    label = f"in-plane modes ({md.n_inplane})" if modal_condensation else \
        "in-plane stiffness (full condensation: no in-plane modes)"
    with stage(label):
        ubasis = fe.inplane_basis(mesh, like=basis)
        if section is None:
            Ku = fe.membrane_stiffness(ubasis, E, mat.poisson_ratio, g.thickness)
        else:
            Ku = fe.membrane_stiffness_voigt(ubasis, section.voigt, section.thickness)
        Mu = fe.mass(ubasis, mat.density * g.thickness if section is None else
                     section.mass_per_area) if modal_condensation else None
        ufree = fe.free_dofs(ubasis.N, fe.inplane_fixed_dofs(ubasis, facets))
        if modal_condensation and md.n_inplane >= ufree.size - 1:
            raise CaseError(f"modes.n_inplane must be below the {ufree.size - 1} free in-plane "
                            f"dofs of this mesh; got {md.n_inplane}")
        ulu = fe.factorize(Ku, ufree)
        uomega, umodes = (fe.generalized_modes(Ku, Mu, ufree, md.n_inplane, stiffness_factor=ulu)
                          if modal_condensation else (np.zeros(0), None))
        # what the condensation reads of the bending basis, taken before the basis and the
        # in-plane matrices are let go: the peak memory of a cold build is in the next stage
        slopes = vonkarman.slope_fields(basis, lin.modes)
        integrals = fe.unit_load(basis) @ lin.modes
        n_bending_dofs = int(basis.N)
        del Ku, Mu, basis

    with stage("von Karman coefficients and condensation"):
        voigt = fe.plane_stress_voigt(E, mat.poisson_ratio) if section is None else \
            section.voigt
        h = g.thickness if section is None else section.at(
            np.asarray(ubasis.global_coordinates()))  # h at the in-plane quadrature points
        pairs, c, S, f = vonkarman.membrane_pair_terms(ubasis, slopes, voigt, h)
        del slopes
        n = md.n_bending
        cubic_modal = vonkarman.cubic_stiffness(
            S - vonkarman.condense_modal(umodes, uomega, f), pairs, c, n, "inplane-modes",
            md.n_inplane) if modal_condensation else None
        cubic_full = vonkarman.cubic_stiffness(S - vonkarman.condense_full(ulu, ufree, f),
                                               pairs, c, n, "full", 0)
    return StructuralModel(
        mesh_points=_readonly(mesh.p), mesh_triangles=_readonly(mesh.t),
        element=case.fe.element, youngs_modulus=float(E),
        poisson_ratio=float(mat.nu12) if mat.orthotropic else mat.poisson_ratio,
        density=mat.density, thickness=g.thickness, omega=_readonly(omega),
        modes=_readonly(lin.modes), mode_integrals=_readonly(integrals),
        inplane_omega=_readonly(uomega),
        n_bending_dofs=n_bending_dofs, n_inplane_dofs=int(ubasis.N),
        cubic_inplane_modes=cubic_modal, cubic_full=cubic_full,
        condensation=md.condensation, zeta_1=case.damping.zeta_1,
        damping_rule=case.damping.rule, calibrated=mat.calibrate,
        build_seconds=time.perf_counter() - t0)


STRUCTURE_SECTIONS = ("geometry", "material", "fe", "modes")


@blas_limited
def load_or_build(case: Case, use_cache: bool = True) -> StructuralModel:
    """The structural model of a case, from the disk cache when it holds it.

    The cache key covers the geometry, material, FE and mode settings; the
    damping settings are applied on top, since they cost nothing.
    """
    key = case.key(*STRUCTURE_SECTIONS)
    if use_cache:
        stored = cache.load("structure", key)
        if stored is not None:
            try:
                model = StructuralModel.from_arrays(stored)
            except (KeyError, ValueError, TypeError):
                model = None
            if model is not None:
                return _with_damping(model, case)
    model = build_structure(case)
    if use_cache:
        cache.store("structure", key, model.to_arrays())
    return model


def _with_damping(model: StructuralModel, case: Case) -> StructuralModel:
    from dataclasses import replace
    return replace(model, zeta_1=case.damping.zeta_1, damping_rule=case.damping.rule,
                   condensation=case.modes.condensation)
