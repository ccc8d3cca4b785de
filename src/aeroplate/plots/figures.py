"""Drawing of the reference figures F2-F10 (docs/model.md section 10) from their results.

Each ``draw_f*`` takes the results a figure function of
:mod:`aeroplate.studies.figures` computed and returns a matplotlib figure;
nothing is computed here.
"""

from __future__ import annotations

import numpy as np

from ..results import axis_label
from .base import cover, is_constant, subplots


def draw_f2(scans, title: str):
    """Flutter boundary speed and frequency against alpha0, per branch."""
    fig, (ax1, ax2) = subplots(1, 2, figsize=(10, 4))
    markers = {"modes 1-3": "o", "modes 4-6": "s", "modes 7+": "x"}
    seen = set()
    for sc in scans:
        for b in sc.boundaries:
            label = f"{b.branch}, {b.kind}" + ("" if b.dominant_modes_resolved else " (unresolved)")
            kw = dict(marker=markers[b.branch], linestyle="none",
                      color="C0" if b.kind == "onset" else "C1",
                      alpha=1.0 if b.dominant_modes_resolved else 0.4,
                      label=None if label in seen else label)
            seen.add(label)
            ax1.plot(sc.alpha0_deg, b.speed, **kw)
            ax2.plot(sc.alpha0_deg, b.frequency_hz, **kw)
    cover((ax1, ax2), [sc.alpha0_deg for sc in scans])
    if not seen:
        ax1.text(0.5, 0.5, "no boundary in the scanned speeds", transform=ax1.transAxes,
                 ha="center")
    ax1.set_xlabel(axis_label("alpha0_deg"))
    ax1.set_ylabel(axis_label("boundary_speed"))
    ax2.set_xlabel(axis_label("alpha0_deg"))
    ax2.set_ylabel(axis_label("frequency"))
    if seen:
        ax1.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def draw_f2_branches(tracked, title: str):
    """Onset speed and frequency against alpha0, one curve per tracked branch family
    (artifacts dashed and faint); ``tracked`` holds one BranchScan per alpha0."""
    from .branches import plot_boundaries
    fig = plot_boundaries(tracked, None)
    fig.suptitle(title)
    return fig


def draw_lco_amplitude_map(maps, onsets=None):
    """LCO tip RMS over (airspeed, alpha0), one LcoMap per alpha0, beside the flutter onsets
    ``{alpha0: speed or None}`` (F2L)."""
    from .branches import plot_lco_amplitude_map
    fig = plot_lco_amplitude_map(maps, None, onsets)
    fig.suptitle("F2L: limit-cycle amplitude and flutter onsets\n(free response, stepping "
                 "up in speed)", fontsize=10)
    return fig


def draw_f3(curves: dict, speeds, alphas, periodic: dict | None = None):
    """Tip RMS against gust frequency; ``curves[(U, alpha0)] = (up, down)`` FrequencyResponses
    as points, over the harmonic-balance curves ``periodic[(U, alpha0)]`` (unstable dashed)."""
    from .periodic import draw_periodic_curve
    fig, axes = subplots(1, len(speeds), figsize=(13, 4), sharey=True, squeeze=False)
    periodic = periodic or {}
    for ax, U in zip(axes[0], speeds):
        unsettled = False
        for a in alphas:
            up, dn = curves[(U, a)]
            ax.plot(up.frequency[up.settled], up.rms_deflection_over_thickness[up.settled], "o",
                    ms=3, label=f"{a:g} deg up")
            color = ax.lines[-1].get_color()
            ax.plot(dn.frequency[dn.settled], dn.rms_deflection_over_thickness[dn.settled], "s",
                    ms=3, mfc="none", color=color, label=f"{a:g} deg down")
            for r in (up, dn):  # runs that did not settle: drawn apart, in grey
                bad = ~r.settled & np.isfinite(r.rms_deflection_over_thickness)
                unsettled |= bool(bad.any())
                ax.plot(r.frequency[bad], r.rms_deflection_over_thickness[bad], "x", ms=4,
                        color="0.55")
            if (U, a) in periodic:
                draw_periodic_curve(ax, periodic[(U, a)], color=color)
        if unsettled:
            ax.plot([], [], "x", ms=4, color="0.55", label="not settled (either way)")
        ax.set_title(f"U = {U:g} m/s")
        ax.set_xlabel(axis_label("gust_frequency"))
    axes[0, 0].set_ylabel(axis_label("rms_deflection_over_thickness"))
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("F3: tip RMS vs gust frequency (0.75 deg); stepping up (dots) and down "
                 "(squares) over the harmonic-balance curve (dashed: unstable, x: folds)")
    fig.tight_layout()
    return fig


def draw_f4(runs: dict, thickness: float, max_frequency_hz: float = 60.0):
    """Tip histories and spectra; ``runs[gust frequency] = (SimulationResult, (f, A))``."""
    fig, axes = subplots(len(runs), 2, figsize=(11, 8), squeeze=False)
    for row, (f, (r, (fr, A))) in enumerate(runs.items()):
        w, _ = r.sensors["tip"]
        y = w / thickness
        axes[row, 0].set_ylabel(axis_label("tip_deflection_over_thickness",
                                           short=f"{f:g} Hz: w_tip / h"))
        axes[row, 1].set_ylabel(axis_label("fft_amplitude_over_thickness"))
        if is_constant(y):
            # a response that does not change: its value, not its round-off magnified
            mean, ptp = float(np.mean(y)), float(np.ptp(y))
            axes[row, 0].plot(r.time, np.full_like(y, mean))
            pad = 0.05 * max(abs(mean), 1.0)
            axes[row, 0].set_ylim(mean - pad, mean + pad)
            axes[row, 0].text(0.02, 0.85, f"constant: {mean:.4f} h (varies by {ptp:.0e} h)",
                              transform=axes[row, 0].transAxes, fontsize=8)
            axes[row, 1].text(0.5, 0.5, "no spectrum: the response is constant",
                              transform=axes[row, 1].transAxes, ha="center", fontsize=8)
            axes[row, 1].set_xticks([])
            axes[row, 1].set_yticks([])
            continue
        axes[row, 0].plot(r.time, y)
        keep = fr <= max_frequency_hz
        axes[row, 1].plot(fr[keep], A[keep] / thickness)
    axes[-1, 0].set_xlabel(axis_label("time"))
    axes[-1, 1].set_xlabel(axis_label("frequency"))
    fig.suptitle("F4: tip deflection and FFT at U = 30 m/s, alpha0 = 1 deg")
    fig.tight_layout()
    return fig


def draw_vs_speed(name: str, responses: dict, variable: str, label: str):
    """A quantity against airspeed; ``responses[(gust frequency, alpha0)] = SpeedResponse``."""
    freqs = sorted({k[0] for k in responses})
    fig, axes = subplots(1, len(freqs), figsize=(11, 4), squeeze=False)
    for ax, f in zip(axes[0], freqs):
        for (fk, a), r in responses.items():
            if fk == f:
                y, ok = getattr(r, variable), r.settled_mask()
                ax.plot(r.speed, np.where(ok, y, np.nan), label=f"alpha0 = {a:g} deg")
                bad = ~ok & np.isfinite(y)  # drawn apart: no maximum is read from them
                if bad.any():
                    ax.plot(r.speed[bad], y[bad], "x", ms=4, color="0.55")
        ax.set_title(f"gust {f:g} Hz")
        ax.set_xlabel(axis_label("speed", short="U"))
        ax.set_ylabel(axis_label(variable))
        ax.legend(fontsize=7)
    fig.suptitle(f"{name}: {label} vs airspeed (0.75 deg gust)")
    fig.tight_layout()
    return fig


def draw_f7(sweeps: dict):
    """Tip velocity in the sweeps; ``sweeps[label] = SweepResponse``."""
    fig, axes = subplots(len(sweeps), 1, figsize=(10, 9), sharex=True, squeeze=False)
    for ax, (k, r) in zip(axes[:, 0], sweeps.items()):
        ax.plot(r.time, r.tip_velocity, lw=0.6)
        ax.set_ylabel(axis_label("tip_velocity"))
        ax.set_title(k, fontsize=9)
    axes[-1, 0].set_xlabel(axis_label("time"))
    fig.suptitle("F7: tip velocity in 0-40 Hz sweeps over 2.8 s, U = 20 m/s")
    fig.tight_layout()
    return fig


def draw_f8(sweeps: dict, thickness: float):
    """Sweep response against the instantaneous gust frequency."""
    fig, ax = subplots(figsize=(9, 4))
    for k, r in sweeps.items():
        w = r.tip_deflection
        f, y = broken_at_jumps(r.instantaneous_frequency, (w - w.mean()) / thickness)
        ax.plot(f, y, lw=0.5, label=k)
    ax.set_xlabel(axis_label("instantaneous_frequency"))
    ax.set_ylabel(axis_label("deflection_about_mean_over_thickness"))
    ax.legend(fontsize=7)
    fig.suptitle("F8: sweep response against the instantaneous gust frequency")
    fig.tight_layout()
    return fig


#: A change of the instantaneous gust frequency between two samples larger than this (Hz)
#: is the sweep starting again (or its dead time), not the sweep: the line is broken there.
FREQUENCY_JUMP_HZ = 1.0


def broken_at_jumps(f, y):
    """(f, y) with a NaN between samples where f jumps by more than FREQUENCY_JUMP_HZ, so
    that no line is drawn across the plot from the end of a sweep back to its start."""
    f, y = np.asarray(f, dtype=float), np.asarray(y, dtype=float)
    cut = np.flatnonzero(np.abs(np.diff(f)) > FREQUENCY_JUMP_HZ) + 1
    return np.insert(f, cut, np.nan), np.insert(y, cut, np.nan)


def draw_f9(spectra: dict, alphas, speeds_shown):
    """Spectra of the sweep responses; ``spectra[(alpha0, U)] = SweepResponse``."""
    fig, axes = subplots(1, len(alphas), figsize=(13, 4), sharey=True, squeeze=False)
    for ax, a in zip(axes[0], alphas):
        for U in speeds_shown:
            r = spectra[(a, U)]
            ax.plot(r.fft_frequency, r.velocity_fft_amplitude, lw=0.7, label=f"{U:g} m/s")
        ax.set_title(f"alpha0 = {a:g} deg")
        ax.set_xlabel(axis_label("frequency"))
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel(axis_label("velocity_fft_amplitude"))
    fig.suptitle("F9: spectra of the 0-40 Hz sweep responses")
    fig.tight_layout()
    return fig


def draw_f10(speeds, dominant: np.ndarray, alphas):
    """Dominant response frequency in the sweep against airspeed, per alpha0."""
    fig, ax = subplots(figsize=(7, 4))
    for k, a in enumerate(alphas):
        ax.plot(speeds, dominant[k], "o-", label=f"alpha0 = {a:g} deg")
    ax.set_xlabel(axis_label("speed", short="U"))
    ax.set_ylabel(axis_label("dominant_frequency"))
    ax.legend()
    fig.suptitle("F10: dominant response frequency in the sweep vs airspeed")
    fig.tight_layout()
    return fig
