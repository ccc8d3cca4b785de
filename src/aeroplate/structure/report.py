"""The plate's modes against the published reference: the report of ``aeroplate modes``.

Frequencies, frequency ratios f_n / f_1 and their gap to the published
finite-element model, optionally the mesh convergence (three levels and the
Richardson limit) and a least-squares (E, nu) fit to target frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._version import __version__
from ..case import Case
from ..reference import EXPERIMENT_FREQUENCIES_HZ, PUBLISHED_FE_FREQUENCIES_HZ
from .calibration import FrequencyConvergence, MaterialFit, fit_material, frequency_convergence
from .modal import StructuralModel
from ..runtime import blas_limited


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a).ravel()]


@dataclass(frozen=True, eq=False)
class ModesReport:
    """Bending modes of a case against the published FE model and experiment.

    Attributes
    ----------
    case, structure : what was built
    ratio_error_vs_published_fe : (f_n/f_1) / (published f_n/f_1) - 1 for the published modes
    convergence : frequencies at three mesh levels and their limit, if asked
    material_fit : least-squares (E, nu) fit, if asked
    """

    case: Case
    structure: StructuralModel
    ratio_error_vs_published_fe: np.ndarray
    convergence: FrequencyConvergence | None = None
    material_fit: MaterialFit | None = None

    def to_dict(self) -> dict:
        """The JSON form (keys of ``aeroplate modes --json``)."""
        s, c = self.structure, self.case
        f = s.frequencies_hz
        out = {
            "frequencies_hz": _floats(f), "youngs_modulus_pa": float(s.youngs_modulus),
            "youngs_modulus_calibrated": bool(s.calibrated),
            "poisson_ratio": float(s.poisson_ratio), "density_kg_m3": float(s.density),
            "n_bending_dofs": int(s.n_bending_dofs), "n_inplane_dofs": int(s.n_inplane_dofs),
            "element": s.element, "mesh_level": c.fe.mesh_level,
            "frequency_ratios": _floats(f / f[0]),
            "reference_wing": c.is_reference_wing(),
            # the published FE and ground-vibration test are of the reference wing only
            "published_fe_frequencies_hz": list(PUBLISHED_FE_FREQUENCIES_HZ)
            if c.is_reference_wing() else None,
            "experiment_frequencies_hz": list(EXPERIMENT_FREQUENCIES_HZ)
            if c.is_reference_wing() else None,
            "ratio_error_vs_published_fe": _floats(self.ratio_error_vs_published_fe)
            if c.is_reference_wing() else None,
            "inplane_frequencies_hz": _floats(s.inplane_frequencies_hz),
            "damping_ratios": _floats(s.damping_ratios), "condensation": s.condensation,
            "n_inplane_modes": c.modes.n_inplane, "model_choices": c.model.choices,
            "warnings": list(c.warnings()), "package_version": __version__}
        if self.convergence is not None:
            cv = self.convergence
            out["convergence"] = {
                "levels": list(cv.levels), "n_dofs": list(cv.n_dofs),
                "frequencies_hz": [_floats(r) for r in cv.frequencies_hz],
                "observed_order": _floats(cv.observed_order),
                "extrapolated_hz": _floats(cv.extrapolated_hz),
                "relative_error_finest": _floats(cv.relative_error(cv.levels[-1]))}
        if self.material_fit is not None:
            mf = self.material_fit
            out["material_fit"] = {"youngs_modulus_pa": mf.youngs_modulus,
                                   "poisson_ratio": mf.poisson_ratio,
                                   "frequencies_hz": _floats(mf.frequencies_hz),
                                   "targets_hz": _floats(mf.targets_hz),
                                   "relative_errors": _floats(mf.relative_errors)}
        return out


@blas_limited
def modes_report(case: Case, structure: StructuralModel, convergence: bool = False,
                 fit_targets_hz=None) -> ModesReport:
    """The modes report; ``convergence`` adds mesh levels L-2, L-1, L (L the case's level,
    at least 0, 1, 2) and ``fit_targets_hz`` a least-squares (E, nu) fit to them."""
    f = structure.frequencies_hz
    n = min(len(PUBLISHED_FE_FREQUENCIES_HZ), f.size)
    pub = np.array(PUBLISHED_FE_FREQUENCIES_HZ[:n])
    err = (f[:n] / f[0]) / (pub / pub[0]) - 1.0
    conv = None
    if convergence:
        low = max(case.fe.mesh_level - 2, 0)
        conv = frequency_convergence(case, levels=(low, low + 1, low + 2))
    fit = None if fit_targets_hz is None else fit_material(case, fit_targets_hz)
    return ModesReport(case, structure, err, conv, fit)
