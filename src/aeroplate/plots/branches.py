"""Figures of flutter branches and LCO maps: V-g / V-f, root locus, boundaries, LCO amplitude.

Plots are functions of results (:class:`~aeroplate.analyses.branches.BranchScan`,
:class:`~aeroplate.analyses.lco_map.LcoMap`); they compute nothing.  They draw on
a :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot, no global
backend state), return the figure and, given a path, save it.  Branches judged
discretization artifacts are drawn faint and dashed, never hidden
(docs/flutter-branches.md).
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from ..results import axis_label

PHYSICAL_ALPHA = 1.0
ARTIFACT_ALPHA = 0.3


def _figure(width: float, height: float):
    from .base import figure
    return figure(width, height, layout="constrained")


def _save(fig, path):
    if path is not None:
        from .base import save
        save(fig, path, dpi=130)
    return fig


def _label(branch) -> str:
    modes = ",".join(str(m) for m in branch.dominant_modes) or "-"
    tag = " (artifact)" if branch.artifact else ""
    return f"#{branch.id} modes {modes}{tag}"


def _style(branch) -> dict:
    return {"alpha": ARTIFACT_ALPHA if branch.artifact else PHYSICAL_ALPHA,
            "linestyle": "--" if branch.artifact else "-"}


def _shown(scan, only_near: float | None):
    """Branches to draw: all, or those reaching |z| above ``only_near``."""
    if only_near is None:
        return scan.branches
    return tuple(b for b in scan.branches if b.abs_eigenvalue.max() >= only_near)


def distinct_colours(n: int) -> list:
    """n colours, all different: matplotlib's 10-colour cycle repeats from the 11th line
    (two branches of one V-g plot looked the same); up to 20 from 'tab20', beyond that
    evenly spaced along 'turbo'."""
    import matplotlib

    if n <= 10:
        return [f"C{i}" for i in range(n)]
    if n <= 20:
        cmap = matplotlib.colormaps["tab20"]
        return [cmap(i) for i in range(n)]
    cmap = matplotlib.colormaps["turbo"]
    return [cmap(x) for x in np.linspace(0.0, 1.0, n)]


def plot_vg(scans, path=None, only_near: float | None = 0.98):
    """V-g and V-f diagrams: damping ratio and frequency versus airspeed per branch.

    Onsets are marked by filled circles, recoveries by open ones; g = 0 is the
    stability boundary.

    Parameters
    ----------
    scans : a BranchScan or several (one column each, e.g. one per alpha0)
    path : file to save to (PNG, PDF, SVG by suffix), or None
    only_near : draw only branches whose |z| reaches this (None: all)
    """
    scans = _as_list(scans)
    fig = _figure(4.2 * len(scans), 6.0)
    axes = fig.subplots(2, len(scans), sharex="col", squeeze=False)
    for c, scan in enumerate(scans):
        ag, af = axes[0, c], axes[1, c]
        shown = list(_shown(scan, only_near))
        colours = distinct_colours(len(shown))
        for b, colour in zip(shown, colours):
            st = _style(b)
            line, = ag.plot(b.speeds, b.damping_ratio, label=_label(b), color=colour, **st)
            af.plot(b.speeds, b.frequency_hz, color=line.get_color(), **st)
            for cr in b.crossings:
                face = line.get_color() if cr.kind == "onset" else "none"
                ag.plot([cr.speed], [0.0], "o", mfc=face, mec=line.get_color(), alpha=st["alpha"])
                af.plot([cr.speed], [cr.frequency_hz], "o", mfc=face, mec=line.get_color(),
                        alpha=st["alpha"])
        ag.axhline(0.0, color="k", lw=0.8)
        ag.set_title(f"alpha0 = {scan.alpha0_deg:g} deg")
        ag.set_ylabel(axis_label("damping_ratio"))
        af.set_ylabel(axis_label("frequency"))
        af.set_xlabel(axis_label("speed"))
        ag.legend(fontsize=6, loc="best")
    fig.suptitle("V-g / V-f per tracked branch (artifacts faint, dashed)", fontsize=9)
    return _save(fig, path)


def plot_root_locus(scans, path=None, plane: str = "z", only_near: float | None = 0.9):
    """Root locus of the tracked eigenvalues, coloured by airspeed.

    Parameters
    ----------
    scans : a BranchScan or several (one panel each, e.g. one per alpha0)
    path : file to save to (PNG, PDF, SVG by suffix), or None
    plane : ``"z"`` (discrete eigenvalues with the unit circle) or ``"s"``
        (continuous s = ln z / dt: decay rate (1/s) against frequency (Hz))
    only_near : draw only branches whose |z| reaches this (None: all)
    """
    if plane not in ("z", "s"):
        from ..errors import CaseError
        raise CaseError(f"plane must be 'z' or 's'; got {plane!r}")
    scans = _as_list(scans)
    fig = _figure(5.5 * len(scans) + 0.8, 5.0)
    axes = fig.subplots(1, len(scans), squeeze=False)[0]
    lo = min(float(np.min(s.speeds)) for s in scans)
    hi = max(float(np.max(s.speeds)) for s in scans)
    sc = None
    for ax, scan in zip(axes, scans):
        for b in _shown(scan, only_near):
            z = b.eigenvalues
            if plane == "z":
                x, y = z.real, z.imag
            else:
                s = np.log(z) / b.dt
                x, y = s.real, s.imag / (2 * np.pi)
            st = _style(b)
            ax.plot(x, y, color="0.6", lw=0.6, alpha=st["alpha"], linestyle=st["linestyle"])
            sc = ax.scatter(x, y, c=b.speeds, cmap="viridis", vmin=lo, vmax=hi, s=8,
                            alpha=st["alpha"], marker="x" if b.artifact else "o")
            ax.annotate(f"#{b.id}", (x[-1], y[-1]), fontsize=6, alpha=st["alpha"])
        if plane == "z":
            t = np.linspace(0, np.pi, 200)
            ax.plot(np.cos(t), np.sin(t), "k", lw=0.8)
            ax.set_xlabel(axis_label("eigenvalue_real"))
            ax.set_ylabel(axis_label("eigenvalue_imag"))
            ax.set_aspect("equal")
        else:
            ax.axvline(0.0, color="k", lw=0.8)
            ax.set_xlabel(axis_label("growth_rate"))
            ax.set_ylabel(axis_label("branch_frequency"))
        ax.set_title(f"alpha0 = {scan.alpha0_deg:g} deg", fontsize=9)
    if sc is not None:
        fig.colorbar(sc, ax=list(axes), label="airspeed U (m/s)")
    fig.suptitle("root locus of the tracked branches (artifacts: x, faint)", fontsize=9)
    return _save(fig, path)


def family(dominant_modes) -> str:
    """The branch family of a boundary by its leading mode: modes 1-3, 4-6 or 7+."""
    lead = dominant_modes[0] if len(dominant_modes) else 0
    return "modes 1-3" if lead <= 3 else ("modes 4-6" if lead <= 6 else "modes 7+")


def boundary_curves(scans: Iterable) -> list[dict]:
    """Lowest onset per alpha0 of each family, physical and artifact apart.

    Returns ``[{"family", "artifact", "alpha0_deg": [...], "speed_m_s": [...],
    "frequency_hz": [...]}]``, one curve per (family, artifact), alpha0 ascending.
    """
    curves: dict[tuple[str, bool], dict] = {}
    for scan in sorted(scans, key=lambda s: s.alpha0_deg):
        best: dict[tuple[str, bool], tuple[float, float]] = {}
        for b in scan.branches:
            for c, art in zip(b.onsets, b.onset_artifact or (False,) * len(b.onsets)):
                key = (family(c.dominant_modes), bool(art))
                if key not in best or c.speed < best[key][0]:
                    best[key] = (c.speed, c.frequency_hz)
        for key, (u, f) in best.items():
            cur = curves.setdefault(key, {"family": key[0], "artifact": key[1], "alpha0_deg": [],
                                          "speed_m_s": [], "frequency_hz": []})
            cur["alpha0_deg"].append(float(scan.alpha0_deg))
            cur["speed_m_s"].append(float(u))
            cur["frequency_hz"].append(float(f))
    return [curves[k] for k in sorted(curves)]


def plot_boundaries(scans, path=None):
    """Flutter onset speed and frequency versus alpha0, one curve per branch family.

    Physical families solid, artifacts dashed and faint (F2 of the reference studies).
    Every alpha0 scanned appears: where no physical onset lies in the scanned speeds, a
    marker "stable to U_max" sits at the top of the range, so that "stable" is told apart
    from "not computed".
    """
    scans = sorted(_as_list(scans), key=lambda s: s.alpha0_deg)
    fig = _figure(8.0, 3.6)
    au, af = fig.subplots(1, 2)
    colours = {"modes 1-3": "C0", "modes 4-6": "C1", "modes 7+": "C3"}
    for cur in boundary_curves(scans):
        st = {"alpha": ARTIFACT_ALPHA if cur["artifact"] else PHYSICAL_ALPHA,
              "linestyle": "--" if cur["artifact"] else "-", "marker": "o", "ms": 3,
              "color": colours[cur["family"]]}
        lab = cur["family"] + (" (artifact)" if cur["artifact"] else "")
        au.plot(cur["alpha0_deg"], cur["speed_m_s"], label=lab, **st)
        af.plot(cur["alpha0_deg"], cur["frequency_hz"], label=lab, **st)
    stable = [(s.alpha0_deg, float(np.max(s.speeds))) for s in scans
              if s.first_physical_onset is None and len(s.speeds)]
    if stable:
        top = max(u for _, u in stable)
        au.plot([a for a, _ in stable], [u for _, u in stable], "^", color="0.35", ms=6,
                linestyle="none", label=f"no physical onset: stable to U_max = {top:g} m/s")
    from .base import cover
    cover((au, af), [s.alpha0_deg for s in scans])
    au.set_xlabel(axis_label("alpha0_deg"))
    au.set_ylabel(axis_label("onset_speed"))
    af.set_xlabel(axis_label("alpha0_deg"))
    af.set_ylabel(axis_label("onset_frequency"))
    au.legend(fontsize=7)
    return _save(fig, path)


def plot_lco_map(maps, path=None):
    """LCO amplitude (tip RMS / h) and frequency versus airspeed, up and down.

    Up-stepping points are solid triangles, down-stepping open ones on a dashed line;
    a difference between them is hysteresis.  Diverged points are marked x on the
    speed axis, points that did not settle are drawn grey.
    """
    maps = _as_list(maps)
    fig = _figure(6.0, 5.5)
    aa, af = fig.subplots(2, 1, sharex=True)
    for m, colour in zip(maps, distinct_colours(len(maps))):
        for leg, marker, ls, face in (("up", "^", "-", colour), ("down", "v", "--", "none")):
            pts = [p for p in m.points if p.direction == leg]
            ok = [p for p in pts if p.tip_rms_over_thickness is not None]
            if ok:
                u = [p.speed for p in ok]
                aa.plot(u, [p.tip_rms_over_thickness for p in ok], ls, color=colour, lw=0.8,
                        label=f"alpha0 = {m.alpha0_deg:g} deg, {leg}")
                af.plot(u, [p.frequency_hz for p in ok], ls, color=colour, lw=0.8)
                for p in ok:
                    c = colour if p.settled else "0.6"
                    aa.plot(p.speed, p.tip_rms_over_thickness, marker, mec=c,
                            mfc=face if p.settled else "none")
                    af.plot(p.speed, p.frequency_hz, marker, mec=c,
                            mfc=face if p.settled else "none")
            bad = [p.speed for p in pts if p.tip_rms_over_thickness is None]
            if bad:
                aa.plot(bad, np.zeros(len(bad)), "x", color=colour)
    aa.set_ylabel(axis_label("tip_rms_over_thickness"))
    af.set_ylabel(axis_label("frequency"))
    af.set_xlabel(axis_label("speed"))
    aa.legend(fontsize=7)
    return _save(fig, path)


#: Markers of the LCO amplitude map for the points that carry no amplitude on the colour
#: scale, by status.
LCO_STATUS_MARKERS = {"decayed": ("o", "no limit cycle (decayed)"),
                      "not settled": ("D", "not settled"),
                      "diverged": ("x", "diverged"), "static lost": ("+", "static lost")}


def plot_lco_amplitude_map(maps, path=None, onsets=None):
    """LCO amplitude over (airspeed, alpha0): one LcoMap per alpha0, up-stepping points.

    The settled limit cycles are coloured squares on one colour scale shared by every
    alpha0 (0 to the largest amplitude of the figure, one colour bar); decayed runs (no
    limit cycle), unsettled, diverged and lost points have markers of their own, outside
    the scale.  ``onsets``, {alpha0: onset speed (m/s), (speed, branch family) or None},
    draws the flutter boundaries beside them (a bar at each onset, solid for the modes 1-3
    family, dashed grey for a higher-mode one; None: no onset in the scanned speeds).
    """
    from matplotlib.colors import Normalize

    maps = sorted(_as_list(maps), key=lambda m: m.alpha0_deg)
    fig = _figure(6.5, 4.6)
    ax = fig.subplots()
    rows = []
    for m in maps:
        pts = [p for p in m.points if p.direction == "up"] or list(m.points)
        rows.append((m, pts))
    amplitudes = [p.tip_rms_over_thickness for _, pts in rows for p in pts
                  if p.status == "settled" and p.tip_rms_over_thickness is not None]
    norm = Normalize(vmin=0.0, vmax=max(amplitudes) if amplitudes else 1.0)
    sc = None
    shown = set()
    for m, pts in rows:
        lco = [p for p in pts if p.status == "settled" and p.tip_rms_over_thickness is not None]
        if lco:
            sc = ax.scatter([p.speed for p in lco], [m.alpha0_deg] * len(lco),
                            c=[p.tip_rms_over_thickness for p in lco], cmap="magma_r", s=40,
                            marker="s", norm=norm)
        for status, (marker, label) in LCO_STATUS_MARKERS.items():
            u = [p.speed for p in pts if p.status == status]
            if u:
                ax.plot(u, [m.alpha0_deg] * len(u), marker, color="0.45", mfc="none",
                        linestyle="none", label=None if status in shown else label)
                shown.add(status)
    if onsets:
        labelled = set()
        for a, onset in sorted(onsets.items()):
            if onset is None:
                continue
            u, fam = (onset, None) if np.isscalar(onset) else onset
            low = fam in (None, "modes 1-3")
            label = ("flutter onset (F2 scan)" if fam is None else
                     f"flutter onset, {fam} (F2 scan)")
            ax.plot([u, u], [a - 0.2, a + 0.2], "-" if low else "--",
                    color="C0" if low else "0.4", lw=2,
                    label=None if label in labelled else label)
            labelled.add(label)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="LCO tip RMS / h (settled limit cycles)")
    ax.set_xlabel(axis_label("speed"))
    ax.set_ylabel(axis_label("alpha0_deg"))
    if shown or onsets:  # below the axes: no marker of the map hidden under it
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2,
                  frameon=False)
    return _save(fig, path)


def _as_list(x) -> list:
    if hasattr(x, "branches") or hasattr(x, "points"):
        return [x]
    return list(x)
