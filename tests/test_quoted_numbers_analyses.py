"""The numbers the analysis pages quote from a run, against a fresh run (issue: docs whose
numbers cannot drift): docs/harmonic-balance.md, docs/flutter-branches.md,
docs/batched-march.md, docs/model.md, docs/validation.md, docs/imported-modes.md and
docs/figures.md.  Every check goes through the ``quotes`` fixture (conftest.PageQuotes):
the pattern occurs once on the page and each number equals the run's to one unit of its
last digit.  Numbers inside ``<!-- generated: NAME -->`` blocks, the validation table and
the figures page's F2L numbers are checked elsewhere (tests/test_generated_pages.py,
tests/test_validation.py, tests/test_figures.py); timings are not checked."""

from __future__ import annotations

import re

import numpy as np
import pytest

import aeroplate
from aeroplate.analyses import harmonic_balance as hb
from aeroplate.studies.figures import study_case

HB = "harmonic-balance.md"
BRANCHES = "flutter-branches.md"
BATCH = "batched-march.md"
MODEL = "model.md"
VALIDATION = "validation.md"
FIGURES = "figures.md"


@pytest.fixture(scope="module")
def study(_isolated_cache):
    """The study configuration (element-centre loads, the excluding ROM rule)."""
    case, _ = study_case(aeroplate.Case.default())
    return aeroplate.build(case, warn=False)


@pytest.fixture(scope="module")
def study_rom(study):
    return study.system("rom")


def _numbers(text: str) -> list[str]:
    return re.findall(r"\d+(?:\.\d+)?", text)


def _grouped(quoted: str) -> str:
    """A number the page writes in groups of three digits ("29 169") as digits."""
    return quoted.replace(" ", "")


def _same_list(quotes, quoted: str, values, what: str) -> None:
    """Every number of ``quoted`` (a table cell) is the run's, in order."""
    numbers = _numbers(quoted)
    assert len(numbers) == len(values), (what, quoted, values)
    for q, v in zip(numbers, values):
        assert quotes.same(q, v), f"{what}: the page quotes {q} where the run gives {v!r}"


# ------------------------------------------------------------------ harmonic-balance.md

CURVE_ROWS = [(10.0, 0.0, 0.75), (10.0, 0.0, 1.5), (10.0, 1.0, 0.75), (10.0, 1.0, 1.5),
              (20.0, 0.0, 0.75), (20.0, 1.0, 0.75)]


def _curve_row(quotes, curve, speed, alpha, gust):
    """One row of the table "Curves (ROM, 4-16 Hz, continued from 4 Hz)"."""
    m = quotes(HB, rf"^\| {speed:g} \| {alpha:g} \| {gust:g} \| (\d+)(?: \(cap\))? \| "
                   r"([\d.]+) \| ([\d.]+) \| ([^|]+) \| ([^|]+) \|$",
               curve.harmonics, curve.peak_frequency_hz,
               curve.rms_deflection_over_thickness.max(), None, None)
    assert curve.completed and curve.stability_computed, curve.message
    folds, unstable = m.group(4).strip(), m.group(5).strip()
    if folds == "none":
        assert not curve.folds, curve.folds
    elif not re.match(r"\d+, ", folds) or ";" in folds:  # the folds one by one
        _same_list(quotes, folds, [f for f, _ in curve.folds], f"folds at {speed:g} m/s")
    else:  # "N, lowest-highest"
        f = [f for f, _ in curve.folds]
        _same_list(quotes, folds, [len(f), min(f), max(f)], f"folds at {speed:g} m/s")
    f_unstable = curve.frequency_hz[~curve.stable]
    if unstable == "none":
        assert f_unstable.size == 0, f_unstable
    else:
        _same_list(quotes, unstable, [f_unstable.min(), f_unstable.max()],
                   f"unstable points at {speed:g} m/s")
    return curve


def test_hb_curves_table_of_the_study_configuration(quotes, study_rom):
    # harmonic-balance.md, "Curves (ROM, 4-16 Hz, continued from 4 Hz)": the table's rows
    # of U = 10 m/s and of 20 m/s with the 0.75-deg gust (H, peak, largest RMS, the folds,
    # the unstable range), and the loops of the paragraph below it
    curves = {}
    for speed, alpha, gust in CURVE_ROWS:
        curve = hb.frequency_response_hb(study_rom, speed, alpha, 4.0, 16.0, amplitude_deg=gust)
        curves[speed, alpha, gust] = _curve_row(quotes, curve, speed, alpha, gust)
    loop = sorted(f for f, _ in curves[20.0, 0.0, 0.75].folds)
    quotes(HB, r"a narrow hysteresis loop \(([\d.]+)-([\d.]+) Hz\)", *loop)
    wide = [f for f, _ in curves[10.0, 0.0, 1.5].folds][:2]
    quotes(HB, r"the loop is wider \(([\d.]+)-([\d.]+) Hz\)", min(wide), max(wide))
    # harmonic-balance.md, "Speed": the benchmark's curve (bench_harmonic_balance.py:
    # 20 m/s, 0 deg, 4-16 Hz) has 103 points at H = 5, its stability evaluated at 16
    c = curves[20.0, 0.0, 0.75]
    quotes(HB, r"4-16 Hz, (\d+) curve points,\nH = (\d+), one BLAS", c.frequency_hz.size,
           c.harmonics)
    quotes(HB, r"stability is now evaluated at (\d+) points\)",
           int(np.isfinite(c.max_multiplier).sum()))
    # "Speed": the curve the worker threads were timed on (20 m/s, 1 deg, 2-25 Hz)
    c = hb.frequency_response_hb(study_rom, 20.0, 1.0, 2.0, 25.0, stability=False)
    quotes(HB, r"alpha0 = 1 deg, 2-25 Hz \((\d+) points, H = (\d+)\) 1\.7 times faster",
           c.frequency_hz.size, c.harmonics)


@pytest.mark.slow
def test_hb_curve_of_the_large_gust_at_20_m_s(quotes, study_rom):
    # harmonic-balance.md, "Curves": the last row (20 m/s, 0 deg, 1.5-deg gust: H at the
    # cap, its folds and unstable range), and "Number of harmonics": "needs the cap, H = 15"
    curve = hb.frequency_response_hb(study_rom, 20.0, 0.0, 4.0, 16.0, amplitude_deg=1.5)
    _curve_row(quotes, curve, 20.0, 0.0, 1.5)
    quotes(HB, r"a 1\.5-deg gust at 20 m/s needs the cap, H = (\d+)\.", curve.harmonics)
    assert curve.harmonics == 15  # the cap, max_harmonics


@pytest.mark.slow
def test_hb_curves_of_the_published_configuration(quotes, default_model):
    # harmonic-balance.md, "Curves", the paragraph "Published configuration": the default
    # case's ROM at 10 m/s, 4-16 Hz: peaks, H, folds, the stable points at 1 deg, and the
    # unstable static equilibrium (|z|, frequency and growth rate of the largest eigenvalue)
    rom = default_model.system("rom")
    c0 = hb.frequency_response_hb(rom, 10.0, 0.0, 4.0, 16.0)
    c1 = hb.frequency_response_hb(rom, 10.0, 1.0, 4.0, 16.0)
    f0 = [f for f, _ in c0.folds]
    assert len(f0) == 2 and c0.completed and c1.completed
    quotes(HB, r"peak ([\d.]+) Hz \(alpha0 = 0,\n0\.75 deg, H = (\d+), folds ([\d.]+) and "
               r"([\d.]+) Hz\) and ([\d.]+) Hz \(alpha0 = 1 deg, H = (\d+)\)",
           c0.peak_frequency_hz, c0.harmonics, *f0, c1.peak_frequency_hz, c1.harmonics)
    assert not c0.stable.any()
    stable = c1.frequency_hz[c1.stable]
    quotes(HB, r"at 1 deg all but (\d+) of the (\d+) points \(([\d.]+)-([\d.]+) Hz,",
           stable.size, c1.frequency_hz.size, stable.min(), stable.max())
    eq = rom.static(10.0, 0.0)
    z = np.linalg.eigvals(rom.transition_matrix(10.0, eq.q))
    z = z[np.argmax(abs(z))]
    dt = rom.blocks(10.0).dt
    quotes(HB, r"has \|z\| = ([\d.]+) on a (\d+)-Hz high-mode branch \(growth ([\d.]+) /s",
           abs(z), abs(np.angle(z)) / (2 * np.pi * dt), np.log(abs(z)) / dt)


def test_hb_limit_cycle_branch(quotes, study_rom):
    # harmonic-balance.md, "Limit cycles": the Neimark-Sacker onset, the entry point of the
    # branch (0.05 h RMS, an input) and its end at 45 m/s
    b = hb.lco_branch_hb(study_rom, 0.0, 45.0)
    assert b.stable.all()
    quotes(HB, r"the onset is at ([\d.]+) m/s, ([\d.]+) Hz; the branch is", b.onset_speed,
           b.onset_frequency_hz)
    quotes(HB, r"\(tip RMS ([\d.]+) h at ([\d.]+) m/s, ([\d.]+) h at ([\d.]+) m/s, "
               r"([\d.]+) Hz\)", b.rms_deflection_over_thickness[0], b.speed[0],
           b.rms_deflection_over_thickness[-1], b.speed[-1], b.frequency_hz[-1])


def test_hb_sizes_and_the_one_period_map_frequency(quotes, default_model, study_rom):
    # harmonic-balance.md, "Method" (645 vortices), "Stability" (29 states of the ROM) and
    # "What the checks show" (f = 1/(64 dt) = 12.30 Hz at 20 m/s)
    full = default_model.system("full")
    quotes(HB, r"The full-order propagator \((\d+) vortices\)", full.aero.n_states)
    n = study_rom.aero.n_states + 2 * study_rom.n_modes
    quotes(HB, r"for the ROM \((\d+)\nstates\)", n)
    quotes(HB, r"f = 1/\(64 dt\) = ([\d.]+) Hz", 1.0 / (64 * study_rom.blocks(20.0).dt))
    # "Stability", Hill's method: the size the full-order lattice would need at H = 5, as
    # the refusal states it
    from aeroplate.errors import CaseError

    with pytest.raises(CaseError, match="Hill eigenproblem of size") as e:
        hb.frequency_response_hb(full, 20.0, 0.0, 10.0, 10.5, n_harmonics=5,
                                 stability_method="hill")
    size = int(re.search(r"of size (\d+)", str(e.value))[1])
    m = quotes(HB, r"the full-order lattice would need ~(\d+)\nunknowns", None)
    assert abs(size - int(m[1])) <= 0.05 * int(m[1]), (size, m[1])  # "~": to 5 %


# ------------------------------------------------------------------ flutter-branches.md

# the rows of "What the published case shows": alpha0, the branch cell, its onset modes
BRANCH_ROWS = [(0, "mode 8", [8]), (0, "mode 7", [7]), (0, "mode 2", [2]),
               (1, "mode 8", [8]), (1, "mode 7", [7]),
               (1, r"modes 7, 8 \(mode (\d+) at low speed\)", [7, 8]),
               (2, "mode 8", [8]), (2, "mode 7", [7]),
               (2, r"modes 7, 8 \(mode (\d+) at low speed\)", [7, 8])]


def _published_scans(default_model, refine: bool) -> dict:
    from aeroplate.analyses.branches import track_branches

    rom = default_model.system("rom")
    return {a: track_branches(rom, float(a), np.arange(5.0, 45.01, 0.5), build=aeroplate.build,
                              refine=refine) for a in (0, 1, 2)}


def _check_branch_table(quotes, scans: dict, refine: bool) -> None:
    """Every row of the table of "What the published case shows" against the tracked
    branches (onset, recovery, the verdict's omega dt and the boundaries moved by the
    load point and, with ``refine``, the lattice twice as fine)."""
    for alpha, label, modes in BRANCH_ROWS:
        branch = next(b.to_dict() for b in scans[alpha].branches
                      if b.to_dict()["onset_dominant_modes"][:1] == [modes])
        low = 1 if "low speed" in label else 0  # the row names the modes at low speed
        m = quotes(BRANCHES, rf"^\| {alpha} \| {label} \| ([\d.]+), ([\d.]+) \| "
                             r"(-|[\d.]+, [\d.]+) \| ([^|]+) \|$",
                   *([branch["dominant_modes_changes"][0]["dominant_modes"][0]] * low),
                   branch["onsets_m_s"][0], branch["onset_frequencies_hz"][0], None, None)
        recovery, verdict = m.groups()[-2:]
        what = f"alpha0 = {alpha}, {label}"
        if recovery == "-":
            assert not branch["recoveries_m_s"], what
        else:
            _same_list(quotes, recovery, [branch["recoveries_m_s"][0],
                                          branch["recovery_frequencies_hz"][0]], what)
        evidence = branch["onset_evidence"][0]
        assert verdict.strip().startswith("artifact") == evidence["artifact"], what
        dt = re.search(r"`omega dt` = ([\d.]+)", verdict).group(1)
        assert quotes.same(dt, evidence["omega_dt"][0]), (what, dt, evidence["omega_dt"])
        checks = {c["label"][:3]: c for c in evidence["checks"]}
        moved = re.search(r"([\d.]+) m/s,? \(?\+(\d+) %\)?,? with centre loads", verdict)
        if moved:
            _same_list(quotes, " ".join(moved.groups()), [
                checks["(b)"]["speed_m_s"], 100 * checks["(b)"]["relative_shift"]], what)
        else:  # "gone with centre loads", "(..., gone)"
            assert "gone" in verdict and checks["(b)"]["speed_m_s"] is None, what
        if not refine:
            continue
        fine = re.search(r"([\d.]+) m/s \(\+(\d+) %\) on 2 km", verdict)
        if fine:
            _same_list(quotes, " ".join(fine.groups()), [
                checks["(c)"]["speed_m_s"], 100 * checks["(c)"]["relative_shift"]], what)
        elif "on 2 km" in verdict or verdict.strip().endswith("gone)"):
            assert checks["(c)"]["speed_m_s"] is None, what


def test_published_branch_table_and_the_older_scan(quotes, default_model):
    # flutter-branches.md, "What the published case shows": the table's onsets, recoveries,
    # omega dt and load-point moves (without (c); the verdicts are the same), the first
    # physical onset; "Why the largest |z| is not enough": the older scan's mode 8 onset
    # for every alpha0 and its "recovery" at alpha0 = 1; "LCO maps": the artifacts'
    # onsets at alpha0 = 0
    from aeroplate.analyses.flutter import flutter_scan

    scans = _published_scans(default_model, refine=False)
    _check_branch_table(quotes, scans, refine=False)
    first = scans[0].first_physical_onset
    assert first["dominant_modes"] == [2]
    quotes(BRANCHES, r"So `first_physical_onset` is ([\d.]+) m/s, ([\d.]+) Hz, mode (\d+) at "
                     r"alpha0 = 0\. At alpha0 = 1 and 2", first["speed_m_s"],
           first["frequency_hz"], 2)
    assert scans[1].first_physical_onset is None and scans[2].first_physical_onset is None
    rom = default_model.system("rom")
    older = {a: flutter_scan(rom, float(a), np.arange(5.0, 45.01, 0.5)) for a in (0, 1, 2)}
    lowest = [s.boundaries[0] for s in older.values()]
    assert all(b.kind == "onset" and b.dominant_modes == (8,) for b in lowest)
    quotes(BRANCHES, r"mode 8 onset near ([\d.]+)-([\d.]+) m/s and (\d+)-(\d+) Hz for every",
           min(b.speed for b in lowest), max(b.speed for b in lowest),
           min(b.frequency_hz for b in lowest), max(b.frequency_hz for b in lowest))
    recovery = [b for b in older[1].boundaries if b.kind == "recovery"]
    quotes(BRANCHES, r"The older scan's \"recovery\" at ([\d.]+) m/s \(alpha0 = 1\)",
           recovery[0].speed)
    onsets = {tuple(b.to_dict()["onset_dominant_modes"][0]): b.to_dict()["onsets_m_s"][0]
              for b in scans[0].branches if b.to_dict()["onsets_m_s"]}
    quotes(BRANCHES, r"mode-8 artifacts are unstable from ([\d.]+)-([\d.]+) m/s", onsets[8, ],
           onsets[7, ])
    # "Solvers": the sizes of the two state vectors
    full = default_model.system("full")
    quotes(BRANCHES, r"The ROM \((\d+) states\) uses", rom.aero.n_states + 2 * rom.n_modes)
    quotes(BRANCHES, r"The full order\n\((\d+) states\)", full.aero.n_states + 2 * full.n_modes)


@pytest.mark.slow
def test_published_branch_table_with_the_refined_lattice(quotes, default_model):
    # flutter-branches.md, "What the published case shows": the table with refine=True
    # (the "on 2 km" moves) and the onset on a grid to 60 m/s at alpha0 = 2
    from aeroplate.analyses.branches import track_branches

    _check_branch_table(quotes, _published_scans(default_model, refine=True), refine=True)
    scan = track_branches(default_model.system("rom"), 2.0, np.arange(5.0, 60.01, 0.5),
                          build=aeroplate.build)
    first = scan.first_physical_onset
    branch = next(b.to_dict() for b in scan.branches if b.id == first["branch_id"])
    centre = branch["onset_evidence"][0]["checks"][0]
    m = quotes(BRANCHES, r"On a grid to 60 m/s, a modes ([\d, ]+) onset appears at\n([\d.]+) "
                         r"m/s \(alpha0 = 2\); with centre loads it is at ([\d.]+) m/s",
               None, first["speed_m_s"], centre["speed_m_s"])
    assert [int(k) for k in m.group(1).split(",")] == first["dominant_modes"]


def test_modes_1_3_onsets_of_the_rules_and_load_points(quotes, study_rom):
    # flutter-branches.md, the last paragraph: the published case with the excluding ROM
    # rule, and its move with centre loads (the study configuration)
    import dataclasses

    from aeroplate.analyses.branches import track_branches

    case = aeroplate.Case.default()
    case = dataclasses.replace(case, rom=dataclasses.replace(
        case.rom, selection="slowest-excluding-wake-relaxation"))
    speeds = np.arange(5.0, 45.01, 0.5)

    def modes_1_3(system):
        scan = track_branches(system, 0.0, speeds, classify=False)
        b = next(b.to_dict() for b in scan.branches
                 if b.to_dict()["onsets_m_s"] and max(b.to_dict()["onset_dominant_modes"][0]) <= 3)
        return b["onsets_m_s"][0], b["onset_frequencies_hz"][0]

    u, f = modes_1_3(aeroplate.build(case, warn=False).system("rom"))
    quotes(BRANCHES, r"the modes 1-3 onset at alpha0 = 0 is\n([\d.]+) m/s, ([\d.]+) Hz\.", u, f)
    u_centre, f_centre = modes_1_3(study_rom)
    quotes(BRANCHES, r"The onset moves by \+(\d+) %\n\(([\d.]+) m/s\) with centre loads",
           100 * (u_centre / u - 1), u_centre)
    # "LCO maps": the boundary of the study configuration
    quotes(BRANCHES, r"the modes 1-3 boundary is at ([\d.]+) m/s\nand ([\d.]+) Hz\.",
           u_centre, f_centre)


@pytest.mark.slow
def test_modes_1_3_onset_of_the_full_order(quotes, default_model):
    # flutter-branches.md, the last paragraph: "The full order gives 33.44 m/s, 24.4 Hz"
    # (the published case's full-order lattice, tracked by Arnoldi)
    from aeroplate.analyses.branches import track_branches

    scan = track_branches(default_model.system("full"), 0.0, np.arange(30.0, 37.01, 0.5),
                          classify=False)
    b = next(b.to_dict() for b in scan.branches
             if b.to_dict()["onsets_m_s"] and max(b.to_dict()["onset_dominant_modes"][0]) <= 3)
    quotes(BRANCHES, r"The full order gives ([\d.]+) m/s, ([\d.]+) Hz\.", b["onsets_m_s"][0],
           b["onset_frequencies_hz"][0])


def test_lco_map_tables(quotes, study_rom, default_model):
    # flutter-branches.md, "LCO maps": the study configuration's table (up and down RMS,
    # frequency of the way up), the 4-s limit cycles beside it; the published case's map
    # of the example at the top of the page
    from aeroplate.analyses.lco import limit_cycle
    from aeroplate.analyses.lco_map import lco_map

    m = lco_map(study_rom, 0.0, [37.0, 39.0, 40.0, 42.0, 44.0], direction="both")
    up = {p.speed: p for p in m.branch("up")}
    down = {p.speed: p for p in m.branch("down")}
    assert up[37.0].status == down[37.0].status == "decayed"
    quotes(BRANCHES, r"^\| 37 \| decayed \| decayed \| - \|$")
    for speed in (39.0, 40.0, 42.0):
        assert up[speed].status == down[speed].status == "settled"
        quotes(BRANCHES, rf"^\| {speed:g} \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$",
               up[speed].tip_rms_over_thickness, down[speed].tip_rms_over_thickness,
               up[speed].frequency_hz)
    assert 44.0 not in down and up[44.0].status == "settled"
    quotes(BRANCHES, r"^\| 44 \| ([\d.]+) \| - \| ([\d.]+) \|$",
           up[44.0].tip_rms_over_thickness, up[44.0].frequency_hz)
    gap = {}
    for speed in (39.0, 40.0, 42.0, 44.0):
        lc = limit_cycle(study_rom, speed, 0.0, duration=4.0)
        gap[speed] = lc.rms_tip_deflection_over_thickness
    worst = max(abs(gap[s] / up[s].tip_rms_over_thickness - 1) for s in (40.0, 42.0, 44.0))
    quotes(BRANCHES, r"runs of 4 s agree to ([\d.]+) %\nat 40-44 m/s; at 39 m/s, next to the "
                     r"onset, 4 s is too short to settle \(([\d.]+) h\)", 100 * worst, gap[39.0])
    # the published case: settled, diverged and the odd cycle of the way down
    p = lco_map(default_model.system("rom"), 0.0, np.arange(36.0, 44.1, 1.0), direction="both")
    up = {pt.speed: pt for pt in p.branch("up")}
    down = {pt.speed: pt for pt in p.branch("down")}
    assert all(up[u].status == "diverged" for u in (37.0, 38.0, 39.0, 40.0, 41.0, 42.0, 44.0))
    assert all(down[u].status == "diverged" for u in (36.0, 38.0, 39.0, 40.0, 41.0, 42.0))
    assert up[36.0].status == up[43.0].status == down[43.0].status == "settled"
    assert down[43.0].tip_rms_over_thickness == up[43.0].tip_rms_over_thickness
    assert set(up[36.0].dominant_modes) == set(up[43.0].dominant_modes) == {7, 8}
    quotes(BRANCHES, r"settle on\n([\d.]+) h and ([\d.]+) h cycles at (\d+)-(\d+) Hz dominated",
           up[36.0].tip_rms_over_thickness, up[43.0].tip_rms_over_thickness,
           up[36.0].frequency_hz, up[43.0].frequency_hz)
    odd = down[37.0]
    assert odd.status == "settled"
    quotes(BRANCHES, r"37 m/s settles on a ([\d.]+) h \"cycle\" at (\d+) Hz \(modes (\d+),\s"
                     r"(\d+), (\d+) and (\d+)\)",
               odd.tip_rms_over_thickness, odd.frequency_hz, *odd.dominant_modes)


# ------------------------------------------------------------------ batched-march.md

def _operator_kb(monkeypatch, system, **kw) -> float:
    """The step operators per case that march_batch states when it refuses a batch (the
    machine's memory made 1 byte)."""
    import aeroplate.aeroelastic.batch as batch
    from aeroplate.errors import CaseError

    monkeypatch.setattr(batch, "_physical_memory", lambda: 1)
    with pytest.raises(CaseError) as e:
        batch.march_batch(system, [batch.BatchCase(speed=20.0, alpha0_deg=0.0, duration=0.01)],
                          **kw)
    return float(re.search(r"case\(s\) of ([\d.]+) kB of operators each", str(e.value))[1])


def test_batch_sizes_counts_and_the_static_divergence(quotes, default_model, monkeypatch):
    # batched-march.md, "Cases": the stacked step operators per case (ROM, full order
    # structured and dense), the static divergence speed at alpha0 = 0 (bisected to
    # 0.01 m/s on the static solve), the element length and the time step at 20 m/s
    from aeroplate.errors import ConvergenceError

    rom, full = default_model.system("rom"), default_model.system("full")
    quotes(BATCH, r"and stacked step operators \((\d+) kB a case for the default ROM; for the "
                  r"full order (\d+) kB\nwith its structured step, the default, and (\d+) kB "
                  r"with the dense one;", _operator_kb(monkeypatch, rom),
           _operator_kb(monkeypatch, full), _operator_kb(monkeypatch, full, aero_step="dense"))
    lo, hi = 50.0, 60.0
    rom.static(lo, 0.0)
    with pytest.raises(ConvergenceError, match="static divergence"):
        rom.static(hi, 0.0)
    while hi - lo > 0.01:
        mid = (lo + hi) / 2
        try:
            rom.static(mid, 0.0)
            lo = mid
        except ConvergenceError:
            hi = mid
    quotes(BATCH, r"on the default case at\nalpha0 = 0, from ([\d.]+) m/s\)", hi)
    dx = rom.lattice.layout.dx * default_model.case.geometry.root_chord \
        if rom.lattice.layout.dx < 0.01 else rom.lattice.layout.dx
    assert dx == pytest.approx(default_model.case.geometry.root_chord
                               / default_model.case.lattice.chordwise_elements)
    quotes(BATCH, r"\): ([\d.]+) mm on the default case, so ([\d.]+) ms at\n20 m/s\.",
           1e3 * dx, 1e3 * rom.blocks(20.0).dt)
    # "Why the cases are bit-identical": the monomials of the von Karman force and Jacobian
    cubic = default_model.structure.cubic
    n = rom.n_modes
    quotes(BATCH, r"gathers its (\d+) cubic monomials and applies the \((\d+) x (\d+)\)",
           cubic.cubic_index.shape[0], *cubic.coefficients.shape)
    quotes(BATCH, r"gathers the (\d+) quadratic monomials and applies\n\s*a \((\d+) x (\d+)\) "
                  r"matrix for the (\d+) entries", cubic.quadratic_index.shape[0],
           n * (n + 1) // 2, cubic.quadratic_index.shape[0], n * (n + 1) // 2)
    # "The full-order step": the lattice's size and the dense product's memory per step
    quotes(BATCH, r"For the full-order lattice \((\d+) vortices\), the dense propagator",
           full.aero.n_states)
    quotes(BATCH, r"makes each step a (\d+) x (\d+) matrix-vector product", full.aero.n_states,
           full.aero.n_states)
    quotes(BATCH, r"product is about ([\d.]+) MB of memory traffic per step",
           8 * full.aero.n_states ** 2 / 1e6)
    # "What limits the batched ROM march": the stored bytes and the collocation points
    quotes(BATCH, r"because the output is (\d+) bytes per step", 2 * n * 8)
    quotes(BATCH, r"It saves memory: (\d+) bytes instead of (\d+) per case-step", 16, 2 * n * 8)
    quotes(BATCH, r"the gust normal-wash at the (\d+)\n\s*collocation points", rom.lattice.n_wing)
    # "Ctrl-C": the length from which a single march runs on the helper thread, in
    # simulated time at 20 m/s
    from aeroplate.aeroelastic.operators import IN_PLACE_STEPS

    m = quotes(BATCH, r"a march of (\d+ \d+) steps or more \((\d+) s of simulated\ntime at "
                      r"20 m/s\)", None, IN_PLACE_STEPS * rom.blocks(20.0).dt)
    assert int(_grouped(m[1])) == IN_PLACE_STEPS


def test_batch_benchmark_cases(quotes, default_model):
    # batched-march.md, "Speed": the cases of benchmarks/bench_batch.py (its own
    # cases_for), marched one by one as the benchmark does: case-steps, Newton iterations
    # per step, the ROM's sizes; "What limits": the mean iteration count 1.88
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from bench_batch import cases_for
    finally:
        sys.path.pop(0)
    rom = default_model.system("rom")
    cases = cases_for(rom, 32, 0.5)
    runs = [rom.march(c.speed, c.alpha0_deg, c.duration, initial=c.initial,
                      perturbation=c.perturbation, gust_normalwash=c.gust_normalwash)
            for c in cases]
    steps = sum(r.q.shape[0] - 1 for r in runs)
    newton = sum(r.newton_iterations.sum() for r in runs) / steps
    assert len(cases) == 32 and min(c.speed for c in cases) == 15.0
    quotes(BATCH, r"uses (\d+) nonlinear ROM cases\n\(R_a = (\d+), n = (\d+) modes\), "
                  r"(\d+)-(\d+) m/s,", len(cases), rom.aero.n_states, rom.n_modes,
           min(c.speed for c in cases), max(c.speed for c in cases))
    m = quotes(BATCH, r"\((\d+ \d+) case-steps, ([\d.]+) Newton iterations per step\)",
               None, newton)
    assert quotes.same(_grouped(m[1]), steps), (m[1], steps)
    quotes(BATCH, r"mean iteration count only from ([\d.]+) to", newton)


# ------------------------------------------------------------------ model.md

def test_model_page_sizes_and_modal_numbers(quotes, default_model):
    # model.md, section 2.1 "Mesh" (root divisions, grading levels, dofs), section 2.2 (the
    # first in-plane mode and its ratio to f1; the monomials of F_N), section 2.3 (the
    # damping ratios of modes 2 and 5), section 3.1 (wing and wake elements), section 5
    # (the full-order state), section 8 (the phase jump of a restarted 3-s run at 9.25 Hz)
    s, case = default_model.structure, default_model.case
    m = quotes(MODEL, r"The default `L = 3` has (\d+) root divisions and (\d+) grading levels:"
                      r"\n(\d+ \d+) Morley bending dofs and (\d+ \d+) in-plane dofs\.",
               case.fe.base_divisions * 2 ** case.fe.mesh_level,
               case.fe.grading + case.fe.mesh_level, None, None)
    assert quotes.same(_grouped(m[3]), s.n_bending_dofs), (m[3], s.n_bending_dofs)
    assert quotes.same(_grouped(m[4]), s.n_inplane_dofs), (m[4], s.n_inplane_dofs)
    quotes(MODEL, r"the first in-plane mode is at (\d+) Hz, (\d+) times `f1`",
           s.inplane_frequencies_hz[0], s.inplane_frequencies_hz[0] / s.frequencies_hz[0])
    quotes(MODEL, r"one coefficient per distinct index triple \((\d+) for\n(\d+) modes\)",
           s.cubic.cubic_index.shape[0], s.n_modes)
    quotes(MODEL, r"`zeta_2 = ([\d.]+)` and `zeta_5 = ([\d.]+)`\non the default case",
           s.damping_ratios[1], s.damping_ratios[4])
    layout = default_model.system("rom").lattice.layout
    assert layout.n_wake == (case.lattice.total_rows - case.lattice.chordwise_elements) \
        * layout.n_strips
    quotes(MODEL, r"That is (\d+) wing\nelements, and with `kmm = 50` there are (\d+) x (\d+) = "
                  r"(\d+) wake elements", layout.n_wing,
           case.lattice.total_rows - case.lattice.chordwise_elements, layout.n_strips,
           layout.n_wake)
    full = default_model.system("full")
    quotes(MODEL, r"`Gamma` itself \((\d+) states on the reference grid, against `R_a = (\d+)`",
           full.aero.n_states, default_model.system("rom").aero.n_states)
    duration, f = 3.0, 9.25  # the phase the next run would start at, modulo a turn
    quotes(MODEL, r"a 3-s run at 9\.25 Hz then jumps by (\d+) deg", 360 * ((f * duration) % 1))


# ------------------------------------------------------------------ figures.md

def _settings(quick: bool):
    import aeroplate.studies.figures as fg

    return fg.StudySettings.of(aeroplate.Case.default(), quick=quick)


def _jump(speeds, res, alpha):
    """Where the sweep's dominant frequency falls from the mode-2 band to the first mode:
    the speeds either side and the dominant frequencies before and after."""
    dom = [res[(alpha, U)].dominant_frequency_hz for U in speeds]
    k = next(i for i in range(1, len(dom)) if dom[i] < 0.5 * dom[i - 1])
    assert all(d > 25.0 for d in dom[:k]) and all(d < 25.0 for d in dom[k:]), dom
    return speeds[k - 1], speeds[k], dom[:k], dom[k:]


def test_figures_f9_f10_dominant_frequencies_and_f4_static_tip(quotes, study):
    # figures.md, "F9 and F10": where the dominant frequency of the sweep jumps from the
    # mode-2 band to the first mode (quick run at 0 deg), the two bands, the spectra's
    # resolution; "F4": the constant tip without gust
    import aeroplate.studies.figures as fg

    jump = _jump
    speeds, res = fg._sweep_speeds(_settings(True))
    u0, u1, high, low = jump(speeds, res, 0.0)
    quotes(FIGURES, r"from the\nmode-2 band \((\d+)-(\d+) Hz\) to the first mode \((\d+)-(\d+) "
                    r"Hz\) between (\d+) and (\d+) m/s", min(high), max(high), min(low),
           max(low), u0, u1)
    df = res[(0.0, speeds[0])].fft_frequency
    quotes(FIGURES, r"the\nspectra's resolution \(([\d.]+) Hz for a 2\.8-s record\)",
           df[1] - df[0])
    f4 = fg.figure_f4(_settings(True))
    row = next(text for _, case, text in f4.rows if case.endswith("gust 0 Hz"))
    assert "at rest at the static state" in row, row
    mean = float(re.search(r"mean ([\d.]+) h", row)[1])
    eq = study.system("rom").static(30.0, 1.0)
    quotes(FIGURES, r"the static state held, a\nconstant ([\d.]+) h, so no spectrum", mean)
    assert mean == pytest.approx(eq.tip_deflection / study.structure.thickness, abs=1e-3)


@pytest.mark.slow
def test_figures_f10_full_run(quotes, study):
    # figures.md, "F9 and F10": in the full run's 2.5-m/s steps the jump at 0 and at 1 deg
    import aeroplate.studies.figures as fg

    speeds, res = fg._sweep_speeds(_settings(False))
    quotes(FIGURES, r"in the\nfull run's 2\.5-m/s steps between ([\d.]+) and ([\d.]+) m/s, and "
                    r"at 1 deg between ([\d.]+) and ([\d.]+) m/s\)",
           *_jump(speeds, res, 0.0)[:2], *_jump(speeds, res, 1.0)[:2])


def _f2_scans(settings):
    """F2's tracked branches (figures.figure_f2: the study configuration, refine=True)."""
    import aeroplate.studies.figures as fg
    from aeroplate.analyses.branches import track_branches

    system = fg.study_system(settings.case_toml)
    alphas = np.round(np.arange(0.0, 2.001, 0.25 if settings.quick else 0.1), 10)
    speeds = np.arange(5.0, 45.01, 1.0 if settings.quick else 0.5)
    return {float(a): track_branches(system, a, speeds, build=fg.variant_model, refine=True)
            for a in alphas}


def _artifact_alphas(scans, mode: int) -> list[float]:
    return [a for a, s in scans.items() for b in s.branches
            if b.artifact and b.onsets and b.to_dict()["onset_dominant_modes"][0][0] == mode]


@pytest.mark.slow
def test_figures_f2_quick_and_full(quotes):
    # figures.md, "F2": the modes 1-3 onset at 0 deg, the alpha0 of the mode-7 artifact and
    # where the wing is stable to 45 m/s (quick run); the onset at 0 and 0.1 deg and the
    # artifact's alpha0 in the full run; "F5 and F6": the onset of F2 the speed axis ends below
    quick = _f2_scans(_settings(True))
    first = quick[0.0].first_physical_onset
    assert max(first["dominant_modes"]) <= 3
    quotes(FIGURES, r"Here the modes 1-3 onset at\n0 deg \(([\d.]+) m/s, ([\d.]+) Hz\) and a "
                    r"mode-7 artifact at ([\d.]+)-([\d.]+) deg; from ([\d.]+) deg on the",
           first["speed_m_s"], first["frequency_hz"], min(_artifact_alphas(quick, 7)),
           max(_artifact_alphas(quick, 7)),
           min(a for a, s in quick.items() if s.first_physical_onset is None))
    assert all(s.first_physical_onset is None for a, s in quick.items() if a >= 0.25)
    quotes(FIGURES, r"below the ([\d.]+) m/s onset of F2\.", first["speed_m_s"])
    full = _f2_scans(_settings(False))
    f0, f1 = full[0.0].first_physical_onset, full[0.1].first_physical_onset
    assert all(s.first_physical_onset is None for a, s in full.items() if a > 0.15)
    quotes(FIGURES, r"the modes 1-3 onset rising from ([\d.]+) m/s\nat 0 deg to ([\d.]+) m/s at "
                    r"0\.1 deg and leaving the range above it, and the mode-7 artifact\nfrom "
                    r"([\d.]+) to ([\d.]+) deg:", f0["speed_m_s"], f1["speed_m_s"],
           min(_artifact_alphas(full, 7)), max(_artifact_alphas(full, 7)))


@pytest.mark.slow
def test_figures_f2l_full_run(quotes):
    # figures.md, "F2L", the full run: the first limit cycle at 0 deg, the onset bar at
    # 0.5 deg (the mode-7 branch of F2's largest-|z| scan), no cycle above 1e-3 h off 0 deg
    import aeroplate.studies.figures as fg

    f = fg.figure_f2l(_settings(False))
    rows = {case: text for _, case, text in f.rows}
    m = re.search(r"LCO from ([\d.]+) m/s \(([\d.]+) h", rows["alpha0 = 0 deg"])
    quotes(FIGURES, r"the limit cycles\nat 0 deg start at ([\d.]+) m/s \(([\d.]+) h\);",
           float(m[1]), float(m[2]))
    bar = re.search(r"flutter onset ([\d.]+) m/s \(modes 7\+", rows["alpha0 = 0.5 deg"])
    assert bar, rows["alpha0 = 0.5 deg"]
    quotes(FIGURES, r"at 0\.5 deg the dashed bar at ([\d.]+) m/s is the onset\nof the mode-7",
           float(bar[1]))
    assert rows["alpha0 = 0.5 deg"].startswith("no limit cycle"), rows


# ------------------------------------------------------------------ validation.md

@pytest.fixture(scope="module")
def validation_full(_isolated_cache):
    """``aeroplate validation`` without --quick (the quick run's rows and the sensitivity)."""
    from aeroplate.validation import validation

    return validation(quick=False)


def _pct(x: float) -> float:
    return 100 * x


@pytest.mark.slow
def test_validation_summary_sentences_and_mach_table(quotes, validation_full):
    # validation.md, below "The table": the count of rows within tolerance and the own
    # plate's miss at Mach 0.678; "What each case tests": the default lift slope's grid
    # error, the own plate's modes against the test's frequencies, its stiffness against
    # Yates's modes 2 and 4; the Mach table's aeroplate columns and the sentences beside it;
    # "Why the frequencies miss": 16 % high, 0.62
    from aeroplate.validation import agard445

    r = validation_full
    rows = {(c.name, c.quantity): c for c in r.cases}
    quotes(VALIDATION, r"^(\d+) of (\d+) rows within their tolerance\.",
           sum(c.passed for c in r.cases), len(r.cases))
    miss = rows["agard445-plate-M0.678", "flutter_speed_index"]
    peer = max(agard445.peer_errors(0.678, "flutter_speed_index"))
    quotes(VALIDATION, r"^([\d.]+) points outside the largest error of the established codes "
                       r"\(\+([\d.]+) % against", _pct(miss.relative_error - peer),
           _pct(miss.relative_error))
    quotes(VALIDATION, r"own plate modes: ([\d.]+) against its 0\.4537\)", miss.value)
    lift = rows["default-wing-lift-slope", "lift_slope_per_rad"]
    quotes(VALIDATION, r"which adds lift: \+([\d.]+) % is its\nknown grid error",
           _pct(lift.relative_error))
    plate = [rows["agard445-plate-modes", f"frequency_hz_mode_{k}"].value for k in (1, 2, 3, 4)]
    errors = [_pct(f / t - 1) for f, t in zip(plate, agard445.MEASURED_FREQUENCIES_HZ)]
    quotes(VALIDATION, r"the plate is ([-+][\d.]+), ([-+][\d.]+), ([-+][\d.]+), ([-+][\d.]+) % "
                       r"from them\)", *errors)
    stiffer = [_pct(rows["agard445-plate-modes", f"frequency_hz_mode_{k}"].relative_error)
               for k in (2, 4)]
    quotes(VALIDATION, r"stiffer than Yates's model in modes 2 and 4 by about (\d+) %",
           sum(stiffer) / 2)
    for mach in ("0.499", "0.678"):
        imported = [rows[f"agard445-measured-modes-M{mach}", q] for q in
                    ("flutter_speed_index", "frequency_ratio")]
        own = [rows[f"agard445-plate-M{mach}", q] for q in
               ("flutter_speed_index", "frequency_ratio")]
        cells = r"\) \| ".join(r"([\d.]+) \(\+([\d.]+) %\), ([\d.]+) \(\+([\d.]+) %"
                              for _ in range(2))
        quotes(VALIDATION, rf"^\| {mach} \| [^|]+ \| {cells}\) \|",
               *[x for c in imported + own for x in (c.value, _pct(c.relative_error))])
    faster = [rows[f"agard445-plate-M{m}", "flutter_speed_index"].value
              / rows[f"agard445-measured-modes-M{m}", "flutter_speed_index"].value - 1
              for m in ("0.499", "0.678")]
    quotes(VALIDATION, r"flutters (\d+) % faster\nthan the imported modes", _pct(min(faster)))
    assert quotes.same("3", _pct(max(faster)))
    flaap = {p.mach: p.flutter_speed_index for p in agard445.PEERS
             if p.code.startswith("doublet lattice + p-k, own plate")}
    differ = [abs(rows[f"agard445-plate-M{m:.3f}", "flutter_speed_index"].value / flaap[m] - 1)
              for m in (0.499, 0.678)]
    quotes(VALIDATION, r"the two codes' plate results differ by ([\d.]+) % and ([\d.]+) %",
           *map(_pct, differ))
    high = rows["agard445-measured-modes-M0.499", "frequency_ratio"]
    quotes(VALIDATION, r"The flutter frequency is (\d+) % high at Mach 0\.499",
           _pct(high.relative_error))
    stays = [rows[f"agard445-measured-modes-M{m}", "frequency_ratio"].value
             for m in ("0.499", "0.678")]
    m = quotes(VALIDATION, r"ours stays at ([\d.]+)\. Measured", None)
    assert all(quotes.same(m[1], v) for v in stays), stays
    # "the full run gives the same rows" as the quick run's table (tests/test_validation.py)
    from aeroplate.validation import validation

    quick = {(c.name, c.quantity): c.value for c in validation(quick=True).cases}
    assert quick == pytest.approx({k: c.value for k, c in rows.items()}, rel=1e-9)


@pytest.mark.slow
def test_validation_sensitivity_table(quotes, validation_full):
    # validation.md, "Sensitivity (the full run)": the index (speed, ratio) on the case
    # lattice's ROM, its full order and the 15 x 18 lattice's ROM, every row
    from aeroplate.validation import _onset, agard445

    r = validation_full
    rows = {(c.name, c.quantity): c.value for c in r.cases}
    sens = {(s.name, s.aero, s.lattice.split(",")[0]): s for s in r.sensitivity}
    for label, kind in (("imported modes", "measured-modes"), ("own plate", "plate")):
        for mach in ("0.499", "0.678"):
            name = f"agard445-{kind}-M{mach}"
            speed = _onset(r.flutter[name])[0]
            cells = [(rows[name, "flutter_speed_index"], speed, rows[name, "frequency_ratio"])]
            for key in ((name, "full", "10 x 12"), (name, "rom", "15 x 18")):
                s = sens[key]
                cells.append((s.flutter_speed_index, s.flutter_speed_m_s, s.frequency_ratio))
            if kind == "plate":  # the own plate's rows give no speed
                cell = r"([\d.]+) \(([\d.]+)\)"
                values = [x for i, s, q in cells for x in (i, q)]
            else:
                cell = r"([\d.]+) \(([\d.]+) m/s, ([\d.]+)\)"
                values = [x for c in cells for x in c]
            quotes(VALIDATION, rf"^\| {label}, {mach} \| " + r" \| ".join([cell] * 3) + r" \|$",
                   *values)
            for i, _, _ in cells[1:]:  # "moves by less than 1 % with the discretization"
                assert abs(i / cells[0][0] - 1) < 0.01
    quotes(VALIDATION, r"15 x 18 \((\d+) wake rows\), ROM", 60 - 15)
    assert agard445.TEST_POINTS  # the points of the table


@pytest.mark.slow
def test_validation_mesh_levels_mass_and_other_runs(quotes):
    # validation.md, "agard445-plate-modes": the frequencies at mesh levels 1-3 and their
    # Richardson limit, the plate's mass against the test's implied mass; "the full-wing
    # aspect ratio" and mid-chord sweep of the planform; the index with the measured
    # frequencies (10 x 12 and 20 x 24 lattices); "Why the frequencies miss": the ratio and
    # index at four Mach numbers at the Mach 0.499 density; "The mass ratio": 1.867 kg
    import dataclasses

    from aeroplate.conventions import richardson
    from aeroplate.validation import _onset, agard445

    from aeroplate.structure.calibration import frequency_convergence

    # "default-wing-modes": the default case's mesh error (aeroplate modes --convergence)
    cv = frequency_convergence(aeroplate.Case.default())
    quotes(VALIDATION, r"at level 3 modes 2-5 lie within ([\d.]+) % of their Richardson limit",
           _pct(np.max(np.abs(cv.relative_error(3)[1:5]))))
    f = np.array([aeroplate.build(agard445.plate_case(mesh_level=L), warn=False)
                  .structure.frequencies_hz[:4] for L in (1, 2, 3)])
    g = r"([\d.]+), ([\d.]+), ([\d.]+)"
    quotes(VALIDATION, rf"The frequencies at\nmesh levels 1, 2, 3 are {g} / {g} / {g} /\n{g} Hz",
           *f.T.ravel())
    limit, _ = richardson(f[0], f[1], f[2])
    first_order = 2 * f[2] - f[1]
    quotes(VALIDATION, r"level 3 within ([\d.]+) % of their Richardson limit\n\(observed "
                       r"order, `aeroplate.conventions.richardson`; ([\d.]+) % of the "
                       r"first-order limit\)", _pct(np.max(1 - f[2] / limit)),
           _pct(np.max(1 - f[2] / first_order)))
    case = agard445.plate_case()
    mass = agard445.plate_mass(aeroplate.build(case, warn=False).structure, case)
    implied = agard445.implied_wing_mass(agard445.TEST_POINTS[0.499])
    quotes(VALIDATION, r"The plate weighs ([\d.]+) kg \(density times the section's volume\), "
                       r"([\d.]+) % less than the ([\d.]+) kg", mass, _pct(1 - mass / implied),
           implied)
    quotes(VALIDATION, r"wing mass of `mu rho V` = ([\d.]+) kg", implied)
    pf = case.geometry.planform_shape()
    quotes(VALIDATION, r"full-wing\naspect ratio ([\d.]+), mid-chord sweep ([\d.]+) deg\)",
           2 * pf.semi_span ** 2 / pf.area,
           np.degrees(np.arctan((pf.tan_sweep + pf.tan_trailing_sweep) / 2)))

    def index_ratio(c, mach):
        p = agard445.TEST_POINTS[mach]
        speeds = [0.8 * p.speed + 2.0 * k for k in range(int(0.4 * p.speed / 2.0) + 1)]
        u, fr = _onset(aeroplate.build(c, warn=False).flutter(0.0, speeds=speeds, aero="rom"))
        return agard445.flutter_speed_index(u, p.mass_ratio), agard445.frequency_ratio(fr)

    measured = {}
    for mach in (0.499, 0.678):
        for km, kn, total in ((10, 12, 40), (20, 24, 60)):
            c = agard445.measured_modes_case(mach, km, kn, total)
            c = dataclasses.replace(c, modes=dataclasses.replace(
                c.modes, frequencies_hz=agard445.MEASURED_FREQUENCIES_HZ))
            measured[mach, km] = index_ratio(c, mach)[0]
    quotes(VALIDATION, r"the index is\n([\d.]+) at Mach 0\.499 and ([\d.]+) at 0\.678 \(10 x 12 "
                       r"lattice\), ([\d.]+) and ([\d.]+) on a 20 x 24\nlattice with (\d+) wake "
                       r"rows", measured[0.499, 10], measured[0.678, 10], measured[0.499, 20],
           measured[0.678, 20], 60 - 20)
    sweep = []
    for mach in (0.01, 0.3, 0.499, 0.678):
        c = agard445.measured_modes_case(0.499)
        sweep.append(index_ratio(dataclasses.replace(c, air=dataclasses.replace(
            c.air, mach=mach)), 0.499))
    quotes(VALIDATION, r"the ratio is ([\d.]+), ([\d.]+), ([\d.]+), ([\d.]+) at\nMach 0\.01, "
                       r"0\.3, 0\.499, 0\.678 \(index ([\d.]+), ([\d.]+), ([\d.]+), ([\d.]+)\)",
           *[r for _, r in sweep], *[i for i, _ in sweep])


# ------------------------------------------------------------------ harmonic-balance.md:
# "Completion over the cases users run" (benchmarks/bench_hb_grid.py's grid, its
# completion columns; its times are not checked)

WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7}


def _frequency_response(capsys, case, speed, alpha, gust, method):
    """``aeroplate frequency-response --frequencies 2:40:1 --json`` as bench_hb_grid.py
    runs it, in-process: (exit status, JSON)."""
    import json

    from aeroplate.cli import main

    argv = ["--quiet", "frequency-response", "--speed", f"{speed:g}", "--alpha0-deg",
            f"{alpha:g}", "--gust-amplitude-deg", f"{gust:g}", "--frequencies", "2:40:1",
            "--method", method, "--json"] + ([] if case is None else ["--case", str(case)])
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_hb_completion_over_the_cases_users_run(quotes, capsys):
    # harmonic-balance.md, "Completion over the cases users run": per case the curves that
    # cover 2-40 Hz, stop (exit 1), meet the criterion, and the H used (the table); the
    # default case's march that stops; the six stops and where; the "not verified" curves;
    # the template rectangle's one miss; the newcomer's case
    import itertools
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import bench_hb_grid as grid
    finally:
        sys.path.pop(0)
    labels = {"default": "default case", "study": "study configuration",
              "template": "rectangle, template choices", "recommended": "rectangle, recommended"}
    runs = {}
    for name, U, a, g in itertools.product(grid.CASES, grid.SPEEDS, grid.ALPHAS, grid.GUSTS):
        runs[name, U, a, g] = _frequency_response(capsys, grid.CASES[name], U, a, g, "hb")
    for name, label in labels.items():
        mine = [v for k, v in runs.items() if k[0] == name]
        hs = sorted({d["harmonics"] for _, d in mine})
        used = ", ".join(rf"{h} \((\d+)\)" for h in hs)
        quotes(HB, rf"^\| {label} \| (\d+) \| (\d+) \| (\d+) \| {used} \| ",
               sum(c == 0 for c, _ in mine), sum(c == 1 for c, _ in mine),
               sum(d["harmonics_converged"] for _, d in mine),
               *[sum(d["harmonics"] == h for _, d in mine) for h in hs])
        assert all(c in (0, 1) and (c == 0) == d["completed"] for c, d in mine)
    march = [_frequency_response(capsys, None, U, a, g, "march")[0]
             for U, a, g in itertools.product(grid.SPEEDS, grid.ALPHAS, grid.GUSTS)]
    quotes(HB, r"\| [\d.]+ s \([\d.]+ s\); (\d+) of (\d+) stopped \|",
           sum(c == 1 for c in march), len(march))
    done = sum(c == 0 for c, _ in runs.values())
    quotes(HB, r"its partial curve: (\d+) of (\d+)\ncomplete\.", done, len(runs))
    stops = {k: d for k, (c, d) in runs.items() if c == 1}
    assert {k[0] for k in stops} == {"default"} and {k[3] for k in stops} == {1.0}
    assert sorted((k[1], k[2]) for k in stops) == [(20.0, 0.0), (20.0, 1.0), (20.0, 2.0),
                                                   (30.0, 0.0), (30.0, 1.0), (30.0, 2.0)]
    assert all("fold" in d["message"] and len(d["folds"]) == 20 for d in stops.values())
    reached = [max(p["frequency_hz"] for p in d["points"]) for d in stops.values()]
    hs = [d["harmonics"] for d in stops.values()]
    m = quotes(HB, r"The (\w+) stops are all on the default case", None)
    assert WORDS[m[1]] == len(stops), m[1]
    quotes(HB, r"with H = (\d+)-(\d+) the curve folds back\ntwenty times before ([\d.]+)-([\d.]+) "
               r"Hz", min(hs), max(hs), min(reached), max(reached))
    quotes(HB, r"The curve at 20 m/s, 2 deg\nreaches ([\d.]+) Hz with its twentieth fold",
           max(p["frequency_hz"] for p in stops["default", 20.0, 2.0, 1.0]["points"]))
    unverified = [k for k, (_, d) in runs.items()
                  if any("not verified" in w for w in d["warnings"])]
    assert {k[0] for k in unverified} == {"default"}
    m = quotes(HB, r"In (\w+) curves of the default case the check's H \+ 2 solve", None)
    assert WORDS[m[1]] == len(unverified), (m[1], unverified)
    failed = [d for k, (_, d) in runs.items() if k[0] == "default" and not
              d["harmonics_converged"] and not any("not verified" in w for w in d["warnings"])]
    m = quotes(HB, r"\"harmonic convergence not verified\", and in (\w+) others the criterion\n"
                   r"did not hold at H = (\d+);", None, 15)
    assert WORDS[m[1]] == len(failed) and {d["harmonics"] for d in failed} == {15}, failed
    missed = [d for k, (_, d) in runs.items() if k[0] == "template" and not
              d["harmonics_converged"]]
    assert len(missed) == 1
    quotes(HB, r"in one curve of the rectangle\nwith template choices the criterion did not "
               r"hold at H = (\d+)\.", missed[0]["harmonics"])
    code, d = _frequency_response(capsys, grid.CASES["template"], 30.0, 1.0, 0.75, "hb")
    assert code == 0 and d["harmonics_converged"]
    quotes(HB, r"covers 2-40 Hz with H = (\d+)\nand the criterion met \(RMS change (\d+e-\d+)\)",
           d["harmonics"], d["convergence"]["rms_change"])


@pytest.mark.slow
def test_hb_f3_curves_labelled_by_both_stability_methods(quotes, study_rom):
    # harmonic-balance.md, "Stability": F3's nine curves (2-25 Hz, 0.75 deg, H by the
    # criterion) labelled by the monodromy and by Hill at H + 1: their points and
    # evaluations, the points that differ (the table: H, count, where, the monodromy's
    # verdict and |mu|, Hill at 2H + 3 agreeing), those between folds and those away
    from aeroplate.analyses import floquet
    from aeroplate.studies.figures import GUST_DEG, HB_STOP_HZ

    points = evaluations = 0
    differ, between, away = {}, [], []
    for U in (10.0, 20.0, 30.0):
        for a in (0.0, 1.0, 2.0):
            mono, hill = (hb.frequency_response_hb(study_rom, U, a, 2.0, HB_STOP_HZ,
                                                   amplitude_deg=GUST_DEG, stability_method=m)
                          for m in ("monodromy", "hill"))
            np.testing.assert_array_equal(mono.frequency_hz, hill.frequency_hz)
            assert mono.folds == hill.folds
            points += mono.frequency_hz.size
            evaluations += int(np.isfinite(mono.max_multiplier).sum())
            idx = np.flatnonzero(mono.stable != hill.stable)
            if idx.size:
                differ[U, a] = (mono, idx)
            folds = [f for f, _ in mono.folds]
            pairs = [sorted(folds[k:k + 2]) for k in range(0, len(folds) - 1, 2)]
            for i in idx:
                f = mono.frequency_hz[i]
                inside = [p for p in pairs if p[0] <= f <= p[1]]
                if not mono.stable[i] and hill.stable[i]:
                    (between if inside else away).append((U, a, i, f, inside))
    quotes(HB, r"H by the criterion; (\d+) points, (\d+)\nevaluations\)", points, evaluations)
    m = quotes(HB, r"the same labels at all\nbut (\d+) points of (\w+) curves; at each of the "
                   r"(\d+), Hill", sum(i.size for _, i in differ.values()), None,
               sum(i.size for _, i in differ.values()))
    assert WORDS[m[2]] == len(differ)
    for (U, a), (mono, idx) in differ.items():
        w = 2 * np.pi * mono.frequency_hz[idx]
        exact = [floquet.monodromy_stability(study_rom, U, wi, mono.coefficients[i])
                 for wi, i in zip(w, idx)]
        check = [floquet.hill_stability(study_rom, U, wi, mono.coefficients[i],
                                        hill_harmonics=2 * mono.harmonics + 3)
                 for wi, i in zip(w, idx)]
        assert [c.stable for c in check] == [e.stable for e in exact] \
            == list(mono.stable[idx]), (U, a)
        cell = r"((?:[^|]|\\\|)+)"  # a cell, with its escaped pipes
        row = quotes(HB, rf"^\| {U:g} \| {a:g} \| (\d+) \| (\d+) \| {cell} \| {cell} \|$",
                     mono.harmonics, idx.size, None, None)
        where, verdict = row[3].strip(), row[4].strip()
        stable = bool(mono.stable[idx[0]])
        assert verdict.startswith("stable" if stable else "unstable"), (U, a, verdict)
        mu = max(e.max_abs for e in exact)
        assert quotes.same(_numbers(verdict)[-1], mu), (U, a, verdict, mu)
        f = np.sort(mono.frequency_hz[idx])
        folds = [fo for fo, _ in mono.folds]
        if idx.size == 1 and "beside the fold" in where:
            expected = [f[0], min(folds, key=lambda fo: abs(fo - f[0]))]
        elif idx.size == 1:  # "between two folds 3e-4 Hz apart"
            near = sorted(folds, key=lambda fo: abs(fo - f[0]))[:2]
            gap = re.search(r"two folds (\d+e-\d+) Hz apart", where)[1]
            assert quotes.same(gap, abs(near[0] - near[1])), (gap, near)
            where, expected = where[:where.index("two folds")], [f[0]]
        else:
            inner = [b[3] for b in between if b[:2] == (U, a)]
            pair = next(b[4][0] for b in between if b[:2] == (U, a))
            outer = sorted(b[3] for b in away if b[:2] == (U, a))
            expected = [min(inner), max(inner), *pair, *outer]
        _same_list(quotes, where, expected, f"{U:g} m/s, {a:g} deg")
    mu_away = [floquet.monodromy_stability(study_rom, U, 2 * np.pi * f, differ[U, a][0]
                                           .coefficients[i]).max_abs for U, a, i, f, _ in away]
    quotes(HB, r"Hill at H \+ 1 had\nlabelled (\d+) points there stable\. At ([\d.]+)-([\d.]+) "
               r"Hz \(30 m/s, 1 deg\), away from any fold, (\d+)\nmore are unstable, \|mu\| = "
               r"([\d.]+)-([\d.]+):", len(between), min(b[3] for b in away),
           max(b[3] for b in away), len(away),
           min(mu_away), max(mu_away))
    assert {b[:2] for b in away} == {(30.0, 1.0)}


@pytest.mark.slow
def test_hb_checks_against_the_march_hill_and_the_full_order(quotes, study, study_rom):
    # harmonic-balance.md, "What the checks show": the stable points against the settled
    # march (20 m/s; 0 deg at 10 Hz, 1 deg at 14 Hz; H = 7 as in
    # tests/test_harmonic_balance.py) and the full order against the ROM (10 Hz, 20 m/s,
    # H = 5; also "Speed", last paragraph); "Stability": Hill at H + 1 against the
    # monodromy on the fold curve; "Curves": where the stepping march jumps
    from aeroplate.analyses import floquet
    from aeroplate.analyses.simulation import simulate
    from aeroplate.gusts import Harmonic
    from aeroplate.studies import frequency_response

    tip = hb._tip(study_rom)
    gaps = []
    for alpha, f in ((0.0, 10.0), (1.0, 14.0)):
        p = hb.forced_problem(study_rom, 20.0, alpha, hb.GustHarmonics(0.75), 7)
        x, _ = hb.solve_forced(p, 2 * np.pi * f)
        rms = hb.tip_statistics(x.reshape(-1, study_rom.n_modes), tip)[1]
        r = simulate(study_rom, 20.0, alpha, Harmonic(amplitude_deg=0.75, frequency=f), 6.0)
        assert r.settled
        gaps.append(abs(rms / r.tip.rms_deflection_m - 1))
    quotes(HB, r"HB RMS agrees with the settled march within ([\d.]+) % \(U = 20 m/s",
           100 * max(gaps))
    out = []
    for s in (study_rom, study.system("full")):
        p = hb.forced_problem(s, 20.0, 0.0, hb.GustHarmonics(0.75), 5)
        x, _ = hb.solve_forced(p, 2 * np.pi * 10.0)
        out.append(hb.tip_statistics(x.reshape(-1, s.n_modes), hb._tip(s))[1])
    below = 100 * (1 - out[1] / out[0])
    quotes(HB, r"within 2 % of the ROM's \(slow test; ([\d.]+) % seen\)", below)
    quotes(HB, r"10-Hz RMS at U = 20 m/s is ([\d.]+) % below the ROM's", below)
    c = hb.frequency_response_hb(study_rom, 20.0, 0.0, 11.8, 12.8, n_harmonics=5)
    off = [abs(floquet.hill_stability(study_rom, 20.0, 2 * np.pi * f, X).max_abs - m)
           for f, X, m in zip(c.frequency_hz, c.coefficients, c.max_multiplier)
           if np.isfinite(m)]
    quotes(HB, r"\|mu\| is off by up to (\d+\.\de-\d+) near the\nfolds of the 20 m/s, alpha0 = 0 "
               r"curve \(11\.8-12\.8 Hz, H = (\d+)\)", max(off), c.harmonics)

    def jump(speed, gust, f, direction, phase="continuous"):
        r = frequency_response(study_rom, speed, 0.0, f, direction, duration=3.0,
                               amplitude_deg=gust, phase=phase)
        fr = np.asarray(getattr(r.frequency, "values", r.frequency))
        rms = np.asarray(getattr(r.rms_deflection_over_thickness, "values",
                                 r.rms_deflection_over_thickness))
        k = int(np.argmax(np.abs(np.diff(rms))))
        return fr[k], fr[k + 1]

    f = np.round(np.arange(12.1, 12.81, 0.1), 3)
    quotes(HB, r"jumps between ([\d.]+) and ([\d.]+) Hz up, and down\nbetween ([\d.]+) and "
               r"([\d.]+) Hz", *jump(20.0, 0.75, f, "up"), *jump(20.0, 0.75, f, "down"))
    f = np.round(np.arange(9.5, 11.01, 0.1), 3)
    quotes(HB, r"the march leaves the upper branch at ([\d.]+)-([\d.]+) Hz, before the fold,",
           *jump(10.0, 1.5, f, "up", "restart"))
    quotes(HB, r"default continuous phase it leaves it at ([\d.]+)-([\d.]+) Hz\.",
           *jump(10.0, 1.5, f, "up"))


def test_hb_monodromy_steps_on_the_f3_curves(quotes):
    # harmonic-balance.md, "Monodromy (the default)": the steps N of the product with the
    # phase bound 1e-5 (floquet.monodromy_steps), for the periods of F3's harmonic-balance
    # curves (2 Hz to HB_STOP_HZ at 10, 20 and 30 m/s; dt = dx / U of the study
    # configuration's lattice, what system.blocks(U).dt is).  Dirichlet's bound on N, the
    # range of T / dt, and the median and largest N over a 0.01-Hz grid; pure arithmetic,
    # no BLAS: the numbers are exact on every machine.
    from aeroplate.aero.lattice import layout
    from aeroplate.analyses import floquet
    from aeroplate.studies.figures import HB_STOP_HZ

    case, _ = study_case(aeroplate.Case.default())
    dx = layout(case.geometry.planform_shape(), case.lattice).dx
    speeds, tol = (10.0, 20.0, 30.0), 1e-5
    spp = np.array([1.0 / (f * dx / U) for U in speeds
                    for f in np.arange(2.0, HB_STOP_HZ + 1e-9, 0.01)])
    got = [floquet.monodromy_steps(s, tol) for s in spp]
    N = np.array([n for n, _ in got])
    assert all(abs(d) / n <= tol for n, d in got)
    bound = 2 * np.pi / (tol * (spp - 0.5)) + spp + 1  # Dirichlet: some p <= P meets tol
    assert np.all(N <= bound)
    m = quotes(HB, r"\|delta\| / N <= 1e-5 \(`floquet\.monodromy_steps`\)\. By Dirichlet's\n"
                   r"approximation theorem that N is at most 2 pi / \(1e-5 \(T/dt - 1/2\)\) "
                   r"\+ T/dt \+ 1 steps: at\nmost (\d+ \d+) on the F3 curves, whose periods "
                   r"are (\d+)-(\d+) steps \((\d+)-(\d+) Hz at (\d+)-(\d+) m/s\)\. On a\n"
                   r"0\.01-Hz grid of those frequencies at the three speeds the median N is "
                   r"(\d+) and the largest\n(\d+ \d+)\. ",
               None, spp.min(), spp.max(), 2.0, HB_STOP_HZ, speeds[0], speeds[-1],
               np.median(N), None)
    assert quotes.same(_grouped(m[1]), bound.max()), (m[1], bound.max())
    assert quotes.same(_grouped(m[9]), N.max()), (m[9], N.max())
