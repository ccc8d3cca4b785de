"""Gust signals: lateral gust angle, uniform in span, frozen and convected (docs/model.md section 7).

A gust is described by its angle alpha_g(s) (degrees in the interface) as a
function of the retarded time s = t - x / U, x from the apex: the gust seen at
a point x lags the apex by x / U.  Inside, w_g = U alpha_g (small angles), and
the lattice normal-wash is w_gust = -w_g / U = -alpha_g (docs/model.md section 3.3).

Objects (frozen, composable):

- ``Harmonic``: alpha_g = A sin(2 pi f s)
- ``TwoHarmonic``: A1 sin(2 pi f s) + A2 sin(2 (2 pi f s) + phi12)
- ``Sweep``: linear chirp f1 -> f2 over T, phase 2 pi (f1 s + (f2 - f1) s^2 / (2 T)),
  optionally repeated with period T and a dead time at the start of each period
- ``Measured``: a gust-angle time series (e.g. from CSV), linearly interpolated
- envelopes: ``Constant``, ``Polynomial`` (least-squares fit in time, degree 4 in the
  reference work), ``Tabulated`` (amplitude against frequency or airspeed)
- every gust takes ``onset``: zero for s < onset.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..conventions import gust_normalwash
from ..errors import CaseError


# ----------------------------------------------------------------------------- envelopes

@dataclass(frozen=True)
class Constant:
    """Constant amplitude (deg)."""

    amplitude_deg: float

    def __call__(self, s, frequency, speed):
        return np.full(np.shape(s), float(self.amplitude_deg))


@dataclass(frozen=True)
class Polynomial:
    """Amplitude (deg) as a polynomial in time, coefficients highest power first."""

    coefficients: tuple[float, ...]
    t_min: float = -np.inf
    t_max: float = np.inf

    @classmethod
    def fit(cls, times, amplitudes_deg, degree: int = 4) -> "Polynomial":
        """Least-squares fit to measured amplitudes (the reference work uses degree 4).

        Outside the fitted time range the end values are held.
        """
        t = np.asarray(times, dtype=float)
        a = np.asarray(amplitudes_deg, dtype=float)
        if t.shape != a.shape or t.size <= degree:
            raise CaseError(f"Polynomial.fit needs more than {degree} (time, amplitude) pairs of "
                            f"equal length; got {t.size} and {a.size}")
        return cls(tuple(float(c) for c in np.polyfit(t, a, degree)), float(t.min()),
                   float(t.max()))

    def __call__(self, s, frequency, speed):
        return np.polyval(self.coefficients, np.clip(s, self.t_min, self.t_max))


@dataclass(frozen=True)
class Tabulated:
    """Amplitude (deg) interpolated from a table against frequency (Hz) or airspeed (m/s)."""

    x: tuple[float, ...]
    amplitude_deg: tuple[float, ...]
    against: str = "frequency"

    def __post_init__(self):
        if self.against not in ("frequency", "speed"):
            raise CaseError(f"Tabulated.against must be 'frequency' or 'speed'; "
                            f"got {self.against!r}")
        if len(self.x) != len(self.amplitude_deg) or len(self.x) < 2:
            raise CaseError("Tabulated needs two or more (x, amplitude) pairs of equal length")
        if np.any(np.diff(self.x) <= 0):
            raise CaseError("Tabulated.x must be increasing")

    def __call__(self, s, frequency, speed):
        arg = frequency if self.against == "frequency" else np.full(np.shape(s), speed)
        return np.interp(arg, self.x, self.amplitude_deg)


def _finite(name: str, value, unit: str, *, minimum: float | None = None) -> None:
    """CaseError unless ``value`` is a finite real number (>= ``minimum`` if given)."""
    from ..inputs import _real
    bound = "" if minimum is None else f" >= {minimum:g}"
    expected = f"a finite number{bound} ({unit})"
    v = _real(value, f"gust {name}", expected)
    if minimum is not None and v < minimum:
        raise CaseError(f"gust {name} must be {expected}; got {value!r}")


def _amplitudes(**amplitudes) -> None:
    """Constant amplitudes (deg): finite, and together within the small-angle limit of the
    lattice (as alpha0); an envelope (a callable) is taken as it is."""
    from ..inputs import MAX_ALPHA0_DEG
    constant = {k: v for k, v in amplitudes.items() if not callable(v)}
    for name, value in constant.items():
        _finite(name, value, "deg")
    if sum(abs(v) for v in constant.values()) > MAX_ALPHA0_DEG:
        names = " + ".join(f"gust {k}" for k in constant)
        raise CaseError(f"{names} must be within {MAX_ALPHA0_DEG:g} deg (the lattice is "
                        f"linear in the incidence: small angles); got "
                        f"{' + '.join(repr(v) for v in constant.values())}")


def _onset(value) -> None:
    """A finite onset, or -inf (the gust is on from before the run, as a stepping
    continues it); NaN and +inf (a gust that never starts) are refused."""
    if isinstance(value, (float, np.floating)) and value == -np.inf:
        return
    _finite("onset", value, "s")


def _envelope(amplitude) -> object:
    if isinstance(amplitude, (int, float)):
        return Constant(float(amplitude))
    if callable(amplitude):
        return amplitude
    raise CaseError(f"a gust amplitude must be a number (deg) or an envelope; got {amplitude!r}")


# ----------------------------------------------------------------------------- gusts

@dataclass(frozen=True)
class Gust:
    """Base: ``angle_deg(s, speed)`` at retarded times s (s), zero before ``onset``."""

    onset: float = 0.0

    def _angle(self, s, speed):  # pragma: no cover - abstract
        raise NotImplementedError

    def instantaneous_frequency(self, s):
        """Instantaneous frequency (Hz) at retarded time s."""
        return np.zeros(np.shape(s))

    def highest_frequency_hz(self) -> float:
        """The highest frequency the gust is made of, Hz (0: none stated, e.g. a pulse or a
        measured record, whose content is that of its samples)."""
        return 0.0

    def angle_deg(self, s, speed: float = 1.0) -> np.ndarray:
        """Gust angle (deg) at retarded times s."""
        s = np.asarray(s, dtype=float)
        return np.where(s >= self.onset, self._angle(s, speed), 0.0)

    def normalwash(self, x, t, speed: float) -> np.ndarray:
        """w_gust = -alpha_g(t - x / U) (rad) at points x (m) and times t (s): shape (t, x)."""
        s = np.asarray(t, dtype=float)[:, None] - np.asarray(x, dtype=float)[None, :] / speed
        return gust_normalwash(self.angle_deg(s, speed))


@dataclass(frozen=True, kw_only=True)
class NoGust(Gust):
    def _angle(self, s, speed):
        return np.zeros(np.shape(s))


@dataclass(frozen=True, kw_only=True)
class Harmonic(Gust):
    """alpha_g = A sin(2 pi f s + phi); A in deg (or an envelope), f in Hz, phi in deg.

    ``phase_deg`` lets a stepping continue the phase of the previous run, as a real gust
    generator changes frequency without a jump.
    """

    amplitude_deg: object = 0.75
    frequency: float = 10.0
    phase_deg: float = 0.0

    def __post_init__(self):
        _finite("frequency", self.frequency, "Hz", minimum=0.0)
        _amplitudes(amplitude_deg=self.amplitude_deg)
        _finite("phase_deg", self.phase_deg, "deg")
        _onset(self.onset)

    def instantaneous_frequency(self, s):
        return np.full(np.shape(s), float(self.frequency))

    def highest_frequency_hz(self) -> float:
        return float(self.frequency)

    def _angle(self, s, speed):
        env = _envelope(self.amplitude_deg)
        return env(s, self.instantaneous_frequency(s), speed) * np.sin(
            2 * np.pi * self.frequency * s + np.radians(self.phase_deg))

    def normalwash(self, x, t, speed: float) -> np.ndarray:
        """As :meth:`Gust.normalwash`; for a constant amplitude by the angle-addition formula,
        sin(w t + phi - w x / U) = sin(w t + phi) cos(w x / U) - cos(w t + phi) sin(w x / U):
        two outer products of sines of t and of x instead of a sine per (t, x) point (equal
        to round-off: the argument itself is only known to about 1e-16 of w t)."""
        if not isinstance(self.amplitude_deg, (int, float)):
            return super().normalwash(x, t, speed)
        t = np.asarray(t, dtype=float)
        x = np.asarray(x, dtype=float)
        w = 2 * np.pi * self.frequency
        at = w * t + np.radians(self.phase_deg)
        bx = w * x / speed
        angle = float(self.amplitude_deg) * (np.outer(np.sin(at), np.cos(bx))
                                             - np.outer(np.cos(at), np.sin(bx)))
        if self.onset != -np.inf:  # zero before the front reaches each point (as Gust)
            s = t[:, None] - x[None, :] / speed
            angle = np.where(s >= self.onset, angle, 0.0)
        return gust_normalwash(angle)


@dataclass(frozen=True, kw_only=True)
class TwoHarmonic(Gust):
    """A1 sin(2 pi f s) + A2 sin(2 (2 pi f s) + phi12); amplitudes in deg, phase in deg."""

    amplitude_deg: object = 0.75
    second_amplitude_deg: object = 0.0
    frequency: float = 10.0
    phase_deg: float = 0.0

    def __post_init__(self):
        _finite("frequency", self.frequency, "Hz", minimum=0.0)
        _amplitudes(amplitude_deg=self.amplitude_deg,
                    second_amplitude_deg=self.second_amplitude_deg)
        _finite("phase_deg", self.phase_deg, "deg")
        _onset(self.onset)

    def instantaneous_frequency(self, s):
        return np.full(np.shape(s), float(self.frequency))

    def highest_frequency_hz(self) -> float:
        """2 f: the second harmonic (present unless its amplitude is the constant 0)."""
        a2 = self.second_amplitude_deg
        none = isinstance(a2, (int, float)) and a2 == 0
        return float(self.frequency) * (1.0 if none else 2.0)

    def _angle(self, s, speed):
        f = self.instantaneous_frequency(s)
        th = 2 * np.pi * self.frequency * s
        a1 = _envelope(self.amplitude_deg)(s, f, speed)
        a2 = _envelope(self.second_amplitude_deg)(s, 2 * f, speed)
        return a1 * np.sin(th) + a2 * np.sin(2 * th + np.radians(self.phase_deg))


@dataclass(frozen=True, kw_only=True)
class Sweep(Gust):
    """Linear frequency sweep from f_start to f_end (Hz) over ``duration`` (s).

    Increasing when f_end > f_start, decreasing otherwise.  With ``repeat`` the
    sweep restarts every ``duration`` seconds; ``dead_time`` (s) at the start of
    each period has no gust (the motor restart of the reference work's tunnel),
    and the sweep then runs over duration - dead_time.
    """

    amplitude_deg: object = 0.75
    f_start: float = 0.0
    f_end: float = 40.0
    duration: float = 2.8
    repeat: bool = False
    dead_time: float = 0.0

    def __post_init__(self):
        _finite("f_start", self.f_start, "Hz", minimum=0.0)
        _finite("f_end", self.f_end, "Hz", minimum=0.0)
        _finite("duration", self.duration, "s")
        _amplitudes(amplitude_deg=self.amplitude_deg)
        _onset(self.onset)
        if not self.duration > 0:
            raise CaseError(f"sweep duration must be > 0 s; got {self.duration}")
        if not 0 <= self.dead_time < self.duration:
            raise CaseError(f"sweep dead_time must be within [0, duration); got {self.dead_time}")
        if min(self.f_start, self.f_end) < 0:
            raise CaseError("sweep frequencies must be >= 0 Hz")

    def _local(self, s):
        s = np.asarray(s, dtype=float) - self.onset
        if self.repeat:
            s = np.mod(s, self.duration)
        tau = s - self.dead_time
        active = (tau >= 0) & (tau <= self.duration - self.dead_time)
        return tau, active

    def highest_frequency_hz(self) -> float:
        return float(max(self.f_start, self.f_end))

    def instantaneous_frequency(self, s):
        tau, active = self._local(s)
        T = self.duration - self.dead_time
        f = self.f_start + (self.f_end - self.f_start) * np.clip(tau, 0, T) / T
        return np.where(active, f, 0.0)

    def _angle(self, s, speed):
        tau, active = self._local(s)
        T = self.duration - self.dead_time
        phase = 2 * np.pi * (self.f_start * tau + (self.f_end - self.f_start) * tau**2 / (2 * T))
        amp = _envelope(self.amplitude_deg)(np.asarray(s, dtype=float),
                                            self.instantaneous_frequency(s), speed)
        return np.where(active, amp * np.sin(phase), 0.0)


@dataclass(frozen=True, kw_only=True)
class Measured(Gust):
    """A measured gust angle history (deg) against time (s), linearly interpolated.

    Outside the record the gust is zero.  ``from_csv`` reads two columns
    (time in s, angle in deg) with an optional header line.
    """

    times: tuple[float, ...] = field(default=())
    angles_deg: tuple[float, ...] = field(default=())

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float)
        if t.size < 2 or t.size != len(self.angles_deg):
            raise CaseError("a measured gust needs two or more (time, angle) samples of equal "
                            f"length; got {t.size} and {len(self.angles_deg)}")
        if np.any(np.diff(t) <= 0):
            raise CaseError("measured gust times must be strictly increasing")
        a = np.asarray(self.angles_deg, dtype=float)
        if not (np.isfinite(t).all() and np.isfinite(a).all()):
            raise CaseError("measured gust times and angles must be finite numbers (s, deg)")
        _onset(self.onset)

    @classmethod
    def from_csv(cls, path: str | Path, onset: float = 0.0) -> "Measured":
        rows = []
        with open(path, newline="") as fh:
            for k, row in enumerate(csv.reader(fh)):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    rows.append((float(row[0]), float(row[1])))
                except (ValueError, IndexError):
                    if k == 0:
                        continue  # header
                    raise CaseError(f"{path}: line {k + 1} is not 'time_s, angle_deg': "
                                    f"{row!r}") from None
        if not rows:
            raise CaseError(f"{path}: no (time_s, angle_deg) rows")
        t, a = zip(*rows)
        return cls(onset=onset, times=tuple(t), angles_deg=tuple(a))

    def _angle(self, s, speed):
        return np.interp(s, self.times, self.angles_deg, left=0.0, right=0.0)
