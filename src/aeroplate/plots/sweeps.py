"""Figures of parameter sweeps: the model-choice sensitivity study."""

from __future__ import annotations

import math

from ..results import axis_label
from .base import finish, subplots

__all__ = ["model_choices_figure"]

ANGLE_COLOURS = {0.0: "tab:blue", 1.0: "tab:orange", 2.0: "tab:green"}


def _colour(alpha: float) -> str:
    return ANGLE_COLOURS.get(float(alpha), "tab:gray")


def model_choices_figure(mc, path=None):
    """The headline results of every variant against the reference (the first variant).

    Four panels sharing the variant axis: the static tip deflection; every stability
    boundary at each angle (onsets as right-pointing triangles, recoveries left-pointing,
    artifacts hollow; a cross at the lowest speed where a branch is unstable there already,
    its onset below the scan); the RMS-peak frequency of the frequency stepping; and the dominant
    frequency of the gust sweep.  Points that failed are left out (the tables say why).
    Dashed lines mark the reference's values.  Returns the matplotlib Figure, or writes it
    to ``path`` (PNG) and returns the path.
    """
    names = [v.name for v in mc.variants]
    y = {name: len(names) - 1 - i for i, name in enumerate(names)}
    fig, axes = subplots(1, 4, figsize=(15.0, 0.32 * len(names) + 2.6), sharey=True,
                             gridspec_kw={"width_ratios": [1.0, 2.2, 1.2, 1.2]})
    ref = mc.variants[0]
    ax = axes[0]
    ax.plot([v.static_tip_over_thickness for v in mc.variants], [y[n] for n in names], "ko")
    if math.isfinite(ref.static_tip_over_thickness):
        ax.axvline(ref.static_tip_over_thickness, color="k", ls="--", lw=0.8)
    st = mc.settings["static"]
    ax.set_xlabel(axis_label("static_tip_over_thickness", short=(
        f"static tip / h at {st.get('U', 0):g} m/s, {st.get('alpha0_deg', 0):g} deg")))
    ax.set_yticks(range(len(names)), names[::-1])

    ax = axes[1]
    alphas = sorted(ref.boundaries)
    offset = {a: 0.25 * (i - (len(alphas) - 1) / 2) for i, a in enumerate(alphas)}
    low = getattr(mc, "lowest_speed", math.nan)
    for v in mc.variants:
        for a in alphas:
            n = getattr(v, "unstable_at_lowest", {}).get(a, (math.nan,))[0]
            if math.isfinite(n) and n > 0 and not v.flutter_note[a]:
                ax.plot(low, y[v.name] + offset[a], "x", color=_colour(a), ms=6)
            for b in v.boundaries[a]:
                c = _colour(a)
                ax.plot(b.speed_m_s, y[v.name] + offset[a], ">" if b.onset else "<",
                        color=c, mfc="none" if b.artifact else c, ms=6)
    for a in alphas:
        ax.plot([], [], ">", color=_colour(a), label=f"onset, {a:g} deg")
    ax.plot([], [], "<", color="k", label="recovery")
    ax.plot([], [], ">", color="k", mfc="none", label="artifact onset")
    ax.plot([], [], "x", color="k", label="unstable at the lowest speed")
    s = ref.first_onset.get(alphas[0], (math.nan, math.nan))[0] if alphas else math.nan
    if math.isfinite(s):
        ax.axvline(s, color=_colour(alphas[0]), ls="--", lw=0.8)
    ax.set_xlabel(axis_label("speed", short="stability boundaries, speed"))
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3,
                  frameon=False)

    for ax, values, title in (
            (axes[2], lambda v: v.rms_peak_hz,
             axis_label("frequency",
                        short=f"RMS peak at {mc.settings['rms_peak'].get('U', 0):g} m/s")),
            (axes[3], lambda v: v.sweep_dominant_hz,
             axis_label("frequency", short=f"sweep dominant at "
                        f"{mc.settings['sweep_dominant'].get('U', 0):g} m/s"))):
        angles = sorted(values(ref))
        off = {a: 0.25 * (i - (len(angles) - 1) / 2) for i, a in enumerate(angles)}
        for a in angles:
            ax.plot([values(v)[a] for v in mc.variants], [y[n] + off[a] for n in names], "o",
                    color=_colour(a), ms=5, label=f"{a:g} deg")
            r = values(ref)[a]
            if math.isfinite(r):
                ax.axvline(r, color=_colour(a), ls="--", lw=0.8)
        ax.set_xlabel(title)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3,
                  frameon=False)
    for ax in axes:
        ax.grid(True, axis="x", lw=0.3)
    fig.suptitle(f"Model-choice sensitivity: {mc.configuration}", fontsize=10)
    if path is None:
        fig.tight_layout()
        return fig
    return finish(fig, path)
