"""aeroplate: nonlinear aeroelastic gust response of a cantilevered plate wing.

>>> import aeroplate
>>> case = aeroplate.Case.default()
>>> model = aeroplate.build(case)
>>> round(model.static(speed=20.0, alpha0_deg=1.0).tip_deflection_over_thickness, 3)
1.388

The names below are imported on first use, so that ``import aeroplate`` (and
the command line's ``--help``) stays fast.
"""

from __future__ import annotations

import importlib

from ._version import __version__

_LAZY = {
    "Case": ("case", "Case"),
    "Model": ("model", "Model"),
    "build": ("model", "build"),
    "Range": ("inputs", "Range"),
    "gusts": ("gusts", None),
    "AeroplateError": ("errors", "AeroplateError"),
    "CaseError": ("errors", "CaseError"),
    "ConvergenceError": ("errors", "ConvergenceError"),
    "DivergenceError": ("errors", "DivergenceError"),
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'aeroplate' has no attribute {name!r}") from None
    mod = importlib.import_module(f".{module}", __name__)
    value = mod if attr is None else getattr(mod, attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
