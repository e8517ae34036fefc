"""The quantity behind each claim, defined on one curve w(γ) (any length unit; the claims
use grain diameters).  Every estimator is a plain function of arrays, so the jackknife over
realizations (:func:`analysis.claims.measure.jackknife_measure`) applies it unchanged to the
pooled curve and to each leave-one-out curve.

Definitions (the paper gives none; these are ours, chosen to be robust to the pair-to-pair
noise of a pooled DEM curve):

initial width w0
    The mean of w over the first :data:`N_START` pairs with a finite width (the first pairs
    of a DEM curve can have no contained zone; the γ of w0 is reported with it).
smoothed curve
    A centred running mean over :data:`SMOOTH` consecutive pairs (shorter at the ends).
onset and end of the decrease
    With Δ = w0 − w_s: the onset γ_on is the first strain at which the smoothed curve falls to
    ``w0 − LEVEL · Δ``, the end γ_end the first strain after γ_on at which it falls to
    ``w_s + LEVEL · Δ`` (linear interpolation between the pairs around the crossing); NaN
    when Δ ≤ 0 or the curve never crosses.
late slope
    The least-squares slope dw/dγ of the (unsmoothed) curve over γ ≥ γ_end (at least
    :data:`MIN_POINTS` pairs, else NaN).
early rise (rods)
    The mean of w over the pairs after the first :data:`N_START` and before γ_on, minus w0.
    Not the maximum: the maximum of a noisy curve is biased upwards (a flat start would
    "rise"); the mean over a window that ends at the onset includes the first tenth of the
    decrease, so it is biased low, i.e. conservative (its false-alarm rate and power are
    measured in the tests).
reversal jump
    w0 of the reversed branch (γ from the reversal) minus w0 of the random start.
reversal plateau
    The slope over γ in :data:`PLATEAU` of the reversed branch, and its contrast with the
    slope over :data:`AFTER` (the final shrinking): plateau − after.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["AFTER", "LEVEL", "MIN_POINTS", "N_START", "PLATEAU", "SMOOTH", "crossing",
           "decrease_strains", "early_rise", "initial_width", "late_slope",
           "reversal_contrast", "reversal_jump", "slope", "smooth"]

#: pairs averaged for the initial width
N_START = 2
#: pairs of the centred running mean
SMOOTH = 3
#: fraction of w0 − w_s that defines the onset and the end of the decrease
LEVEL = 0.1
#: fewest pairs of a slope fit
MIN_POINTS = 3
#: strain window of the reversal plateau (the paper: from γ ≈ 0.1 to γ ≈ 0.5)
PLATEAU = (0.1, 0.5)
#: strain window of the shrinking after the plateau
AFTER = (0.5, 1.5)


def _finite(gamma, w) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(gamma, float)
    w = np.asarray(w, float)
    if g.shape != w.shape or g.ndim != 1:
        raise ValueError(f"gamma and w: expected 1-d arrays of one length, got shapes "
                         f"{g.shape} and {w.shape}")
    ok = np.isfinite(g) & np.isfinite(w)
    return g[ok], w[ok]


def smooth(w, k: int = SMOOTH) -> np.ndarray:
    """Centred running mean over ``k`` points (odd), shorter windows at the ends."""
    w = np.asarray(w, float)
    h = k // 2
    c = np.concatenate([[0.0], np.cumsum(w)])
    i = np.arange(w.size)
    lo, hi = np.clip(i - h, 0, w.size), np.clip(i + h + 1, 0, w.size)
    return (c[hi] - c[lo]) / (hi - lo)


def initial_width(gamma, w, n: int = N_START) -> float:
    """w0: the mean of the first ``n`` finite widths (NaN without any)."""
    _, w = _finite(gamma, w)
    return float(np.mean(w[:n])) if w.size else math.nan


def crossing(gamma, w, level: float, after: float = -math.inf) -> float:
    """The first γ > ``after`` at which ``w`` falls to ``level`` or below (linear
    interpolation from the pair before), NaN when it never does."""
    g, w = np.asarray(gamma, float), np.asarray(w, float)
    for k in np.flatnonzero((w <= level) & (g > after)):
        if k == 0 or g[k - 1] <= after:
            return float(g[k])
        w1, w2 = w[k - 1], w[k]
        t = (w1 - level) / (w1 - w2) if w1 != w2 else 1.0
        return float(g[k - 1] + t * (g[k] - g[k - 1]))
    return math.nan


def decrease_strains(gamma, w, w_s: float, level: float = LEVEL) -> tuple[float, float]:
    """(γ_on, γ_end) of the decrease from w0 to ``w_s`` (module docstring)."""
    g, w = _finite(gamma, w)
    w0 = initial_width(g, w)
    delta = w0 - w_s
    if not (np.isfinite(delta) and delta > 0) or g.size < 2:
        return math.nan, math.nan
    ws = smooth(w)
    on = crossing(g, ws, w0 - level * delta)
    end = crossing(g, ws, w_s + level * delta, after=on) if np.isfinite(on) else math.nan
    return on, end


def slope(gamma, w, lo: float, hi: float = math.inf) -> float:
    """Least-squares dw/dγ over ``lo <= γ <= hi`` (NaN with fewer than MIN_POINTS pairs)."""
    g, w = _finite(gamma, w)
    sel = (g >= lo) & (g <= hi)
    if sel.sum() < MIN_POINTS or np.ptp(g[sel]) == 0:
        return math.nan
    return float(np.polyfit(g[sel], w[sel], 1)[0])


def late_slope(gamma, w, gamma_end: float) -> float:
    """dw/dγ over γ ≥ ``gamma_end`` (the end of the decrease)."""
    return slope(gamma, w, gamma_end) if np.isfinite(gamma_end) else math.nan


def early_rise(gamma, w, gamma_on: float) -> float:
    """Mean of w over the pairs after the first N_START and before ``gamma_on``, minus w0
    (NaN without an onset or without such pairs)."""
    g, w = _finite(gamma, w)
    if not np.isfinite(gamma_on):
        return math.nan
    sel = (g < gamma_on) & (np.arange(g.size) >= N_START)
    if not sel.any():
        return math.nan
    return float(np.mean(w[sel]) - initial_width(g, w))


def reversal_jump(gamma_rev, w_rev, gamma_fwd, w_fwd) -> float:
    """w0 of the reversed branch minus w0 of the random start."""
    return initial_width(gamma_rev, w_rev) - initial_width(gamma_fwd, w_fwd)


def reversal_contrast(gamma_rev, w_rev) -> float:
    """Slope over :data:`PLATEAU` minus slope over :data:`AFTER` of the reversed branch
    (> 0: w decreases less on the plateau than after it)."""
    return slope(gamma_rev, w_rev, *PLATEAU) - slope(gamma_rev, w_rev, *AFTER)
