"""A measured-looking w(γ) made by the band model at known parameters (injection tests).

The model runs with its own seed and R (not a fit's), its shape is put on the γ grid given,
scaled by the lattice length a, and gets Gaussian noise of a fixed relative size with that
error as ``w_err``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.calibration import CalibrationConfig, model_curve
from analysis.calibration.model import _band_params


def injected_curve(H: int, ratio: float, a: float, gamma, rel_err: float, seed: int, *,
                   R: int = 512, model_seed: int = 99) -> pd.DataFrame:
    """``gamma, w, w_err`` of the model at H̃ = ``H``, σ_r/m_r = ``ratio`` (strain scale 1,
    γ0 = 0), times ``a`` [d], with ``rel_err`` relative Gaussian noise (rng ``seed``)."""
    g = np.asarray(gamma, float)
    cover = float(g.max())
    p = _band_params(CalibrationConfig.quick(), H, ratio, 0.0, cover)
    p["R"] = R
    m = model_curve(p, model_seed, cover)
    f, _ = m.shape_at(g)
    w = a * m.w_s * f
    err = rel_err * w
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"gamma": g, "w": w + err * rng.standard_normal(g.size), "w_err": err})
