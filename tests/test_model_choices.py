"""The model-choice study read back from a real sweep store: tables and figure
(aeroplate.sweeps.model_choices, aeroplate.plots.sweeps)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroplate.errors import CaseError
from aeroplate.plots.sweeps import model_choices_figure
from aeroplate.sweeps import run_sweep
from aeroplate.sweeps.model_choices import boundary_table, headline_table, read_model_choices

# The four studies of examples/sweeps/model_choices.toml, cut down: two variants, one angle
# for the scan, three gust frequencies, a short sweep (the flutter scan unclassified: the
# classification builds a second lattice per variant).
SPEC = """
[variants]
reference = {}
rom_R_a_6 = {rom = {n_aero_modes = 6}}

[studies.static]
analysis = "static"
axes = {}
settings = {U = 20.0, alpha0_deg = 1.0}

[studies.flutter]
analysis = "flutter"
axes = {alpha0_deg = [0.0]}
settings = {speeds = "17:23:1", max_boundaries = 4}

[studies.rms_peak]
analysis = "frequency-response"
axes = {alpha0_deg = [0.0, 1.0]}
settings = {U = 10.0, frequencies = [8.0, 9.0, 10.0], duration = 0.8}

[studies.sweep_dominant]
analysis = "simulate"
axes = {alpha0_deg = [0.0]}
[studies.sweep_dominant.settings]
U = 20.0
duration = 0.5
transient_s = 0.0
gust = {kind = "sweep", f_start_hz = 0.0, f_end_hz = 40.0, sweep_duration = 0.5}
"""


@pytest.fixture(scope="module")
def study(default_model, tmp_path_factory):
    """The cut-down study, with the third march of the run made to fail (one stepping
    stops as a stepping whose response runs away does): (the study read back, its store)."""
    from aeroplate.aeroelastic.system import CoupledSystem
    from aeroplate.errors import DivergenceError

    real = CoupledSystem.march
    calls = []

    def third_fails(self, *args, **kw):
        calls.append(1)
        if len(calls) == 3:
            raise DivergenceError("ran away (injected)")
        return real(self, *args, **kw)

    store = tmp_path_factory.mktemp("choices") / "choices.zarr"
    mp = pytest.MonkeyPatch()
    mp.setattr(CoupledSystem, "march", third_fails)
    try:
        result = run_sweep(SPEC, store, scheduler="synchronous")
    finally:
        mp.undo()
    assert result.failed == 1
    return read_model_choices(store), store


def test_headline_values_are_the_librarys(study, default_model):
    study, _ = study
    # Read back through the store, the static tip and the onsets equal the library's own
    # computations of the same points (to the table's printed digits).
    from aeroplate.analyses.branches import track_branches

    ref = study.variant("reference")
    system = default_model.system("rom")
    tip = system.static(20.0, 1.0).tip_deflection_over_thickness
    assert ref.static_tip_over_thickness == pytest.approx(tip, rel=1e-12)
    scan = track_branches(system, 0.0, np.arange(17.0, 23.5, 1.0), classify=False)
    crossings = sorted((c.speed, c.kind == "onset") for b in scan.branches for c in b.crossings)
    assert [(b.speed_m_s, b.onset) for b in ref.boundaries[0.0]] == crossings
    onsets = [s for s, is_onset in crossings if is_onset]
    assert onsets and ref.first_onset[0.0][0] == onsets[0]
    assert not study.classified and study.configuration.startswith("published configuration")
    table = headline_table(study)
    row = next(line for line in table.splitlines() if line.startswith("| reference |"))
    assert f"| {tip:.3f} |" in row
    assert "first onset (not classified) at 0 deg" in table
    assert f"on {onsets[0]:.1f} m/s" in boundary_table(study)


def test_a_branch_unstable_at_the_lowest_speed_is_reported(study, default_model):
    # The published reference case at 17-23 m/s: the quarter-chord high-mode branches are
    # unstable from 7.5 and 8.9 m/s, so at 17 m/s already; no crossing locates them, and the
    # first onset found in the scan (mode 2, 20.2 m/s) is not the first onset.  The tables
    # say the scan starts unstable instead of reporting 20.2 m/s as the first onset.
    from aeroplate.analyses.branches import track_branches

    study, _ = study
    scan = track_branches(default_model.system("rom"), 0.0, np.arange(17.0, 23.5, 1.0),
                          classify=False)
    low = [b for b in scan.branches if b.speeds[0] == 17.0 and b.abs_eigenvalue[0] >= 1.0]
    assert len(low) >= 1
    worst = max(low, key=lambda b: b.abs_eigenvalue[0])
    ref = study.variant("reference")
    n, f, mode = ref.unstable_at_lowest[0.0]
    assert n == len(low) and f == pytest.approx(worst.frequency_hz[0], rel=1e-12)
    assert study.lowest_speed == 17.0
    row = next(line for line in headline_table(study).splitlines()
               if line.startswith("| reference |")).split(" | ")
    assert row[2] == "unstable at 17" and row[3] == f"({f:.1f})"
    assert f"{len(low):g} branch" in boundary_table(study)
    assert "unstable at 17 m/s (onset below the scan" in boundary_table(study)


def test_the_sweep_dominant_frequency_is_the_f10_one(study, default_model):
    # The sweep column is the reference work's F10 quantity, the peak above 1 Hz of the
    # tip-velocity spectrum over the whole sweep (aeroplate.analyses.response.sweep_response),
    # not the dominant deflection frequency of the steady window (for a sweep, which never
    # settles, the last half of the run: 0.25-0.5 s here, the sweep's 20-40 Hz).
    from aeroplate.gusts import Sweep
    from aeroplate.analyses.response import sweep_response

    study, _ = study
    r = sweep_response(default_model.system("rom"), 20.0, 0.0,
                       Sweep(amplitude_deg=0.75, f_start=0.0, f_end=40.0, duration=0.5))
    assert study.variant("reference").sweep_dominant_hz[0.0] == r.dominant_frequency_hz
    row = next(line for line in headline_table(study).splitlines()
               if line.startswith("| reference |"))
    assert row.rstrip(" |").endswith(f"{r.dominant_frequency_hz:.1f}")


def failed_stepping(store):
    """(variant, alpha0) of the stepping that stopped, from the store itself."""
    import xarray as xr
    ds = xr.open_zarr(store, group="rms_peak")
    (i, j), = np.argwhere(ds.status.values == 2)
    return str(ds.variant.values[i]), float(ds.alpha0_deg.values[j])


def test_a_stepping_that_stopped_is_reported_stopped_not_as_a_peak(study):
    study, store = study
    name, alpha = failed_stepping(store)
    for v in study.variants:
        for a in (0.0, 1.0):
            if (v.name, a) == (name, alpha):
                assert math.isnan(v.rms_peak_hz[a]) and "ran away (injected)" in v.rms_peak_note[a]
            else:
                # the first run (twice as long) settles at 0.8 s; the peak is a settled run's
                assert v.rms_peak_hz[a] in (8.0, 9.0, 10.0) and v.rms_peak_note[a] == ""
    row = next(line for line in headline_table(study).splitlines()
               if line.startswith(f"| {name} |"))
    assert "stopped at" in row.split("|")[5].split("/")[[0.0, 1.0].index(alpha)]


def test_figure_draws_every_variant_and_leaves_out_what_failed(study, tmp_path):
    study, store = study
    name, alpha = failed_stepping(store)
    fig = model_choices_figure(study)
    axes = fig.axes
    assert [t.get_text() for t in axes[0].get_yticklabels()] == ["rom_R_a_6", "reference"]
    # the RMS peak panel: one series of dots per angle (labelled), over the variants in the
    # spec's order (the dashed reference lines are not series)
    drawn = {line.get_label(): line.get_xdata() for line in axes[2].lines
             if line.get_marker() == "o"}
    assert sorted(drawn) == ["0 deg", "1 deg"]
    names = [v.name for v in study.variants]
    for a in (0.0, 1.0):
        x = drawn[f"{a:g} deg"]
        assert len(x) == len(names)
        for n, value in zip(names, x):
            assert math.isnan(value) == ((n, a) == (name, alpha))
    n_boundaries = sum(len(v.boundaries[0.0]) for v in study.variants)
    n_low = sum(v.unstable_at_lowest[0.0][0] > 0 for v in study.variants)
    assert n_low == 2  # the published case at 17 m/s: the high-mode branches
    assert sum(len(line.get_xdata()) for line in axes[1].lines
               if len(line.get_xdata()) == 1 and line.get_marker() != "x") == n_boundaries
    assert [line.get_xdata()[0] for line in axes[1].lines
            if len(line.get_xdata()) == 1 and line.get_marker() == "x"] == [17.0] * n_low
    path = model_choices_figure(study, tmp_path / "choices.png")
    assert path.stat().st_size > 10_000


def test_a_store_that_is_not_a_model_choice_study_is_refused(tmp_path):
    with pytest.raises(CaseError, match="does not exist"):
        read_model_choices(tmp_path / "missing.zarr")
    spec = '[studies.static]\nanalysis = "static"\naxes = {alpha0_deg = [1.0]}\n' \
           'settings = {U = 20.0}\n'
    run_sweep(spec, tmp_path / "only.zarr", scheduler="synchronous")
    with pytest.raises(CaseError, match="has no 'flutter' sweep"):
        read_model_choices(tmp_path / "only.zarr")


@pytest.mark.slow
def test_the_docs_tables_are_what_the_shipped_study_spec_gives(tmp_path):
    # The whole study in the study configuration (162 points, about 2 min on one worker
    # with every variant model built, docs/model-choices.md), against the table printed in
    # docs/model-choices.md; the published configuration is not checked this way: there
    # the artifact drives the 10 m/s steppings to Newton failures whose frequencies change
    # with round-off (docs/model-choices.md).
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    run_sweep(root / "examples" / "sweeps" / "model_choices_study.toml", tmp_path / "s.zarr",
              workers=2)
    # the rom_participation row is left out: that rule's ranking is set by round-off in
    # the far-wake cluster and differs between CPU kernels (docs/reproducibility.md)
    def reproducible(text):
        return "\n".join(line for line in text.strip().splitlines()
                         if not line.startswith("| rom_participation |"))
    table = headline_table(read_model_choices(tmp_path / "s.zarr"))
    docs = (root / "docs" / "model-choices.md").read_text()
    section = docs.split("## Study configuration", 1)[1].split("## Published configuration")[0]
    section = reproducible(section)
    assert reproducible(table) in section
    assert reproducible(boundary_table(read_model_choices(tmp_path / "s.zarr"))) in section


def test_points_not_computed_failed_or_truncated_are_said_so(study, tmp_path):
    # Edited copies of the real store: a static point an interrupted run had not reached,
    # a failed static point, and a finished scan that stored only its first boundaries.
    import shutil

    import zarr

    study, store = study
    copy = tmp_path / "edited.zarr"
    shutil.copytree(store, copy)
    root = zarr.open_group(str(copy), mode="r+")
    root["static"]["status"][0] = 0  # reference: pending
    root["static"]["status"][1] = 2  # rom_R_a_6: failed
    root["static"]["error"][1] = "ConvergenceError: Newton did not converge"
    root["flutter"]["error"][0, 0] = "6 boundaries, only the first 4 stored"
    edited = read_model_choices(copy)
    rows = {line.split(" | ")[0][2:]: line.split(" | ")
            for line in headline_table(edited).splitlines()[2:]}
    assert rows["reference"][1] == "not computed" and rows["rom_R_a_6"][1] == "failed"
    assert "(6 boundaries, only the first 4 stored)" in boundary_table(edited).splitlines()[2]
    assert headline_table(edited) != headline_table(study)
