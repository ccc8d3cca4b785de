"""Harmonic balance (HB) of the coupled discrete-time aeroelastic system.

The time march (:mod:`aeroplate.aeroelastic`) advances, with dt = dx / U,

    H q' + F_N(q') / 2 = Rq q + Rv v + Ra a - F_N(q) / 2 + Qn w_e' + Qc w_e,
    v' = 2 / dt (q' - q) - v,
    a' = Pa a + Gn w' + Gc w,   w = Ev v + Eq q + w_e,   w_e = w_alpha + w_gust,

primes at t + dt.  A periodic response of angular frequency omega, sampled at the
steps, is q_j = q(t_j) with q(t) = sum_k Q_k exp(i k omega t), the same for v, a
and F_N(q(t)).  Shifting by one step multiplies harmonic k by
z_k = exp(i k omega dt), so every linear relation holds harmonic by harmonic and
v and a are eliminated exactly:

    V_k = D_k Q_k,            D_k = (2 / dt) (z_k - 1) / (z_k + 1),
    A_k = (z_k I - Pa)^-1 (z_k Gn + Gc) (Ev V_k + Eq Q_k + W_k),

which leaves for the structural harmonics (c_k = (z_k + 1) / 2)

    L_k Q_k + N_k = B_k W_k,
    L_k = [z_k H - Rq - Rv D_k - Ra T_k (Ev D_k + Eq)] / c_k,
    B_k = [Ra T_k + z_k Qn + Qc] / c_k,     T_k = (z_k I - Pa)^-1 (z_k Gn + Gc),

with N_k the harmonics of F_N(q(t)), found by alternating frequency/time (AFT):
q(t) on a uniform grid of M points over one period (M >= 4 H + 2, so the cubic
folds no alias onto the kept harmonics), F_N there, back by the discrete Fourier
transform.  The period need not be a whole number of time steps.  At k = 0,
L_0 = K - Kaero and B_0 W_0 = Qalpha alpha0: the zeroth harmonic is the static
equilibrium problem, so a mean deflection (alpha0 != 0) comes out with the
oscillation.  The linear part is exact (no truncation): with F_N off, HB is the
transfer function of the linearized step.

Unknowns are real: X = [Q_0; a_1; b_1; ...; a_H; b_H] with
q(t) = Q_0 + sum_k (a_k cos k omega t + b_k sin k omega t), i.e. 2 Q_k = a_k - i b_k.

Gust: a frozen convected gust seen at collocation point x delayed by x / U;
``Harmonic`` (amplitude A): w_gust = -A sin(omega (t - x / U)); ``TwoHarmonic``
adds -A2 sin(2 omega (t - x / U) + phi12) (:mod:`aeroplate.gusts`).

Number of harmonics: H is raised from 5 in steps of two until, at the largest
response of the curve (tip RMS), (i) the tip RMS changes by less
than ``rms_tol`` (0.1 %) from H to H + 2 and (ii) the two highest harmonics
carry less than ``energy_tol`` (1e-4) of the energy of the tip-deflection signal,
sum_k>=1 |tip . Q_k|^2 (H = 3 never passed in the cases of docs/harmonic-balance.md).
Steps of two because at alpha0 = 0 the cubic plate is symmetric and the even
harmonics vanish: the highest kept harmonic alone may be empty while the next odd
one is not.  The curve is computed with H = 5, checked at its peak, and computed
once more if the check raised H.

Autonomous LCO: no gust, omega unknown, closed by the phase condition that the
sine part of the first harmonic of the tip deflection vanishes.

The package: :mod:`.operators` (the linear part, AFT, the gust's harmonics),
:mod:`.problems` (residuals, Jacobians and their Newton solves), :mod:`.results` (typed
results), :mod:`.curves` (forced curves by continuation, with their harmonic count and
stability), :mod:`.lco` (the autonomous LCO branch); the continuation itself is
:mod:`aeroplate.analyses.continuation`, the stability :mod:`aeroplate.analyses.floquet`.
"""

from __future__ import annotations

from .curves import (DEFAULT_SETTINGS, _tip, frequency_response_hb,  # noqa: F401
                     frequency_responses_hb)
from .lco import lco_branch_hb, neimark_sacker_point, periodic_state
from .operators import (DiscreteOperators, GustHarmonics, HarmonicBasis, discrete_operators,
                        gust_harmonics, harmonic_basis)
from .problems import (ForcedProblem, LcoProblem, forced_problem, harmonic_energy,
                       lco_problem, newton, resize, solve_forced, solve_lco,  # noqa: F401
                       tip_statistics)
from .results import HarmonicConvergence, LcoBranch, PeriodicCurve

__all__ = [
    "DEFAULT_SETTINGS", "frequency_response_hb", "frequency_responses_hb", "lco_branch_hb", "PeriodicCurve",
    "LcoBranch", "HarmonicConvergence", "neimark_sacker_point", "periodic_state",
    "DiscreteOperators", "discrete_operators", "HarmonicBasis", "harmonic_basis",
    "ForcedProblem", "forced_problem", "LcoProblem", "lco_problem", "GustHarmonics",
    "gust_harmonics", "solve_forced", "solve_lco", "tip_statistics", "harmonic_energy",
]
