"""Commands on the plate and the rigid lattice: ``modes``, ``aero``."""

from __future__ import annotations

import math
from typing import Optional

import typer

from .common import (AlphaOption, app, _case, CaseOption, emit, Flag, JsonOption, _model,
                     _out_file, Progress, say, _table, _write)


# ----------------------------------------------------------------------------- structure

@app.command()
def modes(case: Optional[str] = CaseOption, json_out: bool = JsonOption,
          plot: Optional[str] = typer.Option(None, "--plot", help="Draw the first six mode "
                                              "shapes to this PNG file."),
          convergence: bool = Flag(False, "--convergence", help="Also report the first "
                                           "six frequencies at mesh levels L-2, L-1, L and their "
                                           "extrapolated limit."),
          fit: Optional[str] = typer.Option(None, "--fit", help="Comma-separated target "
                                            "frequencies (Hz): also fit (E, nu) to them by "
                                            "least squares.")) -> None:
    """Plate bending modes against the published FE and experimental frequencies."""
    from ..inputs import parse_list
    c = _case(case)
    targets = None if fit is None else parse_list(fit, "--fit")
    if targets is not None and (len(targets) < 2 or min(targets) <= 0):
        from ..errors import InputError
        raise InputError(f"--fit must give two or more positive frequencies in Hz (E and nu "
                        f"are fitted together); got {fit!r}")
    plot = _out_file(plot, "--plot")
    from ..structure.report import modes_report
    if c.modes.source == "file" and (convergence or targets is not None or plot is not None):
        from ..errors import InputError
        raise InputError("--convergence, --fit and --plot need the plate model; this case's "
                         "modes are imported (modes.source = 'file')")
    with Progress("modes") as progress:
        model = _model(c, progress)
    if c.modes.source == "file":
        data = model.structure.report(c)
        if json_out:
            emit(data)
            return
        _table(f"Imported modes ({data['file']})", ("mode", "f (Hz)", "spline error"),
               [(str(k + 1), f"{fk:.3f}", f"{100 * e:.2f} %") for k, (fk, e) in enumerate(
                   zip(data["frequencies_hz"], data["interpolation_error"]))])
        say(f"{data['n_points']} points; spline error: at every 7th point, fitted without "
            f"it, relative to the mode's largest deflection")
        return
    with Progress("modes") as progress:
        if convergence:
            progress.note("mesh convergence (three levels)")
        report = modes_report(c, model.structure, convergence, targets)
    data = report.to_dict()
    if plot is not None:
        from ..plots import plot_mode_shapes
        _write(plot, lambda p: plot_mode_shapes(model.structure, p, clamp=(
            c.geometry.clamp_start, c.geometry.clamp_end)), data, "plot")
    if json_out:
        emit(data)
        return
    f = data["frequencies_hz"]
    title = (f"Bending modes ({data['element']}, mesh level {data['mesh_level']}, "
             f"{data['n_bending_dofs']} dofs)")
    if data["reference_wing"]:  # the published FE model and the test are of this wing
        pub, ex = data["published_fe_frequencies_hz"], data["experiment_frequencies_hz"]
        rows = [(str(k + 1), f"{fk:.3f}", f"{fk / f[0]:.3f}",
                 f"{pub[k]:.2f}" if k < len(pub) else "",
                 f"{pub[k] / pub[0]:.3f}" if k < len(pub) else "",
                 f"{ex[k]:.2f}" if k < len(ex) else "") for k, fk in enumerate(f)]
        _table(title, ("mode", "f (Hz)", "f/f1", "published FE (Hz)", "FE ratio",
                       "experiment (Hz)"), rows)
    else:
        _table(title, ("mode", "f (Hz)", "f/f1"),
               [(str(k + 1), f"{fk:.3f}", f"{fk / f[0]:.3f}") for k, fk in enumerate(f)])
    m = c.material
    stiffness = (f"orthotropic: E1 = {m.E1 / 1e9:.4f} GPa, E2 = {m.E2 / 1e9:.4f} GPa, "
                 f"G12 = {m.G12 / 1e9:.4f} GPa, nu12 = {m.nu12}, axis 1 at {m.axis_1_deg} deg"
                 if m.orthotropic else
                 f"E = {data['youngs_modulus_pa'] / 1e9:.4f} GPa "
                 f"({'calibrated to f1' if data['youngs_modulus_calibrated'] else 'given'}), "
                 f"nu = {data['poisson_ratio']}")
    inplane = (f"first in-plane mode {data['inplane_frequencies_hz'][0]:.1f} Hz"
               if data["inplane_frequencies_hz"] else
               "condensed fully (no in-plane modes solved)")
    say(f"{stiffness}, rho_m = {data['density_kg_m3']} kg/m^3; in-plane dofs "
        f"{data['n_inplane_dofs']}; {inplane}")
    if "convergence" in data:
        cv = data["convergence"]
        say(f"mesh levels {cv['levels']}: extrapolated "
            f"{[round(v, 3) for v in cv['extrapolated_hz']]} Hz; finest level error "
            f"{[round(100 * v, 3) for v in cv['relative_error_finest']]} %")
    if "material_fit" in data:
        mf = data["material_fit"]
        say(f"fit: E = {mf['youngs_modulus_pa'] / 1e9:.4f} GPa, nu = {mf['poisson_ratio']:.4f}, "
            f"errors {[round(100 * v, 2) for v in mf['relative_errors']]} %")
    if plot is not None:
        say(f"mode shapes written to {plot}")


# ----------------------------------------------------------------------------- aerodynamics

@app.command()
def aero(alpha0_deg: float = AlphaOption, case: Optional[str] = CaseOption,
         json_out: bool = JsonOption) -> None:
    """Steady aerodynamics of the rigid flat plate on the case's lattice, and its grid limit."""
    from ..aero.report import steady_report
    from ..inputs import alpha0_deg as check_alpha
    a = check_alpha(alpha0_deg, "--alpha0-deg")
    data = steady_report(_case(case), a).to_dict()
    if json_out:
        emit(data)
        return
    cv = data["converged"]
    rows = [(f"case (km={data['lattice']['chordwise_elements']})",
             f"{data['lift_coefficient']:.4f}", f"{data['lift_slope_per_rad']:.4f}",
             f"{data['center_of_pressure_x_over_c']:.4f}")]
    rows += [(f"km={km}", f"{sl * math.radians(a):.4f}", f"{sl:.4f}", "")
             for km, sl in zip(cv["chordwise_elements"], cv["lift_slope_per_rad"])]
    rows.append(("converged (limit)", f"{cv['lift_coefficient_limit']:.4f}",
                 f"{cv['lift_slope_per_rad_limit']:.4f}",
                 f"{cv['center_of_pressure_x_over_c_limit']:.4f}"))
    _table(f"Steady aerodynamics, rigid plate at alpha0 = {a:g} deg",
           ("lattice", "C_L", "dC_L/dalpha (1/rad)", "x_cp / c"), rows)
    say(f"{data['n_wing_elements']} wing + {data['n_wake_elements']} wake elements; case-lattice "
        f"grid error {cv['grid_error_of_case_lattice'] * 100:+.1f} % (observed order "
        f"{cv['observed_order']:.2f})")
