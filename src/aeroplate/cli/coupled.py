"""Commands on the coupled system: statics, stability and flutter, limit cycles, gust
response, frequency response."""

from __future__ import annotations

from typing import Optional

import typer

from ..inputs import COMPRESSIBLE_MAX_SPEED as COMPRESSIBLE  # each case's own bound after


def _case_speeds(U, case, option: str) -> None:
    """Airspeeds checked against the case's bound (100 m/s incompressible, 400 m/s with a
    Mach number): the options are read before the case, with the larger bound."""
    import numpy as np

    from ..inputs import speed, speed_bound
    speed(float(np.max(U)), option, maximum=speed_bound(case.air.mach))


from .common import (_aero, AeroOption, _warn, AlphaOption, app, _case, CaseOption,
                     _check_turbulence_options, emit, Flag, JsonOption, _model, _netcdf, _onset,
                     _out_file, _outcome, Progress, say, SpeedOption, _table, _write)


# ----------------------------------------------------------------------------- coupled system

StabilityMethodOption = typer.Option(
    None, "--stability-method", help="hb: monodromy (default: the product of the step "
    "Jacobians over whole periods) | hill (Hill's method at H + 1 harmonics) | none (the "
    "curve alone: every point's stable is null)")


def _stability_method(value, method: str) -> str:
    """The --stability-method given (monodromy by default), checked; it applies to --method
    hb only."""
    from ..errors import InputError
    if value is None:
        return "monodromy"
    if method != "hb":
        raise InputError("--stability-method applies to --method hb; the march's runs are "
                         "their own verdict")
    if value not in ("monodromy", "hill", "none"):
        raise InputError(f"--stability-method must be 'monodromy', 'hill' or 'none'; got "
                         f"{value!r}")
    return value


def _stability(kind: str, stability_method: str) -> dict:
    """The harmonic-balance stability arguments: computed for the ROM unless 'none'."""
    if stability_method == "none":
        return {"stability": False}
    return {"stability": kind == "rom", "stability_method": stability_method}


@app.command()
def static(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
           case: Optional[str] = CaseOption, linear: bool = Flag(
               False, "--linear", help="Switch the von Karman terms off."),
           json_out: bool = JsonOption) -> None:
    """Static aeroelastic equilibrium: tip deflection at (U, alpha0)."""
    from ..analyses.static import static_report
    from ..inputs import alpha0_deg as check_alpha, speed as check_speed
    U = check_speed(speed, "--speed", maximum=COMPRESSIBLE)
    a = check_alpha(alpha0_deg, "--alpha0-deg")
    c = _case(case)
    _case_speeds(U, c, "--speed")
    with Progress("static") as progress:
        model = _model(c, progress)
        # without --linear, the von Karman terms wherever the structure has them
        report = static_report(model.system("rom", nonlinear=False if linear else None), U, a)
    data = report.to_dict()
    _warn(data, c)
    if json_out:
        emit(data)
        return
    eq = report.equilibrium
    say(f"static tip deflection at U = {U:g} m/s, alpha0 = {a:g} deg: "
        f"{eq.tip_deflection * 1e3:.3f} mm = {eq.tip_deflection_over_thickness:.4f} h "
        f"({'nonlinear' if eq.nonlinear else 'linear'}, residual {eq.relative_residual:.1e})")


@app.command()
def stability(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
              case: Optional[str] = CaseOption, aero: str = AeroOption,
              json_out: bool = JsonOption) -> None:
    """Linear stability about the static equilibrium at (U, alpha0)."""
    from ..inputs import alpha0_deg as check_alpha, speed as check_speed
    U, a, kind = check_speed(speed, "--speed", maximum=COMPRESSIBLE), \
        check_alpha(alpha0_deg, "--alpha0-deg"), \
        _aero(aero)
    c = _case(case)
    _case_speeds(U, c, "--speed")
    with Progress("stability") as progress:
        p = _model(c, progress).stability(U, a, kind)
    data = p.to_dict()
    if json_out:
        emit(data)
        return
    say(f"{'stable' if p.stable else 'UNSTABLE'}: max |z| = {p.max_abs_eigenvalue:.6f} at "
        f"{p.critical_frequency_hz:.2f} Hz, modes {list(p.dominant_modes)}"
        f"{'' if p.dominant_modes_resolved else ' (not resolved by dt: artifact?)'}; "
        f"{data['aero']}")


@app.command()
def flutter(alpha0_deg: str = typer.Option("0,0.5,1,1.5,2", "--alpha0-deg",
                                           help="Comma-separated angles of attack (deg)."),
            speeds: str = typer.Option("5:45:0.5", "--speeds", help="start:stop:step (m/s)."),
            case: Optional[str] = CaseOption, aero: str = AeroOption,
            json_out: bool = JsonOption,
            plot: Optional[str] = typer.Option(None, "--plot", help="Draw the boundaries "
                                                "(speed and frequency vs alpha0) to a PNG "
                                                "(PDF, SVG by the suffix)."),
            check_grid: bool = Flag(False, "--grid-check", help="Repeat on a lattice "
                                            "twice as fine (km, kn, kmm doubled) and report how "
                                            "far each boundary moves (slow)."),
            vg: Optional[str] = typer.Option(None, "--vg", help="Draw damping and frequency "
                                              "versus speed per tracked branch (V-g / V-f) to "
                                              "a PNG (PDF, SVG by the suffix); artifacts faint."),
            root_locus: Optional[str] = typer.Option(None, "--root-locus", help="Draw the "
                                                      "tracked eigenvalues in the z-plane, "
                                                      "coloured by speed, to a PNG (PDF, SVG "
                                                      "by the suffix)."),
            converge: bool = Flag(False, "--converge", help="Also scan on lattices 4/3 and 2 "
                                  "times as fine and extrapolate each physical onset to the "
                                  "grid limit, with its uncertainty: the number to quote "
                                  "(slow on a first run).")
            ) -> None:
    """Flutter boundaries: every eigenvalue branch tracked in airspeed, per angle of attack.

    Each branch is classified as physical or as a discretization artifact (with the
    evidence); first_physical_onset excludes the artifacts."""
    from ..inputs import (COMPRESSIBLE_MAX_SPEED, alpha0_deg as check_alpha, parse_list,
                          parse_range, speed as check_speed, speed_bound)
    U = parse_range(speeds, "--speeds", positive=True,
                    each=lambda v, n: check_speed(v, n, maximum=COMPRESSIBLE_MAX_SPEED))
    if U.size < 2:
        from ..errors import InputError
        raise InputError(f"--speeds must give at least 2 airspeeds to track the branches "
                        f"between; got {speeds!r} ({U.size} point)")
    alphas = [check_alpha(v, "--alpha0-deg") for v in parse_list(alpha0_deg, "--alpha0-deg")]
    if len(set(alphas)) != len(alphas):
        from ..errors import InputError
        raise InputError(f"--alpha0-deg lists an angle twice; got {alpha0_deg!r}")
    kind = _aero(aero)
    plot, vg, root_locus = (_out_file(p, n) for p, n in ((plot, "--plot"), (vg, "--vg"),
                                                          (root_locus, "--root-locus")))
    c = _case(case)
    check_speed(U.max(), "--speeds", maximum=speed_bound(c.air.mach))  # the case's own bound
    with Progress("flutter") as progress:
        model = _model(c, progress)
        if check_grid:
            progress.note("scanning the case lattice and a lattice twice as fine (slow)")
        if converge:
            progress.note("scanning on three lattices to extrapolate the onsets (slow)")
        result = model.flutter(alphas, U, aero=kind, grid_check=check_grid, converge=converge,
                               progress=progress)
    data = result.to_dict()
    from ..plots.branches import plot_root_locus, plot_vg
    from ..plots import plot_flutter
    _write(plot, lambda p: plot_flutter(result.scans, p, title=result.labels.aero), data, "plot")
    _write(vg, lambda p: plot_vg(result.branches, p), data, "vg")
    _write(root_locus, lambda p: plot_root_locus(result.branches, p), data, "root_locus")
    if json_out:
        emit(data)
        return
    columns = ["alpha0 (deg)", "U (m/s)", "f (Hz)", "kind", "modes", "resolved by dt"]
    if check_grid:
        columns += ["U on 2 km (m/s)", "shift", "grid-converged"]
    rows = []
    for pt in data["points"]:
        for b in pt["boundaries"]:
            row = [f"{pt['alpha0_deg']:g}", f"{b['speed_m_s']:.2f}", f"{b['frequency_hz']:.1f}",
                   b["kind"], ",".join(map(str, b["dominant_modes"])),
                   "yes" if b["time_step_resolves_dominant_modes"] else "NO"]
            if check_grid:
                fine = b["fine_grid_speed_m_s"]
                row += ["gone" if fine is None else f"{fine:.2f}",
                        "" if b["grid_shift"] is None else f"{100 * b['grid_shift']:+.1f} %",
                        "yes" if b["grid_converged"] else "NO"]
            rows.append(row)
        if not pt["boundaries"]:
            rows.append([f"{pt['alpha0_deg']:g}", "none"] + [""] * (len(columns) - 2))
    _table(f"Flutter boundaries: every |z| = 1 crossing of a tracked branch ({data['aero']})",
           columns, rows)
    rows = []
    for pt in data["points"]:
        low = {u["branch_id"]: u for u in pt["unstable_at_lowest_speed"]}
        for b in pt["branches"]:
            if not (b["onsets_m_s"] or b["recoveries_m_s"] or b["id"] in low):
                continue
            onsets = ", ".join(f"{u:.2f}" for u in b["onsets_m_s"])
            if b["id"] in low:  # unstable from the first speed: its onset is below the grid
                onsets = ", ".join(x for x in (f"< {low[b['id']]['speed_m_s']:.2f}", onsets)
                                   if x)
            rows.append([f"{pt['alpha0_deg']:g}", str(b["id"]),
                         ",".join(map(str, b["dominant_modes"])), onsets or "-",
                         ", ".join(f"{u:.2f}" for u in b["recoveries_m_s"]) or "-",
                         "not judged" if b["id"] in low and not b["onsets_m_s"] else
                         "ARTIFACT" if b["artifact"] else "physical"])
    _table("Tracked branches that cross |z| = 1 or are unstable from the lowest speed "
           "(evidence under --json: artifact_reason)",
           ["alpha0 (deg)", "branch", "modes", "onsets (m/s)", "recoveries (m/s)", "verdict"],
           rows)
    if converge:
        rows = [[f"{pt['alpha0_deg']:g}", c["branch"], ",".join(map(str, c["dominant_modes"])),
                 ", ".join("-" if g["speed_m_s"] is None else f"{g['speed_m_s']:.2f}"
                           for g in c["grids"]),
                 "-" if c["speed_m_s"] is None else
                 f"{c['speed_m_s']:.2f} +- {c['uncertainty_m_s']:.2f}",
                 "-" if c["frequency_hz"] is None else f"{c['frequency_hz']:.1f}",
                 "yes" if c["asymptotic"] else "NO"]
                for pt in data["points"] for c in pt["converged"]]
        _table(f"Physical onsets extrapolated to the grid limit (km = "
               f"{', '.join(map(str, data['converged_km']))}): the numbers to quote",
               ["alpha0 (deg)", "branch", "modes", "U on each grid (m/s)", "U limit (m/s)",
                "f limit (Hz)", "asymptotic"], rows or [["-"] * 7])
    for pt in data["points"]:
        f, low = pt["first_physical_onset"], pt["unstable_at_lowest_speed"]
        say(f"alpha0 = {pt['alpha0_deg']:g} deg: first physical onset " +
            ("none in the scanned speeds" if f is None else
             f"{f['speed_m_s']:.2f} m/s, {f['frequency_hz']:.1f} Hz, modes "
             f"{','.join(map(str, f['dominant_modes']))}"))
        if low:
            say(f"alpha0 = {pt['alpha0_deg']:g} deg: UNSTABLE at the lowest speed "
                f"{low[0]['speed_m_s']:g} m/s already: {len(low)} branch(es), the most unstable "
                f"|z| = {low[0]['abs_eigenvalue']:.6f} at {low[0]['frequency_hz']:.1f} Hz, modes "
                f"{','.join(map(str, low[0]['dominant_modes']))}"
                f"{'' if low[0]['time_step_resolves_dominant_modes'] else ' (not resolved by dt)'}"
                "; their onsets lie below the scan (start --speeds lower to locate and judge "
                "them)")


@app.command()
def lco(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
        duration: float = typer.Option(4.0, "--duration", help="Simulated time (s)."),
        case: Optional[str] = CaseOption, aero: str = AeroOption,
        json_out: bool = JsonOption) -> None:
    """Free response from the perturbed static state: limit-cycle amplitude and frequency."""
    from ..inputs import alpha0_deg as check_alpha, duration as check_duration, \
        speed as check_speed
    U = check_speed(speed, "--speed", maximum=COMPRESSIBLE)
    a = check_alpha(alpha0_deg, "--alpha0-deg")
    T, kind = check_duration(duration, "--duration"), _aero(aero)
    c = _case(case)
    _case_speeds(U, c, "--speed")
    with Progress("lco") as progress:
        lc = _model(c, progress).limit_cycle(U, a, T, kind)
    data = lc.to_dict()
    _warn(data, c)
    stopped = (f"the march stopped at t = {lc.simulated_s:.4g} s of {T:g} s: {lc.message}; "
               f"what it computed is reported")
    if json_out:
        emit(data)
        return _outcome(lc.completed, stopped)
    say(f"{lc.summary()}; {data['aero']}")
    _outcome(lc.completed, stopped)


@app.command("lco-map")
def lco_map_cmd(alpha0_deg: float = AlphaOption,
                speeds: str = typer.Option(..., "--speeds", help="start:stop:step (m/s)."),
                direction: str = typer.Option("up", "--direction", help="up | down | both"),
                case: Optional[str] = CaseOption, aero: str = AeroOption,
                method: str = typer.Option("march", "--method", help="march (each speed from "
                                           "the previous end state) | hb (the LCO branch by "
                                           "harmonic balance from the flutter onset, with its "
                                           "stability)"),
                plot: Optional[str] = typer.Option(None, "--plot", help="Amplitude and "
                                                    "frequency versus speed, PNG."),
                out: Optional[str] = typer.Option(None, "--out", help="The marched map as "
                                                  "NetCDF (--method march)."),
                stability_method: Optional[str] = StabilityMethodOption,
                json_out: bool = JsonOption) -> None:
    """LCO amplitude and frequency versus airspeed: marched from speed to speed, or the
    periodic branch by harmonic balance (--method hb)."""
    from ..analyses.lco_map import DIRECTIONS
    from ..errors import InputError
    from ..inputs import alpha0_deg as check_alpha, parse_range, speed as check_speed
    a = check_alpha(alpha0_deg, "--alpha0-deg")
    U = parse_range(speeds, "--speeds", positive=True,
                    each=lambda x, n: check_speed(x, n, maximum=COMPRESSIBLE))
    if direction not in DIRECTIONS:
        raise InputError(f"--direction must be one of {', '.join(DIRECTIONS)}; got {direction!r}")
    kind, plot = _aero(aero), _out_file(plot, "--plot")
    if method not in ("march", "hb"):
        raise InputError(f"--method must be 'march' or 'hb'; got {method!r}")
    stability_method = _stability_method(stability_method, method)
    out = _out_file(out, "--out")
    c = _case(case)
    _case_speeds(U, c, "--speeds")
    if method == "hb":
        from ..analyses.harmonic_balance import lco_branch_hb
        from ..plots.periodic import plot_lco_branch
        with Progress("lco-map") as progress:
            system = _model(c, progress).system(kind)
            progress.note("LCO branch by harmonic balance from the flutter onset")
            branch = lco_branch_hb(system, a, float(U[-1]), speed_start=float(U[0]),
                                   **_stability(kind, stability_method))
        data = branch.to_dict()
        _write(out, lambda p: _netcdf(p, branch.to_xarray()), data, "out")
        _write(plot, lambda p: plot_lco_branch(branch, p), data, "plot")
        if json_out:
            emit(data)
            return
        onset = data["onset_speed_m_s"]
        if onset is None or onset != onset:  # none (or NaN): no onset in the speeds
            say(f"no flutter onset of the modes the branch follows between {U[0]:g} and "
                f"{U[-1]:g} m/s: no LCO branch")
            return
        say(f"LCO branch from the onset at {onset:.2f} m/s, "
            f"{data['onset_frequency_hz']:.2f} Hz: {len(data['points'])} points")
        return
    with Progress("lco-map") as progress:
        model = _model(c, progress)
        progress.note(f"marching {U.size} speeds {direction}")
        result = model.lco_map(a, U, direction, kind)
    data = result.to_dict()
    from ..plots.branches import plot_lco_map
    _write(out, lambda p: _netcdf(p, result.to_xarray()), data, "out")
    _write(plot, lambda p: plot_lco_map([result], p), data, "plot")
    if json_out:
        emit(data)
        return
    _table(f"LCO map at alpha0 = {a:g} deg ({direction})",
           ["U (m/s)", "direction", "tip RMS / h", "peak-to-peak / h", "f (Hz)", "status"],
           [(f"{p['speed_m_s']:.2f}", p["direction"], _number(p["tip_rms_over_thickness"], 4),
             _number(p["tip_peak_to_peak_over_thickness"], 4), _number(p["frequency_hz"], 2),
             p["status"]) for p in data["points"]])


def _interval(ci, digits: int = 4) -> str:
    """A 95 % interval [low, high] to ``digits`` decimals, as the estimate beside it (it
    printed the floats' full repr)."""
    if ci is None or any(c is None for c in ci):  # one realization: no interval
        return "(no interval)"
    low, high = ci
    return f"(95 % CI {low:.{digits}f}-{high:.{digits}f})"


def _number(value, digits: int) -> str:
    """A table cell: the number to ``digits`` decimals, or "-" where a point has none (a
    diverged point, a lost equilibrium)."""
    return "-" if value is None else f"{value:.{digits}f}"


GradientOption = typer.Option(None, "--gradient-m", help="1-cosine gust gradient H (m).")
GustVelocityOption = typer.Option(None, "--gust-velocity-m-s", help="1-cosine gust amplitude "
                                  "U_ds (m/s), or use --design.")
DesignOption = typer.Option(None, "--design", help="Design gust velocity by a standard: cs25 "
                            "(CS-25.341 / FAR 25.341).")
AltitudeOption = typer.Option(None, "--altitude-m", help="Altitude for the design gust (m).")
FgOption = typer.Option(None, "--fg", help="Flight profile alleviation factor F_g (0-1].")
SpectrumOption = typer.Option("von-karman", "--spectrum", help="Turbulence spectrum: "
                              "von-karman | dryden.")
ScaleOption = typer.Option(None, "--scale-m", help="Turbulence scale length L (m).")
SigmaOption = typer.Option(None, "--sigma-m-s", help="Turbulence intensity sigma_w (m/s).")
SeedOption = typer.Option(0, "--seed", help="Random seed of the turbulence realization.")


def _positive_or_none(value, name):
    from ..inputs import positive
    return None if value is None else positive(value, name)


@app.command()
def simulate(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
             gust: str = typer.Option("none", "--gust", help="none | harmonic | two-harmonic | "
                                      "sweep | one-minus-cosine | turbulence"),
             gust_amplitude_deg: float = typer.Option(0.75, "--gust-amplitude-deg"),
             gust_frequency: Optional[float] = typer.Option(None, "--gust-frequency",
                                                            help="Hz"),
             second_harmonic_deg: float = typer.Option(0.0, "--second-harmonic-deg"),
             sweep_from: float = typer.Option(0.0, "--sweep-from", help="Hz"),
             sweep_to: float = typer.Option(40.0, "--sweep-to", help="Hz"),
             sweep_duration: float = typer.Option(2.8, "--sweep-duration", help="s"),
             sweep_direction: Optional[str] = typer.Option(
                 None, "--sweep-direction", help="up | down (default: from --sweep-from to "
                 "--sweep-to)"),
             gust_onset: float = typer.Option(0.0, "--gust-onset", help="s"),
             gradient_m: Optional[float] = GradientOption,
             gust_velocity_m_s: Optional[float] = GustVelocityOption,
             design: Optional[str] = DesignOption, altitude_m: Optional[float] = AltitudeOption,
             fg: Optional[float] = FgOption, spectrum: str = SpectrumOption,
             scale_m: Optional[float] = ScaleOption, sigma_m_s: Optional[float] = SigmaOption,
             seed: int = SeedOption,
             duration: float = typer.Option(4.0, "--duration", help="Simulated time (s)."),
             case: Optional[str] = CaseOption, aero: str = AeroOption,
             out: Optional[str] = typer.Option(None, "--out", help="Write the run as NetCDF."),
             plot: Optional[str] = typer.Option(None, "--plot", help="Tip history PNG."),
             json_out: bool = JsonOption) -> None:
    """Nonlinear gust response from the static equilibrium; tip statistics."""
    from .. import inputs as v
    from ..gusts.options import GUST_KINDS, from_options
    from ..errors import InputError
    U = v.speed(speed, "--speed", maximum=COMPRESSIBLE)
    a = v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    T, kind = v.duration(duration, "--duration"), _aero(aero)
    if gust not in GUST_KINDS:
        raise InputError(f"--gust must be one of {', '.join(GUST_KINDS)}; got {gust!r}")
    options = dict(
        amplitude_deg=v.amplitude_deg(gust_amplitude_deg, "--gust-amplitude-deg"),
        second_amplitude_deg=v.amplitude_deg(second_harmonic_deg, "--second-harmonic-deg"),
        frequency=None if gust_frequency is None else v.frequency_hz(gust_frequency,
                                                                     "--gust-frequency"),
        sweep_from=v.frequency_hz(sweep_from, "--sweep-from"),
        sweep_to=v.frequency_hz(sweep_to, "--sweep-to"),
        sweep_duration=v.duration(sweep_duration, "--sweep-duration"),
        direction=sweep_direction,
        onset=_onset(gust_onset),
        gradient_m=_positive_or_none(gradient_m, "--gradient-m"),
        gust_velocity_m_s=gust_velocity_m_s, design=design,
        altitude_m=altitude_m, fg=fg, speed=U, spectrum=spectrum,
        scale_m=_positive_or_none(scale_m, "--scale-m"),
        sigma_m_s=_positive_or_none(sigma_m_s, "--sigma-m-s"), seed=int(seed), duration=T)
    if gust != "none" and options["onset"] >= T:
        raise InputError(f"--gust-onset {options['onset']:g} s is at or after the end of the run "
                        f"(--duration {T:g} s): the gust would never act; expected an onset "
                        f"before {T:g} s")
    if gust != "turbulence":
        g = from_options(gust, **options)  # every gust but turbulence is checked before the build
    else:  # turbulence needs the time step: its options are checked here, the gust made later
        _check_turbulence_options(spectrum, scale_m, sigma_m_s, seed)
    out, plot = _out_file(out, "--out"), _out_file(plot, "--plot")
    c = _case(case)
    _case_speeds(U, c, "--speed")
    with Progress("simulate") as progress:
        model = _model(c, progress)
        _covers_statistics(model.lattice, U, T, "--duration")  # before the system's build
        system = model.system(kind)
        transient = None
        if gust == "turbulence":
            from ..analyses.random_response import transient_for
            g = from_options(gust, dt=system.blocks(U).dt, chord_m=system.lattice.chord,
                             **options)
            transient = transient_for(system, None, T)
        # a march that stops early keeps what it computed: written, reported, flagged
        r = model.simulate(U, a, g, T, aero=kind, transient_s=transient, keep_partial=True)
    data = r.to_dict()
    _warn(data, c)
    from ..plots import plot_history
    _write(out, lambda p: _netcdf(p, r.to_xarray()), data, "out")
    _write(plot, lambda p: plot_history(r, p), data, "plot")
    stopped = (f"the march stopped at t = {r.simulated_s:.4g} s of {T:g} s: {r.message}; what "
               f"it computed is reported" + (" and written" if out or plot else ""))
    if json_out:
        emit(data)
        return _outcome(r.completed, stopped)
    t = r.tip
    h = c.geometry.thickness
    say(f"tip: mean {t.mean_deflection_m / h:.4f} h, RMS {t.rms_deflection_over_thickness:.4f} h, "
        f"velocity RMS {t.rms_velocity_m_s:.4g} m/s, dominant {t.dominant_frequency_hz:.2f} Hz "
        f"({r.n_steps} steps of {r.dt * 1e3:.3f} ms; {data['aero']})" +
        ("" if r.completed else f"; stopped early at t = {r.simulated_s:.4g} s of {T:g} s: "
         f"{r.message}"))
    _outcome(r.completed, stopped)


def _covers_statistics(lattice, speed: float, duration: float, option: str) -> None:
    """Refuse a run too short for the tip statistics (``option`` the CLI's name for it);
    dt = dx / U needs only the lattice, not the coupled system (its aerodynamics built)."""
    from ..conventions import n_steps
    from ..errors import InputError
    from ..signals import MIN_SAMPLES
    dt = lattice.time_step(speed)
    if n_steps(duration, dt, option) + 1 < MIN_SAMPLES:
        raise InputError(f"{option} must cover at least {MIN_SAMPLES - 1} time steps "
                        f"({MIN_SAMPLES} samples for the tip statistics): dt = dx / U = "
                        f"{dt:.3g} s at U = {speed:g} m/s; got {duration:g} s")


@app.command("gust-envelope")
def gust_envelope_cmd(speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
                      gradients: str = typer.Option(..., "--gradients", help="start:stop:step "
                                                    "of the gust gradient H (m)."),
                      gust_velocity_m_s: Optional[float] = GustVelocityOption,
                      design: Optional[str] = DesignOption,
                      altitude_m: Optional[float] = AltitudeOption,
                      fg: Optional[float] = FgOption, case: Optional[str] = CaseOption,
                      aero: str = AeroOption,
                      plot: Optional[str] = typer.Option(None, "--plot", help="Peaks versus "
                                                          "H, PNG."),
                      json_out: bool = JsonOption) -> None:
    """Peak responses to 1-cosine gusts versus the gust gradient H, and the tuned gust."""
    from .. import inputs as v
    from ..analyses.gust_envelope import gust_envelope
    U = v.speed(speed, "--speed", maximum=COMPRESSIBLE)
    a = v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    H = v.parse_range(gradients, "--gradients", positive=True)
    kind, plot = _aero(aero), _out_file(plot, "--plot")
    c = _case(case)
    _case_speeds(U, c, "--speed")
    with Progress("gust-envelope") as progress:
        system = _model(c, progress).system(kind)
        progress.note(f"marching {H.size} gusts")
        env = gust_envelope(system, U, a, H, velocity_m_s=gust_velocity_m_s, design=design,
                            altitude_m=altitude_m, fg=fg)
    data = env.to_dict()
    from ..plots.gusts import plot_gust_envelope
    _write(plot, lambda p: plot_gust_envelope(env, p), data, "plot")
    if json_out:
        emit(data)
        return
    _table(f"1-cosine gusts at U = {U:g} m/s, alpha0 = {a:g} deg",
           ["H (m)", "U_ds (m/s)", "peak tip / h", "peak root moment (N m)"],
           [(f"{h:.2f}", f"{u:.3f}", f"{d:.4f}", f"{m:.4g}") for h, u, d, m in zip(
               data["gradients_m"], data["velocities_m_s"],
               data["peak_deflection_over_thickness"], data["peak_root_bending_moment_n_m"])])
    say(f"tuned gust: H = {data['tuned_gradient_m']:.2f} m, peak tip "
        f"{data['tuned_peak_deflection_over_thickness']:.4f} h")


@app.command("turbulence-response")
def turbulence_response_cmd(
        speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
        spectrum: str = SpectrumOption,
        scale_m: float = typer.Option(..., "--scale-m", help="Scale length L (m)."),
        sigma_m_s: float = typer.Option(..., "--sigma-m-s", help="Intensity sigma_w (m/s)."),
        realizations: int = typer.Option(16, "--realizations", help="Monte Carlo samples."),
        duration: float = typer.Option(30.0, "--duration", help="s per realization."),
        seed: int = SeedOption, case: Optional[str] = CaseOption,
        plot: Optional[str] = typer.Option(None, "--plot", help="PSD of the tip response, "
                                            "PNG."),
        json_out: bool = JsonOption) -> None:
    """RMS response to continuous turbulence: linear PSD beside linear and nonlinear Monte Carlo."""
    from .. import inputs as v
    from ..analyses.random_response import turbulence_response
    from ..errors import InputError
    U = v.speed(speed, "--speed", maximum=COMPRESSIBLE)
    a = v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    T = v.duration(duration, "--duration")
    L, sigma = _positive_or_none(scale_m, "--scale-m"), _positive_or_none(sigma_m_s,
                                                                         "--sigma-m-s")
    if not 1 <= realizations <= 10_000:
        raise InputError(f"--realizations must be within [1, 10000]; got {realizations}")
    _check_turbulence_options(spectrum, L, sigma, seed)
    plot = _out_file(plot, "--plot")
    c = _case(case)
    _case_speeds(U, c, "--speed")
    with Progress("turbulence-response") as progress:
        model = _model(c, progress)
        progress.note(f"{realizations} realizations of {T:g} s, nonlinear and linear")
        res = turbulence_response(model.system("rom"), model.system("rom", nonlinear=False), U,
                                  a, spectrum, L, sigma, realizations, T, seed)
    data = res.to_dict()
    from ..plots.gusts import plot_turbulence_response
    _write(plot, lambda p: plot_turbulence_response(res, p), data, "plot")
    if json_out:
        emit(data)
        return
    lin, nl, lmc = data["linear"], data["nonlinear"], data["linear_monte_carlo"]
    say(f"tip RMS / h: linear PSD {lin['rms_deflection_over_thickness']:.4f} (N0 "
        f"{lin['n0_hz']:.2f} Hz), linear Monte Carlo {lmc['rms_deflection_over_thickness']:.4f} "
        f"{_interval(lmc['ci95'])}, nonlinear Monte Carlo "
        f"{nl['rms_deflection_over_thickness']:.4f} {_interval(nl['ci95'])}; gust sigma "
        f"{data['gust_check']['sigma_measured_m_s']:.4f} m/s "
        f"(target {data['gust_check']['sigma_target_m_s']:.4f})")


def _hb_settings(f, step: float, max_steps: int, max_folds: int):
    """The continuation's settings from the CLI: the first step, the step and fold limits,
    and the largest step at most the --frequencies step (and at most the default 0.3)."""
    import dataclasses

    import numpy as np

    from .. import inputs as v
    from ..analyses.harmonic_balance import DEFAULT_SETTINGS
    ds = v.positive(step, "--step")
    spacing = float(np.min(np.abs(np.diff(f)))) if len(f) > 1 else DEFAULT_SETTINGS.ds_max
    ds_max = max(min(DEFAULT_SETTINGS.ds_max, spacing), ds)
    return dataclasses.replace(DEFAULT_SETTINGS, ds=ds, ds_max=ds_max,
                               max_steps=v.count(max_steps, "--max-steps", low=1),
                               max_folds=v.count(max_folds, "--max-folds", low=1))


@app.command("frequency-response")
def frequency_response_cmd(
        speed: float = SpeedOption, alpha0_deg: float = AlphaOption,
        frequencies: str = typer.Option("2:30:0.5", "--frequencies", help="start:stop:step Hz"),
        direction: Optional[str] = typer.Option(None, "--direction",
                                                help="march: up (default) | down"),
        gust_amplitude_deg: float = typer.Option(0.75, "--gust-amplitude-deg"),
        run_duration: Optional[float] = typer.Option(
            None, "--run-duration", help="march: s per frequency (default 3)"),
        case: Optional[str] = CaseOption, aero: str = AeroOption,
        method: str = typer.Option("march", "--method", help="march (step the nonlinear march "
                                   "through the frequencies) | hb (harmonic balance with "
                                   "continuation: the whole curve with its unstable branch)"),
        phase: Optional[str] = typer.Option(
            None, "--phase", help="march: continuous (default: each run continues the gust "
            "phase of the previous one, as a gust generator does) | restart (each run starts "
            "at phase 0)"),
        harmonics: Optional[int] = typer.Option(
            None, "--harmonics", help="hb: a fixed number of harmonics H (default: chosen by "
            "the harmonic criterion from 5, in steps of two)"),
        max_harmonics: int = typer.Option(15, "--max-harmonics",
                                          help="hb: the largest H the criterion may choose"),
        step: float = typer.Option(0.1, "--step", help="hb: the continuation's first "
                                   "arclength step (tip deflection over h and Hz)"),
        max_steps: int = typer.Option(2000, "--max-steps",
                                      help="hb: continuation steps before it stops"),
        max_folds: int = typer.Option(20, "--max-folds",
                                      help="hb: folds of the curve before it stops"),
        stability_method: Optional[str] = StabilityMethodOption,
        out: Optional[str] = typer.Option(None, "--out", help="NetCDF file."),
        plot: Optional[str] = typer.Option(None, "--plot", help="PNG file."),
        json_out: bool = JsonOption) -> None:
    """Tip RMS vs gust frequency: stepping the march up or down (each run from the previous
    end), or the periodic solutions by harmonic balance and continuation (--method hb: the
    step of --frequencies bounds the continuation's step in frequency, at most 0.3)."""
    from .. import inputs as v
    from ..errors import InputError
    from ..analyses.response import DIRECTIONS, PHASES, frequency_response
    U = v.speed(speed, "--speed", maximum=COMPRESSIBLE)
    a = v.alpha0_deg(alpha0_deg, "--alpha0-deg")
    f = v.parse_range(frequencies, "--frequencies", each=v.frequency_hz)
    if method == "hb":  # the march's options mean nothing to the continued curve
        given = [name for name, value in (("--direction", direction), ("--phase", phase),
                                          ("--run-duration", run_duration)) if value is not None]
        if given:
            raise InputError(f"{', '.join(given)} appl{'ies' if len(given) == 1 else 'y'} to "
                            f"--method march; --method hb continues the whole curve")
        settings = _hb_settings(f, step, max_steps, max_folds)
        H = None if harmonics is None else v.count(harmonics, "--harmonics", low=1, high=41)
        max_h = v.count(max_harmonics, "--max-harmonics", low=1, high=41)
    stability_method = _stability_method(stability_method, method)
    direction = "up" if direction is None else direction
    phase = "continuous" if phase is None else phase
    run_duration = 3.0 if run_duration is None else run_duration
    if direction not in DIRECTIONS:
        raise InputError(f"--direction must be 'up' or 'down'; got {direction!r}")
    amp = v.amplitude_deg(gust_amplitude_deg, "--gust-amplitude-deg")
    T, kind = v.duration(run_duration, "--run-duration"), _aero(aero)
    if method not in ("march", "hb"):
        raise InputError(f"--method must be 'march' or 'hb'; got {method!r}")
    if phase not in PHASES:
        raise InputError(f"--phase must be one of {', '.join(PHASES)}; got {phase!r}")
    out, plot = _out_file(out, "--out"), _out_file(plot, "--plot")
    c = _case(case)
    _case_speeds(U, c, "--speed")
    if method == "hb":
        from ..analyses.harmonic_balance import frequency_response_hb
        from ..plots.periodic import plot_periodic_curve
        with Progress("frequency-response") as progress:
            system = _model(c, progress).system(kind)
            progress.note("harmonic balance with pseudo-arclength continuation")
            curve = frequency_response_hb(system, U, a, float(f[0]), float(f[-1]),
                                          amplitude_deg=amp, n_harmonics=H,
                                          max_harmonics=max(max_h, H or 0),
                                          settings=settings, progress=progress,
                                          **_stability(kind, stability_method))
        data = curve.to_dict()
        _warn(data, c)
        _write(out, lambda p: _netcdf(p, curve.to_xarray()), data, "out")
        _write(plot, lambda p: plot_periodic_curve(curve, p), data, "plot")
        stopped = f"{curve.message}; the curve it reached is reported" + (
            " and written" if out or plot else "")
        if json_out:
            emit(data)
            return _outcome(curve.completed, stopped)
        folds = ", ".join(f"{d['frequency_hz']:.3f} Hz" for d in data["folds"]) or "none"
        say(f"peak at {data['peak_frequency_hz']:.3f} Hz ({data['harmonics']} harmonics"
            f"{'' if curve.harmonics_converged else ', criterion not met'}, "
            f"{len(data['points'])} points, {curve.steps} steps); folds: {folds}")
        return _outcome(curve.completed, stopped)
    with Progress("frequency-response") as progress:
        model = _model(c, progress)
        _covers_statistics(model.lattice, U, T, "--run-duration")  # before the system's build
        system = model.system(kind)
        fr = frequency_response(system, U, a, f, direction, amp, T, progress=progress,
                                phase=phase)
    data = {"method": "march", **fr.to_dict()}
    _warn(data, c)
    from ..plots import plot_frequency_response
    _write(out, lambda p: _netcdf(p, fr.to_xarray()), data, "out")
    _write(plot, lambda p: plot_frequency_response(fr, p), data, "plot")
    stopped = f"the stepping {fr.stopped}; the frequencies before it are reported" + (
        " and written" if out or plot else "")
    if json_out:
        emit(data)
        return _outcome(fr.completed, stopped)
    if fr.computed_hz is None:
        say(f"no frequency computed ({direction}; {data['aero']}); {fr.stopped}")
        return _outcome(fr.completed, stopped)
    # the settled runs' peak (of the range computed when the stepping stopped), the runs
    # that did not settle, where and why the stepping stopped, and what to try
    say(f"{fr.summary} ({direction}; {data['aero']})")
    _outcome(fr.completed, stopped)
