"""The real Fourier basis of a periodic signal sampled over one period.

A signal with harmonics up to H is f(theta) = c_0 + sum_k (a_k cos k theta + b_k sin k theta);
sampled at theta_m = 2 pi m / M (M > 2 H), its coefficients [c_0; a_1; b_1; ...; a_H; b_H]
and its samples are related exactly by V (samples from coefficients) and P (coefficients
from samples, the discrete Fourier transform).  Harmonic balance uses them for the
alternating frequency/time evaluation of the cubic force, Hill's method for the
harmonics of the tangent stiffness along an orbit.
"""

from __future__ import annotations

import numpy as np

__all__ = ["basis_at", "real_basis"]


def basis_at(n_harmonics: int, theta: np.ndarray) -> np.ndarray:
    """(len(theta), 2H + 1): the columns 1, cos theta, sin theta, ..., cos H theta, sin H theta
    at the given angles (rad)."""
    th = np.asarray(theta, dtype=float)
    k = np.arange(1, int(n_harmonics) + 1)
    cs = np.stack([np.cos(th[:, None] * k), np.sin(th[:, None] * k)], axis=2)
    return np.concatenate([np.ones((th.size, 1)), cs.reshape(th.size, -1)], axis=1)


def real_basis(n_harmonics: int, n_time: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V, P, W) for H = ``n_harmonics`` harmonics on M = ``n_time`` samples.

    V : (M, 2H + 1), the columns 1, cos theta, sin theta, ..., cos H theta, sin H theta
    P : (2H + 1, M), P @ V = I for M > 2H
    W : (M, 2H + 1, 2H + 1), W[m, r, s] = P[r, m] V[m, s]: the coefficients of g(theta)
        f(theta) are sum_m W[m] g(theta_m) applied to those of f (for a band-limited product)
    """
    V = basis_at(n_harmonics, 2 * np.pi * np.arange(n_time) / n_time)
    P = V.T * (2.0 / n_time)
    P[0] *= 0.5
    W = P.T[:, :, None] * V[:, None, :]
    return V, P, W
