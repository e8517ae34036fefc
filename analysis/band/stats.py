"""Statistics helpers of the band-model analysis: power-law fits and region means."""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["power_law_fit", "region_stats"]


def power_law_fit(x, y, y_err=None) -> tuple[float, float, float]:
    """Fit ``y = c · x^p`` by weighted least squares in log-log.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Positive values; non-finite points are dropped.
    y_err : array_like, shape (n,), optional
        Standard errors of ``y`` (weights ``y/y_err`` in log space).

    Returns
    -------
    p, p_err, c : float
        Exponent, its standard error (scaled by the reduced χ² when > 1; NaN for two
        points without errors) and prefactor.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    e = np.ones_like(y) * np.nan if y_err is None else np.asarray(y_err, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    x, y, e = x[ok], y[ok], e[ok]
    nan = float("nan")
    if x.size < 2:
        return nan, nan, nan
    lx, ly = np.log(x), np.log(y)
    sig = e / y
    weighted = bool(np.all(np.isfinite(sig) & (sig > 0)))
    wts = 1.0 / sig if weighted else np.ones_like(ly)
    # "unscaled": the covariance inv(AᵀWA) of the weights as given; it is scaled below by
    # max(1, χ²/dof) (weighted) or the residual variance (unweighted), while polyfit's
    # cov=True would always scale by χ²/dof (and refuses two points).
    coef, cov = np.polyfit(lx, ly, 1, w=wts, cov="unscaled")
    resid = (ly - np.polyval(coef, lx)) * wts
    dof = x.size - 2
    if weighted:
        chi2 = float(resid @ resid) / dof if dof > 0 else 1.0
        cov = cov * max(1.0, chi2)
    elif dof > 0:
        cov = cov * float(resid @ resid) / dof
    else:
        cov = cov * nan
    return float(coef[0]), float(np.sqrt(cov[0, 0])), float(np.exp(coef[1]))


def region_stats(values: np.ndarray, regions: dict[str, np.ndarray]) -> pd.DataFrame:
    """Mean and spread of a per-realization field over regions of its sites.

    Parameters
    ----------
    values : numpy.ndarray, shape (R, H, W)
        The field of each realization (e.g. the final μ_eff).
    regions : dict of str to numpy.ndarray of bool, shape (R, H, W)
        Region name -> mask of its sites; the first region is the reference of
        ``fraction_of_zone``.

    Returns
    -------
    pandas.DataFrame
        Index ``region``; columns ``n_sites`` (over all realizations), ``mu_mean``,
        ``mu_std`` (pooled over sites and realizations), ``mu_mean_err`` (standard error from
        the spread of the per-realization means), ``mu_mean_spread`` (that spread),
        ``fraction_of_zone``.
    """
    mu = values
    n_zone = next(iter(regions.values())).sum()
    rows = {}
    for name, m in regions.items():
        vals = mu[m]
        per_real = np.array(
            [mu[r][m[r]].mean() if m[r].any() else np.nan for r in range(mu.shape[0])]
        )
        per_real = per_real[np.isfinite(per_real)]
        rows[name] = {
            "n_sites": int(m.sum()),
            "mu_mean": float(vals.mean()) if vals.size else float("nan"),
            "mu_std": float(vals.std(ddof=1)) if vals.size > 1 else float("nan"),
            "mu_mean_err": float(per_real.std(ddof=1) / np.sqrt(per_real.size))
            if per_real.size > 1 else float("nan"),
            "mu_mean_spread": float(per_real.std(ddof=1))
            if per_real.size > 1 else float("nan"),
            "fraction_of_zone": float(m.sum() / n_zone) if n_zone else float("nan"),
        }
    df = pd.DataFrame.from_dict(rows, orient="index")
    df.index.name = "region"
    return df
