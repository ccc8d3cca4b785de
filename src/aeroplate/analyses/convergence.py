"""A converged flutter speed with its error bar: the scan on a sequence of lattices.

The lattice's grid error moves every flutter boundary (docs/limits.md section 3), so a
boundary on one grid is not yet a number to quote.  :func:`converged_boundaries` repeats
the branch scan on the case's lattice and on lattices ``GRID_FACTORS`` times as fine
(chordwise and spanwise elements and the wake rows scaled alike, so that the wake's length
in chords stays the same), follows each physical onset of the case's grid across the others
(the same branch family, kind and frequency within 15 %), and extrapolates its speed and
frequency to the grid limit by Richardson's method for grids refined by unequal ratios
(Celik et al., "Procedure for estimation and reporting of uncertainty due to
discretization in CFD applications", J. Fluids Eng. 130, 078001, 2008, equations 1-5).
The uncertainty is the grid convergence index of the finest grid (Roache: a safety factor
of 1.25 on three grids) in m/s.  A sequence whose differences do not shrink monotonically,
or whose observed order lies outside [0.5, 6], is not in its asymptotic range: the finest
grid's value is given with an uncertainty of three times its last difference (Roache's
factor for too few grids) and a verdict that says so.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..runtime import blas_limited

__all__ = ["GRID_FACTORS", "ConvergedBoundary", "grid_sequence", "richardson_unequal",
           "converged_boundaries"]

#: Refinement factors of the lattice sequence (the case's km, 4/3 km, 2 km: 15, 20, 30 on
#: the reference grid).
GRID_FACTORS = (1.0, 4.0 / 3.0, 2.0)
#: Observed orders of accuracy accepted as asymptotic (the lattice converges at about first
#: to second order in its elements, docs/verification.md).
ORDER_RANGE = (0.5, 6.0)


def grid_sequence(case, factors=GRID_FACTORS) -> list:
    """The case on each lattice of the sequence: km, kn and the wake rows scaled by each
    factor (rounded), the wake's length in chords kept."""
    lat = case.lattice
    out = []
    for f in factors:
        out.append(dataclasses.replace(case, lattice=dataclasses.replace(
            lat, chordwise_elements=int(round(f * lat.chordwise_elements)),
            spanwise_elements=int(round(f * lat.spanwise_elements)),
            total_rows=int(round(f * lat.total_rows)))))
    return out


def richardson_unequal(h, values):
    """(limit, observed order, GCI of the finest grid, asymptotic, verdict) from three
    grids of sizes ``h`` (any order; refined by unequal ratios) and their values.

    Celik et al. (2008): with h1 < h2 < h3, e21 = phi2 - phi1, e32 = phi3 - phi2,
    r21 = h2 / h1, r32 = h3 / h2, the order p solves
    p = |ln |e32 / e21| + q(p)| / ln r21, q(p) = ln((r21^p - s) / (r32^p - s)),
    s = sign(e32 / e21); phi_ext = (r21^p phi1 - phi2) / (r21^p - 1) and
    GCI = 1.25 |e21 / phi1| / (r21^p - 1) (relative).

    >>> h = [1 / 30, 1 / 20, 1 / 15]
    >>> lim, p, gci, ok, _ = richardson_unequal(h, [40 + 80 * x**2 for x in h])
    >>> round(lim, 6), round(p, 6), ok
    (40.0, 2.0, True)
    """
    order = np.argsort(h)
    h1, h2, h3 = (float(h[i]) for i in order)
    f1, f2, f3 = (float(values[i]) for i in order)
    e21, e32 = f2 - f1, f3 - f2
    r21, r32 = h2 / h1, h3 / h2
    if e21 == 0.0 or e32 == 0.0:
        same = e21 == 0.0 and e32 == 0.0
        return f1, math.nan, 0.0 if same else math.nan, same, (
            "the three grids agree exactly" if same else "two grids agree, the third not: "
            "no order can be observed")
    s = math.copysign(1.0, e32 / e21)
    p = 1.0
    for _ in range(200):
        q = math.log(abs((r21**p - s) / (r32**p - s))) if (r32**p - s) != 0 else 0.0
        p_new = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
        if abs(p_new - p) < 1e-12:
            p = p_new
            break
        p = p_new
    limit = (r21**p * f1 - f2) / (r21**p - 1.0)
    gci = 1.25 * abs(e21 / f1) / (r21**p - 1.0)
    if s < 0:
        return f1, p, math.nan, False, (
            f"oscillatory convergence (the grid differences {e32:+.3g}, {e21:+.3g} change "
            f"sign): not in the asymptotic range")
    if not ORDER_RANGE[0] <= p <= ORDER_RANGE[1]:
        return f1, p, math.nan, False, (
            f"observed order {p:.2f} outside [{ORDER_RANGE[0]:g}, {ORDER_RANGE[1]:g}]: not in "
            f"the asymptotic range")
    return limit, p, gci, True, f"monotone, observed order {p:.2f}"


@dataclass(frozen=True)
class ConvergedBoundary:
    """A physical flutter boundary extrapolated to the grid limit.

    Attributes
    ----------
    branch : the branch family ("modes 1-3", "modes 4-6", "modes 7+")
    kind : "onset" (or "recovery")
    dominant_modes : natural modes (1-based) leading it on the case's grid
    speed_m_s, frequency_hz : the extrapolated speed (m/s) and frequency (Hz); the finest
        grid's when the sequence is not asymptotic
    uncertainty_m_s : the grid convergence index of the speed, in m/s (Roache's safety
        factors: 1.25 on an asymptotic sequence, 3 on the last difference otherwise)
    observed_order : the observed order of the speed's convergence (NaN when none)
    asymptotic : whether the sequence is in its asymptotic range
    verdict : one sentence: how the sequence converges, or why it is not asymptotic
    grids : ((km, speed m/s, frequency Hz), ...) coarse to fine; a grid where the
        boundary was not found has speed None
    """

    branch: str
    kind: str
    dominant_modes: tuple[int, ...]
    speed_m_s: float | None
    frequency_hz: float | None
    uncertainty_m_s: float | None
    observed_order: float | None
    asymptotic: bool
    verdict: str
    grids: tuple[tuple[int, float | None, float | None], ...]

    def to_dict(self) -> dict:
        def num(v):
            return None if v is None or not math.isfinite(v) else float(v)
        return {"branch": self.branch, "kind": self.kind,
                "dominant_modes": list(self.dominant_modes),
                "speed_m_s": num(self.speed_m_s), "frequency_hz": num(self.frequency_hz),
                "uncertainty_m_s": num(self.uncertainty_m_s),
                "observed_order": num(self.observed_order), "asymptotic": self.asymptotic,
                "verdict": self.verdict,
                "grids": [{"km": km, "speed_m_s": num(u), "frequency_hz": num(f)}
                          for km, u, f in self.grids]}


def _physical_onsets(tracked):
    """(Boundary, verdict) of every onset of a classified branch scan judged physical."""
    from .flutter import Boundary, _branch
    out = []
    for b in tracked.branches:
        for c, artifact in zip(b.onsets, b.onset_artifact):
            if not artifact:
                out.append(Boundary(alpha0_deg=float(tracked.alpha0_deg), speed=float(c.speed),
                                    frequency_hz=float(c.frequency_hz), kind="onset",
                                    dominant_modes=tuple(c.dominant_modes),
                                    participation=np.asarray(c.participation),
                                    branch=_branch(c.dominant_modes),
                                    dominant_modes_resolved=bool(all(w < 1 for w in c.omega_dt))))
    return sorted(out, key=lambda x: x.speed)


def _match(boundary, candidates):
    from .flutter import _same
    match = [f for f in candidates if f.kind == boundary.kind and f.branch == boundary.branch
             and _same(f.frequency_hz, boundary.frequency_hz)]
    return min(match, key=lambda x: abs(x.speed - boundary.speed)) if match else None


def _extrapolated(b, found, kms):
    speeds = [None if f is None else f.speed for f in found]
    freqs = [None if f is None else f.frequency_hz for f in found]
    grids = tuple((km, u, fr) for km, u, fr in zip(kms, speeds, freqs))
    if any(u is None for u in speeds):
        lost = [km for km, u in zip(kms, speeds) if u is None]
        return dataclasses.replace(_blank(b, grids), verdict=(
            f"not found on the lattice(s) km = {', '.join(map(str, lost))}: no extrapolation "
            f"(the boundary moves or vanishes with the grid: treat it as not converged)"))
    h = [1.0 / km for km in kms]
    speed, p, gci, ok, verdict = richardson_unequal(h, speeds)
    freq, _, _, _, _ = richardson_unequal(h, freqs)
    fine = int(np.argmax(kms))
    if ok:
        uncertainty = gci * abs(speed if speed else speeds[fine])
    else:
        medium = int(np.argsort(kms)[-2])
        uncertainty = 3.0 * abs(speeds[fine] - speeds[medium])
        speed, freq = speeds[fine], freqs[fine]
        verdict += "; the finest grid's value, +- 3 x its last difference"
    return ConvergedBoundary(b.branch, b.kind, tuple(b.dominant_modes), float(speed),
                             float(freq), float(uncertainty), float(p), bool(ok), verdict,
                             grids)


def _blank(b, grids) -> ConvergedBoundary:
    return ConvergedBoundary(b.branch, b.kind, tuple(b.dominant_modes), None, None, None,
                             None, False, "", grids)


@blas_limited
def converged_boundaries(model, alpha0_deg, speeds, aero: str, build, tracked=None,
                         factors=GRID_FACTORS, progress=None):
    """The physical boundaries at each alpha0 (deg) over ``speeds`` (m/s), extrapolated to
    the grid limit: one tuple of :class:`ConvergedBoundary` per alpha0.

    ``model`` is the case's built model, ``aero`` "rom" or "full"; ``build(case) -> Model``
    builds the finer lattices (:meth:`aeroplate.Model.flutter` passes its memoized
    :func:`aeroplate.model.variant_model`); ``tracked`` the case grid's classified branch
    scans, if already computed (one per alpha0).
    """
    from .branches import track_branches
    from .flutter import boundaries_of_branches
    alphas = [float(a) for a in np.atleast_1d(alpha0_deg)]
    U = np.asarray(speeds, dtype=float)
    cases = grid_sequence(model.case, factors)
    kms = [c.lattice.chordwise_elements for c in cases]
    base = model.system(aero)
    if tracked is None:
        tracked = [track_branches(base, a, U, build=build) for a in alphas]
    finer = [build(c).system(aero) for c in cases[1:]]
    out = []
    for i, (a, scan) in enumerate(zip(alphas, tracked)):
        if progress is not None:
            progress(i, len(alphas), f"converging alpha0 = {a:g} deg")
        onsets = _physical_onsets(scan)
        others = [boundaries_of_branches(track_branches(s, a, U, classify=False))
                  for s in finer] if onsets else []
        out.append(tuple(_extrapolated(b, [b] + [_match(b, o) for o in others], kms)
                         for b in onsets))
    return tuple(out), tuple(kms)
