"""Figures of the design-gust and turbulence analyses (functions of their results)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..results import axis_label
from .base import finish, subplots


def plot_gust_envelope(envelope, path: str | Path) -> Path:
    """Peak tip deflection and root bending moment against the 1-cosine gust gradient H."""
    fig, (a1, a2) = subplots(1, 2, figsize=(10, 4))
    H = np.asarray(envelope.gradients_m)
    a1.plot(H, envelope.peak_deflection_over_thickness, "o-", ms=3)
    a1.axvline(envelope.tuned_gradient_m, color="k", ls=":", lw=0.8)
    a1.set_xlabel(axis_label("gradient_m"))
    a1.set_ylabel(axis_label("peak_deflection_over_thickness"))
    a2.plot(H, envelope.peak_root_bending_moment_n_m, "o-", ms=3, color="C1")
    a2.set_xlabel(axis_label("gradient_m"))
    a2.set_ylabel(axis_label("peak_root_bending_moment_n_m"))
    fig.suptitle("1-cosine gust envelope (dotted: tuned gradient)")
    return finish(fig, path)


def plot_turbulence_response(response, path: str | Path) -> Path:
    """PSD of the linear tip response and of the gust, with the RMS answers in the title."""
    lin = response.linear
    fig, (a1, a2) = subplots(1, 2, figsize=(10, 4))
    f = np.asarray(lin.frequency)
    keep = f > 0
    a1.loglog(f[keep], np.asarray(lin.gust_psd)[keep])
    a1.set_xlabel(axis_label("frequency"))
    a1.set_ylabel(axis_label("gust_psd"))
    a2.loglog(f[keep], np.asarray(lin.tip_psd)[keep] / lin.thickness**2, color="C1")
    a2.set_xlabel(axis_label("frequency"))
    a2.set_ylabel(axis_label("deflection_psd"))
    fig.suptitle(f"tip RMS / h: linear PSD {lin.rms_deflection_over_thickness:.3f}, nonlinear "
                 f"Monte Carlo {response.nonlinear.rms_deflection_over_thickness:.3f}")
    return finish(fig, path)
