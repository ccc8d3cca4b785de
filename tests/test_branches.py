"""Flutter branch tracking and artifact classification (docs/flutter-branches.md)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from aeroplate import CaseError, build
from aeroplate.analyses.flutter import flutter_scan
from aeroplate.analyses.branches import other_load_point_case, track_branches

EXCLUDING = "slowest-excluding-wake-relaxation"
CONTRACT = {"id", "dominant_modes", "speeds_m_s", "frequency_hz", "damping_ratio",
            "abs_eigenvalue", "onsets_m_s", "recoveries_m_s", "artifact", "artifact_reason"}


@pytest.fixture(scope="module")
def published(default_model):
    return default_model.system("rom")


@pytest.fixture(scope="module")
def study(default_model):
    # element-centre loads and the ROM rule that skips the far-wake cluster
    return build(other_load_point_case(default_model.case)).system("rom", rule=EXCLUDING)


@pytest.fixture(scope="module")
def published_scans(published):
    grid = np.arange(5.0, 45.01, 1.0)
    return {a: track_branches(published, a, grid, build=build) for a in (0.0, 2.0)}


# -- a constructed system: two branches unstable over overlapping speed intervals ---------

class _SyntheticSystem:
    """Two decoupled modes with prescribed continuous-time eigenvalues s_k(U).

    sigma_1 > 0 for 15 < U < 25 m/s and sigma_2 > 0 for 20 < U < 30 m/s; the
    frequencies cross at U = 30 m/s (10 + 0.3 (U - 10) = 20 - 0.2 (U - 10) Hz).  The step
    is the exact z = exp(s dt), dt = dx / U, with eigenvectors (i omega, 1) on (v_k, q_k).
    """

    n_modes = 2
    dx = 0.02

    def __init__(self):
        self.structure = SimpleNamespace(omega=2 * np.pi * np.array([10.0, 20.0]),
                                         frequencies_hz=np.array([10.0, 20.0]))
        self.aero = SimpleNamespace(n_states=0, kind="rom", describe=lambda: "synthetic")
        self.lattice = SimpleNamespace(layout=SimpleNamespace(dx=self.dx, n_strips=0))

    @staticmethod
    def s(U):
        sigma = 0.5 * np.array([1 - ((U - 20) / 5) ** 2, 1 - ((U - 25) / 5) ** 2])
        f = np.array([10 + 0.3 * (U - 10), 20 - 0.2 * (U - 10)])
        return sigma + 2j * np.pi * f

    def blocks(self, U):
        return SimpleNamespace(dt=self.dx / U)

    def static(self, U, alpha0_deg, q0=None):
        return SimpleNamespace(q=np.zeros(2))

    def transition_matrix(self, U, q_static=None):
        dt = self.dx / U
        Phi = np.zeros((4, 4))
        for k, s in enumerate(self.s(U)):
            w = abs(s.imag)
            V = np.array([[1j * w, -1j * w], [1, 1]])
            z = np.exp(s * dt)
            B = (V @ np.diag([z, np.conj(z)]) @ np.linalg.inv(V)).real
            idx = [k, 2 + k]  # (v_k, q_k) in x = [v1, v2, q1, q2]
            Phi[np.ix_(idx, idx)] = B
        return Phi


def test_overlapping_unstable_branches_are_both_reported():
    # Constructed: the analytic boundaries are 15 and 25 m/s (branch of mode 1) and 20
    # and 30 m/s (mode 2); the bisection tolerance is 0.01 m/s and |z| is smooth, so
    # the linear interpolation inside the last interval errs by much less than that.
    scan = track_branches(_SyntheticSystem(), 0.0, np.arange(10.25, 35.0, 1.0),
                          classify=False)
    by_mode = {b.dominant_modes[0]: b for b in scan.branches}
    assert set(by_mode) == {1, 2}
    b1, b2 = by_mode[1], by_mode[2]
    assert [c.speed for c in b1.onsets] == pytest.approx([15.0], abs=0.01)
    assert [c.speed for c in b1.recoveries] == pytest.approx([25.0], abs=0.01)
    assert [c.speed for c in b2.onsets] == pytest.approx([20.0], abs=0.01)
    assert [c.speed for c in b2.recoveries] == pytest.approx([30.0], abs=0.01)
    # the frequencies cross at 30 m/s: the branches keep their identity (eigenvector
    # continuity), each following its own prescribed frequency on both sides
    for k, b in ((0, b1), (1, b2)):
        f = np.array([_SyntheticSystem.s(u)[k].imag / (2 * np.pi) for u in b.speeds])
        np.testing.assert_allclose(b.frequency_hz, f, rtol=1e-9)
        assert all(c["dominant_modes"] == [k + 1] for c in b.dominant_modes_changes())


def test_a_branch_unstable_from_the_lowest_speed_is_reported():
    # Constructed: mode 1 is unstable for 15 < U < 25 m/s, so a grid from 17 m/s starts
    # inside its unstable interval and only its recovery at 25 m/s crosses |z| = 1; mode 2
    # is unstable in 27-28 m/s too but stable at 17.  The step is z = exp(s dt): at 17 m/s
    # |z| = exp(sigma_1 dt) and the frequency is 10 + 0.3 (17 - 10) Hz, both exact.
    system = _SyntheticSystem()
    scan = track_branches(system, 0.0, np.arange(17.0, 28.01, 1.0), classify=False)
    low, = scan.unstable_at_lowest_speed
    b = next(b for b in scan.branches if b.id == low.branch_id)
    s1 = _SyntheticSystem.s(17.0)[0]
    assert low.dominant_modes == (1,) and low.speed_m_s == 17.0
    assert low.abs_eigenvalue == pytest.approx(np.exp(s1.real * system.dx / 17.0), rel=1e-12)
    assert low.frequency_hz == pytest.approx(12.1, rel=1e-9)
    # omega_1 dt = 2 pi 10 Hz * 0.02 m / 17 m/s = 0.074: resolved
    assert low.time_step_resolves_dominant_modes
    assert [c.speed for c in b.recoveries] == pytest.approx([25.0], abs=0.01) and not b.onsets
    assert scan.to_dict()["unstable_at_lowest_speed"] == [low.to_dict()]
    # from 10.25 m/s every branch starts stable: nothing is reported
    assert track_branches(system, 0.0, np.arange(10.25, 28.0, 1.0),
                          classify=False).unstable_at_lowest_speed == ()


def test_a_branch_unstable_over_the_whole_grid_says_so(published):
    # The published case's modes 1-3 onset is at 20.19 m/s at alpha0 = 0 (docs/limits.md);
    # a grid from 21 to 22 m/s lies above it and below its recovery: the branch never
    # crosses there, and its reason must not read as a stable branch's.  (The quarter-chord
    # mode-8 artifact, docs/limits.md section 1, is unstable there too.)
    scan = track_branches(published, 0.0, [21.0, 22.0], classify=False)
    low = scan.unstable_at_lowest_speed
    assert all(u.speed_m_s == 21.0 and u.abs_eigenvalue >= 1.0 for u in low)
    assert [u.abs_eigenvalue for u in low] == sorted((u.abs_eigenvalue for u in low),
                                                     reverse=True)
    u13 = [u for u in low if set(u.dominant_modes) & {1, 2, 3}]
    assert len(u13) == 1
    b = next(b for b in scan.branches if b.id == u13[0].branch_id)
    assert not b.crossings and "unstable over the whole grid" in b.artifact_reason
    # from 18 m/s the same branch crosses at the published onset instead
    below = track_branches(published, 0.0, [18.0, 19.0, 20.0, 21.0], classify=False)
    onset = [c for b in below.branches for c in b.onsets if set(c.dominant_modes) & {1, 2, 3}]
    assert [round(c.speed, 1) for c in onset] == [20.2]
    assert not [u for u in below.unstable_at_lowest_speed if set(u.dominant_modes) & {1, 2, 3}]


def test_tracking_reproduces_the_largest_eigenvalue_scan(published, study):
    # Independent reference: today's scan of the largest |z| (its own event detection
    # by frequency and bisection on "the largest |z| near f").  Wherever it reports a
    # boundary the tracked branches must have the same one: both bisect to 0.01 m/s
    # and interpolate linearly, so they agree to a few 0.01 m/s and in frequency to
    # well under 1 %.
    grid = np.arange(5.0, 45.01, 1.0)
    checked = 0
    for system, alphas in ((published, (0.0, 1.0)), (study, (0.0,))):
        for a in alphas:
            ref = flutter_scan(system, a, grid)
            tracked = track_branches(system, a, grid, classify=False)
            crossings = [c for b in tracked.branches for c in b.crossings]
            for bd in ref.boundaries:
                same = [c for c in crossings if c.kind == bd.kind
                        and abs(c.speed - bd.speed) < 0.03]
                assert len(same) == 1, (a, bd.kind, bd.speed, crossings)
                assert same[0].frequency_hz == pytest.approx(bd.frequency_hz, rel=5e-3)
                checked += 1
            # the tracked scan finds at least as many boundaries as the largest-|z| scan
            assert len(crossings) >= len(ref.boundaries)
    assert checked >= 5


def test_tracked_frequency_and_damping_are_eigenvalues_of_the_step(published):
    # At each speed every tracked z must be an eigenvalue of Phi about the continued
    # static equilibrium (recomputed here with numpy), and frequency and damping are
    # those of s = ln z / dt (f = Im s / 2 pi, zeta = -Re s / |s|).
    speeds = np.array([6.0, 12.0, 18.0, 24.0])
    scan = track_branches(published, 1.0, speeds, classify=False)
    q = None
    for u in speeds:
        eq = published.static(u, 1.0, q0=q)
        q = eq.q
        z_all = np.linalg.eigvals(published.transition_matrix(u, eq.q))
        dt = published.blocks(u).dt
        tracked = []
        for b in scan.branches:
            k = int(np.argmin(np.abs(b.speeds - u)))
            assert b.speeds[k] == u
            z = b.eigenvalues[k]
            assert np.min(np.abs(z_all - z)) < 1e-9
            s = np.log(z) / dt
            assert b.frequency_hz[k] == pytest.approx(s.imag / (2 * np.pi), rel=1e-9)
            assert b.damping_ratio[k] == pytest.approx(-s.real / abs(s), rel=1e-9, abs=1e-12)
            tracked.append(z)
        # one eigenvalue per branch: no eigenvalue claimed twice
        tracked = np.array(tracked)
        assert np.min(np.abs(tracked[:, None] - tracked[None, :]) + np.eye(tracked.size)) > 1e-9


def test_low_speed_limit_in_vacuo_frequencies_and_quasi_steady_damping(published, default_model):
    # docs/model.md: dt = dx / U resolves a mode only for omega dt well below 1; for those
    # the aeroelastic frequency at low speed is the in-vacuo one, lowered by the
    # trapezoidal compression 2 atan(omega dt / 2) / (omega dt) - 1 ~ -(omega dt)^2 / 12
    # and by the added mass of the air: about pi rho_air c / (4 rho_m h) ~ 7 % of the
    # plate's mass for a mean local chord c ~ 0.2 m (strip theory), so f drops by
    # about 3-4 %; the bound allows 6 % below the compressed value.  Mode 1's
    # aerodynamic damping is positive and of the order of the quasi-steady estimate
    # d11 / (2 omega_1), d11 the steady generalized force per unit q1' (as in
    # tests/test_aeroelastic.py::test_low_speed_frequencies_and_aerodynamic_damping).
    m = default_model
    s = m.structure
    U = 6.0
    scan = track_branches(published, 0.0, [U, 7.0], classify=False)
    dt = published.blocks(U).dt
    checked = []
    for b in scan.branches:
        mode = b.dominant_modes_changes()[0]["dominant_modes"]
        if len(mode) != 1:
            continue
        k = mode[0] - 1
        wdt = s.omega[k] * dt
        if wdt >= 0.5:
            continue
        compression = 2 * np.arctan(wdt / 2) / wdt - 1
        shift = b.frequency_hz[0] / s.frequencies_hz[k] - 1
        assert compression - 0.06 < shift < compression, (k + 1, shift, compression)
        checked.append(k + 1)
        if k == 0:
            zeta_aero = b.damping_ratio[0] - s.damping_ratios[0]
            blk = published.blocks(U)
            S = np.linalg.solve(m.lattice.A + m.lattice.B, m.lattice.T)
            zeta_qs = ((blk.C1 + blk.C2) @ (S @ blk.Ev))[0, 0] / (2 * s.omega[0])
            assert zeta_aero > 0 and zeta_qs > 0
            assert 0.3 < zeta_aero / zeta_qs < 3.0, (zeta_aero, zeta_qs)
    assert 1 in checked


def test_published_case_artifact_and_modes_1_3_branch(published_scans):
    # Issue 10, measured by hand on the published case: every alpha0 has a first onset
    # at 7.0-7.5 m/s, 90-93 Hz, mode 8 (omega_8 dt > 3: unresolved; it vanishes with
    # element-centre loads, docs/flutter-branches.md), and at alpha0 = 0 the modes 1-3
    # branch has its onset near 20.2 m/s, 27.7 Hz (ROM rule "slowest").
    for a, scan in published_scans.items():
        first = min((c for b in scan.branches for c in b.onsets), key=lambda c: c.speed)
        assert 6.95 <= first.speed <= 7.5 and 90.0 <= first.frequency_hz <= 93.0  # 6.98 at 2 deg
        assert first.dominant_modes == (8,)
        owner = next(b for b in scan.branches if first in b.onsets)
        assert owner.artifact
        assert "omega dt" in owner.artifact_reason and "load point" in owner.artifact_reason
    fpo = published_scans[0.0].first_physical_onset
    assert fpo is not None
    assert fpo["speed_m_s"] == pytest.approx(20.2, abs=0.1)
    assert fpo["frequency_hz"] == pytest.approx(27.7, abs=0.3)
    assert set(fpo["dominant_modes"]) <= {1, 2, 3}


def test_result_contract_is_json_ready(published_scans):
    d = published_scans[0.0].to_dict()
    json.dumps(d)
    assert d["branches"] and all(CONTRACT <= set(b) for b in d["branches"])
    assert set(d["first_physical_onset"]) >= {"speed_m_s", "frequency_hz", "dominant_modes"}
    for b in d["branches"]:
        n = len(b["speeds_m_s"])
        assert len(b["frequency_hz"]) == len(b["damping_ratio"]) == len(b["abs_eigenvalue"]) == n
        assert isinstance(b["artifact"], bool) and b["artifact_reason"]


def test_bad_speed_grids_are_rejected(published):
    with pytest.raises(CaseError, match="ascending"):
        track_branches(published, 0.0, [10.0, 8.0], classify=False)
    with pytest.raises(CaseError, match="at least 2"):
        track_branches(published, 0.0, [10.0], classify=False)


@pytest.mark.slow
def test_excluding_rule_modes_1_3_onset(default_model):
    # Issue 10: with the rule that skips the far-wake cluster the modes 1-3 onset at
    # alpha0 = 0 is about 34 m/s, 24-25 Hz (the full order is within 2 % of it,
    # tests/test_aeroelastic.py); the quarter-chord mode 7/8 artifacts stay flagged.
    system = default_model.system("rom", rule=EXCLUDING)
    scan = track_branches(system, 0.0, np.arange(5.0, 45.01, 0.5), build=build)
    fpo = scan.first_physical_onset
    assert fpo["speed_m_s"] == pytest.approx(34.0, abs=0.5)
    assert 23.5 < fpo["frequency_hz"] < 25.0
    assert all(b.artifact for b in scan.branches
               if b.onsets and min(b.onsets[0].dominant_modes) >= 7)


@pytest.mark.slow
def test_full_order_arnoldi_agrees_with_dense(default_model):
    # The Arnoldi solve (largest |z|) must give the same tracked boundaries as the dense
    # eigen-decomposition on the full-order lattice (same matrices, converged to 1e-10).
    # Its modes 1-3 onset is within 2 % of the ROM that skips the far-wake cluster
    # (the accuracy that ROM is built for, tests/test_aeroelastic.py).
    full = default_model.system("full")
    grid = np.arange(30.0, 40.01, 1.0)
    a = track_branches(full, 0.0, grid, classify=False, solver="arnoldi")
    d = track_branches(full, 0.0, grid, classify=False, solver="dense")
    ca = sorted((c.kind, round(c.speed, 3)) for b in a.branches for c in b.crossings)
    cd = sorted((c.kind, round(c.speed, 3)) for b in d.branches for c in b.crossings)
    assert ca == cd
    rom = track_branches(default_model.system("rom", rule=EXCLUDING), 0.0, grid,
                         classify=False)
    low = [c.speed for b in a.branches for c in b.onsets if max(c.dominant_modes) <= 3]
    ref = [c.speed for b in rom.branches for c in b.onsets if max(c.dominant_modes) <= 3]
    assert len(low) == len(ref) == 1
    assert low[0] == pytest.approx(ref[0], rel=0.02)


@pytest.mark.slow
def test_refined_lattice_evidence(published):
    # docs/flutter-branches.md: on a lattice twice as fine the quarter-chord mode 7/8
    # onsets disappear (MODEL-level pitfall of the reference grid: a branch that moves
    # like that with the grid is a discretization artifact), while the modes 1-3 onset
    # survives (it moves, so the reason says it is sensitive).
    scan = track_branches(published, 0.0, np.arange(5.0, 25.01, 1.0), refine=True,
                          build=build)
    for b in scan.branches:
        for c, ev in zip(b.onsets, b.onset_evidence):
            fine = next(x for x in ev["checks"] if x["label"].startswith("(c)"))
            if min(c.dominant_modes) >= 7:
                assert fine["speed_m_s"] is None and ev["artifact"]
            else:
                assert fine["speed_m_s"] is not None and not ev["artifact"]
    assert scan.first_physical_onset["speed_m_s"] == pytest.approx(20.2, abs=0.1)


@pytest.mark.slow
def test_a_grid_check_classifies_with_the_finer_lattice(default_model):
    # With --grid-check the flutter study has the lattice twice as fine at hand; the branch
    # classification must weigh it (check (c)).  It did not: on the study configuration at
    # 0.5 deg the mode-7 branch was "gone" on 2 km in the grid check yet "physical" in the
    # branch table (a newcomer's report).  Here, on the published case at 0 deg, the
    # verdicts agree with the refined-lattice evidence of the test above.
    res = default_model.flutter([0.0], "5:25:1", grid_check=True)
    scan = res.branches[0]
    onsets = [(c, ev) for b in scan.branches for c, ev in zip(b.onsets, b.onset_evidence)]
    assert onsets
    for c, ev in onsets:
        fine = [x for x in ev["checks"] if x["label"].startswith("(c)")]
        assert len(fine) == 1
        assert ev["artifact"] == (min(c.dominant_modes) >= 7)
    # and the grid check of the boundaries says the same of the artifact onsets: gone
    for b, g in zip(res.scans[0].boundaries, res.grid_checks[0]):
        if b.kind == "onset" and min(b.dominant_modes) >= 7:
            assert g.fine_speed is None


def test_branch_plots_are_written(published_scans, tmp_path):
    from aeroplate.plots.branches import (boundary_curves, plot_boundaries,
                                                 plot_root_locus, plot_vg)

    scans = list(published_scans.values())
    fig = plot_vg(scans, tmp_path / "vg.png", only_near=None)  # every branch
    from matplotlib.colors import to_rgba

    from aeroplate.plots.branches import distinct_colours
    for ag, scan in zip(fig.axes[:len(scans)], scans):
        colours = [to_rgba(line.get_color()) for line in ag.get_lines()
                   if not line.get_label().startswith("_")]
        assert len(colours) == len(scan.branches) and len(set(colours)) == len(colours)
    # a case with more modes has more branches than matplotlib's 10-colour cycle, which
    # repeated from the 11th
    for n in (11, 20, 35):
        assert len({to_rgba(c) for c in distinct_colours(n)}) == n
    plot_root_locus(scans, tmp_path / "rl-z.png")
    plot_root_locus(scans[0], tmp_path / "rl-s.png", plane="s")
    plot_boundaries(scans, tmp_path / "f2.png")
    for name in ("vg", "rl-z", "rl-s", "f2"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    curves = boundary_curves(scans)
    art = [c for c in curves if c["family"] == "modes 7+" and c["artifact"]]
    assert art and art[0]["alpha0_deg"] == [0.0, 2.0]  # the mode-8 artifact at both angles
    with pytest.raises(CaseError, match="plane"):
        plot_root_locus(scans[0], plane="w")


def test_the_flutter_study_boundaries_are_the_tracked_crossings(published):
    # Two eigenvalues go unstable 1.4 m/s apart near 93-97 Hz (modes 8 and 7 of the
    # published case at alpha0 = 0): the scan that matches unstable eigenvalues by
    # frequency sees one onset, the tracked branches (and so the study's boundaries) two,
    # each located as the tracking locates it (checked against the scan above and the
    # constructed overlapping branches).
    from aeroplate.analyses.flutter import flutter_study
    from aeroplate.model import variant_model
    grid = np.arange(6.0, 10.01, 0.5)
    study = flutter_study(published, [0.0], grid, build=variant_model)
    tracked = [c for b in study.branches[0].branches for c in b.crossings]
    got = [(b.kind, b.speed, b.frequency_hz, b.dominant_modes) for b in study.scans[0].boundaries]
    assert got == sorted([(c.kind, c.speed, c.frequency_hz, tuple(c.dominant_modes))
                          for c in tracked], key=lambda r: r[1])
    onsets = [(round(u, 2), modes[0]) for k, u, _, modes in got if k == "onset"]
    assert onsets == [(7.47, 8), (8.87, 7)]
    assert [b.kind for b in flutter_scan(published, 0.0, grid).boundaries] == ["onset"]
    d = study.to_dict()["points"][0]["boundaries"]
    assert [round(b["speed_m_s"], 2) for b in d] == [7.47, 8.87]
    assert [b["time_step_resolves_dominant_modes"] for b in d] == [False, False]
