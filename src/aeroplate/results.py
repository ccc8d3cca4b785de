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


#: Units and long names of the variables and coordinates the results' datasets hold, by
#: name ({name: (units, long_name)}); :func:`described` gives them to a dataset, a
#: result's own wording (``overrides``) first.  Strings carry a long name only.
VARIABLES: dict[str, tuple[str, str]] = {
    "time": ("s", "time from the start of the run (the static state, or the given state)"),
    "mode": ("1", "natural bending mode (1-based)"),
    "q": ("m kg^1/2", "mass-normalized modal coordinates"),
    "q_dot": ("m kg^1/2 / s", "mass-normalized modal velocities"),
    "final_q": ("m kg^1/2", "modal coordinates at the last step computed"),
    "gust_angle_deg": ("deg", "gust angle of attack at the apex"),
    "tip_deflection": ("m", "tip deflection"),
    "tip_velocity": ("m/s", "tip velocity"),
    "speed": ("m/s", "airspeed"),
    "alpha0_deg": ("deg", "steady angle of attack"),
    "frequency": ("Hz", "gust frequency"),
    "rms_deflection_over_thickness": ("1", "tip RMS deflection about the mean / plate "
                                           "thickness h"),
    "rms_velocity": ("m/s", "tip RMS velocity about the mean"),
    "mean_deflection": ("m", "tip mean deflection"),
    "dominant_frequency": ("Hz", "dominant frequency of the tip response"),
    "settled": ("1", "1 where the run settled (its statistics a steady response), 0 not"),
    "instantaneous_frequency": ("Hz", "instantaneous frequency of the gust sweep"),
    "velocity_fft_amplitude": ("m/s", "amplitude spectrum of the tip velocity"),
    "fft_frequency": ("Hz", "frequency of the spectrum"),
    "tip_rms_over_thickness": ("1", "tip RMS / h over the last window"),
    "tip_peak_to_peak_over_thickness": ("1", "tip peak-to-peak / h over the last window"),
    "growth": ("1", "RMS of the last window over the one before (1: settled)"),
    "mean_tip_over_thickness": ("1", "tip mean / h over the last window"),
    "static_tip_over_thickness": ("1", "static tip deflection / h at that speed"),
    "duration": ("s", "time marched at that speed"),
    "status": ("1", "outcome of the point (see the dataset's flag meanings or attributes)"),
    "direction": ("", "direction of the continuation in speed"),
    "dominant_modes": ("", "natural modes (1-based) with at least 15 % of the energy"),
    "eigenvalue_real": ("1", "real part of the eigenvalue z of the linearized step"),
    "eigenvalue_imag": ("1", "imaginary part of the eigenvalue z of the linearized step"),
    "damping_ratio": ("1", "equivalent continuous-time damping ratio of the eigenvalue"),
    "participation": ("1", "modal energy share of the eigenvector"),
    "velocity_m_s": ("m/s", "peak gust velocity"),
    "gradient_m": ("m", "gust gradient H (distance to the peak velocity)"),
    "peak_deflection_over_thickness": ("1", "peak tip deflection change / h"),
    "peak_root_bending_moment_n_m": ("N m", "peak root bending moment change"),
    "peak_root_shear_n": ("N", "peak root shear force change"),
    "stable": ("1", "1 stable, 0 unstable (Floquet multipliers), NaN not computed"),
    "max_multiplier": ("1", "largest Floquet multiplier modulus"),
    "n_steps": ("1", "time steps asked for"),
    "steps_done": ("1", "time steps computed"),
    "case": ("1", "index of the case in the batch"),
    "step": ("1", "time step index"),
    "dt": ("s", "time step dt = dx / U"),
}


#: The quantities on the figures' axes: {name: (short name, units)}.  A units of None takes
#: the name's units from :data:`VARIABLES`, the table the results' NetCDF files are written
#: with, so that an axis and its data's file say the same unit; "1" is a ratio (no unit
#: shown).  :func:`axis_label` is the one labelling function of every figure.
AXES: dict[str, tuple[str, str | None]] = {
    "x": ("x", "m"), "y": ("y", "m"),
    "time": ("time", None), "record_time": ("time from the record start", "s"),
    "sweep_time": ("time within the sweep period", "s"),
    "speed": ("airspeed U", None), "alpha0_deg": ("alpha0", None),
    "frequency": ("frequency", "Hz"), "gust_frequency": ("gust frequency", "Hz"),
    "instantaneous_frequency": ("instantaneous gust frequency", None),
    "dominant_frequency": ("dominant frequency", None),
    "gust_angle_deg": ("gust angle", None), "gust_amplitude_deg": ("gust angle amplitude", "deg"),
    "tip_velocity": ("tip velocity", None),
    "velocity_fft_amplitude": ("FFT of tip velocity", None),
    "tip_deflection_over_thickness": ("tip deflection / h", "1"),
    "deflection_about_mean_over_thickness": ("tip deflection about mean / h", "1"),
    "rms_deflection_over_thickness": ("tip w_rms / h", None),
    "tip_rms_over_thickness": ("tip RMS / h", None),
    "rms_velocity": ("tip velocity RMS", None),
    "static_tip_over_thickness": ("static tip / h", None),
    "lco_rms_over_thickness": ("LCO tip RMS / h", "1"), "lco_frequency": ("LCO frequency", "Hz"),
    "fft_amplitude_over_thickness": ("FFT amplitude / h", "1"),
    "boundary_speed": ("boundary speed", "m/s"), "onset_speed": ("onset speed", "m/s"),
    "onset_frequency": ("onset frequency", "Hz"),
    "damping_ratio": ("damping ratio g", None),
    "eigenvalue_real": ("Re z", None), "eigenvalue_imag": ("Im z", None),
    "growth_rate": ("Re s = ln|z| / dt", "1/s"), "branch_frequency": ("Im s / 2 pi", "Hz"),
    "gradient_m": ("gust gradient H", None),
    "peak_deflection_over_thickness": ("peak |tip - static| / h", None),
    "peak_root_bending_moment_n_m": ("peak |root moment - static|", None),
    "gust_psd": ("gust PSD", "(m/s)^2/Hz"), "deflection_psd": ("tip deflection PSD", "h^2/Hz"),
}


def axis_label(name: str | None = None, *, short: str | None = None,
               units: str | None = None) -> str:
    """The label of an axis showing quantity ``name`` (:data:`AXES`): "short name (units)",
    the units those of the data's NetCDF (:data:`VARIABLES`) unless the axis states its own;
    a ratio ("1") shows none.  ``short`` and ``units`` override (a figure's own wording,
    e.g. a measured channel in its unit); ``name`` None labels from them alone.

    >>> axis_label("speed"), axis_label("rms_deflection_over_thickness")
    ('airspeed U (m/s)', 'tip w_rms / h')
    """
    base_short, base_units = AXES.get(name, (None, None)) if name else (None, None)
    if name and base_units is None and name in VARIABLES:
        base_units = VARIABLES[name][0]
    text = short or base_short or (VARIABLES[name][1] if name in VARIABLES else str(name))
    u = units if units is not None else base_units
    return text if u in (None, "", "1") else f"{text} ({u})"


def described(ds, **overrides):
    """``ds`` with a long name (and for numbers units) on every variable and coordinate:
    its own attributes first, then ``overrides`` ({name: (units, long_name)}), then
    :data:`VARIABLES`; a sensor's histories (``NAME_deflection``, ``NAME_velocity``) are
    named after their sensor."""
    for name in list(ds.variables):
        attrs = ds[name].attrs
        key = str(name)
        units, long_name = overrides.get(key) or VARIABLES.get(key) or _sensor(key)
        attrs.setdefault("long_name", long_name)
        if ds[name].dtype.kind in "fiub" and units:
            attrs.setdefault("units", units)
    return ds


def _sensor(name: str) -> tuple[str, str]:
    for suffix, units in (("_deflection", "m"), ("_velocity", "m/s")):
        if name.endswith(suffix):
            return units, f"{suffix[1:]} at the sensor {name[:-len(suffix)]!r}"
    return "", name.replace("_", " ")


def describes(**overrides):
    """Decorator of a ``to_xarray`` method: its dataset :func:`described` (every variable
    with its long name and units), ``overrides`` {name: (units, long_name)} first."""
    import functools

    def wrap(method):
        @functools.wraps(method)
        def inner(self, *args, **kwargs):
            return described(method(self, *args, **kwargs), **overrides)
        return inner
    return wrap
