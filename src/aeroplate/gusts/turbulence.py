"""Continuous atmospheric turbulence: von Karman and Dryden vertical-gust spectra.

Spectra (one-sided, per unit spatial frequency Omega in rad/m, so that
int_0^inf Phi dOmega = sigma^2; MIL-F-8785C section 3.7, MIL-HDBK-1797 appendix A):

    von Karman:  Phi_w(Omega) = sigma^2 (L / pi) [1 + (8/3)(a L Omega)^2]
                                / [1 + (a L Omega)^2]^(11/6),   a = 1.339
    Dryden:      Phi_w(Omega) = sigma^2 (L / pi) [1 + 3 (L Omega)^2] / [1 + (L Omega)^2]^2

Frozen turbulence (Taylor's hypothesis): the plate flies through a field w_g(X)
at airspeed U, so the gust seen at chordwise position x at time t is the field
at X = U (t - x / U) = U s, and the temporal spectrum in hertz is

    Phi_w(f) = (2 pi / U) Phi_w(Omega = 2 pi f / U),   int_0^inf Phi_w(f) df = sigma^2.

Scale length L and intensity sigma are given, or follow the low-altitude rules
(h below 1000 ft = 304.8 m, MIL-F-8785C 3.7.2.3 and MIL-HDBK-1797):
sigma_w = 0.1 W_20 with W_20 the wind speed at 20 ft (light 15 kt, moderate
30 kt, severe 45 kt); L_w = h for the Dryden form, and for the von Karman form
L_w = h under MIL-F-8785C and 2 L_w = h under MIL-HDBK-1797; h is clamped to
the rules' range 10 ft .. 1000 ft.

Time series: spectral synthesis, not forming filters.  The field is a sum of
harmonics at f_k = k / T_rec with independent Gaussian cosine and sine
amplitudes of variance Phi_w(f_k) df (an inverse real FFT), so

- the von Karman spectrum, which has no rational forming filter, is reproduced
  exactly at every harmonic instead of through a rational approximation (the
  usual forming filters for it are fits of order 2-3);
- both spectra come from one code path, and the sample is Gaussian and
  stationary with the target variance in expectation (random amplitudes, not
  only random phases, so the variance itself fluctuates as it does in nature);
- the spectrum is band-limited to the coupled step's Nyquist frequency
  1 / (2 dt), so sampling at the lattice's retarded times does not alias.

Harmonic k carries the variance of the band [f_k - df/2, f_k + df/2] (the
first one also the band [0, df/2] below it), so a record holds the whole
variance below the Nyquist frequency.  The record is periodic with period
T_rec; it is made long (at least 64 integral times L / U, and the run length
plus the chord's transit time) so that the run never wraps and the slowest
harmonic is slow against the plate (1 / T_rec = U / (64 L)).  The field is stored against distance
on a grid of spacing U dt / oversample and read by linear interpolation at
X = U s; with the default oversample of 4 the collocation points of whole
lattice elements (at 3/4 of an element, delays (i + 3/4) dt) fall on the grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.fft

from .._arrays import readonly as _readonly
from .. import inputs
from ..errors import CaseError
from .deterministic import Gust

SPECTRA = ("von-karman", "dryden")
VON_KARMAN_A = 1.339
"""The von Karman constant a = 1.339 (a = Gamma(1/3)/(sqrt(pi) Gamma(5/6)) to four figures)."""

FOOT = 0.3048
KNOT = 1852.0 / 3600.0
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
"""Wind speed at 20 ft by turbulence severity, knots (MIL-F-8785C, MIL-HDBK-1797)."""

LOW_ALTITUDE_RULES = ("mil-hdbk-1797", "mil-f-8785c")


# ----------------------------------------------------------------------------- validation

def _positive(name: str, value, unit: str = "") -> float:
    """A finite positive number (the package's check, :mod:`aeroplate.inputs`)."""
    return inputs.positive(value, name, unit.strip(), maximum=math.inf)


def _spectrum_name(spectrum) -> str:
    if spectrum not in SPECTRA:
        raise CaseError(f"spectrum must be one of {', '.join(SPECTRA)}; got {spectrum!r}")
    return spectrum


# ----------------------------------------------------------------------------- spectra

def spatial_psd(spectrum: str, wavenumber, scale_m: float, sigma_m_s: float) -> np.ndarray:
    """One-sided vertical-gust PSD per unit spatial frequency, (m/s)^2 / (rad/m).

    Parameters
    ----------
    spectrum : ``"von-karman"`` or ``"dryden"``
    wavenumber : spatial frequency Omega >= 0, rad/m
    scale_m : scale length L, m
    sigma_m_s : RMS gust velocity sigma_w, m/s

    Examples
    --------
    >>> from scipy.integrate import quad
    >>> round(quad(lambda W: spatial_psd("dryden", W, 50.0, 1.0), 0, float("inf"))[0], 6)
    1.0
    """
    _spectrum_name(spectrum)
    L = _positive("scale_m", scale_m, " m")
    s2 = _positive("sigma_m_s", sigma_m_s, " m/s") ** 2
    W = np.asarray(wavenumber, dtype=float)
    if np.any(W < 0) or not np.all(np.isfinite(W)):
        raise CaseError(f"spatial frequency must be finite and >= 0 rad/m; got {wavenumber!r}")
    if spectrum == "von-karman":
        r = (VON_KARMAN_A * L * W) ** 2
        return s2 * (L / np.pi) * (1 + (8.0 / 3.0) * r) / (1 + r) ** (11.0 / 6.0)
    r = (L * W) ** 2
    return s2 * (L / np.pi) * (1 + 3 * r) / (1 + r) ** 2


def gust_psd(spectrum: str, frequency, speed: float, scale_m: float,
             sigma_m_s: float) -> np.ndarray:
    """One-sided PSD of the gust velocity w_g(t) seen at airspeed U, (m/s)^2 / Hz.

    Phi_w(f) = (2 pi / U) Phi_w(Omega = 2 pi f / U): frozen turbulence.
    """
    U = _positive("speed", speed, " m/s")
    f = np.asarray(frequency, dtype=float)
    if np.any(f < 0) or not np.all(np.isfinite(f)):
        raise CaseError(f"frequency must be finite and >= 0 Hz; got {frequency!r}")
    return (2 * np.pi / U) * spatial_psd(spectrum, 2 * np.pi * f / U, scale_m, sigma_m_s)


def variance_below(spectrum: str, frequency: float, speed: float, scale_m: float,
                   sigma_m_s: float) -> float:
    """int_0^f Phi_w df (m/s)^2: the variance the band [0, f] holds (numerical quadrature)."""
    from scipy.integrate import quad
    U = _positive("speed", speed, " m/s")
    L = _positive("scale_m", scale_m, " m")
    _positive("sigma_m_s", sigma_m_s, " m/s")
    _spectrum_name(spectrum)
    if not (np.isfinite(frequency) and frequency >= 0):
        raise CaseError(f"frequency must be finite and >= 0 Hz; got {frequency!r}")
    # in the variable u = Omega L the integrand is O(1) wide; split at the knee
    umax = 2 * np.pi * float(frequency) / U * L
    g = lambda u: float(spatial_psd(spectrum, u / L, L, sigma_m_s)) / L  # noqa: E731
    pts = [p for p in (1.0, 10.0, 100.0, 1000.0) if p < umax]
    edges = [0.0] + pts + [umax]
    return float(sum(quad(g, a, b, limit=200)[0] for a, b in zip(edges[:-1], edges[1:])))


@dataclass(frozen=True)
class TurbulenceParameters:
    """Scale length and intensity of vertical turbulence (m, m/s) and where they came from.

    Attributes
    ----------
    spectrum : ``"von-karman"`` or ``"dryden"``
    scale_m : the scale length L_w, m
    sigma_m_s : the RMS vertical gust velocity sigma_w, m/s
    altitude_m : the height above ground they were derived for, m (None: given)
    wind_20ft_m_s : the wind speed at 20 ft they were derived from, m/s (None: given)
    rule : the rule that derived them, or ``"given"``
    """

    spectrum: str
    scale_m: float
    sigma_m_s: float
    altitude_m: float | None = None
    wind_20ft_m_s: float | None = None
    rule: str = "given"

    def to_dict(self) -> dict:
        return {"spectrum": self.spectrum, "scale_m": float(self.scale_m),
                "sigma_m_s": float(self.sigma_m_s), "altitude_m": self.altitude_m,
                "wind_20ft_m_s": self.wind_20ft_m_s, "rule": self.rule}


def low_altitude_turbulence(spectrum: str, altitude_m: float, wind_20ft_m_s: float | None = None,
                            severity: str | None = None,
                            rule: str = "mil-hdbk-1797") -> TurbulenceParameters:
    """Vertical-gust scale and intensity below 1000 ft (MIL-F-8785C / MIL-HDBK-1797).

    sigma_w = 0.1 W_20; L_w = h (Dryden; von Karman under MIL-F-8785C) or h / 2
    (von Karman under MIL-HDBK-1797, ``2 L_w = h``).  h is clamped to 10..1000 ft,
    the rules' range.

    Parameters
    ----------
    spectrum : ``"von-karman"`` or ``"dryden"``
    altitude_m : height above ground, m (0 < h <= 304.8 m)
    wind_20ft_m_s : wind speed at 20 ft, m/s (or give ``severity``)
    severity : ``"light"``, ``"moderate"`` or ``"severe"`` (or give ``wind_20ft_m_s``)
    rule : ``"mil-hdbk-1797"`` (default) or ``"mil-f-8785c"``

    Examples
    --------
    >>> p = low_altitude_turbulence("von-karman", 50.0, severity="light")
    >>> round(p.scale_m, 1), round(p.sigma_m_s, 3)
    (25.0, 0.772)
    """
    _spectrum_name(spectrum)
    if rule not in LOW_ALTITUDE_RULES:
        raise CaseError(f"rule must be one of {', '.join(LOW_ALTITUDE_RULES)}; got {rule!r}")
    h = _positive("altitude_m", altitude_m, " m")
    if h > 1000 * FOOT:
        raise CaseError(f"altitude_m must be at most 304.8 m (1000 ft) for the low-altitude "
                        f"turbulence rules; got {altitude_m!r}")
    if (wind_20ft_m_s is None) == (severity is None):
        raise CaseError("give exactly one of wind_20ft_m_s (m/s) or severity "
                        f"({', '.join(W20_KNOTS)}); got {wind_20ft_m_s!r} and {severity!r}")
    if severity is not None:
        if severity not in W20_KNOTS:
            raise CaseError(f"severity must be one of {', '.join(W20_KNOTS)}; got {severity!r}")
        w20 = W20_KNOTS[severity] * KNOT
    else:
        w20 = _positive("wind_20ft_m_s", wind_20ft_m_s, " m/s")
    hc = min(max(h, 10 * FOOT), 1000 * FOOT)
    L = hc / 2 if (spectrum == "von-karman" and rule == "mil-hdbk-1797") else hc
    return TurbulenceParameters(spectrum, L, 0.1 * w20, float(h), float(w20), rule)


# ----------------------------------------------------------------------------- synthesis

@dataclass(frozen=True, eq=False)
class TurbulenceSeries:
    """A frozen vertical-gust field w_g(X) on a uniform distance grid (periodic).

    Attributes
    ----------
    distance_step_m : grid spacing dX, m
    values_m_s : (n,) w_g at X_j = j dX, m/s (the record repeats with period n dX)
    spectrum, scale_m, sigma_m_s : the spectrum sampled
    max_frequency_hz, speed : band limit f_max at the airspeed U it was made for
    seed : the seed of numpy's default generator
    expected_variance : sum of Phi_w(f_k) df over the harmonics kept, (m/s)^2
    """

    distance_step_m: float
    values_m_s: np.ndarray
    spectrum: str
    scale_m: float
    sigma_m_s: float
    max_frequency_hz: float
    speed: float
    seed: int
    expected_variance: float

    @property
    def period_m(self) -> float:
        return self.distance_step_m * self.values_m_s.size

    def at_distance(self, X) -> np.ndarray:
        """w_g (m/s) at distances X (m), linearly interpolated, periodic."""
        X = np.asarray(X, dtype=float)
        n = self.values_m_s.size
        u = np.mod(X / self.distance_step_m, n)
        j = np.floor(u).astype(np.int64)
        r = u - j
        j = np.minimum(j, n - 1)
        w = self.values_m_s
        return (1 - r) * w[j] + r * w[(j + 1) % n]


def synthesize(spectrum: str, scale_m: float, sigma_m_s: float, speed: float, dt: float,
               duration: float, seed: int, oversample: int = 4,
               min_integral_times: float = 64.0, chord_m: float = 1.0) -> TurbulenceSeries:
    """A reproducible frozen turbulence field by spectral synthesis (module docstring).

    Parameters
    ----------
    spectrum : ``"von-karman"`` or ``"dryden"``, the vertical-gust spectrum
    scale_m : its scale L, m
    sigma_m_s : its RMS velocity sigma_w, m/s
    speed : airspeed U, m/s (sets the time scale and the grid X = U t)
    dt : time step of the coupled system, s; the field is band-limited to 1 / (2 dt)
    duration : length of the run it must cover, s
    seed : integer seed of ``numpy.random.default_rng``
    oversample : grid points per time step (linear interpolation between them)
    min_integral_times : the record is at least this many L / U long
    chord_m : extra length the planform needs (its chord), m
    """
    _spectrum_name(spectrum)
    L = _positive("scale_m", scale_m, " m")
    sigma = _positive("sigma_m_s", sigma_m_s, " m/s")
    U = _positive("speed", speed, " m/s")
    dt = _positive("dt", dt, " s")
    T = _positive("duration", duration, " s")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CaseError(f"seed must be a non-negative integer; got {seed!r}")
    if isinstance(oversample, bool) or not isinstance(oversample, (int, np.integer)) \
            or not 1 <= oversample <= 64:
        raise CaseError(f"oversample must be an integer in 1..64; got {oversample!r}")
    h = dt / oversample
    T_rec = max(T + chord_m / U + 2 * dt, min_integral_times * L / U)
    n = scipy.fft.next_fast_len(int(np.ceil(T_rec / h)), real=True)
    if n % 2:
        n += 1
    T_rec = n * h
    df = 1.0 / T_rec
    f_max = 0.5 / dt
    k = np.arange(1, n // 2)
    fk = k * df
    keep = fk <= f_max
    P = np.where(keep, gust_psd(spectrum, fk, U, L, sigma), 0.0) * df
    # the first harmonic also carries the band [0, df / 2] below it (Phi is flat there to
    # O((df L / U)^2)), so that the record holds the whole in-band variance
    P[0] = variance_below(spectrum, 1.5 * df, U, L, sigma) if keep[0] else 0.0
    rng = np.random.default_rng(int(seed))
    a = rng.standard_normal(k.size)
    b = rng.standard_normal(k.size)
    X = np.zeros(n // 2 + 1, dtype=complex)
    X[1:n // 2] = 0.5 * n * np.sqrt(P) * (a - 1j * b)
    w = scipy.fft.irfft(X, n)
    return TurbulenceSeries(distance_step_m=U * h, values_m_s=_readonly(w), spectrum=spectrum,
                            scale_m=L, sigma_m_s=sigma, max_frequency_hz=f_max, speed=U,
                            seed=int(seed), expected_variance=float(P.sum()))


@dataclass(frozen=True, kw_only=True)
class Turbulence(Gust):
    """A frozen turbulence gust: alpha_g(s) = w_g(X = U s) / U (rad; degrees in the interface).

    The plate starts inside the field: ``onset`` defaults to -inf (gust everywhere);
    a finite onset switches it on at that retarded time.  The field is convected over
    the planform through the retarded time s = t - x / U like every gust.

    Build it with :func:`turbulence_gust`, or from a :class:`TurbulenceSeries`.
    """

    onset: float = -np.inf
    series: TurbulenceSeries | None = field(default=None, repr=False)

    def __post_init__(self):
        if not isinstance(self.series, TurbulenceSeries):
            raise CaseError(f"Turbulence.series must be a TurbulenceSeries; got {self.series!r}")
        if np.isnan(self.onset):
            raise CaseError("Turbulence.onset must be a time in s or -inf; got nan")

    def __repr__(self) -> str:
        s = self.series
        return (f"Turbulence(spectrum={s.spectrum!r}, scale_m={s.scale_m:g}, "
                f"sigma_m_s={s.sigma_m_s:g}, seed={s.seed}, onset={self.onset:g})")

    def velocity(self, s, speed: float) -> np.ndarray:
        """w_g (m/s) at retarded times s (s)."""
        return self.series.at_distance(float(speed) * np.asarray(s, dtype=float))

    def _angle(self, s, speed):
        return np.degrees(self.velocity(s, speed) / float(speed))

    def instantaneous_frequency(self, s):
        """0: a random gust has no instantaneous frequency (see ``steady_window_s``)."""
        return np.zeros(np.shape(s))

    def steady_window_s(self, speed: float) -> float:
        """Window for a steady-state rule: 10 integral times L / U of the gust, s."""
        return 10.0 * self.series.scale_m / _positive("speed", speed, " m/s")


def turbulence_gust(spectrum: str, scale_m: float, sigma_m_s: float, seed: int,
                    duration: float, speed: float, dt: float, onset: float = -np.inf,
                    chord_m: float = 1.0) -> Turbulence:
    """A :class:`Turbulence` gust for a run of ``duration`` s at airspeed U and step dt.

    Examples
    --------
    >>> g = turbulence_gust("von-karman", 25.0, 1.0, seed=1, duration=2.0, speed=20.0, dt=1e-3)
    >>> g.angle_deg([0.0, 0.5], 20.0).shape
    (2,)
    """
    return Turbulence(onset=onset, series=synthesize(spectrum, scale_m, sigma_m_s, speed, dt,
                                                     duration, seed, chord_m=chord_m))
