"""Signal analysis of time histories: mean, RMS about the mean, dominant frequency.

All functions take uniformly sampled signals (sample interval dt in s).
"""

from __future__ import annotations

import numpy as np

from .errors import CaseError


MIN_SAMPLES = 4  # the fewest samples a signal's statistics are taken of


def _check(x, dt):
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < MIN_SAMPLES:
        raise CaseError(f"a signal must be a 1-D array of at least {MIN_SAMPLES} samples; got "
                        f"shape {x.shape}")
    if not dt > 0:
        raise CaseError(f"dt must be a positive sample interval in s; got {dt}")
    return x


def rms_about_mean(x) -> float:
    """Root mean square of x about its mean."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean((x - x.mean()) ** 2)))


def dominant_frequency(x, dt: float) -> float:
    """Frequency (Hz) of the largest peak of the Hann-windowed amplitude spectrum.

    The peak is refined by a parabola through the log-magnitudes of the three bins
    around it (accurate to a small fraction of a bin for a pure tone).
    """
    x = _check(x, dt)
    y = (x - x.mean()) * np.hanning(x.size)
    spec = np.abs(np.fft.rfft(y))
    if spec.size < 3 or not np.any(spec[1:] > 0):
        return 0.0
    k = int(np.argmax(spec[1:]) + 1)
    df = 1.0 / (x.size * dt)
    if 1 <= k < spec.size - 1:
        a, b, c = np.log(np.maximum(spec[k - 1:k + 2], 1e-300))
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
        return float((k + shift) * df)
    return float(k * df)


def amplitude_spectrum(x, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided FFT amplitude spectrum of x about its mean: (frequency Hz, amplitude).

    Normalized so that a sinusoid of amplitude a (an integer number of periods in
    the record) shows a peak of height a.
    """
    x = _check(x, dt)
    y = x - x.mean()
    spec = np.abs(np.fft.rfft(y)) * 2.0 / x.size
    spec[0] *= 0.5
    return np.fft.rfftfreq(x.size, dt), spec


def welch_psd(x, dt: float, segment_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density (units of x^2 per Hz), Hann segments with 50 % overlap."""
    from scipy.signal import welch

    x = _check(x, dt)
    nper = x.size if segment_s is None else max(8, min(x.size, int(round(segment_s / dt))))
    return welch(x - x.mean(), fs=1.0 / dt, nperseg=nper)


def steady_start(x, dt: float, window_s: float, tol: float = 0.005) -> tuple[int, bool]:
    """Index where the steady part of x begins, by the window-RMS rule.

    x is cut into consecutive windows of ``window_s`` seconds (choose a whole number
    of excitation periods); the steady part starts at the first window from which
    on every window's RMS about its mean differs from the last window's by less
    than ``tol`` (0.5 %).  Returns (start index, settled); when no such window
    exists the last half is used and settled is False.
    """
    x = _check(x, dt)
    n = max(2, int(round(window_s / dt)))
    k = x.size // n
    if k < 3:
        return x.size // 2, False
    r = np.array([rms_about_mean(x[x.size - (k - i) * n: x.size - (k - i - 1) * n])
                  for i in range(k)])
    ref = r[-1]
    if ref == 0:
        return x.size - 2 * n, True
    ok = np.abs(r / ref - 1) < tol
    # first index from which all windows are within tol
    bad = np.flatnonzero(~ok)
    first = 0 if bad.size == 0 else int(bad[-1]) + 1
    if first >= k - 1:
        return x.size // 2, False
    return x.size - (k - first) * n, True
