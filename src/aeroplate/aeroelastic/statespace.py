"""Aerodynamic state-space of the coupled system: full order or reduced order.

Both fit one airspeed-free form (docs/model.md sections 4 and 5),

    a' = Pa a + Gn w' + Gc w,      Gamma = Xa a + Sa w,

with a the aerodynamic state and w the wing normal-wash.  The full-order lattice
has a = Gamma (Gc = 0, Xa = I, Sa = 0); the ROM has a = gamma_d, the retained
Schur coordinates with the static correction Gamma = S w + X gamma_d.  The two
types below differ only in how they are built and described; the coupled
system uses their arrays and never asks which one it has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._arrays import readonly
from ..aero.rom import AeroSpectrum, ReducedAerodynamics


@dataclass(frozen=True, eq=False)
class FullOrderAero:
    """The full-order lattice: every vortex strength is a state (a = Gamma).

    Attributes
    ----------
    Pa : (N, N) one-step propagator -A^-1 B (from its real Schur form)
    Gn : (N, n_wing) A^-1 T, the response to the new normal-wash
    Gc : (N, n_wing) zeros (the full order has no explicit term in w)
    Xa, Sa : Gamma = Xa a + Sa w with Xa = I, Sa = 0
    """

    Pa: np.ndarray
    Gn: np.ndarray
    Gc: np.ndarray
    Xa: np.ndarray
    Sa: np.ndarray

    @property
    def n_states(self) -> int:
        return self.Pa.shape[0]

    def describe(self) -> str:
        return f"full-order lattice ({self.n_states} vortices)"

    def initial_state(self, static_map: np.ndarray, w_equilibrium: np.ndarray,
                      w_now: np.ndarray) -> np.ndarray:
        """Vortices at the steady solution of the equilibrium normal-wash: S w_eq."""
        return static_map @ w_equilibrium


@dataclass(frozen=True, eq=False)
class ReducedAero:
    """Retained aerodynamic eigenmodes in an ordered Schur basis (a = gamma_d).

    Attributes
    ----------
    Pa : (R, R) the quasi-triangular reduced dynamics T11
    Gn, Gc : (R, n_wing) W^T (G - S) and T11 W^T S
    Xa : (N, R) right basis
    Sa : (N, n_wing) the static map S
    Wa : (N, R) left basis
    rule, n_modes, sep : how the modes were chosen and the conditioning of the projection
    """

    Pa: np.ndarray
    Gn: np.ndarray
    Gc: np.ndarray
    Xa: np.ndarray
    Sa: np.ndarray
    Wa: np.ndarray
    rule: str
    n_modes: int
    sep: float

    @property
    def n_states(self) -> int:
        return self.Pa.shape[0]

    def describe(self) -> str:
        return f"ROM, R_a = {self.n_modes} aerodynamic modes, rule '{self.rule}'"

    def initial_state(self, static_map: np.ndarray, w_equilibrium: np.ndarray,
                      w_now: np.ndarray) -> np.ndarray:
        """gamma_d such that Gamma = S w_now + X gamma_d is the equilibrium's S w_eq.

        A perturbation of q at t = 0 changes w but not yet the vortices, so the
        dynamic part carries the difference: gamma_d = W^T S (w_eq - w_now).
        """
        return self.Wa.T @ (self.Sa @ (w_equilibrium - w_now))


AeroStateSpace = FullOrderAero | ReducedAero


def full_order(spectrum: AeroSpectrum) -> FullOrderAero:
    """The full-order lattice in the generic form (Pa = Q T Q^T from the Schur form)."""
    P = spectrum.Q @ spectrum.T @ spectrum.Q.T
    N, nw = spectrum.G.shape
    return FullOrderAero(readonly(P), spectrum.G, readonly(np.zeros((N, nw))),
                         readonly(np.eye(N)), readonly(np.zeros((N, nw))))


def reduced_order(red: ReducedAerodynamics) -> ReducedAero:
    """The ROM of MODEL form: gamma_d' = T11 gamma_d + T11 W^T S w + W^T (G - S) w'."""
    Gn = red.W.T @ (red.G - red.S)
    Gc = red.Z @ (red.W.T @ red.S)
    return ReducedAero(red.Z, readonly(Gn), readonly(Gc), red.X, red.S, red.W, red.rule,
                       red.n_modes, red.sep)
