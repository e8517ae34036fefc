"""The zone-width estimator: bias and spread of candidates on DEM-like synthetic profiles.

Run with ``splitbottom bench estimator [--n 300] [--quick] [--seed 0]`` (the table) and
``splitbottom bench estimator --noise RUN_DIR ...`` (the noise structure of real DEM runs).

Synthetic profiles (:func:`synthetic_pairs`) copy the noise structure measured on this
project's DEM dumps (``--noise``, documented in :doc:`/science/definitions`): a straight cell
36 d wide in bins of 1 d; per frame pair ``Binomial(8, 0.8)`` grains per bin (mean 6.4,
variance/mean 0.2, as measured); each grain's normalised displacement is the expected profile
plus Gaussian noise of standard deviation ``s_floor + s_zone·sqrt(D(1 − D))`` (measured:
``s_zone ≈ 0.28``, ``s_floor ≈ 0.004``); the expected profile is a generalised-normal CDF
of shape ``β`` (``β = 2`` is the erf; the demo's pooled profiles give ``β = 1.6–2.0``) scaled
so that the standard deviation of ``dD/dy`` is ``w``.  With ``--wander`` each pair's zone also
fluctuates coherently (its own ``w`` and ``y0``, as the measured single-pair scatter demands).

The estimand ("true w"): the standard deviation of ``dD/dy`` of the expected profile (the
second moment of the strain-rate profile, shape-free; for an erf profile it is the ``w`` of
:func:`analysis.erffit.erf_profile`).  For a pooled profile with zone fluctuations the
estimand is that of the expected pooled profile, ``sqrt(<w_k²> + var(y0_k))``.

Regimes: one frame pair; ``pairs`` pooled (a run's stationary profile: 20 pairs; a pooled
ensemble's γ point: 4 realizations).  Candidates: see :data:`ESTIMATORS`.  The JSON goes
through ``benchmarks/_results.py``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.special import gamma as gamma_fn
from scipy.stats import gennorm

from analysis.erffit import fit_erf
from analysis.observables.profiles import binned_mean, fit_zone

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

HALF, BIN = 18.0, 1.0  # cell half-width and bin, in d
OCC_N, OCC_P = 8, 0.8  # grains per bin per pair ~ Binomial(8, 0.8)
S_FLOOR, S_ZONE = 0.004, 0.28


def expected_profile(y, y0, w, beta):
    """Generalised-normal CDF of shape ``beta`` whose derivative has standard deviation w."""
    s = w * np.sqrt(gamma_fn(1.0 / beta) / gamma_fn(3.0 / beta))
    return gennorm.cdf((np.asarray(y, float) - y0) / s, beta)


def synthetic_pairs(rng, n_pairs, w, beta, s_zone=S_ZONE, s_floor=S_FLOOR, wander=(0.0, 0.0)):
    """Per-grain (y, D) of ``n_pairs`` frame pairs pooled, and the estimand.

    ``wander = (s_w, s_y0)``: relative sd of each pair's width and sd of its centre (d).
    """
    edges = np.arange(-HALF, HALF + BIN / 2, BIN)
    ys, ds, w2, y0s = [], [], [], []
    for _ in range(n_pairs):
        wk = w * (1.0 + wander[0] * rng.standard_normal()) if wander[0] else w
        wk = max(wk, 0.3 * w)
        y0k = wander[1] * rng.standard_normal() if wander[1] else 0.0
        counts = rng.binomial(OCC_N, OCC_P, edges.size - 1)
        y = np.repeat(edges[:-1], counts) + BIN * rng.random(counts.sum())
        mean = expected_profile(y, y0k, wk, beta)
        sd = s_floor + s_zone * np.sqrt(mean * (1.0 - mean))
        ys.append(y)
        ds.append(mean + sd * rng.standard_normal(y.size))
        w2.append(wk * wk)
        y0s.append(y0k)
    true = float(np.sqrt(np.mean(w2) + np.var(y0s)))
    return np.concatenate(ys), np.concatenate(ds), edges, true


# ---------------------------------------------------------------- candidate estimators
def _erf_weighted(x, m, sem, b):
    f = fit_zone(x, m, sem, bin_width=b)
    return f.w if f.ok else np.nan


def _erf_unweighted(x, m, sem, b):
    f = fit_zone(x, m, None, bin_width=b)
    return f.w if f.ok else np.nan


def _erf_window(x, m, sem, b, k=3.0):
    f = fit_zone(x, m, None, bin_width=b)
    if not f.ok:
        return np.nan
    near = np.abs(x - f.y0) <= k * f.w
    g = fit_zone(x[near], m[near], None, bin_width=b)
    return g.w if g.ok else np.nan


def _erf_plateaus(x, m, sem, b):
    from scipy.optimize import curve_fit

    from analysis.erffit import erf_profile
    f = fit_zone(x, m, None)
    good = np.isfinite(m)
    if not f.ok:
        return np.nan
    try:
        p, _ = curve_fit(lambda y, y0, w, lo, hi: lo + (hi - lo) * erf_profile(y, y0, w),
                         x[good], m[good], p0=[f.y0, f.w, 0.0, 1.0])
    except RuntimeError:
        return np.nan
    w2 = p[1] ** 2 - b * b / 12.0
    return float(np.sqrt(w2)) if w2 > 0 else np.nan


def _moment(x, m, sem, b, window=None):
    good = np.isfinite(m)
    x, m = x[good], m[good]
    dd = np.diff(m)
    mid = 0.5 * (x[1:] + x[:-1])
    if window is not None:
        f = fit_zone(x, m, None)
        if not f.ok:
            return np.nan
        keep = np.abs(mid - f.y0) <= window * f.w
        dd, mid = dd[keep], mid[keep]
    tot = dd.sum()
    mu = np.sum(dd * mid) / tot
    var = np.sum(dd * (mid - mu) ** 2) / tot - np.mean(np.diff(x)) ** 2 / 12.0 - b * b / 12.0
    return float(np.sqrt(var)) if var > 0 else np.nan


ESTIMATORS = {
    "erf weighted": _erf_weighted,
    "erf unweighted": _erf_unweighted,
    "erf unweighted, |y-y0|<3w": _erf_window,
    "erf free plateaus": _erf_plateaus,
    "moment, whole cell": _moment,
    "moment, |y-y0|<4w": lambda x, m, s, b: _moment(x, m, s, b, window=4.0),
}


def run_case(rng, n, w, beta, pairs, estimators, s_zone=S_ZONE, wander=(0.0, 0.0)):
    """Relative bias, its standard error, relative spread and failures per estimator."""
    vals = {k: [] for k in estimators}
    for _ in range(n):
        y, d, edges, true = synthetic_pairs(rng, pairs, w, beta, s_zone, wander=wander)
        mean, sem, _ = binned_mean(y, d, edges)
        x = 0.5 * (edges[1:] + edges[:-1])
        for key, est in estimators.items():
            vals[key].append(est(x, mean, sem, BIN) / true - 1.0)
    out = {}
    for key, v in vals.items():
        v = np.asarray(v)
        ok = np.isfinite(v)
        k = int(ok.sum())
        out[key] = {"bias": float(np.mean(v[ok])) if k else np.nan,
                    "bias_se": float(np.std(v[ok], ddof=1) / np.sqrt(k)) if k > 1 else np.nan,
                    "spread": float(np.std(v[ok], ddof=1)) if k > 1 else np.nan,
                    "failed": int(n - k)}
    return out
