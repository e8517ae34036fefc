"""The delete-one jackknife, shared by the band model's and the DEM ensembles' errors."""

from __future__ import annotations

import numpy as np

__all__ = ["jackknife"]


def jackknife(full: float, leave_one_out: list[float]) -> float:
    """Delete-one jackknife standard error from the leave-one-out estimates.

    Parameters
    ----------
    full : float
        The estimate from all sub-ensembles (not used by the formula; kept for the call sites).
    leave_one_out : list of float
        The estimates with each sub-ensemble left out in turn.

    Returns
    -------
    float
        ``sqrt((k − 1)/k · Σ (v_i − mean v)²)``; NaN for fewer than two estimates or any
        non-finite one.
    """
    v = np.asarray(leave_one_out, float)
    if v.size < 2 or not np.all(np.isfinite(v)):
        return float("nan")
    k = v.size
    return float(np.sqrt((k - 1) / k * np.sum((v - v.mean()) ** 2)))
