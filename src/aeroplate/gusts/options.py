"""Gusts from command-line style options: the table of gust kinds by name.

Each builder takes keyword options (degrees, Hz, s, m, m/s) and returns a frozen gust of
:mod:`aeroplate.gusts` (deterministic, design or turbulence).
"""

from __future__ import annotations

from .design import one_minus_cosine
from ..errors import CaseError
from .deterministic import Gust, Harmonic, NoGust, Sweep, TwoHarmonic
from .turbulence import turbulence_gust


def _no_gust(**_):
    return NoGust()


def _harmonic(amplitude_deg, frequency, onset, **_):
    return Harmonic(amplitude_deg=amplitude_deg, frequency=frequency, onset=onset)


def _two_harmonic(amplitude_deg, second_amplitude_deg, frequency, onset, **_):
    return TwoHarmonic(amplitude_deg=amplitude_deg, second_amplitude_deg=second_amplitude_deg,
                       frequency=frequency, onset=onset)


def _sweep(amplitude_deg, sweep_from, sweep_to, sweep_duration, direction, onset, **_):
    """From ``sweep_from`` to ``sweep_to``; a ``direction`` given sweeps their range that way
    (``--sweep-from 0 --sweep-to 40 --sweep-direction down`` runs 40 to 0 Hz)."""
    if direction is None:
        direction = "down" if sweep_from > sweep_to else "up"
    lo, hi = sorted((sweep_from, sweep_to))
    f1, f2 = (lo, hi) if direction == "up" else (hi, lo)
    return Sweep(amplitude_deg=amplitude_deg, f_start=f1, f_end=f2, duration=sweep_duration,
                 onset=onset)


def _one_minus_cosine(gradient_m=None, gust_velocity_m_s=None, design=None, altitude_m=None,
                      fg=None, speed=None, onset=0.0, air_density=None, **_):
    if gradient_m is None:
        raise CaseError("--gust one-minus-cosine needs --gradient-m (m)")
    return one_minus_cosine(gradient_m, velocity_m_s=gust_velocity_m_s, design=design,
                            altitude_m=altitude_m, fg=fg, speed=speed, onset=onset,
                            air_density=air_density)


def _turbulence(spectrum="von-karman", scale_m=None, sigma_m_s=None, seed=0, duration=None,
                speed=None, dt=None, chord_m=1.0, **_):
    if scale_m is None or sigma_m_s is None:
        raise CaseError("--gust turbulence needs --scale-m (m) and --sigma-m-s (m/s)")
    return turbulence_gust(spectrum, scale_m, sigma_m_s, seed, duration, speed, dt,
                           chord_m=chord_m)


GUST_KINDS = {"none": _no_gust, "harmonic": _harmonic, "two-harmonic": _two_harmonic,
              "sweep": _sweep, "one-minus-cosine": _one_minus_cosine,
              "turbulence": _turbulence}
"""Gust kinds by the name the command line uses, each a builder from keyword options."""

NEEDS_FREQUENCY = ("harmonic", "two-harmonic")


def from_options(kind: str, *, frequency: float | None = None, direction: str | None = None,
                 **options) -> Gust:
    """A gust from command-line style options (``kind`` one of :data:`GUST_KINDS`).

    Options: amplitude_deg, second_amplitude_deg, frequency (Hz), sweep_from,
    sweep_to (Hz), sweep_duration (s), direction ("up" | "down"; None: from sweep_from
    to sweep_to), onset (s); for a
    1-cosine gust gradient_m, gust_velocity_m_s or design / altitude_m / fg, speed; for
    turbulence spectrum, scale_m, sigma_m_s, seed, duration, speed, dt, chord_m.
    """
    if kind not in GUST_KINDS:
        raise CaseError(f"--gust must be one of {', '.join(GUST_KINDS)}; got {kind!r}")
    if kind not in NEEDS_FREQUENCY and frequency is not None:
        raise CaseError(f"--gust-frequency applies to --gust {' or '.join(NEEDS_FREQUENCY)}; "
                        f"--gust is {kind!r}")
    if kind in NEEDS_FREQUENCY and frequency is None:
        raise CaseError(f"--gust {kind} needs --gust-frequency (Hz)")
    if direction is not None and direction not in ("up", "down"):
        raise CaseError(f"--sweep-direction must be 'up' or 'down'; got {direction!r}")
    return GUST_KINDS[kind](frequency=frequency, direction=direction, **options)
