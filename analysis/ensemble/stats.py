"""Errors of an ensemble's pooled w(γ): the jackknife over realizations, the error against the
number of realizations, and the centre wander.

Jackknife (delete-one over realizations)
    The pooled estimate is recomputed with each realization left out in turn (pooling the
    other N − 1 from their grain sums); the standard error of every quantity θ (w, y0 and γ of
    each pair, y0_s, w_s) is ``sqrt((N − 1)/N · Σ_i (θ_(i) − mean θ_(.))²)``
    (:func:`analysis.band.stats.jackknife`).  It needs N ≥ 2.

Error against N (:func:`error_vs_n`)
    For subsets of m = 1..N realizations (random subsets, seeded), the mean over the pairs of
    the jackknife error of the surface w of the subset's pooled estimate (m ≥ 2); for m = 1
    the spread (standard deviation over the realizations) of the single-realization w, which
    is the error of one realization.  Independent realizations make it fall like m^-1/2.

Centre wander (:func:`centre_wander`)
    What the wander of the zone centre adds to the pooled stationary width.  Measured: the
    spread of the per-realization stationary centres ``y0_s^(r)`` (each realization alone, the
    same rule) and the rms spread of the per-pair centres over a realization's stationary
    pairs; both include the estimation noise of a centre, so they bound the true wander from
    above.  A Gaussian wander of standard deviation s adds s in quadrature to the erf width,
    so with ``wander_rms² = (N−1)/N · spread_r² + spread_pairs²`` (the variance of the centres
    about the pooled one) the pooled w_s would be ``w_s_without_wander =
    sqrt(w_s² − wander_rms²)`` without it; ``added_by_wander = w_s − w_s_without_wander``.
    Fitted, as a check: the average of the per-realization stationary profiles without and
    with each profile shifted onto the pooled centre, fitted unweighted (``w_uncentred``,
    ``w_centred``, ``added_in_quadrature = sqrt(max(w_uncentred² − w_centred², 0))``; the
    difference of two fits, noisy for small N).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

from analysis.band.stats import power_law_fit
from analysis.ensemble.pool import EnsembleProfiles, PoolEstimate, estimate, stationary_profile
from analysis.observables.profiles import fit_zone
from splitbase.stats import jackknife

__all__ = ["JackknifeErrors", "centre_wander", "error_vs_n", "jackknife_errors",
           "leave_one_out", "subset_sizes"]


@dataclass(frozen=True)
class JackknifeErrors:
    """Jackknife standard errors of a pooled estimate (NaN with fewer than 2 realizations).

    Attributes
    ----------
    w, y0 : dict of str to numpy.ndarray, shape (K,)
        Per layer, per pair.
    gamma : numpy.ndarray, shape (K,)
    y0_s, w_s : float
    complete : dict of str to numpy.ndarray of bool, shape (K,)
        Whether every leave-one-out fit of the pair succeeded (else its error is NaN).
    """

    w: dict
    y0: dict
    gamma: np.ndarray
    y0_s: float
    w_s: float
    complete: dict


def _jk(full: np.ndarray, loo: np.ndarray) -> np.ndarray:
    """Element-wise :func:`jackknife` of arrays ``full`` (K,) and ``loo`` (N, K)."""
    return np.array([jackknife(full[k], loo[:, k]) for k in range(full.size)])


def leave_one_out(ens: EnsembleProfiles, members=None, layers=None) -> list[PoolEstimate]:
    """The pooled estimates with each of ``members`` (default all) left out in turn (by
    position: a resample that draws a realization twice leaves out one copy); [] for fewer
    than two members.  What the jackknife of any derived quantity needs (the claims'
    estimators, :mod:`analysis.claims`, reuse them)."""
    members = list(range(ens.n_realizations)) if members is None else list(members)
    if len(members) < 2:
        return []
    return [estimate(ens, members[:i] + members[i + 1:], layers) for i in range(len(members))]


def jackknife_errors(ens: EnsembleProfiles, members=None, layers=None,
                     full: PoolEstimate | None = None,
                     loo: list[PoolEstimate] | None = None) -> JackknifeErrors:
    """Delete-one jackknife errors over the realizations ``members`` (default all).

    Parameters
    ----------
    ens : EnsembleProfiles
    members : sequence of int, optional
    layers : sequence of str, optional
        Layers to compute (default all).
    full : PoolEstimate, optional
        The estimate of all ``members`` (computed when not given).
    loo : list of PoolEstimate, optional
        :func:`leave_one_out` of ``members`` (computed when not given).

    Returns
    -------
    JackknifeErrors
    """
    members = list(range(ens.n_realizations)) if members is None else list(members)
    full = full if full is not None else estimate(ens, members, layers)
    layers = list(full.w)
    loo = loo if loo is not None else leave_one_out(ens, members, layers)
    k = ens.n_pairs
    nan_k = np.full(k, np.nan)
    if not loo:
        return JackknifeErrors({ly: nan_k for ly in layers}, {ly: nan_k for ly in layers},
                               nan_k, math.nan, math.nan,
                               {ly: np.zeros(k, bool) for ly in layers})
    w = {ly: _jk(full.w[ly], np.array([e.w[ly] for e in loo])) for ly in layers}
    y0 = {ly: _jk(full.y0[ly], np.array([e.y0[ly] for e in loo])) for ly in layers}
    complete = {ly: np.all([e.ok[ly] for e in loo], axis=0) for ly in layers}
    gamma = _jk(full.gamma, np.array([e.gamma for e in loo]))
    return JackknifeErrors(w=w, y0=y0, gamma=gamma,
                           y0_s=jackknife(full.y0_s, [e.y0_s for e in loo]),
                           w_s=jackknife(full.w_s, [e.w_s for e in loo]), complete=complete)


def subset_sizes(n: int, max_sizes: int = 12) -> list[int]:
    """Subset sizes 1..n for :func:`error_vs_n`: all of them up to ``max_sizes``, else
    about ``max_sizes`` log-spaced ones (always 1, 2 and n)."""
    if n <= max_sizes:
        return list(range(1, n + 1))
    grid = np.unique(np.round(np.geomspace(1, n, max_sizes)).astype(int))
    return sorted({1, 2, n, *grid.tolist()})


def error_vs_n(ens: EnsembleProfiles, n_subsets: int = 4, seed: int = 0,
               sizes: list[int] | None = None) -> pd.DataFrame:
    """The error of the surface w(γ) against the number of realizations pooled.

    Parameters
    ----------
    ens : EnsembleProfiles
    n_subsets : int
        Random subsets per size (all distinct subsets when there are fewer); the errors are
        averaged over them.
    seed : int
        Seed of the subset choice.
    sizes : list of int, optional
        Subset sizes (default :func:`subset_sizes`).

    Returns
    -------
    pandas.DataFrame
        One row per size: ``n_realizations``, ``n_subsets``, ``method`` (``spread`` for 1,
        ``jackknife`` above), ``w_err_mean [m]`` (mean over pairs and subsets),
        ``w_err_rel_mean [1]`` (of w_err / w), ``reference [m]`` (``c · N^-1/2`` fitted through
        the points), and in ``attrs`` the fitted exponent ``slope`` ± ``slope_err``.
    """
    n = ens.n_realizations
    rng = np.random.default_rng(seed)
    singles = [estimate(ens, [r], ["surface"]) for r in range(n)]
    rows = []
    for m in sizes or subset_sizes(n):
        if m == 1:
            if n < 2:
                continue
            w = np.array([e.w["surface"] for e in singles])
            with warnings.catch_warnings():  # pairs no single realization could fit: NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                err = np.nanstd(w, axis=0, ddof=1)
                rel = err / np.nanmean(w, axis=0)
            rows.append(_row(1, n, "spread", err, rel))
            continue
        subsets = _subsets(n, m, n_subsets, rng)
        errs, rels = [], []
        for sub in subsets:
            full = estimate(ens, sub, ["surface"])
            jk = jackknife_errors(ens, sub, ["surface"], full=full)
            errs.append(jk.w["surface"])
            rels.append(jk.w["surface"] / full.w["surface"])
        rows.append(_row(m, len(subsets), "jackknife", np.concatenate(errs),
                         np.concatenate(rels)))
    df = pd.DataFrame(rows)
    if len(df) >= 2:
        slope, slope_err, _ = power_law_fit(df["n_realizations"], df["w_err_mean [m]"])
        good = np.isfinite(df["w_err_mean [m]"]) & (df["w_err_mean [m]"] > 0)
        c = float(np.exp(np.mean(np.log(df.loc[good, "w_err_mean [m]"])
                                 + 0.5 * np.log(df.loc[good, "n_realizations"]))))
        df["reference [m]"] = c / np.sqrt(df["n_realizations"])
    else:
        slope = slope_err = math.nan
        df["reference [m]"] = np.nan
    df.attrs.update(slope=slope, slope_err=slope_err)
    return df


def _row(m: int, n_sub: int, method: str, err: np.ndarray, rel: np.ndarray) -> dict:
    with np.errstate(invalid="ignore"):
        return {"n_realizations": m, "n_subsets": n_sub, "method": method,
                "w_err_mean [m]": float(np.nanmean(err)) if np.isfinite(err).any()
                else math.nan,
                "w_err_rel_mean [1]": float(np.nanmean(rel)) if np.isfinite(rel).any()
                else math.nan}


def _subsets(n: int, m: int, k: int, rng: np.random.Generator) -> list[list[int]]:
    if m == n:
        return [list(range(n))]
    if math.comb(n, m) <= k:
        return [list(c) for c in combinations(range(n), m)]
    out: list[list[int]] = []
    while len(out) < k:
        sub = sorted(rng.choice(n, m, replace=False).tolist())
        if sub not in out:
            out.append(sub)
    return out


def centre_wander(ens: EnsembleProfiles, pooled: PoolEstimate,
                  singles: list[PoolEstimate]) -> dict:
    """How much the wander of the zone centre broadens the pooled stationary profile.

    Parameters
    ----------
    ens : EnsembleProfiles
    pooled : PoolEstimate
        The estimate of all realizations.
    singles : list of PoolEstimate
        The estimate of each realization alone.

    Returns
    -------
    dict
        ``y0_s_spread [m]`` (std over realizations of ``y0_s^(r)``),
        ``y0_pair_spread [m]`` (rms over realizations of the std of the per-pair centres over
        the stationary pairs), ``wander_rms [m]``, ``w_s_without_wander [m]``,
        ``added_by_wander [m]``, ``w_uncentred [m]``, ``w_centred [m]``,
        ``added_in_quadrature [m]`` (see the module docstring), ``w_s_single_mean [m]`` and
        ``w_s_single_spread [m]``.
    """
    fraction = float(ens.params.get("stationary_fraction", 1 / 3))
    y0s = np.array([e.y0_s for e in singles])
    ws = np.array([e.w_s for e in singles])
    profs, pair_sd = [], []
    for r in range(ens.n_realizations):
        d = ens.pool([r])["surface"]["D"]
        mean, _, k0 = stationary_profile(d, fraction)
        profs.append(mean)
        y0_pairs = singles[r].y0["surface"][k0:]
        if np.isfinite(y0_pairs).sum() > 1:
            pair_sd.append(np.nanstd(y0_pairs, ddof=1))
    x = ens.x
    shifts = np.where(np.isfinite(y0s), y0s - pooled.y0_s, 0.0)
    centred = [_shift(x, p, s) for p, s in zip(profs, shifts, strict=True)]
    w_unc = _mean_width(x, profs)
    w_cen = _mean_width(x, centred)
    with np.errstate(invalid="ignore"):
        added = math.sqrt(max(w_unc**2 - w_cen**2, 0.0)) if np.isfinite(w_unc + w_cen) \
            else math.nan
    n = ens.n_realizations
    spread_r = float(np.nanstd(y0s, ddof=1)) if n > 1 else math.nan
    spread_p = float(np.sqrt(np.mean(np.square(pair_sd)))) if pair_sd else math.nan
    rms = math.sqrt(np.nan_to_num(spread_r) ** 2 * (n - 1) / n + np.nan_to_num(spread_p) ** 2)
    w0 = math.sqrt(max(pooled.w_s**2 - rms**2, 0.0))
    return {"y0_s_spread [m]": spread_r, "y0_pair_spread [m]": spread_p,
            "wander_rms [m]": rms, "w_s_without_wander [m]": w0,
            "added_by_wander [m]": pooled.w_s - w0,
            "w_uncentred [m]": w_unc, "w_centred [m]": w_cen,
            "added_in_quadrature [m]": added,
            "w_s_single_mean [m]": float(np.nanmean(ws)) if np.isfinite(ws).any()
            else math.nan,
            "w_s_single_spread [m]": float(np.nanstd(ws, ddof=1)) if n > 1 else math.nan}


def _shift(x: np.ndarray, prof: np.ndarray, s: float) -> np.ndarray:
    """The profile moved by −s (its value at x + s placed at x); ends held constant."""
    good = np.isfinite(prof)
    if good.sum() < 2:
        return prof
    return np.interp(x + s, x[good], prof[good])


def _mean_width(x: np.ndarray, profs: list[np.ndarray]) -> float:
    """Width of the unweighted erf fit of the mean of profiles (a like-for-like check: the
    standard errors over a few stationary pairs are too noisy to weight by)."""
    with np.errstate(invalid="ignore"):
        mean = np.nanmean(np.array(profs), axis=0)
    fit = fit_zone(x, mean)
    return float(fit.w) if fit.ok else math.nan
