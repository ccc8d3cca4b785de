"""Static nonlinear response and tangent frequencies of the modal plate.

Static equilibrium of the modal equations (docs/model.md section 2.2) under a modal load Q:

    R(q) = diag(omega^2) q + F_N(q) - Q = 0,

solved by Newton's method with load stepping.  About a static state q_s the
small-vibration (tangent) frequencies are the square roots of the eigenvalues
of diag(omega^2) + dF_N/dq(q_s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import CaseError, ConvergenceError
from .vonkarman import CubicStiffness


@dataclass(frozen=True)
class StaticSolution:
    """Static equilibrium: modal coordinates q, relative residual and Newton iterations."""

    q: np.ndarray
    relative_residual: float
    iterations: int


def newton_static(stiffness: np.ndarray, cubic: CubicStiffness | None, load: np.ndarray,
                  q0: np.ndarray | None = None, load_steps: int = 10, tol: float = 1e-11,
                  max_iter: int = 30, where: str = "") -> StaticSolution:
    """Solve K q + F_N(q) = load by Newton's method, stepping the load from q0.

    The one static solver of the package: the plate alone (K = diag(omega^2)) and
    the aeroelastic equilibrium (K = diag(omega^2) - K_aero) both use it.

    Parameters
    ----------
    stiffness : (n, n) matrix K, or (n,) its diagonal (s^-2 in modal units)
    cubic : the cubic modal stiffness, or None for the linear solve K q = load
    load : (n,) modal load (N kg^-0.5)
    q0 : start of the Newton iterations; when given the full load is applied at
        once (continuation from a nearby solution), else the load rises in
        ``load_steps`` equal steps from q = 0
    load_steps : the number of equal load steps from q = 0 (without ``q0``)
    tol : tolerance on |K q + F_N(q) - load| / max(|load|, |K q0|)
    max_iter : Newton iterations allowed per load step
    where : text naming the state, for error messages (e.g. "at U = 20 m/s")

    Raises
    ------
    ConvergenceError
        With the last iterate and residual, when the tangent is singular, the
        iterates stop being finite or a step needs more than ``max_iter`` iterations.
    """
    K = np.asarray(stiffness, dtype=float)
    if K.ndim == 1:
        K = np.diag(K)
    Q = np.asarray(load, dtype=float)
    at = f" {where}" if where else ""
    if cubic is None:
        try:
            return StaticSolution(np.linalg.solve(K, Q), 0.0, 0)
        except np.linalg.LinAlgError:
            raise ConvergenceError(f"singular static stiffness{at}") from None
    q = np.zeros_like(Q) if q0 is None else np.array(q0, dtype=float)
    scale = max(np.linalg.norm(Q), np.linalg.norm(K @ q), np.finfo(float).tiny)
    fractions = [1.0] if q0 is not None else [k / load_steps for k in range(1, load_steps + 1)]
    total, res = 0, 0.0
    for step, frac in enumerate(fractions, start=1):
        target = Q * frac
        for _ in range(max_iter):
            r = K @ q + cubic.force(q) - target
            res = float(np.linalg.norm(r) / scale)
            if res < tol:
                break
            try:
                dq = np.linalg.solve(K + cubic.jacobian(q), r)
            except np.linalg.LinAlgError:
                raise ConvergenceError(f"singular tangent stiffness{at} (divergence)",
                                       last_iterate=q, residual=res) from None
            q = q - dq
            total += 1
            if not np.all(np.isfinite(q)):
                raise ConvergenceError(f"static Newton diverged{at}", last_iterate=q,
                                       residual=res)
        else:
            raise ConvergenceError(
                f"static equilibrium not found{at}: relative residual {res:.2e} after "
                f"{max_iter} Newton iterations at load step {step}/{len(fractions)} "
                f"(tolerance {tol:.0e})", last_iterate=q, residual=res)
    return StaticSolution(q, res, total)


def solve_static(omega: np.ndarray, cubic: CubicStiffness | None, load: np.ndarray,
                 load_steps: int = 10, tol: float = 1e-11, max_iter: int = 30) -> StaticSolution:
    """Static deflection of the plate alone: diag(omega^2) q + F_N(q) = load (modal units).

    ``cubic=None`` gives the linear solution; see :func:`newton_static`.
    """
    return newton_static(np.asarray(omega, dtype=float) ** 2, cubic, load,
                         load_steps=load_steps, tol=tol, max_iter=max_iter)


def tangent_frequencies_hz(omega: np.ndarray, cubic: CubicStiffness, q: np.ndarray) -> np.ndarray:
    """Small-vibration frequencies (Hz) about the static state q."""
    K = np.diag(np.asarray(omega, dtype=float) ** 2) + cubic.jacobian(q)
    lam = np.linalg.eigvalsh(0.5 * (K + K.T))
    return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)


def backbone_frequency_hz(omega: np.ndarray, cubic: CubicStiffness, mode: int,
                          amplitude: float) -> float:
    """Single-mode backbone (Hz) at modal amplitude A: first-order harmonic balance.

    q'' + omega^2 q + gamma q^3 = 0 with gamma = N_k,(kkk) gives
    omega_nl^2 = omega^2 + 3/4 gamma A^2.
    """
    idx = np.flatnonzero(np.all(cubic.cubic_index == mode, axis=1))[0]
    gamma = cubic.coefficients[mode, idx]
    return float(np.sqrt(omega[mode] ** 2 + 0.75 * gamma * amplitude**2) / (2 * np.pi))


@dataclass(frozen=True)
class CondensationComparison:
    """How much stiffer the truncated in-plane condensation is than the full one.

    Uniform pressures are chosen so that the *linear* tip deflection equals each
    of ``linear_tip_over_thickness``; each row then holds, for the in-plane-modes
    (a) and full (b) condensations, the nonlinear static tip deflection (over h)
    and the tangent first frequency about that static state (Hz).  The backbone
    rows give the single-mode-1 backbone frequency at tip amplitudes
    ``backbone_tip_over_thickness`` (over h).
    """

    linear_tip_over_thickness: np.ndarray
    static_tip_over_thickness: dict[str, np.ndarray]
    tangent_first_frequency_hz: dict[str, np.ndarray]
    backbone_tip_over_thickness: np.ndarray
    backbone_frequency_hz: dict[str, np.ndarray]
    gamma_1111: dict[str, float]


def compare_condensations(structure, tip_point, linear_tip_over_thickness=(0.5, 1.0, 2.0, 4.0),
                          backbone_tip_over_thickness=(0.5, 1.0, 2.0)) -> CondensationComparison:
    """Static deflection, tangent and backbone frequencies under both condensations.

    ``structure`` is a :class:`~aeroplate.structure.StructuralModel`; ``tip_point`` the
    (x, y) sensor (m) where deflections are measured.
    """
    if getattr(structure, "cubic_inplane_modes", None) is None:
        raise CaseError("compare_condensations needs the condensation through in-plane modes "
                        "too; the structure was built with modes.condensation = 'full', which "
                        "solves none (build it with modes.condensation = 'inplane-modes')")
    h = structure.thickness
    tip = structure.shapes(np.asarray(tip_point, dtype=float)).value[0]
    unit = structure.mode_integrals  # modal load of a unit pressure
    linear_tip = float(tip @ (unit / structure.omega**2))
    variants = {"inplane-modes": structure.cubic_inplane_modes, "full": structure.cubic_full}
    lin = np.asarray(linear_tip_over_thickness, dtype=float)
    bb = np.asarray(backbone_tip_over_thickness, dtype=float)
    static, tangent, backbone, gamma = {}, {}, {}, {}
    for name, cubic in variants.items():
        tips, f1 = [], []
        for target in lin:
            sol = solve_static(structure.omega, cubic, unit * target * h / linear_tip,
                               load_steps=20)
            tips.append(tip @ sol.q / h)
            f1.append(tangent_frequencies_hz(structure.omega, cubic, sol.q)[0])
        static[name], tangent[name] = np.array(tips), np.array(f1)
        backbone[name] = np.array([backbone_frequency_hz(structure.omega, cubic, 0,
                                                         a * h / tip[0]) for a in bb])
        gamma[name] = float(cubic.coefficients[0, 0])
    return CondensationComparison(lin, static, tangent, bb, backbone, gamma)
