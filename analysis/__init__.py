"""Dump readers, observables, fits, calibration and reports for split-bottom shear.

The public names are imported on first use (PEP 562, through ``lazy_loader.attach``), so that
``import analysis`` — and every ``splitbottom`` command that does not fit or read dumps, such as
``splitbottom dem run`` — does not pay for scipy and numba at start-up.
"""

from __future__ import annotations

import lazy_loader

__getattr__, _, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "erffit": ["ErfFit", "fit_erf", "fit_width"],
    "io": ["Frame", "Trajectory", "read"],
    "strain": ["local_strain", "zone_strain"],
})


def __dir__():  # lazy_loader's lists the lazy names only; the module's own names stay in dir()
    return sorted(set(globals()) | set(__all__))
