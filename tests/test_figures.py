"""The figures say what their data say: checks on the figure objects (colour norms, markers,
axis offsets, the swept coordinate covered), not on pixels.

The drawings are functions of results; they are fed here small results whose content is
known (plain objects with the attributes the drawings read), and the quick reference
figures of the study configuration where the claim is about the run's own data.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from aeroplate import Case
from aeroplate.plots.base import is_constant, plain_axes
from aeroplate.plots.branches import plot_boundaries, plot_lco_amplitude_map
from aeroplate.plots.figures import draw_f4


def _point(speed, rms, status):
    return SimpleNamespace(direction="up", speed=speed, tip_rms_over_thickness=rms,
                           status=status, settled=status == "settled", frequency_hz=22.0)


def _maps():
    # alpha0 = 0: limit cycles of 0.088-0.279 h; alpha0 = 2: every run decayed to a 9e-5 h
    # residue (the data whose own colour scale made F2L say the opposite)
    lco = SimpleNamespace(alpha0_deg=0.0, points=(
        _point(38.0, 1e-6, "decayed"), _point(39.5, 0.088, "settled"),
        _point(45.0, 0.279, "settled"), _point(46.0, None, "diverged")))
    decayed = SimpleNamespace(alpha0_deg=2.0, points=(
        _point(38.0, 9e-5, "decayed"), _point(45.0, 2e-5, "decayed")))
    return [lco, decayed]


def _scatters(fig):
    from matplotlib.collections import PathCollection
    return [c for ax in fig.get_axes() for c in ax.collections if isinstance(c, PathCollection)]


def test_lco_map_has_one_colour_scale_and_decayed_runs_off_it():
    fig = plot_lco_amplitude_map(_maps(), None, onsets={0.0: 38.7, 2.0: None})
    scatters = _scatters(fig)
    # only the settled limit cycles are on the colour scale, all on one norm
    assert len(scatters) == 1
    values = np.asarray(scatters[0].get_array())
    np.testing.assert_allclose(sorted(values), [0.088, 0.279])
    norm = scatters[0].norm
    assert (norm.vmin, norm.vmax) == (0.0, 0.279)
    # one colour bar, on that scale
    bars = [ax for ax in fig.get_axes() if ax.get_label() == "<colorbar>"]
    assert len(bars) == 1
    # decayed and diverged runs drawn with markers of their own, named in the legend
    labels = [t.get_text() for t in fig.get_axes()[0].get_legend().get_texts()]
    assert "no limit cycle (decayed)" in labels and "diverged" in labels
    decayed = [ln for ln in fig.get_axes()[0].get_lines()
               if ln.get_label() == "no limit cycle (decayed)" or ln.get_marker() == "o"]
    speeds = sorted(float(x) for ln in decayed for x in ln.get_xdata())
    assert speeds == [38.0, 38.0, 45.0]
    # the flutter boundary it names: a bar at 38.7 m/s on the alpha0 = 0 row
    assert "flutter onset (F2 scan)" in labels
    onset = next(ln for ln in fig.get_axes()[0].get_lines()
                 if ln.get_label() == "flutter onset (F2 scan)")
    assert list(onset.get_xdata()) == [38.7, 38.7]


def test_boundaries_cover_every_alpha0_with_stable_to_the_top_speed_markers():
    # alpha0 = 1 and 2 have no onset in 5-45 m/s: they appear as "stable to U_max" markers
    # at 45 m/s, and the alpha0 axis covers 0-2 deg
    def scan(a, onset):
        cross = SimpleNamespace(speed=onset, frequency_hz=22.8, dominant_modes=(1, 2))
        branch = SimpleNamespace(onsets=(cross,), onset_artifact=(False,))
        return SimpleNamespace(alpha0_deg=a, speeds=np.arange(5.0, 45.01, 1.0),
                               branches=(branch,) if onset else (),
                               first_physical_onset=({"speed_m_s": onset} if onset else None))
    fig = plot_boundaries([scan(0.0, 38.7), scan(1.0, None), scan(2.0, None)])
    ax = fig.get_axes()[0]
    marks = next(ln for ln in ax.get_lines() if ln.get_label().startswith("no physical onset"))
    assert list(marks.get_xdata()) == [1.0, 2.0] and list(marks.get_ydata()) == [45.0, 45.0]
    lo, hi = ax.get_xlim()
    assert lo < 0.0 and hi > 2.0


def test_a_constant_history_is_drawn_as_its_value_without_a_spectrum():
    # The 0-Hz panel of F4: 2.098 h varying by 1e-8 h (the march's Newton tolerance) was
    # drawn on an axis offset "1e-8 + 2.09801", round-off magnified into an oscillation.
    t = np.linspace(0.0, 4.0, 4001)
    h = 1.0
    flat = 2.09801 + 1e-8 * np.sin(2 * np.pi * 50 * t)
    wavy = 2.0 + 0.5 * np.sin(2 * np.pi * 4 * t)
    runs = {f: (SimpleNamespace(time=t, sensors={"tip": (w * h, None)}),
                (np.linspace(0, 60, 61), np.abs(np.sin(np.linspace(0, 60, 61)))))
            for f, w in ((0.0, flat), (4.0, wavy))}
    fig = plain_axes(draw_f4(runs, h))
    fig.canvas.draw()
    axes = np.array(fig.get_axes()).reshape(2, 2)
    for ax in axes.ravel():
        assert ax.yaxis.get_offset_text().get_text() == ""
        assert ax.xaxis.get_offset_text().get_text() == ""
    y = axes[0, 0].get_lines()[0].get_ydata()
    assert np.ptp(y) == 0.0 and y[0] == pytest.approx(2.09801, abs=1e-7)
    assert any("constant" in tx.get_text() for tx in axes[0, 0].texts)
    assert not axes[0, 1].get_lines() and any("no spectrum" in tx.get_text()
                                              for tx in axes[0, 1].texts)
    assert np.ptp(axes[1, 0].get_lines()[0].get_ydata()) == pytest.approx(1.0, rel=1e-3)
    assert axes[1, 1].get_lines()


def test_the_constant_rule_is_relative_to_the_signal():
    assert is_constant(2.0 + 1e-8 * np.arange(5)) and is_constant([1e-9, -1e-9])
    assert not is_constant(2.0 + 1e-4 * np.arange(5)) and not is_constant([0.0, 1e-3])
    assert is_constant([np.nan, 1.0, 1.0])


def test_the_quick_f2l_shows_what_its_summary_says(default_model):
    # The study configuration's quick F2L: every LCO amplitude its summary row quotes lies
    # inside the figure's one colour range; the decayed rows are off the scale; the onset
    # of alpha0 = 0 is drawn at the speed the summary gives.
    import re

    import aeroplate.studies.figures as fg
    f = fg.figure_f2l(fg.StudySettings.of(Case.default(), quick=True))
    scatters = _scatters(f.figure)
    assert len({id(s.norm) for s in scatters}) == 1
    norm = scatters[0].norm
    quoted = [float(x) for _, _, text in f.rows for x in re.findall(r"([\d.]+) h\b", text)]
    assert quoted and all(norm.vmin <= a <= norm.vmax + 1e-12 for a in quoted)
    assert norm.vmax == pytest.approx(float(np.nanmax(np.where(
        f.data["status"].values == "settled", f.data["tip_rms_over_thickness"].values,
        np.nan))))
    # its axes say what its NetCDF says: the labelling function's units are the data's
    from aeroplate.results import axis_label
    ax = f.figure.get_axes()[0]
    assert ax.get_xlabel() == axis_label("speed") and ax.get_ylabel() == axis_label("alpha0_deg")
    for label, var in ((ax.get_xlabel(), "speed"), (ax.get_ylabel(), "alpha0_deg")):
        assert label.endswith(f"({f.data[var].attrs['units']})"), (label, f.data[var].attrs)
    row0 = next(text for _, case, text in f.rows if case == "alpha0 = 0 deg")
    onset = float(re.search(r"flutter onset ([\d.]+) m/s \(modes 1-3", row0).group(1))
    bar = next(ln for ln in f.figure.get_axes()[0].get_lines()
               if ln.get_label() == "flutter onset, modes 1-3 (F2 scan)")
    assert bar.get_xdata()[0] == pytest.approx(onset, abs=0.05)
    # the gallery page quotes this run's numbers
    m = re.search(r"LCO from ([\d.]+) m/s \(([\d.]+) h.*to ([\d.]+) h at ([\d.]+) m/s", row0)
    page = (__import__("pathlib").Path(__file__).resolve().parent.parent / "docs" /
            "figures.md").read_text()
    u0, a0, a1, u1 = (float(x) for x in m.groups())
    assert f"from {a0:.3f} h at {u0:g} m/s to {a1:.3f} h at {u1:g} m/s" in page
    assert f"beyond the {onset:.1f} m/s onset" in page


STUDY = str(__import__("pathlib").Path(__file__).resolve().parent.parent / "examples" /
            "cases" / "study-configuration.toml")


@pytest.mark.parametrize("argv", [
    ["simulate", "--speed", "15", "--alpha0-deg", "1", "--gust", "harmonic",
     "--gust-frequency", "10", "--duration", "0.5"],
    ["lco-map", "--alpha0-deg", "0", "--speeds", "30:31:1"],
    ["flutter", "--alpha0-deg", "0,1", "--speeds", "20:30:2"],
], ids=["simulate", "lco-map", "flutter"])
def test_every_plot_a_command_writes_has_plain_labelled_axes(argv, tmp_path, written_figures,
                                                             default_model):
    # Every figure goes through one writer; the figures it is handed (the command's
    # --plot, and flutter's --vg) show no axis offset and label both axes of every panel
    # with data.
    from aeroplate.cli import main

    extra = ["--plot", str(tmp_path / "a.png")]
    if argv[0] == "flutter":
        extra += ["--vg", str(tmp_path / "vg.png")]
    assert main(["--quiet", *argv, "--case", STUDY, *extra]) in (0, 1)
    assert len(written_figures) == (2 if argv[0] == "flutter" else 1)
    written_figures.check(argv[0])


def test_a_sweep_drawn_against_its_frequency_is_not_joined_across_its_restart():
    # F8: the sweep's instantaneous frequency runs 0 -> 40 Hz and starts again; the line
    # had been drawn straight across the plot from 40 Hz back to 0 Hz (a flat line a reader
    # takes for a response)
    from aeroplate.plots.figures import draw_f8
    t = np.arange(0.0, 5.6, 1e-3)  # two sweeps of 2.8 s
    f = 40.0 * (t % 2.8) / 2.8
    r = SimpleNamespace(tip_deflection=0.1 * np.sin(2 * np.pi * 5 * t), instantaneous_frequency=f)
    fig = draw_f8({"up": r}, 1.0)
    x = fig.get_axes()[0].get_lines()[0].get_xdata()
    assert np.count_nonzero(np.isnan(x)) == 1
    steps = np.abs(np.diff(x[np.isfinite(x)][:2800]))
    assert steps.max() < 1.0  # within a sweep the line follows the frequency


def test_every_axis_is_labelled_by_the_one_labelling_function():
    # No figure writes an axis label by hand: every set_xlabel / set_ylabel of the drawing
    # modules takes axis_label(...) or a name bound to one, never a string literal, so that
    # an axis and its data's units cannot drift apart.
    import re
    from pathlib import Path
    src = Path(__file__).resolve().parent.parent / "src" / "aeroplate"
    files = sorted((src / "plots").glob("*.py")) + [src / "measured" / "figures.py"]
    literal = re.compile(r"set_[xy]label\(\s*f?[\"']")
    found = [f"{p.name}:{k + 1}" for p in files
             for k, line in enumerate(p.read_text().splitlines()) if literal.search(line)]
    assert not found, found
    calls = sum(len(re.findall(r"set_[xy]label\(", p.read_text())) for p in files)
    direct = sum(len(re.findall(r"set_[xy]label\(\s*axis_label\(", p.read_text()))
                 for p in files)
    assert calls >= 70 and direct >= calls - 4, (calls, direct)  # xlab, title, ... bound ones


def test_axis_units_are_the_units_the_data_files_carry():
    # The labelling function takes its units from results.VARIABLES (the NetCDF units of
    # the results' datasets); the reference figures' NetCDF units (studies.figures.UNITS)
    # must agree with it for every name both give.
    from aeroplate.results import AXES, VARIABLES, axis_label
    from aeroplate.studies.figures import UNITS
    for name, (short, units) in AXES.items():
        shown = units if units is not None else VARIABLES[name][0]
        if name in UNITS:
            assert UNITS[name] == shown, name
        label = axis_label(name)
        assert label.startswith(short) and (shown in ("", "1") or label.endswith(f"({shown})"))
