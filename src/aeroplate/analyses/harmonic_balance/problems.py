"""The residuals and Jacobians of harmonic balance (the forced response and the autonomous
LCO) and their Newton solves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ConvergenceError
from .operators import (DiscreteOperators, GustHarmonics, HarmonicBasis, _aft, _real_blocks,
                        _real_forcing, discrete_operators, harmonic_basis)
from ...runtime import blas_limited
# ----------------------------------------------------------------------------- problems

def harmonic_energy(X: np.ndarray, omega_modes: np.ndarray) -> np.ndarray:
    """Linear strain energy sum_i omega_i^2 (a_ki^2 + b_ki^2) / 2 of harmonics k = 1..H
    (a diagnostic: it weighs the higher modes that the higher harmonics excite)."""
    Hn = (X.shape[0] - 1) // 2
    ab = X[1:].reshape(Hn, 2, -1)
    return 0.5 * np.sum(omega_modes**2 * (ab**2).sum(axis=1), axis=1)


def tip_statistics(X: np.ndarray, tip: np.ndarray) -> tuple[float, float]:
    """(mean, RMS about the mean) of the tip deflection tip . q(t), m, from X (2H + 1, n)."""
    c = X @ tip
    return float(c[0]), float(np.sqrt(0.5 * np.sum(c[1:] ** 2)))


def _forced_harmonics(W: np.ndarray) -> int:
    """1 + the highest harmonic with a non-zero gust coefficient (at least 1)."""
    nz = np.flatnonzero(np.any(W != 0, axis=1))
    return int(nz[-1]) + 1 if nz.size else 1


@dataclass(frozen=True, eq=False)
class ForcedProblem:
    """HB residual of the gust-forced periodic response at fixed (U, alpha0, gust).

    R(X, omega) = Lin(omega) X + N(X) - G(omega), X flattened (2H + 1) n.  The
    parameter is the gust frequency omega (rad/s).
    """

    system: object
    ops: DiscreteOperators
    basis: HarmonicBasis
    gust: GustHarmonics
    alpha0_deg: float
    nonlinear: bool

    @property
    def n_harmonics(self) -> int:
        return self.basis.n_harmonics

    @property
    def size(self) -> int:
        return (2 * self.n_harmonics + 1) * self.ops.n

    def linear(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        Hn = self.n_harmonics
        W = self.gust.coefficients(omega, self.ops.speed, self.ops.collocation_x,
                                   self.alpha0_deg, Hn)
        L, B = self.ops.harmonic_blocks(omega, Hn, n_forcing=_forced_harmonics(W))
        return _real_blocks(L), _real_forcing(B, W, Hn)

    def linear_with_derivative(self, omega: float):
        """(Lin, G, dLin/domega, dG/domega), exact."""
        Hn = self.n_harmonics
        x = self.ops.collocation_x
        W = self.gust.coefficients(omega, self.ops.speed, x, self.alpha0_deg, Hn)
        L, B, dL, dB = self.ops.harmonic_blocks(omega, Hn, derivative=True,
                                                n_forcing=_forced_harmonics(W))
        dW = self.gust.derivative(W, self.ops.speed, x)
        dG = _real_forcing(dB, W, Hn) + _real_forcing(B, dW, Hn)
        return _real_blocks(L), _real_forcing(B, W, Hn), _real_blocks(dL), dG

    def residual(self, x: np.ndarray, omega: float) -> np.ndarray:
        A, g = self.linear(omega)
        r = A @ x - g
        if self.nonlinear:
            r = r + _aft(self.system.structure.cubic, self.basis, x.reshape(-1, self.ops.n),
                         jacobian=False)[0].ravel()
        return r

    def jacobian(self, x: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R, dR/dX, dR/domega), all exact."""
        A, g, dA, dg = self.linear_with_derivative(omega)
        r = A @ x - g
        J = A
        if self.nonlinear:
            F, D = _aft(self.system.structure.cubic, self.basis, x.reshape(-1, self.ops.n))
            r = r + F.ravel()
            J = A + D
        return r, J, dA @ x - dg

    def linear_solution(self, omega: float) -> np.ndarray:
        """Solution with F_N linearized about the static equilibrium (start guess)."""
        A, g = self.linear(omega)
        if not self.nonlinear:
            return np.linalg.solve(A, g)
        eq = self.system.static(self.ops.speed, self.alpha0_deg)
        n = self.ops.n
        x0 = np.zeros(self.size)
        x0[:n] = eq.q
        F, D = _aft(self.system.structure.cubic, self.basis, x0.reshape(-1, n))
        Jt = A + D
        return x0 + np.linalg.solve(Jt, g - A @ x0 - F.ravel())


def forced_problem(system, speed: float, alpha0_deg: float, gust: GustHarmonics,
                   n_harmonics: int, n_time: int | None = None) -> ForcedProblem:
    return ForcedProblem(system, discrete_operators(system, speed),
                         harmonic_basis(n_harmonics, n_time), gust, float(alpha0_deg),
                         bool(system.nonlinear))


def newton(fun, x0: np.ndarray, tol: float = 1e-10, max_iter: int = 30, what: str = "HB"):
    """Damped Newton on fun(x) -> (r, J); converged when |dx| <= tol (|x| + 1e-12 scale).

    Returns (x, iterations).  Raises ConvergenceError with the last iterate.
    """
    x = np.array(x0, dtype=float)
    r, J = fun(x)
    rn = np.linalg.norm(r)
    scale = max(np.linalg.norm(x), 1e-300)
    for it in range(1, max_iter + 1):
        try:
            dx = np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            raise ConvergenceError(f"{what}: singular Jacobian at Newton iteration {it}",
                                   last_iterate=x, residual=rn) from None
        lam = 1.0
        for _ in range(10):
            xt = x - lam * dx
            rt, Jt = fun(xt)
            rtn = np.linalg.norm(rt)
            if np.isfinite(rtn) and (rtn < rn or lam < 0.02 or rn < 1e-300):
                break
            lam *= 0.5
        x, r, J, rn = xt, rt, Jt, rtn
        if np.linalg.norm(lam * dx) <= tol * max(np.linalg.norm(x), scale):
            return x, it
    raise ConvergenceError(f"{what}: Newton did not converge in {max_iter} iterations "
                           f"(residual {rn:.3e})", last_iterate=x, residual=rn)


@blas_limited
def solve_forced(problem: ForcedProblem, omega: float, x0: np.ndarray | None = None,
                 tol: float = 1e-10, max_iter: int = 30) -> tuple[np.ndarray, int]:
    """Periodic response at gust frequency omega (rad/s): (X flattened, Newton iterations)."""
    x0 = problem.linear_solution(omega) if x0 is None else x0
    A, g = problem.linear(omega)
    if not problem.nonlinear:
        return np.linalg.solve(A, g), 0
    cubic = problem.system.structure.cubic
    n = problem.ops.n

    def fun(x):
        F, D = _aft(cubic, problem.basis, x.reshape(-1, n))
        return A @ x - g + F.ravel(), A + D

    return newton(fun, x0, tol, max_iter, what=f"forced HB at {omega / (2 * np.pi):.4g} Hz")


def resize(x: np.ndarray, n: int, n_harmonics: int) -> np.ndarray:
    """Coefficients padded with zeros (or truncated) to ``n_harmonics`` harmonics."""
    X = x.reshape(-1, n)
    out = np.zeros((2 * n_harmonics + 1, n))
    k = min(X.shape[0], out.shape[0])
    out[:k] = X[:k]
    return out.ravel()


# ----------------------------------------------------------------------------- LCO

@dataclass(frozen=True, eq=False)
class LcoProblem:
    """HB residual of the autonomous limit cycle at airspeed U (the parameter).

    Unknowns y = [X; omega]; equations [R(X, omega; U); tip . b_1].  Without gust
    the excitation is only alpha0 (zeroth harmonic).
    """

    system: object
    basis: HarmonicBasis
    alpha0_deg: float
    tip: np.ndarray

    @property
    def n_harmonics(self) -> int:
        return self.basis.n_harmonics

    @property
    def size(self) -> int:
        return (2 * self.n_harmonics + 1) * self.system.n_modes + 1

    def _lin(self, omega: float, speed: float):
        ops = discrete_operators(self.system, speed)
        L, B = ops.harmonic_blocks(omega, self.n_harmonics, n_forcing=1)
        W = np.zeros((1, ops.collocation_x.size), dtype=complex)
        W[0] = -np.radians(self.alpha0_deg)
        return _real_blocks(L), _real_forcing(B, W, self.n_harmonics)

    def _core(self, y: np.ndarray, speed: float, jac: bool):
        n = self.system.n_modes
        x, omega = y[:-1], float(y[-1])
        A, g = self._lin(omega, speed)
        F, D = _aft(self.system.structure.cubic, self.basis, x.reshape(-1, n), jacobian=jac)
        r = np.empty(y.size)
        r[:-1] = A @ x - g + (F.ravel() if self.system.nonlinear else 0.0)
        r[-1] = self.tip @ x[2 * n:3 * n] / self.system.structure.thickness * 1e3
        return r, A, D

    def residual(self, y: np.ndarray, speed: float) -> np.ndarray:
        return self._core(y, speed, False)[0]

    def jacobian(self, y: np.ndarray, speed: float):
        """(R, dR/dy, dR/dU); omega and U derivatives by central differences."""
        n = self.system.n_modes
        x, omega = y[:-1], float(y[-1])
        r, A, D = self._core(y, speed, True)
        N = y.size
        J = np.zeros((N, N))
        J[:-1, :-1] = A + (D if self.system.nonlinear else 0.0)
        J[-1, 2 * n:3 * n] = self.tip / self.system.structure.thickness * 1e3
        h = 1e-6 * max(abs(omega), 1.0)
        Ap, gp = self._lin(omega + h, speed)
        Am, gm = self._lin(omega - h, speed)
        J[:-1, -1] = ((Ap - Am) @ x - (gp - gm)) / (2 * h)
        hu = 1e-6 * speed
        Ap, gp = self._lin(omega, speed + hu)
        Am, gm = self._lin(omega, speed - hu)
        dU = np.zeros(N)
        dU[:-1] = ((Ap - Am) @ x - (gp - gm)) / (2 * hu)
        return r, J, dU


def lco_problem(system, alpha0_deg: float, n_harmonics: int,
                n_time: int | None = None) -> LcoProblem:
    return LcoProblem(system, harmonic_basis(n_harmonics, n_time), float(alpha0_deg),
                      _tip(system))


@blas_limited
def solve_lco(problem: LcoProblem, speed: float, y0: np.ndarray, tol: float = 1e-10,
              max_iter: int = 40) -> tuple[np.ndarray, int]:
    """Limit cycle at airspeed U from the guess y0 = [X; omega]."""
    def fun(y):
        r, J, _ = problem.jacobian(y, speed)
        return r, J

    return newton(fun, y0, tol, max_iter, what=f"LCO HB at {speed:.4g} m/s")

def _tip(system) -> np.ndarray:
    return np.asarray(system.tip_shape, dtype=float)


def _coordinate_scale(system) -> float:
    """Modal amplitude that moves the tip by one thickness (scales the continuation)."""
    return system.structure.thickness / max(np.abs(_tip(system)).max(), 1e-300)
