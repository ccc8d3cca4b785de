"""Material calibration and mesh convergence of the plate frequencies.

- ``fit_material``: least-squares fit of (E, nu) to target frequencies.  For a
  given nu the best E is closed-form (frequencies scale with sqrt(E)); nu is
  then found by a bounded scalar search.
- ``frequency_convergence``: frequencies at several mesh levels and their
  Richardson extrapolation with the observed order (docs/model.md section 2.1).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from ..case import Case
from ..conventions import richardson
from ..errors import CaseError
from .modal import _PROVISIONAL_MODULUS, bending_modes, first_modulus, plate_mesh, plate_section
from ..runtime import blas_limited


def _frequencies(case: Case, poisson_ratio: float, n_modes: int) -> np.ndarray:
    mesh, facets = plate_mesh(case)
    lin, _ = bending_modes(mesh, facets, case.fe.element, _PROVISIONAL_MODULUS, poisson_ratio,
                           case.material.density, case.geometry.thickness, n_modes)
    return lin.frequencies_hz


@dataclass(frozen=True)
class MaterialFit:
    """Result of a (E, nu) fit.

    Attributes
    ----------
    youngs_modulus : Pa
    poisson_ratio
    frequencies_hz : fitted model frequencies
    targets_hz
    relative_errors : (f - target) / target
    """

    youngs_modulus: float
    poisson_ratio: float
    frequencies_hz: np.ndarray
    targets_hz: np.ndarray
    relative_errors: np.ndarray

    @property
    def rms_relative_error(self) -> float:
        return float(np.sqrt(np.mean(self.relative_errors**2)))


@blas_limited
def fit_material(case: Case, targets_hz, poisson_bounds=(0.2, 0.49)) -> MaterialFit:
    """Least-squares fit of E and nu to target frequencies (relative errors, Hz).

    Minimises sum_i (f_i(E, nu) / t_i - 1)^2 over the first len(targets) modes.
    """
    targets = np.asarray(targets_hz, dtype=float)
    if targets.ndim != 1 or targets.size < 2 or np.any(targets <= 0):
        raise CaseError(f"targets_hz must be two or more positive frequencies in Hz; "
                        f"got {targets_hz!r}")
    lo, hi = poisson_bounds
    if not -1.0 < lo < hi < 0.5:
        raise CaseError(f"poisson_bounds must satisfy -1 < low < high < 0.5; got {poisson_bounds}")
    n = targets.size

    def best_scale(nu: float) -> tuple[float, np.ndarray]:
        a = _frequencies(case, nu, n) / targets
        s = a.sum() / (a * a).sum()  # frequency scale sqrt(E / E0) minimising sum (s a - 1)^2
        return s, s * a - 1.0

    res = minimize_scalar(lambda nu: float(np.sum(best_scale(nu)[1] ** 2)), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-4})
    nu = float(res.x)
    s, err = best_scale(nu)
    return MaterialFit(_PROVISIONAL_MODULUS * s**2, nu, targets * (1 + err), targets, err)


@dataclass(frozen=True)
class FrequencyConvergence:
    """Frequencies at successive mesh levels and their extrapolated limit.

    Attributes
    ----------
    levels : mesh levels
    n_dofs : bending dofs per level
    frequencies_hz : (n_levels, n_modes)
    observed_order : (n_modes,) order p from the last three levels (h halves per level)
    extrapolated_hz : (n_modes,) Richardson limit
    """

    levels: tuple[int, ...]
    n_dofs: tuple[int, ...]
    frequencies_hz: np.ndarray
    observed_order: np.ndarray
    extrapolated_hz: np.ndarray

    def relative_error(self, level: int) -> np.ndarray:
        """(f_level - f_limit) / f_limit per mode."""
        row = self.frequencies_hz[self.levels.index(level)]
        return row / self.extrapolated_hz - 1.0


@blas_limited
def frequency_convergence(case: Case, levels=(1, 2, 3), n_modes: int = 6) -> FrequencyConvergence:
    """Bending frequencies at three or more mesh levels (E fixed at the case's value).

    With ``youngs_modulus = "calibrate"`` the modulus calibrated at the finest
    level is used for all, so the levels differ only by the mesh.  An orthotropic
    material or a thickness over the planform is modelled as the model build does
    (``modal.plate_section``).
    """
    levels = tuple(int(v) for v in levels)
    if len(levels) < 3 or list(levels) != sorted(set(levels)):
        raise CaseError(f"levels must be three or more increasing mesh levels; got {levels}")
    mat = case.material
    E0 = first_modulus(mat)
    rows, dofs = [], []
    for level in levels:
        c = replace(case, fe=replace(case.fe, mesh_level=level))
        mesh, facets = plate_mesh(c)
        lin, basis = bending_modes(mesh, facets, c.fe.element, E0, mat.poisson_ratio,
                                   mat.density, c.geometry.thickness, n_modes,
                                   plate_section(c, E0))
        rows.append(lin.frequencies_hz)
        dofs.append(basis.N)
    f = np.array(rows)
    if mat.calibrate:
        f *= mat.calibration_frequency_hz / f[-1, 0]
    limit, p = richardson(f[-3], f[-2], f[-1])
    return FrequencyConvergence(levels, tuple(dofs), f, p, limit)
