"""What every result carries and how results become files.

- :class:`ModelLabels`: which model produced a result (aerodynamics, condensation,
  lattice, package version), included in every analysis result's ``to_dict()``;
- :func:`provenance`: the attributes every NetCDF file gets (the case as TOML,
  the package version, the model labels);
Files are written by :mod:`aeroplate.storage`, the package's one atomic writer.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._version import __version__

CONDENSATION_NOTES = {
    "inplane-modes": "10 in-plane modes: the reference work's model, not a converged von Karman "
                     "plate",
    "full": "full in-plane stiffness (converged)",
}


@dataclass(frozen=True)
class ModelLabels:
    """Which model produced a result.

    Attributes
    ----------
    aero : description of the aerodynamics (full order, or the ROM's R_a and rule)
    condensation : the von Karman condensation; condensation_note says what it is
    lattice : the lattice settings that define the discretization
    package_version : the aeroplate version
    model_choices : the case's named model choices ("reference-work" or "recommended")
    warnings : what a wing other than the reference wing inherited from it (the reference
        work's model choices, its calibration, its damping: :meth:`aeroplate.Case.warnings`)
    """

    aero: str
    condensation: str
    condensation_note: str
    lattice: dict
    package_version: str = __version__
    model_choices: str = "reference-work"
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"aero": self.aero, "condensation": self.condensation,
                "condensation_note": self.condensation_note, "lattice": dict(self.lattice),
                "model_choices": self.model_choices, "warnings": list(self.warnings),
                "package_version": self.package_version}


def model_labels(system) -> ModelLabels:
    """The labels of a CoupledSystem."""
    c = system.case
    cond = c.modes.condensation
    note = (CONDENSATION_NOTES[cond] if cond != "inplane-modes" or c.modes.n_inplane == 10 else
            f"{c.modes.n_inplane} in-plane modes: not a converged von Karman plate")
    lat = c.lattice
    return ModelLabels(
        aero=system.aero.describe(), condensation=cond, condensation_note=note,
        lattice={"chordwise_elements": lat.chordwise_elements,
                 "spanwise_elements": lat.spanwise_elements, "total_rows": lat.total_rows,
                 "leading_edge": lat.leading_edge, "load_point": lat.load_point,
                 "wall_image": lat.wall_image},
        model_choices=c.model.choices, warnings=c.warnings())


def labelled(system, result):
    """``result`` with the labels of ``system`` in its ``labels`` field, and its case in a
    ``case`` field if the result has one (a frozen copy)."""
    import dataclasses
    extra = {"case": system.case} if any(f.name == "case" for f in
                                         dataclasses.fields(result)) else {}
    return dataclasses.replace(result, labels=model_labels(system), **extra)


def attribute(value):
    """A value as a NetCDF attribute: numbers and strings only."""
    if isinstance(value, bool):
        return int(value)
    return value if isinstance(value, (int, float, str)) else str(value)


def provenance(case, labels: ModelLabels | None = None, **settings) -> dict:
    """NetCDF attributes: the settings, the case TOML, the package version and the labels."""
    out = {k: attribute(v) for k, v in settings.items()}
    if labels is not None:
        out.update({"aero": labels.aero, "condensation": labels.condensation,
                    "condensation_note": labels.condensation_note})
    out["model_choices"] = case.model.choices
    if case.warnings():
        out["warnings"] = "\n".join(case.warnings())
    out["case_toml"] = case.to_toml()
    out["package_version"] = __version__
    return out
