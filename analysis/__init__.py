"""Dump readers, observables, fits, calibration and reports for split-bottom shear.

The public names are imported on first use (PEP 562), so that ``import analysis`` — and every
``splitbottom`` command that does not fit or read dumps, such as ``splitbottom dem run`` — does not
pay for scipy and numba at start-up.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "ErfFit": "analysis.erffit",
    "fit_erf": "analysis.erffit",
    "Frame": "analysis.io",
    "Trajectory": "analysis.io",
    "read": "analysis.io",
    "local_strain": "analysis.strain",
    "zone_strain": "analysis.strain",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'analysis' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
