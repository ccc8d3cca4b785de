"""The numbers that docs/design-gusts.md, measurements.md, sweeps.md, cli.md and
reproducibility.md quote from runs of the package, each compared with a fresh run (issue:
docs whose numbers cannot drift).

Every check goes through the ``quotes`` fixture (conftest.PageQuotes): the pattern occurs
once in the page, and each number it captures equals the run's value to one unit of the
last digit shown.  The comment above each check says where the number is on its page.
The long runs (64-realization Monte Carlo, the grid-convergence scan, steppings under two
BLAS kernels) are in the slow set.
"""

from __future__ import annotations

import json
import math
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aeroplate.cli import main

ROOT = Path(__file__).resolve().parent.parent
STUDY = str(ROOT / "examples" / "cases" / "study-configuration.toml")
RULE = "slowest-excluding-wake-relaxation"
GUST_GRADIENTS = [0.25, 0.5, 1, 2, 4, 9, 20, 50, 107]


def _cli(capsys, *argv, code=0):
    """``aeroplate --quiet ARGV --json`` in process: its JSON."""
    got = main(["--quiet", *argv, "--json"])
    out = capsys.readouterr()
    assert got == code, (argv, got, out.err[-2000:])
    return json.loads(out.out)


@pytest.fixture(scope="module")
def study_model(default_model):
    """The study configuration (examples/cases/study-configuration.toml): element-centre
    loads and the ROM rule that excludes the far-wake cluster."""
    import aeroplate

    return aeroplate.build(aeroplate.Case.from_toml(STUDY))


# ----------------------------------------------------------------------- design-gusts.md

def test_design_gusts_user_guide_numbers(default_model, quotes):
    from aeroplate.analyses.random_response import default_transient_s
    from aeroplate.gusts.design import design_gust_velocity
    from aeroplate.gusts.turbulence import low_altitude_turbulence, synthesize, variance_below

    page = "design-gusts.md"
    p = low_altitude_turbulence("von-karman", altitude_m=50.0, severity="light")
    # user guide, "Turbulence": the comment after `p.scale_m, p.sigma_m_s`
    quotes(page, r"p\.scale_m, p\.sigma_m_s +# (\d+\.\d) m, (\d\.\d+) m/s",
           p.scale_m, p.sigma_m_s)
    # "Which scale for a small UAV": L_w, sigma_w, the integral time L / U at 20 and 10 m/s,
    # and the plate's first mode
    f1 = float(default_model.structure.frequencies_hz[0])
    quotes(page, r"gives `L_w = (\d+) m`, and light turbulence \(15 kt at 20 ft\)\ngives "
           r"`sigma_w = (\d\.\d+) m/s`\. At 10-20 m/s the integral time `L / U` is then "
           r"(\d\.\d)-(\d\.\d) s\. That is\nlong against the plate's first mode \((\d\.\d) Hz\)",
           p.scale_m, p.sigma_m_s, p.scale_m / 20.0, p.scale_m / 10.0, f1)
    # "The gust envelope and the tuned gust": the CS-25 design gust of H = 9 m at sea level
    # flown at 10 m/s
    u_ds = design_gust_velocity(9.0, 0.0, 1.0)
    quotes(page, r"beyond it: (\d+\.\d) m/s \(H = 9 m, sea level, `F_g = 1`\) at 10 m/s is "
           r"`U_ds / U = (\d\.\d+) rad`\n\((\d+) deg in the small-angle measure\)",
           u_ds, u_ds / 10.0, math.degrees(u_ds / 10.0))
    # "Limits", small angles: 3 sigma_w / U at 10 and 20 m/s
    quotes(page, r"`3 sigma_w / U` is\n  (\d+) deg, beyond it \((\d\.\d) deg at 20 m/s\)",
           math.degrees(3 * p.sigma_m_s / 10.0), math.degrees(3 * p.sigma_m_s / 20.0))
    # "Monte Carlo": the default transient 5 / (zeta_1 omega_1); and the same number in the
    # heading of "Results on the default case"
    system = default_model.system("rom", rule=RULE)
    tr = default_transient_s(system)
    quotes(page, r"`5 / \(zeta_1 omega_1\)` \((\d\.\d) s on the default case\)", tr)
    quotes(page, r"30 s per realization with (\d\.\d) s transient", tr)
    # "Linear PSD analysis": the share of the gust variance below the Nyquist frequency
    dt = system.blocks(10.0).dt
    share = variance_below("von-karman", 0.5 / dt, 10.0, 25.0, 0.772) / 0.772**2
    quotes(page, r"\((\d+\.\d) % for `L = 25 m` at 10 m/s\)", 100 * share)
    # "Time series": without the lumped first bin a record lacks the band [0, df / 2]
    series = synthesize("von-karman", 25.0, 0.772, 10.0, dt, 30.0, 0,
                        chord_m=float(system.lattice.chord))
    df = 10.0 / series.period_m
    lack = variance_below("von-karman", 0.5 * df, 10.0, 25.0, 0.772) / 0.772**2
    quotes(page, r"records of the UAV case below lack (\d\.\d) % of\nthe gust variance",
           100 * lack)


def test_design_gusts_quarter_chord_branch_at_20_m_s(default_model, quotes):
    # "Results on the default case", last paragraph: the PSD analysis of the default lattice
    # refuses 20 m/s, naming the unstable |z| and its frequency
    from aeroplate.analyses.random_response import UnstableLinearization, psd_response

    system = default_model.system("rom", rule=RULE)
    with pytest.raises(UnstableLinearization) as info:
        psd_response(system, 20.0, 1.0, "von-karman", 25.0, 0.772)
    m = re.search(r"largest \|z\| = (\d\.\d+) at (\d+\.\d) Hz", str(info.value))
    assert m, str(info.value)
    quotes("design-gusts.md", r"`\|z\| = (\d\.\d+)` near\n(\d+) Hz", float(m.group(1)),
           float(m.group(2)))


def test_design_gusts_envelope_table(default_model, study_model, quotes):
    from aeroplate.analyses.gust_envelope import gust_envelope

    page = "design-gusts.md"
    envs = []
    for model, U in ((default_model, 10.0), (study_model, 20.0)):
        env = gust_envelope(model.system("rom", rule=RULE), speed=U, alpha0_deg=1.0,
                            gradients_m=GUST_GRADIENTS, velocity_m_s=1.0)
        envs.append((U, env))
    (u1, e1), (u2, e2) = envs
    # the gust-envelope table after "Gust envelope for a 1 m/s 1-cosine gust": tuned
    # gradient and gust length 2H / U; tuned peaks; the plateau (the peaks at H = 107 m)
    quotes(page, r"\| tuned gradient \| (\d\.\d+) m \(gust length `2H / U` = (\d\.\d+) s\) \| "
           r"(\d\.\d+) m \((\d\.\d+) s\) \|", e1.tuned_gradient_m, 2 * e1.tuned_gradient_m / u1,
           e2.tuned_gradient_m, 2 * e2.tuned_gradient_m / u2)
    quotes(page, r"\| tuned peak `abs\(w - w_s\) / h`; root moment \| (\d\.\d+); (\d\.\d+) N m \| "
           r"(\d\.\d+); (\d\.\d+) N m \|",
           e1.tuned_peak_deflection_over_thickness, e1.tuned_peak_root_bending_moment_n_m,
           e2.tuned_peak_deflection_over_thickness, e2.tuned_peak_root_bending_moment_n_m)
    quotes(page, r"\| quasi-static plateau \(H >= 4 m\) \| (\d\.\d+); (\d\.\d+) N m \| "
           r"(\d\.\d+); (\d\.\d+) N m \|",
           e1.peak_deflection_over_thickness[-1], e1.peak_root_bending_moment_n_m[-1],
           e2.peak_deflection_over_thickness[-1], e2.peak_root_bending_moment_n_m[-1])
    for e in (e1, e2):  # the plateau: every H >= 4 m within 1 % of H = 107 m
        big = np.asarray(e.gradients_m) >= 4.0
        peaks = np.asarray(e.peak_deflection_over_thickness)[big]
        assert np.all(abs(peaks / peaks[-1] - 1) < 0.01), peaks
    # the paragraph below it: the tuned gust's frequency U / (2H), the dynamic overshoot
    # over the plateau, and how much shorter the tuned gradient is than the standard's 9 m
    over = [e.tuned_peak_deflection_over_thickness / e.peak_deflection_over_thickness[-1] - 1
            for e in (e1, e2)]
    quotes(page, r"`U / \(2H\)` is (\d+) and (\d+) Hz, near the first mode stiffened by the\n"
           r"static deflection, and the dynamic overshoot is (\d+) % and (\d+) %",
           u1 / (2 * e1.tuned_gradient_m), u2 / (2 * e2.tuned_gradient_m),
           100 * over[0], 100 * over[1])
    quotes(page, r"its tuned gradient is (\d+)-(\d+) times shorter than\nthe standard's shortest",
           9.0 / e2.tuned_gradient_m, 9.0 / e1.tuned_gradient_m)


def test_design_gusts_static_deflections(default_model, study_model, quotes):
    # "Results on the default case", first row of the table: the static tip deflection of
    # the nonlinear and the linear plate at both speeds
    values = []
    for model, U in ((default_model, 10.0), (study_model, 20.0)):
        for nonlinear in (True, False):
            system = model.system("rom", rule=RULE, nonlinear=nonlinear)
            values.append(system.static(U, 1.0).tip_deflection / system.structure.thickness)
    quotes("design-gusts.md", r"\| static tip deflection, nonlinear / linear plate \| "
           r"(\d\.\d+) / (\d\.\d+) `h` \| (\d\.\d+) / (\d\.\d+) `h` \|", *values)


def test_design_gusts_verification_measurements(default_model, quotes):
    # "Verification" table of design-gusts.md, the measured errors of two of its rows at
    # 10 m/s, alpha0 = 1 deg: (1) the linear march of a small 1-cosine gust (H = 1 m,
    # 0.05 m/s) against the convolution with the impulse response of (Phi, Bn, Bc);
    # (2) a long gust's peak (H = 100 m, 0.1 m/s) against the quasi-static increment
    from aeroplate.analyses.gust_envelope import gust_peaks
    from aeroplate.analyses.random_response import linearize, march
    from aeroplate.gusts.design import OneMinusCosine

    U = 10.0
    nonlinear = default_model.system("rom", rule=RULE)
    linear = default_model.system("rom", rule=RULE, nonlinear=False)
    lin = linearize(linear, U, 1.0)
    g = OneMinusCosine(gradient_m=1.0, velocity_m_s=0.05)
    n = int(round((2 * 1.0 / U + 0.5) / lin.dt))
    u = g.normalwash(linear.lattice.layout.collocation_x, np.arange(n + 1) * lin.dt, U)
    h = lin.impulse_response(n, "tip_deflection_m")
    y = np.zeros(n + 1)
    for i in range(u.shape[1]):
        y += np.convolve(h[1:, i], u[:, i])[:n + 1]
        y[:-1] += h[0, i] * u[1:, i]
    run = march(linear, U, 1.0, n * lin.dt, initial=lin.static, gust_normalwash=u)
    err = np.max(np.abs(run.tip_deflection - lin.static.tip_deflection - y)) / np.max(abs(y))
    m = quotes("design-gusts.md", r"linear march: round-off \(measured below (\de-\d+)\)", None)
    assert err < float(m.group(1)), err
    amp = 0.1
    eq = nonlinear.static(U, 1.0)
    peaks = gust_peaks(nonlinear, U, 1.0, OneMinusCosine(gradient_m=100.0, velocity_m_s=amp),
                       duration=100.0 / U + 0.3, static=eq)
    eq2 = nonlinear.static(U, 1.0 + np.degrees(amp / U))
    ref = (eq2.tip_deflection - eq.tip_deflection) / nonlinear.structure.thickness
    quotes("design-gusts.md", r"\| 0\.5 % \(measured (\de-\d)\) \|",
           abs(peaks["deflection_over_thickness"] / ref - 1))


@pytest.fixture(scope="module")
def turbulence_columns(default_model, study_model):
    """The two columns of "Results on the default case": 64 realizations of 30 s, seeds
    0-63, at 10 m/s (default case) and 20 m/s (element-centre loads)."""
    from aeroplate.analyses.random_response import turbulence_response

    out = {}
    for model, U in ((default_model, 10.0), (study_model, 20.0)):
        nl = model.system("rom", rule=RULE)
        li = model.system("rom", rule=RULE, nonlinear=False)
        r = turbulence_response(nl, li, U, 1.0, "von-karman", 25.0, 0.772,
                                realizations=64, duration=30.0, seed=0)
        out[U] = dict(r.to_dict(), response=r)
    return out


@pytest.mark.slow
def test_design_gusts_turbulence_results_table(turbulence_columns, quotes):
    page = "design-gusts.md"
    a, b = turbulence_columns[10.0], turbulence_columns[20.0]
    num = r"(-?\d+\.\d+)"

    def row(label, cells):
        # one table row of "Results on the default case": the label and both columns
        return r"\| " + label + r" \| " + cells + r" \| " + cells + r" \|"

    def mc(d, cv=False):
        return ([d["rms_deflection_over_thickness_cv"], *d["ci95_cv"]] if cv
                else [d["rms_deflection_over_thickness"], *d["ci95"]])

    quotes(page, row(r"linear PSD: RMS, `N0`", rf"{num} `h`, {num} Hz"),
           a["linear"]["rms_deflection_over_thickness"], a["linear"]["n0_hz"],
           b["linear"]["rms_deflection_over_thickness"], b["linear"]["n0_hz"])
    quotes(page, row(r"linear Monte Carlo, plain: RMS \[95 %\]", rf"{num} \[{num}, {num}\] `h`"),
           *mc(a["linear_monte_carlo"]), *mc(b["linear_monte_carlo"]))
    quotes(page, row(r"linear Monte Carlo, control variate",
                     rf"{num} \[{num}, {num}\] `h` \(r = {num}\)"),
           *mc(a["linear_monte_carlo"], True), a["linear_monte_carlo"]["control_correlation"],
           *mc(b["linear_monte_carlo"], True), b["linear_monte_carlo"]["control_correlation"])
    quotes(page, row(r"tangent PSD \(nonlinear plate linearized at its deflected equilibrium\)",
                     rf"{num} `h`, {num} Hz"),
           a["tangent_linear"]["rms_deflection_over_thickness"], a["tangent_linear"]["n0_hz"],
           b["tangent_linear"]["rms_deflection_over_thickness"], b["tangent_linear"]["n0_hz"])
    quotes(page, row(r"nonlinear Monte Carlo, plain", rf"{num} \[{num}, {num}\] `h`"),
           *mc(a["nonlinear"]), *mc(b["nonlinear"]))
    quotes(page, row(r"nonlinear Monte Carlo, control variate",
                     rf"{num} \[{num}, {num}\] `h` \(r = {num}\)"),
           *mc(a["nonlinear"], True), a["nonlinear"]["control_correlation"],
           *mc(b["nonlinear"], True), b["nonlinear"]["control_correlation"])
    quotes(page, r"\| mean peak `max abs\(w - w_s\)` over (\d+\.\d) s, linear / nonlinear \| "
           rf"{num} / {num} `h` \| {num} / {num} `h` \|",
           a["nonlinear"]["window_s"],
           a["linear_monte_carlo"]["peak_deflection_over_thickness"],
           a["nonlinear"]["peak_deflection_over_thickness"],
           b["linear_monte_carlo"]["peak_deflection_over_thickness"],
           b["nonlinear"]["peak_deflection_over_thickness"])
    quotes(page, row(r"mean shift of the nonlinear response", rf"{num} `h`"),
           a["nonlinear"]["mean_shift_over_thickness"],
           b["nonlinear"]["mean_shift_over_thickness"])
    for label, key, out, unit in (("root bending moment", "rms_root_bending_moment_n_m",
                                   "root_bending_moment_n_m", "N m"),
                                  ("root shear", "rms_root_shear_n", "root_shear_n", "N")):
        vals = [v for d in (a, b) for v in (d["linear"]["outputs"][out]["rms"],
                                            d["linear_monte_carlo"][key], d["nonlinear"][key])]
        quotes(page, row(label + r" RMS: linear PSD / linear MC / nonlinear MC",
                         rf"{num} / {num} / {num} {unit}"), *vals)
        # "The root loads hardly change (within 10 %)": nonlinear MC against both linear
        for d in (a, b):
            for lin in (d["linear"]["outputs"][out]["rms"], d["linear_monte_carlo"][key]):
                assert abs(d["nonlinear"][key] / lin - 1) < 0.10, (label, d["settings"])

    # the paragraph below the table: "The plain estimate falls just below its interval in
    # both columns" (the PSD answer lies above the plain interval)
    for d in (a, b):
        assert d["linear_monte_carlo"]["ci95"][1] < d["linear"]["rms_deflection_over_thickness"]
    # PSD against the control-variate linear MC; the gusts'
    # variance in the analysed windows against the in-band variance
    agree = [abs((d["linear_monte_carlo"]["rms_deflection_over_thickness_cv"]
                  / d["linear"]["rms_deflection_over_thickness"]) - 1) for d in (a, b)]
    quotes(page, r"control variate agree to (\d\.\d+) % and\n(\d\.\d+) %\.",
           100 * agree[0], 100 * agree[1])
    g = [d["gust_check"] for d in (a, b)]
    short = [1 - (x["sigma_measured_run_m_s"] / x["sigma_in_band_m_s"]) ** 2 for x in g]
    quotes(page, r"carry (\d+) % \(10 m/s\) and (\d+) % \(20 m/s\) less variance",
           100 * short[0], 100 * short[1])
    quotes(page, r"`sigma_measured_run_m_s` (\d\.\d+) and (\d\.\d+) against (\d\.\d+) m/s",
           g[0]["sigma_measured_run_m_s"], g[1]["sigma_measured_run_m_s"],
           g[0]["sigma_in_band_m_s"])
    for x in g:
        assert x["sigma_in_band_m_s"] == g[0]["sigma_in_band_m_s"]
    # "What the nonlinearity changes": the RMS ratios, the tangent's share of the drop,
    # the static deflection at 20 m/s, the peaks
    lin = [d["linear"]["rms_deflection_over_thickness"] for d in (a, b)]
    nl = [d["nonlinear"]["rms_deflection_over_thickness"] for d in (a, b)]
    tan = [d["tangent_linear"]["rms_deflection_over_thickness"] for d in (a, b)]
    assert 2.0 < lin[0] / nl[0] < 2.5  # "halves the tip RMS at 10 m/s"
    quotes(page, r"and divides it by about (\d)\s+at 20 m/s", lin[1] / nl[1])
    share = [(x - t) / (x - n) for x, t, n in zip(lin, tan, nl)]
    quotes(page, r"\(tangent PSD\): (\d+) % of it at 10 m/s and nearly all of it at 20 m/s",
           100 * share[0])
    assert share[1] > 0.95, share  # "nearly all of it"
    quotes(page, r"The peaks shrink more than the RMS \((\d\.\d) to (\d\.\d) `h`\)",
           a["linear_monte_carlo"]["peak_deflection_over_thickness"],
           a["nonlinear"]["peak_deflection_over_thickness"])
    # "Control variate": the linear correlation at the UAV scale and how much narrower the
    # interval is (the larger of the two columns)
    quotes(page, r"the correlation\nis (\d\.\d+) for the linear tip deflection",
           a["linear_monte_carlo"]["control_correlation"])
    lmc = [d["linear_monte_carlo"] for d in (a, b)]
    narrower = max((x["ci95"][1] - x["ci95"][0]) / (x["ci95_cv"][1] - x["ci95_cv"][0])
                   for x in lmc)
    quotes(page, r"its\ninterval is up to (\d+) times narrower", narrower)


@pytest.mark.slow
def test_design_gusts_record_length_statistics(default_model, turbulence_columns, quotes):
    # user guide, "Record length and statistics": at 10 m/s, the linear PSD's share of the
    # tip variance below 1 Hz, the scatter of one realization's mean square (seeds 0-63),
    # and the RMS interval of 16 (seeds 0-15) and 64 realizations (linear Monte Carlo)
    from aeroplate.analyses.random_response import monte_carlo
    from aeroplate.gusts.turbulence import turbulence_gust

    r = turbulence_columns[10.0]["response"]
    o = np.argsort(r.linear.frequency)
    f, p = r.linear.frequency[o], r.linear.tip_psd[o]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(f))])
    ms = r.linear_monte_carlo.mean_squares
    li = default_model.system("rom", rule=RULE, nonlinear=False)
    dt = li.blocks(10.0).dt
    gusts = [turbulence_gust("von-karman", 25.0, 0.772, i, 30.0, 10.0, dt,
                             chord_m=float(li.lattice.chord)) for i in range(16)]
    half = []
    for mc in (monte_carlo(li, 10.0, 1.0, gusts, 30.0), r.linear_monte_carlo):
        half.append((mc.ci95[1] - mc.ci95[0]) / 2 / mc.rms_deflection_over_thickness)
    quotes("design-gusts.md", r"1 Hz \((\d+) % of it in the linear PSD at 10 m/s",
           100 * np.interp(1.0, f, cum) / cum[-1])
    quotes("design-gusts.md", r"mean square scatters by\n(\d+) % \(the linear Monte Carlo at "
           r"10 m/s below, seeds 0-63\)\. Sixteen realizations \(seeds\n0-15\) bring its RMS "
           r"interval to \+-(\d\.\d) %, and 64 to \+-(\d\.\d) %",
           100 * ms.std(ddof=1) / ms.mean(), 100 * half[0], 100 * half[1])


@pytest.mark.slow
def test_design_gusts_unlumped_first_bin(default_model, monkeypatch, quotes):
    # "Time series": records synthesized without the lumped first bin (the band [0, df / 2]
    # left out) make the linear Monte Carlo of the UAV case (10 m/s, seeds 0-63) fall short
    # of the PSD integral in mean square, and the control variate detects it
    from scipy import stats

    import aeroplate.gusts.turbulence as turbulence
    from aeroplate.analyses.random_response import monte_carlo, psd_response

    li = default_model.system("rom", rule=RULE, nonlinear=False)
    psd = psd_response(li, 10.0, 1.0, "von-karman", 25.0, 0.772)
    real = turbulence.variance_below
    # synthesize asks for the band [0, 1.5 df]; without the lump its first bin is [df/2, 1.5 df]
    monkeypatch.setattr(turbulence, "variance_below",
                        lambda s, f, U, L, sig: real(s, f, U, L, sig) - real(s, f / 3, U, L, sig))
    dt = li.blocks(10.0).dt
    gusts = [turbulence.turbulence_gust("von-karman", 25.0, 0.772, i, 30.0, 10.0, dt,
                                        chord_m=float(li.lattice.chord)) for i in range(64)]
    mc = monte_carlo(li, 10.0, 1.0, gusts, 30.0)
    ms_psd = psd.rms_deflection_over_thickness ** 2
    ms_cv = mc.rms_deflection_over_thickness_cv ** 2
    lo, hi = (c ** 2 for c in mc.ci95_cv)
    sd = 0.5 * (hi - lo) / stats.t.ppf(0.975, 62)
    quotes("design-gusts.md", r"and the linear Monte Carlo falls (\d\.\d) % short in mean square, "
           r"which the\ncontrol variate below detects at (\d+) standard deviations",
           100 * (1 - ms_cv / ms_psd), (ms_psd - ms_cv) / sd)


@pytest.mark.slow
def test_design_gusts_other_seeds_window_variance(default_model, quotes):
    # "Results on the default case", the paragraph below the table: at 10 m/s, seeds 64-463,
    # the apex gust's mean square over each analysed window against the synthesized in-band
    # variance: the mean and its standard error
    from aeroplate.analyses.random_response import default_transient_s
    from aeroplate.gusts.turbulence import turbulence_gust

    system = default_model.system("rom", rule=RULE)
    dt = system.blocks(10.0).dt
    t = np.arange(int(round(default_transient_s(system) / dt)), int(round(30.0 / dt)) + 1) * dt
    ratios = []
    for seed in range(64, 464):
        g = turbulence_gust("von-karman", 25.0, 0.772, seed, 30.0, 10.0, dt,
                            chord_m=float(system.lattice.chord))
        ratios.append(np.mean(g.velocity(t, 10.0) ** 2) / g.series.expected_variance)
    r = np.asarray(ratios)
    quotes("design-gusts.md", r"at 10 m/s the (\d+) other seeds 64-463 give a window variance "
           r"of\n(\d\.\d+) \+- (\d\.\d+) times the in-band one", r.size, r.mean(),
           r.std(ddof=1) / math.sqrt(r.size))


# ----------------------------------------------------------------------- measurements.md

@pytest.mark.slow
def test_measurements_full_campaign_recovers_the_gust(tmp_path, quotes):
    # "The synthetic campaign", last paragraph: the full campaign correlated with the model
    # that generated it (truth_case); the largest identification errors of its runs
    import aeroplate
    from aeroplate.measured import correlate_campaign, synthesize_campaign
    from aeroplate.measured.synthesize import truth_case

    model = aeroplate.build(truth_case())
    manifest = synthesize_campaign(tmp_path / "c", quick=False, case=model)
    runs = correlate_campaign(manifest.parent, tmp_path / "r", case=model,
                              figures=False).to_dict()["runs"]
    amp = max(abs(e) for r in runs for e in r["gust_amplitude_errors"] if e is not None)
    phase = max(abs(e) for r in runs if r["kind"] == "harmonic"
                for e in r["gust_phase_errors_deg"])
    m = quotes("measurements.md", r"recovers the gust\nharmonics within (\d\.\d) % and "
               r"(\d\.\d) deg \(full campaign, (\d+) runs", 100 * amp, phase, len(runs))
    assert 100 * amp <= float(m.group(1)) and phase <= float(m.group(2))  # "within"


def test_measurements_synthetic_campaign_numbers(quotes):
    from aeroplate.measured import synthesize as syn

    page = "measurements.md"
    quick, full = syn.campaign_plan(True), syn.campaign_plan(False)

    def count(plan):
        sweeps = [r for r in plan if r["kind"] == "sweep"]
        return len(plan), len(sweeps), sweeps[0]["periods"]

    nq, sq, pq = count(quick)
    nf, _, pf = count(full)
    assert sq == 1  # "one sweep"
    # "The synthetic campaign", Runs: the sizes of the quick and the full campaign
    quotes(page, r"Quick: (\d+)\n  runs, one sweep of (\d+) periods; full: (\d+) runs, sweeps of "
           r"(\d+) periods\.", nq, pq, nf, pf)
    # Noise: N, the amplitude standard deviation, its share of the smallest second and
    # first harmonics of the full campaign, and the phase standard deviation
    n = int(syn.HARMONIC_RATE_HZ * syn.HARMONIC_RECORD_S)
    sd = syn.PROBE_NOISE_DEG * math.sqrt(2 / n)
    gen = syn.GustGenerator()
    harm = [r for r in full if r["kind"] == "harmonic"]
    a2 = min(float(gen.second_amplitude_deg(r["gust_frequency_hz"], r["speed_m_s"]))
             for r in harm)
    a1 = min(float(gen.first_amplitude_deg(r["gust_frequency_hz"], r["speed_m_s"]))
             for r in harm)
    quotes(page, r"at 2048 Hz \(N = (\d+)\) the amplitude standard deviation is "
           r"`0\.05 sqrt\(2 / 6144\)` = (\d\.\d+)\n  deg, (\d\.\d) % of the smallest second "
           r"harmonic \(about (\d\.\d+) deg\) and (\d\.\d+) % of the first; the\n  phase "
           r"standard deviation is below (\d\.\d) deg",
           n, sd, 100 * sd / a2, a2, 100 * sd / a1, None)
    assert math.degrees(sd / a2) < 0.2  # the phase's standard deviation, in the worst run
    # "Gust identification", least squares: the phase that the generator's frequency error
    # (its motor, within 0.3 %) turns over a 3 s record at 15 Hz
    quotes(page, r"a (\d\.\d) % error left uncorrected\n  would turn the phase by (\d+) deg over "
           r"a (\d) s record at 15 Hz", 100 * syn.FREQUENCY_ERROR,
           360 * syn.FREQUENCY_ERROR * 15.0 * syn.HARMONIC_RECORD_S, syn.HARMONIC_RECORD_S)
    # cli.md, `measured synthesize --quick`: the same two counts
    quotes("cli.md", r"\| `--quick` \| (\d+) runs and one short sweep instead of (\d+) runs \|",
           nq, nf)


def test_measurements_acceleration_high_pass(quotes):
    # "The campaign format", channels: the high-pass of an integrated acceleration, as
    # integrate_acceleration designs it (run forward and back: the gain squared) at the
    # harmonic runs' tenth of the gust frequency and the sweeps' 0.5 Hz
    from scipy.signal import butter, sosfreqz

    from aeroplate.measured.campaign import _high_pass_hz

    def gain(fc, f, fs=2048.0):
        sos = butter(2, fc / (0.5 * fs), btype="highpass", output="sos")
        return float(abs(sosfreqz(sos, worN=[f], fs=fs)[1][0]) ** 2)

    f = 15.0
    harmonic = gain(_high_pass_hz({"kind": "harmonic", "gust_frequency_hz": f}), f)
    sweep = gain(_high_pass_hz({"kind": "sweep"}), 2.0)
    quotes("measurements.md", r"harmonic runs: amplitude 1 - (\de-\d) at the gust frequency",
           1 - harmonic)
    quotes("measurements.md", r"at (\d\.\d) Hz \(sweeps: (\d\.\d) % at 2 Hz\)",
           _high_pass_hz({"kind": "sweep"}), 100 * (1 - sweep))


# ----------------------------------------------------------------------------- sweeps.md

def test_sweeps_example_spec_and_messages(capsys, quotes):
    from aeroplate.errors import CaseError
    from aeroplate.sweeps import load_spec
    from aeroplate.sweeps.spec import axis_coordinate

    page = "sweeps.md"
    assert main(["--quiet", "sweep", "--example"]) == 0
    example = capsys.readouterr().out
    spec = load_spec(example)
    # the line the command prints without --json, after the options of run_sweep
    quotes(page, r"`(\d+) of (\d+) points done, 0 failed, in example\.zarr`",
           spec.n_points, spec.n_points)
    # Validation: a range axis gives its points as written
    spec = load_spec('analysis = "static"\n[axes]\nU = [10.0]\nalpha0_deg = "0:1:0.1"\n')
    alpha = axis_coordinate(next(a for a in spec.axes if a.name == "alpha0_deg"))
    quotes(page, r'`"0:1:0\.1"` gives (\d\.\d), not (\d\.\d+), so', alpha[3], 0.1 * 3)
    assert repr(float(alpha[3])) == "0.3" and repr(0.1 * 3) == "0.30000000000000004"
    # Validation: the three example messages, as the code words them now
    bad = ['analysis = "static"\n[axes]\nU = [10.0]\n"modes.n_inplane" = [10, -1]\n',
           'analysis = "static"\n[axes]\nU = [10.0, 200.0]\n',
           'analysis = "static"\n[axes]\nU = [10.0]\n[settings]\nduration = 2.0\n']
    for text in bad:
        with pytest.raises(CaseError) as info:
            load_spec(text)
        # the page shortens a message's closing parenthesis of reasons to "(...)"
        message = re.sub(r" \(.*\)$", " (...)", str(info.value)) if "modes." in text \
            else str(info.value)
        quotes(page, "^" + re.escape(message) + "$")


def test_sweeps_failed_point_message(default_model, quotes):
    # "Failures and progress": the error recorded for a static point of the default case at
    # U = 60 m/s (its message begins as the page shows it)
    from aeroplate.errors import ConvergenceError

    with pytest.raises(ConvergenceError) as info:
        default_model.static(60.0, 0.0)
    head = f"ConvergenceError: {info.value}".split(" unstable")[0] + " unstable"
    quotes("sweeps.md", r"`\"" + r"\s+".join(map(re.escape, head.split())) + r" \.\.\.\"`")


# -------------------------------------------------------------------------------- cli.md

def test_cli_flutter_default_case_onsets(default_model, capsys, quotes):
    d = _cli(capsys, "flutter", "--alpha0-deg", "0")
    p = d["points"][0]
    by_mode = {tuple(b["dominant_modes"]): b for b in p["boundaries"] if b["kind"] == "onset"}
    first = p["first_physical_onset"]
    artifacts = {tuple(b["dominant_modes"]): b for b in p["branches"] if b["artifact"]}
    assert {(7,), (8,)} <= set(artifacts)
    # "aeroplate flutter", second paragraph: the mode-7 onset beside the mode-8 artifact
    quotes("cli.md", r"the mode-7 onset at (\d+\.\d+) m/s beside the mode-8\nartifact at "
           r"(\d+\.\d+) m/s", by_mode[(7,)]["speed_m_s"], by_mode[(8,)]["speed_m_s"])
    # third paragraph: the artifact and the first physical onset
    quotes("cli.md", r"mode-8 artifact at (\d+\.\d) m/s is named as such and the modes 1-3 "
           r"onset at (\d+\.\d) m/s is the first\nphysical one", by_mode[(8,)]["speed_m_s"],
           first["speed_m_s"])
    # "aeroplate lco", the paragraph after the examples: the same two onsets
    quotes("cli.md", r"\(the mode-8\nartifact from (\d+\.\d) m/s and the modes 1-3 branch from "
           r"(\d+\.\d) m/s\)", by_mode[(8,)]["speed_m_s"], first["speed_m_s"])
    assert by_mode[(2,)]["branch"] == "modes 1-3"
    # "Keys shared by the coupled analyses": the `aero` label of the default case, and the
    # full-order lattice's
    quotes("cli.md", r'`"ROM, R_a = (\d+) aerodynamic modes, rule \'slowest\'"`',
           int(re.search(r"R_a = (\d+)", d["aero"]).group(1)))
    assert d["aero"] == "ROM, R_a = 9 aerodynamic modes, rule 'slowest'"
    full = default_model.system("full").aero.describe()
    quotes("cli.md", r'`"full-order lattice \((\d+) vortices\)"`',
           int(re.search(r"\((\d+) vortices\)", full).group(1)))


def test_cli_flutter_scan_above_the_onsets(default_model, capsys, quotes):
    d = _cli(capsys, "flutter", "--alpha0-deg", "0", "--speeds", "21:23:1")
    p = d["points"][0]
    assert p["first_physical_onset"] is None and not p["boundaries"]
    u = p["unstable_at_lowest_speed"]
    # "aeroplate flutter", fourth paragraph: the lowest speed, the branches unstable there
    # (their lead modes), the most unstable |z| and its frequency
    m = quotes("cli.md", r'"UNSTABLE at the lowest speed (\d+) m/s already"\nwith the (\w+) '
               r"branches unstable there \(modes (\d+), (\d+) and (\d+); the most unstable "
               r"\|z\| = (\d\.\d+) at\n(\d+\.\d) Hz\)", u[0]["speed_m_s"], None,
               *[b["dominant_modes"][0] for b in u], u[0]["abs_eigenvalue"],
               u[0]["frequency_hz"])
    assert {"two": 2, "three": 3, "four": 4}[m.group(2)] == len(u)
    assert main(["--quiet", "flutter", "--alpha0-deg", "0", "--speeds", "21:23:1"]) == 0
    table = capsys.readouterr().out
    assert table.count("< 21.00") == len(u) and table.count("not judged") == len(u)


def test_cli_lattice_counts_and_nyquist(default_model, quotes):
    system = default_model.system("rom")
    layout = system.lattice.layout
    # "aeroplate aero", JSON keys: the lattice size on the reference grid
    quotes("cli.md", r"lattice size \((\d+) and (\d+) on the reference grid\)", layout.n_wing,
           layout.n_wake)
    # "aeroplate simulate", --gust-frequency: the Nyquist frequency of the step at 20 m/s
    quotes("cli.md", r"`1 / \(2 dt\)`, (\d+) Hz at 20 m/s on the reference grid",
           0.5 / system.blocks(20.0).dt)


def test_cli_lco_default_case_runs_away(default_model, capsys, quotes):
    d = _cli(capsys, "lco", "--speed", "38", "--alpha0-deg", "0", "--duration", "4", code=1)
    assert d["status"] == "stopped" and d["lco_rms_over_thickness"] is None
    # "aeroplate lco", the paragraph after the examples: where the march fails
    m = quotes("cli.md", r"until Newton's method\nfails, at t = (\d\.\d)-(\d\.\d) s", None, None)
    assert float(m.group(1)) <= d["simulated_s"] <= float(m.group(2)), d["simulated_s"]
    # ... how it grows before (past 1 h within 2 s, then tens of h): the same run from Python
    run = default_model.lco(38.0, 0.0, duration=4.0).march
    dev = np.abs(run.tip_deflection - run.static.tip_deflection) / run.thickness
    m = quotes("cli.md", r"the response grows past (\d) `h`\nwithin (\d) s, then runs away "
               r"\(tens of `h`", None, None)
    assert run.time[np.argmax(dev > float(m.group(1)))] < float(m.group(2))
    assert 10 < dev.max() < 100, dev.max()
    # ... and the least-damped branch of the linearization at 38 m/s
    lin = d["linearization"]
    quotes("cli.md", r"\(here modes (\d), (\d) at (\d+\.\d) Hz, growing at (\d+) /s\)",
           *lin["dominant_modes"], lin["frequency_hz"], lin["growth_rate_per_s"])


def test_cli_lco_study_configuration(study_model, capsys, quotes):
    d = _cli(capsys, "lco", "--speed", "41", "--alpha0-deg", "0", "--duration", "4",
             "--case", STUDY)
    fl = _cli(capsys, "flutter", "--alpha0-deg", "0", "--case", STUDY)
    onset = fl["points"][0]["first_physical_onset"]
    assert d["status"] == "settled"
    # "aeroplate lco", end of the paragraph after the examples: the study configuration's
    # onset and the limit cycle at 41 m/s
    quotes("cli.md", r"study configuration \(onset (\d+\.\d) m/s\), settles on a limit cycle of "
           r"(\d\.\d+) `h` at (\d+) Hz", onset["speed_m_s"], d["lco_rms_over_thickness"],
           d["frequency_hz"])


@pytest.mark.slow
def test_cli_flutter_converge_study_configuration(study_model, capsys, quotes):
    import aeroplate

    d = _cli(capsys, "flutter", "--alpha0-deg", "0", "--converge", "--case", STUDY)
    c = next(x for x in d["points"][0]["converged"] if x["branch"] == "modes 1-3")
    grids = {g["km"]: g["speed_m_s"] for g in c["grids"]}
    # the lattice of km = 40 of the same case (kn and kmm refined alike, as --converge does)
    from aeroplate.analyses.convergence import grid_sequence

    (km40,) = grid_sequence(aeroplate.Case.from_toml(STUDY), (40 / 15,))
    fine = aeroplate.build(km40)
    on40 = fine.flutter(alpha0_deg=[0.0], speeds="5:45:0.5").branches[0].first_physical_onset
    # "aeroplate flutter", the paragraph after the examples
    quotes("cli.md", r"the modes 1-3 onset at `alpha0 = 0` is (\d+\.\d+),\n(\d+\.\d+) and "
           r"(\d+\.\d+) m/s on `km` = 15, 20, 30, and its grid limit (\d+\.\d+) \+- (\d\.\d+) "
           r"m/s, (\d+\.\d) Hz\n\(observed order (\d\.\d+)\); the lattice of `km = 40` puts it "
           r"at (\d+\.\d+) m/s", grids[15], grids[20], grids[30], c["speed_m_s"],
           c["uncertainty_m_s"], c["frequency_hz"], c["observed_order"], on40["speed_m_s"])
    assert abs(on40["speed_m_s"] - c["speed_m_s"]) <= c["uncertainty_m_s"]  # "inside"


def _generated_block(page: str, name: str) -> str:
    """The text of the ``<!-- generated: NAME -->`` block of docs/PAGE (written from a run
    by docs/_hooks/generated.py, and checked against the run by test_generated_pages.py)."""
    text = (ROOT / "docs" / page).read_text()
    m = re.search(rf"<!-- generated: {name} -->\n(.*?)<!-- /generated -->", text, flags=re.S)
    assert m, (page, name)
    return m.group(1)


def test_numbers_quoted_from_generated_tables(quotes):
    # cli.md, "--aero": the ROM rule "slowest" puts the modes 1-3 onset "about 40 % low",
    # the R_a = 9 cell of limits.md's rom-error-table
    table = _generated_block("limits.md", "rom-error-table")
    header = re.search(r"^\| `R_a` \|(.*)\|$", table, flags=re.M).group(1).split("|")
    sizes = [int(c) for c in header]

    def row(rule):
        cells = re.search(rf"^\| `\"{rule}\"` \|(.*)\|$", table, flags=re.M).group(1)
        return dict(zip(sizes, (c.strip() for c in cells.split("|"))))

    slowest = float(row("slowest")[9].rstrip(" %"))
    quotes("cli.md", r"which puts the modes 1-3 flutter onset about (\d+) % low", -slowest)
    # reproducibility.md, "The participation ROM rule": the Haswell row is the generated one
    # (the row itself is set by round-off, so test_generated_pages.py leaves it out)
    part = row("participation")
    num = r"(-?\d+\.\d)"
    m = quotes("reproducibility.md", r"has its first-onset error against the full order "
               r"\(docs/limits\.md, section 4\) of (\w+),\n(\w+), " + ", ".join([num] * 4)
               + r" % at R_a = 3, 5, 9, 15, 30, 60 with OpenBLAS's Haswell",
               None, None, *[float(part[n].rstrip(" %")) for n in (9, 15, 30, 60)])
    assert [m.group(1), m.group(2)] == [part[3], part[5]] == ["missing", "missing"]
    # ... and the model-choice study's participation row at 5 m/s (model-choices.md)
    study = _generated_block("model-choices.md", "model-choices-study-boundaries")
    cell = re.search(r"^\| rom_participation \| (\d+) branches unstable at (\d+) m/s \(onset "
                     r"below the scan; the most unstable (\d+\.\d) Hz", study, flags=re.M)
    quotes("reproducibility.md", r"it leaves (\d+) branches unstable at (\d+) m/s \(the most "
           r"unstable at\n(\d+\.\d) Hz\) with Haswell", *[float(g) for g in cell.groups()])


# ---------------------------------------------- cli.md and reproducibility.md: two kernels

KERNEL_RUNS = r'''
import json
import numpy as np
import aeroplate
from aeroplate.gusts import Harmonic
from aeroplate.studies import frequency_response
m = aeroplate.build(aeroplate.Case.default())
out = {}
r = frequency_response(m.system("rom"), 20.0, 1.0, np.arange(2.0, 30.01, 0.5), "down",
                       amplitude_deg=0.75)
f, rms = list(r.frequency), list(r.rms_deflection_over_thickness)
k = f.index(r.stopped_hz)  # the runs in the order stepped
out["down20"] = [r.peak_frequency_hz, r.peak_rms_over_thickness, r.stopped_hz, f[k - 1],
                 float(rms[k - 1])]
r = frequency_response(m.system("rom"), 10.0, 1.0, np.arange(5.0, 20.01, 0.25), "up",
                       amplitude_deg=0.75)
out["up10"] = [r.peak_frequency_hz, r.peak_rms_over_thickness]
out["static"] = m.static(20.0, 1.0).tip_deflection_over_thickness
on = m.flutter(alpha0_deg=[0.0], speeds="5:45:0.5").branches[0].first_physical_onset
out["onset"] = [on["speed_m_s"], on["frequency_hz"]]
r = frequency_response(m.system("rom"), 20.0, 1.0, [11.5, 12.0, 12.5], "up")
out["short"] = r.peak_rms_over_thickness
out["sim"] = m.simulate(20.0, 1.0, Harmonic(frequency=10.0), 3.0).tip.rms_deflection_over_thickness
out["lco38"] = m.lco(38.0, 0.0, duration=4.0).simulated_s
print(json.dumps(out))
'''


def _avx512() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return "avx512f" in next(line for line in f if line.startswith("flags")).split()
    except (OSError, StopIteration):
        return False


@pytest.fixture(scope="module")
def kernel_runs(tmp_path_factory):
    """The runs of KERNEL_RUNS under OpenBLAS's Haswell and SkylakeX kernels, each kernel
    building its model (a cold cache of its own)."""
    out = {}
    for kernel in ("Haswell", "SkylakeX"):
        env = dict(os.environ, OPENBLAS_CORETYPE=kernel, OPENBLAS_NUM_THREADS="1",
                   OMP_NUM_THREADS="1",
                   AEROPLATE_CACHE_DIR=str(tmp_path_factory.mktemp(f"cache-{kernel}")))
        done = subprocess.run([sys.executable, "-c", KERNEL_RUNS], env=env, capture_output=True,
                              text=True, timeout=1800)
        assert done.returncode == 0, done.stderr[-3000:]
        out[kernel] = json.loads(done.stdout.splitlines()[-1])
    return out


@pytest.mark.slow
@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64") or not _avx512(),
                    reason="needs an x86-64 CPU with AVX-512 (the SkylakeX kernel)")
def test_kernel_dependent_steppings(kernel_runs, default_model, quotes):
    from aeroplate.analyses.diagnosis import least_damped_branch

    h, s = kernel_runs["Haswell"]["down20"], kernel_runs["SkylakeX"]["down20"]
    lin = least_damped_branch(default_model.system("rom"), 20.0, 1.0).to_dict()
    # cli.md, end of "aeroplate frequency-response": where the README's 20 m/s stepping
    # stops under each kernel, the artifact's frequency and growth, the settled peak
    m = quotes("cli.md", r"On the default case the example above stops below (\d) Hz", None)
    assert max(h[2], s[2]) < float(m.group(1)), (h, s)
    quotes("cli.md", r"20 m/s \((\d+\.\d) Hz, growing at (\d\.\d) /s, not resolved",
           lin["frequency_hz"], lin["growth_rate_per_s"])
    m = quotes("cli.md", r"\((\d\.\d) Hz with\nOpenBLAS's Haswell kernel, (\d\.\d) Hz with "
               r"SkylakeX, each kernel building its model\)\. The\nsettled peak does not: "
               r"(\d\.\d+) `h` at (\d+) Hz with both", h[2], s[2], h[1], h[0])
    assert s[0] == h[0] and quotes.same(m.group(3), s[1]), (h, s)  # "with both"
    # reproducibility.md, "What cannot agree": the same stops, the artifact, the last run
    # before each stop (which did not settle)
    page = "reproducibility.md"
    quotes(page, r"stops at (\d\.\d) Hz with OpenBLAS's\n  Haswell kernel and at (\d\.\d) Hz "
           r"with SkylakeX \(the mode-8 artifact, (\d+\.\d) Hz, growing at\n  (\d\.\d) /s\)",
           h[2], s[2], lin["frequency_hz"], lin["growth_rate_per_s"])
    quotes(page, r"Its last run before the stop, which did not settle, has an RMS of "
           r"(\d\.\d+) `h` at\n  (\d\.\d) Hz with Haswell and (\d\.\d+) `h` at (\d\.\d) Hz "
           r"with SkylakeX", h[4], h[3], s[4], s[3])
    # "What cannot agree", second item: the lco run's stop under both kernels
    m = quotes(page, r"`lco --speed 38 --alpha0-deg 0` stops between (\d\.\d) and (\d\.\d) s "
               r"\((\d\.\d+) s with\n  Haswell, (\d\.\d+) s with SkylakeX\)", None, None,
               kernel_runs["Haswell"]["lco38"], kernel_runs["SkylakeX"]["lco38"])
    for k in kernel_runs.values():
        assert float(m.group(1)) <= k["lco38"] <= float(m.group(2)), k["lco38"]
    # "Within a tolerance", second row: the settled peaks of the two long steppings
    hu, su = kernel_runs["Haswell"]["up10"], kernel_runs["SkylakeX"]["up10"]
    assert su[0] == hu[0]
    quotes(page, r"\| the same frequency \((\d+) Hz; (\d+\.\d+) Hz\); RMS "
           r"(\d\.\d+) against (\d\.\d+) `h` \((\d\.\d+) %\)", h[0], hu[0], h[1], s[1],
           100 * abs(s[1] / h[1] - 1))
    # "Within a tolerance", first row: the largest relative difference of the settled results
    diffs = []
    for key in ("static", "onset", "short", "sim"):
        a, b = np.atleast_1d(kernel_runs["Haswell"][key]), np.atleast_1d(
            kernel_runs["SkylakeX"][key])
        diffs.append(float(np.max(abs(b / a - 1))))
    m = quotes(page, r"each kernel building its model \| at most (\de-\d+) "
               r"relative \(Haswell against SkylakeX\)", max(diffs))
    assert max(diffs) < 1e-8, diffs


# ----------------------------------------------------------------------- architecture.md

def test_architecture_counts_the_to_dict_methods(quotes):
    # architecture.md, "One dictionary per result": the hand-written `to_dict` methods,
    # counted as `def to_dict` definitions in the package's source
    count = sum(len(re.findall(r"^\s*def to_dict\b", p.read_text(encoding="utf-8"), re.M))
                for p in (ROOT / "src" / "aeroplate").rglob("*.py"))
    m = quotes("architecture.md", r"The `to_dict` methods \((\d+) in `src/aeroplate`, nearly "
                                  r"all\n  on results\)", count)
    assert int(m[1]) == count, (m[1], count)  # a count: exact, not to one unit
