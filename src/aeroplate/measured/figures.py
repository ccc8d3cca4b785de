"""Figures of a correlation, in the reference work's layout (functions of results; PNG, Agg).

- ``gust_vs_frequency_U*.png``: gust harmonics against gust frequency with the degree-4 fits (F11)
- ``gust_vs_speed_f*.png``: gust harmonics against airspeed with the degree-4 fits (F16)
- ``gust_sweep_*.png``: a sweep run's gust record and identified envelope
- ``run_*.png``: time histories and FFT amplitude spectra of test and theory (F12, F14, F15)
- ``rms_vs_frequency_U*.png``: response RMS against gust frequency per alpha0 (F17)
- ``psd_*.png``: PSDs averaged over the sweep periods, test and theory (F19, F20)
- ``rms_vs_speed.png``: response RMS against airspeed (F21)

Drawn with matplotlib's object API on an Agg canvas (no pyplot state, no backend
switch), each file written under a temporary name and renamed into place.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..results import axis_label

TEST_STYLE = {"color": "k", "linewidth": 0.9}
THEORY_STYLE = {"color": "tab:red", "linewidth": 0.9, "linestyle": "--"}


def _figure(width=8.0, height=5.0, rows=1, cols=1):
    from ..plots.base import subplots
    return subplots(rows, cols, figsize=(width, height), squeeze=False)


def _save(fig, path: Path, title: str, synthetic: bool) -> Path:
    if synthetic:
        title = f"SYNTHETIC campaign - {title}"
    fig.suptitle(title, fontsize=10)
    # fixed margins instead of tight_layout: one draw per figure instead of two
    n_rows = fig.axes[0].get_gridspec().nrows if fig.axes else 1
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.1 if n_rows == 1 else 0.07,
                        top=0.9 if n_rows == 1 else 0.93, hspace=0.38)
    path.parent.mkdir(parents=True, exist_ok=True)
    from ..plots.base import save
    return save(fig, path, dpi=100)


def _safe(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in text)


def _units(rc):
    return ("m/s", "velocity") if rc.run.response_name == "velocity" else ("m", "deflection")


def plot_gust_fits(corr, out: Path) -> list[Path]:
    """Identified gust harmonics with the degree-4 envelopes (F11 against f, F16 against U)."""
    paths = []
    synthetic = corr.campaign.synthetic
    harmonic = [r for r in corr.runs if r.run.kind == "harmonic"]
    for name, env in corr.envelopes.items():
        if not name.startswith("first_"):
            continue
        second = corr.envelopes.get(name.replace("first_", "second_"))
        fig, ax = _figure(7, 4.5)
        ax = ax[0, 0]
        if env.against == "frequency":
            U = float(name.split("_U")[1])
            group = [r for r in harmonic if abs(r.run.speed_m_s - U) < 1e-3]
            x = np.array([r.gust.frequency_hz for r in group])
            xlab, tag = axis_label("gust_frequency", short="gust frequency f"), f"U = {U:g} m/s"
            grid = np.linspace(env.x_min, env.x_max, 200)
            xs1, xs2 = grid, 2 * grid
        else:
            f = float(name.split("_f")[1])
            group = [r for r in harmonic if abs(r.run.gust_frequency_hz - f) < 1e-6]
            x = np.array([r.run.speed_m_s for r in group])
            xlab, tag = axis_label("speed"), f"f = {f:g} Hz"
            grid = np.linspace(env.x_min, env.x_max, 200)
            xs1 = xs2 = grid
        a1 = np.array([r.gust.amplitudes[0] for r in group])
        a2 = np.array([r.gust.amplitudes[1] for r in group])
        ax.plot(x, a1, "o", color="tab:blue", label="first harmonic (identified)")
        ax.plot(grid, env.amplitude_deg(xs1), "-", color="tab:blue",
                label=f"degree-{env.degree} least-squares fit")
        ax.plot(x, a2, "s", color="tab:green", label="second harmonic (identified)")
        if second is not None:
            ax.plot(grid, second.amplitude_deg(xs2), "-", color="tab:green",
                    label=f"degree-{second.degree} least-squares fit")
        truths = [r.truth for r in group]
        if all(t is not None for t in truths) and truths:
            ax.plot(x, [t["amplitudes_deg"][0] for t in truths], "+", color="k", ms=9,
                    label="truth (synthetic)")
            ax.plot(x, [t["amplitudes_deg"][1] for t in truths], "+", color="k", ms=9)
        ax.set_xlabel(xlab)
        ax.set_ylabel(axis_label("gust_amplitude_deg"))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        kind = "frequency" if env.against == "frequency" else "speed"
        fname = f"gust_vs_{kind}_{_safe(name.split('_vs_')[1].split('_', 1)[1])}.png"
        paths.append(_save(fig, out / fname, f"Gust harmonics against {kind}, {tag}", synthetic))
    return paths


def plot_sweep_gust(rc, out: Path, synthetic: bool) -> Path:
    """A sweep run's probe record (one period) with the identified envelope."""
    fig, axes = _figure(8, 4.5)
    ax = axes[0, 0]
    g = rc.gust
    fs = rc.run.sample_rate_hz
    i0 = int(np.ceil(g.start_s * fs))
    sl = slice(i0, min(rc.time.size, i0 + int(round(g.period_s * fs))))
    t = rc.time[sl] - rc.time[sl][0]
    ax.plot(t, rc.measured_gust_deg[sl], color="0.6", linewidth=0.5, label="probe (test)")
    from .identify import sweep_phase

    _, active, _, f = sweep_phase(rc.time[sl] - g.start_s, g.f_start_hz, g.f_end_hz, g.period_s,
                                  g.dead_time_s)
    env = np.where(active, g.envelope.amplitude_deg(f), np.nan)
    ax.plot(t, g.mean_deg + env, color="tab:blue", label="degree-4 envelope (identified)")
    ax.plot(t, g.mean_deg - env, color="tab:blue")
    if rc.truth is not None:
        coef = rc.truth["envelope_coefficients"]
        tenv = np.where(active, np.polyval(coef, f), np.nan)
        ax.plot(t, g.mean_deg + tenv, "k:", label="truth (synthetic)")
    ax.set_xlabel(axis_label("sweep_time"))
    ax.set_ylabel(axis_label("gust_angle_deg"))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out / f"gust_sweep_{_safe(rc.run.id)}.png",
                 f"{rc.run.id}: sweep gust and envelope (dead time {g.dead_time_s:g} s)",
                 synthetic)


def plot_run(rc, out: Path, synthetic: bool) -> Path:
    """Time histories (gust and response) and FFT amplitude spectra, test beside theory."""
    unit, name = _units(rc)
    fig, axes = _figure(9, 7.5, 3, 1)
    fs = rc.run.sample_rate_hz
    if rc.run.kind == "harmonic":
        span = min(rc.time[-1], 5.0 / rc.gust.frequency_hz)
    else:
        span = min(rc.time[-1], rc.gust.period_s)
    sl = slice(max(0, rc.time.size - int(round(span * fs))), rc.time.size)
    ax = axes[0, 0]
    ax.plot(rc.time[sl], rc.measured_gust_deg[sl], color="0.6", linewidth=0.6, label="probe")
    ax.plot(rc.time[sl], rc.fitted_gust_deg[sl], color="tab:blue", linewidth=0.9,
            label="identified gust")
    ax.set_xlabel(axis_label("record_time"))
    ax.set_ylabel(axis_label("gust_angle_deg"))
    ax.legend(fontsize=8, loc="upper right")
    ax = axes[1, 0]
    ax.plot(rc.time[sl], rc.measured[sl], label="test", **TEST_STYLE)
    if rc.theory is not None:
        ax.plot(rc.time[sl], rc.theory[sl], label="theory", **THEORY_STYLE)
    ax.set_xlabel(axis_label("record_time"))
    ax.set_ylabel(axis_label(short=f"tip {name}", units=unit))
    ax.legend(fontsize=8, loc="upper right")
    ax = axes[2, 0]
    f, am, at = rc.spectra()
    fmax = min(fs / 2, 4 * rc.gust.frequency_hz if rc.run.kind == "harmonic"
               else 2 * max(rc.gust.f_start_hz, rc.gust.f_end_hz))
    keep = f <= fmax
    ax.plot(f[keep], am[keep], label="test", **TEST_STYLE)
    if at is not None:
        ax.plot(f[keep], at[keep], label="theory", **THEORY_STYLE)
    ax.set_xlabel(axis_label("frequency"))
    ax.set_ylabel(axis_label(short="FFT amplitude", units=unit))
    ax.legend(fontsize=8)
    for a in axes.flat:
        a.grid(alpha=0.3)
    r = rc.run
    return _save(fig, out / f"run_{_safe(r.id)}.png",
                 f"{r.id}: U = {r.speed_m_s:g} m/s, alpha0 = {r.alpha0_deg:g} deg", synthetic)


def plot_psd(rc, out: Path, synthetic: bool) -> Path:
    """PSD averaged over the sweep periods, test and theory (F19, F20)."""
    unit, name = _units(rc)
    f, pm, pt, n = rc.psd()
    fig, axes = _figure(8, 4.5)
    ax = axes[0, 0]
    keep = (f > 0) & (f <= 2 * max(rc.gust.f_start_hz, rc.gust.f_end_hz))
    ax.semilogy(f[keep], pm[keep], label="test", **TEST_STYLE)
    if pt is not None:
        ax.semilogy(f[keep], pt[keep], label="theory", **THEORY_STYLE)
    ax.set_xlabel(axis_label("frequency"))
    ax.set_ylabel(axis_label(short=f"PSD of tip {name}", units=f"{unit}$^2$/Hz"))
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    r = rc.run
    return _save(fig, out / f"psd_{_safe(r.id)}.png",
                 f"{r.id}: PSD averaged over {n} sweep periods, U = {r.speed_m_s:g} m/s, "
                 f"alpha0 = {r.alpha0_deg:g} deg", synthetic)


def _rms_key(rc):
    return "velocity_m_s" if rc.run.response_name == "velocity" else "deflection_m"


def plot_rms_vs_frequency(corr, out: Path) -> list[Path]:
    """Response RMS against gust frequency at each airspeed, one curve per alpha0 (F17)."""
    paths = []
    harmonic = [r for r in corr.runs if r.run.kind == "harmonic"]
    speeds = sorted({round(r.run.speed_m_s, 3) for r in harmonic})
    for U in speeds:
        group = [r for r in harmonic if abs(r.run.speed_m_s - U) < 1e-3]
        if len({r.run.gust_frequency_hz for r in group}) < 3:
            continue
        fig, axes = _figure(7, 4.5)
        ax = axes[0, 0]
        for k, a0 in enumerate(sorted({r.run.alpha0_deg for r in group})):
            sub = sorted((r for r in group if r.run.alpha0_deg == a0),
                         key=lambda r: r.run.gust_frequency_hz)
            f = [r.run.gust_frequency_hz for r in sub]
            color = f"C{k}"
            ax.plot(f, [r.metrics["measured_rms_" + _rms_key(r)] for r in sub], "o",
                    color=color, label=f"test, alpha0 = {a0:g} deg")
            th = [r.metrics["theory_rms_" + _rms_key(r)] for r in sub]
            ax.plot(f, [np.nan if v is None else v for v in th], "-", color=color,
                    label=f"theory, alpha0 = {a0:g} deg")
        unit, name = _units(group[0])
        ax.set_xlabel(axis_label("gust_frequency"))
        ax.set_ylabel(axis_label(short=f"tip {name} RMS", units=unit))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        paths.append(_save(fig, out / f"rms_vs_frequency_U{U:g}.png",
                           f"Response RMS against gust frequency, U = {U:g} m/s",
                           corr.campaign.synthetic))
    return paths


def plot_rms_vs_speed(corr, out: Path) -> list[Path]:
    """Response RMS against airspeed: sweeps per alpha0 (F21), harmonic runs per frequency."""
    groups: dict[str, list] = {}
    for r in corr.runs:
        if r.run.kind == "sweep":
            key = f"sweep {r.run.f_start_hz:g}-{r.run.f_end_hz:g} Hz, alpha0 = {r.run.alpha0_deg:g}"
        else:
            key = f"{r.run.gust_frequency_hz:g} Hz, alpha0 = {r.run.alpha0_deg:g}"
        groups.setdefault(key, []).append(r)
    groups = {k: v for k, v in groups.items()
              if len({round(r.run.speed_m_s, 3) for r in v}) >= (1 if "sweep" in k else 3)}
    if not groups:
        return []
    fig, axes = _figure(7, 4.5)
    ax = axes[0, 0]
    for k, (key, group) in enumerate(groups.items()):
        group = sorted(group, key=lambda r: r.run.speed_m_s)
        U = [r.run.speed_m_s for r in group]
        color = f"C{k}"
        ax.plot(U, [r.metrics["measured_rms_" + _rms_key(r)] for r in group], "o", color=color,
                label=f"test, {key} deg")
        th = [r.metrics["theory_rms_" + _rms_key(r)] for r in group]
        ax.plot(U, [np.nan if v is None else v for v in th], "-" if len(U) > 1 else "x",
                color=color, label=f"theory, {key} deg")
    unit, name = _units(next(iter(groups.values()))[0])
    ax.set_xlabel(axis_label("speed"))
    ax.set_ylabel(axis_label(short=f"tip {name} RMS", units=unit))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return [_save(fig, out / "rms_vs_speed.png", "Response RMS against airspeed",
                  corr.campaign.synthetic)]


def draw_all(corr, out: Path) -> list[Path]:
    """Every figure of a correlation into ``out``; returns the paths."""
    out = Path(out)
    synthetic = corr.campaign.synthetic
    paths = plot_gust_fits(corr, out)
    for rc in corr.runs:
        if rc.run.kind == "sweep":
            paths.append(plot_sweep_gust(rc, out, synthetic))
    for rc in corr.runs:
        paths.append(plot_run(rc, out, synthetic))
        if rc.run.kind == "sweep":
            paths.append(plot_psd(rc, out, synthetic))
    paths += plot_rms_vs_frequency(corr, out)
    paths += plot_rms_vs_speed(corr, out)
    return paths
