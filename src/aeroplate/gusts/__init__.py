"""Gusts: what the plate flies through, as the lattice's normal-wash (docs/model.md section 7).

- :mod:`~aeroplate.gusts.deterministic`: harmonic, two-harmonic, swept and measured gust
  angles, with their envelopes (the names below);
- :mod:`~aeroplate.gusts.design`: the discrete 1-cosine design gust (CS-25 / FAR 25.341);
- :mod:`~aeroplate.gusts.turbulence`: von Karman and Dryden continuous turbulence;
- :mod:`~aeroplate.gusts.options`: a gust from command-line style options, by kind.

>>> from aeroplate.gusts import Harmonic
>>> Harmonic(amplitude_deg=0.75, frequency=12.0).highest_frequency_hz()
12.0
"""

from .deterministic import (Constant, Gust, Harmonic, Measured, NoGust, Polynomial, Sweep,
                            Tabulated, TwoHarmonic)
from .design import OneMinusCosine, one_minus_cosine
from .turbulence import Turbulence, turbulence_gust

__all__ = ["Constant", "Gust", "Harmonic", "Measured", "NoGust", "OneMinusCosine",
           "Polynomial", "Sweep", "Tabulated", "Turbulence", "TwoHarmonic",
           "one_minus_cosine", "turbulence_gust"]
