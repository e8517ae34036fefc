"""Bootstrap over DEM realizations: the part of the parameter errors due to the DEM ensemble.

Each of ``n_boot`` refits draws N realizations with replacement, re-pools them with the
target's ``pool``, weights the re-pooled curve with the full ensemble's errors
(:func:`resample_curve`) and refits the shape at the calibration's H̃ on the model curves already
evaluated there (the cached grid and refinement points; no new model run): σ_r/m_r from a
parabola through the evaluated ratios within two grid spacings of the bootstrap minimum of
the profiled χ²
(2-D with γ0: the best evaluated point), the strain scale from that curve's profile, and
``a = w_s / (w̃_s f_tail)`` with the re-pooled stationary width and the model's amplitude at
the data's tail strains (:meth:`~analysis.calibration.objective._Objective.amplitude`, as the
calibration's a).  H̃ is kept at the calibration's.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pandas as pd

from analysis.calibration.checks import at_bound
from analysis.calibration.data import validate_curve
from analysis.calibration.model import ModelCache, _band_params, model_curve
from analysis.calibration.objective import _Objective, tail_mask

__all__ = ["boot_std", "bootstrap", "bound_note", "draws", "resample_curve", "stationary_error"]


def _tail_mean(data: pd.DataFrame) -> float:
    return float(data["w"][tail_mask(data["gamma"])].mean())


def _candidates(obj: _Objective, H: int):
    """The evaluated (ratio, γ0) at H̃ with the fit's seed, and their model curves."""
    seen, out = set(), []
    view = ModelCache(None)
    view.mem = obj.cache.mem  # the same curves; hits not counted in the calibration's cache
    cfg = obj.cfg
    for r in obj.rows:
        key = (round(r["ratio"], 12), round(r["gamma0"], 12))
        if r["H_tilde"] != H or r["seed"] != cfg.seed or key in seen:
            continue
        seen.add(key)
        p = _band_params(cfg, H, r["ratio"], r["gamma0"], obj.cover)
        out.append((r["ratio"], r["gamma0"], model_curve(p, cfg.seed, obj.cover, view)))
    return out


def _refit(ob: _Objective, cands, fit_gamma0: bool, window: float):
    """(ratio, γ0, s, w̃_s f_tail, χ²) of the best candidate, the ratio refined by a parabola
    through the candidates within ``window`` of it; the amplitude ``w̃_s f_tail`` (each
    candidate's at its own best s) and s interpolated to the refined ratio."""
    prof = [ob.profile(m) for _, _, m in cands]
    amp = [ob.amplitude(m, p[1]) for (_, _, m), p in zip(cands, prof, strict=True)]
    c2 = np.array([p[0] for p in prof])
    k = int(np.argmin(c2))
    ratio, gamma0, m = cands[k]
    if not fit_gamma0:
        rr = np.array([c[0] for c in cands])
        near = np.abs(rr - ratio) <= window
        if len(np.unique(rr[near])) >= 3:
            c = np.polyfit(rr[near], c2[near], 2)
            if c[0] > 0:
                ratio = float(np.clip(-c[1] / (2 * c[0]), rr[near].min(), rr[near].max()))
        srt = np.argsort(rr)
        w_s = float(np.interp(ratio, rr[srt], [amp[i] for i in srt]))
        s = float(np.exp(np.interp(ratio, rr[srt], np.log([prof[i][1] for i in srt]))))
    else:
        w_s, s = amp[k], prof[k][1]
    return ratio, gamma0, s, w_s, float(c2[k])


def draws(target, cfg, w_s_given: float | None) -> tuple[list, Counter]:
    """The ``cfg.n_boot`` re-pooled resamples of the target's realizations (drawn with
    ``cfg.boot_seed``): ``[(curve, w_s), ...]`` with each resample's stationary width, and the
    reasons of the skipped ones.  Empty when the bootstrap is off or impossible."""
    skipped: Counter = Counter()
    if cfg.n_boot <= 0 or not target.can_bootstrap:
        return [], skipped
    reals = list(target.realizations)
    n = len(reals)
    rng = np.random.default_rng(cfg.boot_seed)
    base_tail = _tail_mean(validate_curve(target.curve))
    full = target.pool(reals)
    out = []
    for _ in range(cfg.n_boot):
        pick = rng.integers(0, n, n)
        try:
            cb = validate_curve(resample_curve(target.pool([reals[i] for i in pick]), full),
                                "bootstrap resample")
        except ValueError as exc:  # e.g. every draw the same realization: w_err = 0
            skipped[str(exc).removeprefix("bootstrap resample: ")] += 1
            continue
        w_s = (w_s_given * _tail_mean(cb) / base_tail) if w_s_given else _tail_mean(cb)
        out.append((cb, w_s))
    return out, skipped


def stationary_error(data: pd.DataFrame, resamples: list, w_s: float,
                     n_realizations: int | None = None) -> float:
    """σ of the stationary width w_s [d] in the height term of the profile.

    With resamples over realizations: their spread of w_s, times ``√(N/(N − 1))`` when the
    number ``N`` of realizations is given (the bootstrap's variance of a mean of ``N`` is
    ``(N − 1)/N`` of the standard error's square: 0.87× in σ for the demo's 4).  Else the
    tail's ``w_err`` taken as fully correlated, ``sqrt(mean(w_err²))`` over the last third of
    the γ range: the points of a pooled curve share its realizations, so the tail mean is not
    ``n`` independent measurements (dividing by ``sqrt(n)`` would understate it); without
    ``w_err`` the tail's standard deviation, on the same grounds.  ``w_s`` only scales the
    fallback of a single point (10 % of it).
    """
    if len(resamples) >= 2:
        n = int(n_realizations or 0)
        k = math.sqrt(n / (n - 1)) if n >= 2 else 1.0
        return k * float(np.std([v for _, v in resamples], ddof=1))
    tail = data[tail_mask(data["gamma"])]
    e = tail["w_err"].to_numpy(float)
    if len(e) and np.all(np.isfinite(e)):
        return float(np.sqrt(np.mean(e ** 2)))
    if len(tail) >= 2:
        return float(tail["w"].std(ddof=1))
    return 0.1 * float(w_s)


def bootstrap(obj: _Objective, target, H: int, w_s_given: float | None,
              notes: list[str], resamples: list | None = None) -> pd.DataFrame | None:
    """Refit ``cfg.n_boot`` re-pooled resamples of the target's realizations.

    Parameters
    ----------
    obj : _Objective
        The calibration's objective (its evaluated model curves are reused).
    target : CalibrationTarget
        With ``realizations`` (>= 2) and ``pool``.
    H : int
        The calibration's H̃.
    w_s_given : float or None
        A stationary width given by the caller (d): each resample's is then scaled by the
        ratio of its tail mean to the pooled curve's; None uses each resample's tail mean.
    notes : list of str
        Appended to (resamples that could not be pooled or validated).
    resamples : list, optional
        :func:`draws` made before (the same resamples; pooled once).

    Returns
    -------
    pandas.DataFrame or None
        One row per refit: ``ratio, gamma0, strain_scale, a_d, w_stationary_d, chi2``; None
        when the bootstrap is off or impossible.
    """
    cfg = obj.cfg
    if cfg.n_boot <= 0 or not target.can_bootstrap:
        return None
    cands = _candidates(obj, H)
    if len(cands) < 3:
        notes.append("bootstrap skipped: fewer than 3 model curves evaluated at the best H̃")
        return None
    # two coarse-grid spacings: the grid points there and the refinement points between
    window = 2.01 * (cfg.ratio_bounds[1] - cfg.ratio_bounds[0]) / (cfg.n_grid - 1)
    skipped: Counter = Counter()
    if resamples is None:
        resamples, skipped = draws(target, cfg, w_s_given)
    rows = []
    for cb, w_s in resamples:
        cb = cb[cb["gamma"].to_numpy(float) >= cfg.gamma_min].reset_index(drop=True)
        if len(cb) < 5:
            skipped[f"fewer than 5 points at gamma >= {cfg.gamma_min:g}"] += 1
            continue
        # w_s of a resample is measured where the data's was
        ob = _Objective(cb, w_s, cfg, obj.cache, None, cover=obj.cover, g_tail=obj.g_tail)
        ratio, gamma0, s, amp, c2 = _refit(ob, cands, cfg.fit_gamma0, window)
        rows.append({"ratio": ratio, "gamma0": gamma0, "strain_scale": s,
                     "a_d": w_s / amp, "w_stationary_d": w_s, "chi2": c2})
    for reason, count in skipped.items():
        notes.append(f"bootstrap: {count} of {cfg.n_boot} resamples skipped ({reason})")
    note = bound_note([r["ratio"] for r in rows], cfg.ratio_bounds)
    if note:
        notes.append(note)
    if len(rows) < 2:
        return None
    return pd.DataFrame(rows)


def resample_curve(resample: pd.DataFrame, full: pd.DataFrame) -> pd.DataFrame:
    """A resample's w(γ) weighted as the full ensemble's fit is: its ``w_err`` and
    ``gamma_err`` replaced by those of the pool of all realizations (``full``), matched by
    ``pair`` (by position when a pool has no ``pair`` and the lengths agree).

    The resample's own jackknife errors, from 4 draws of which some repeat, scatter
    pointwise by a factor of ~100 around the full ensemble's (measured on
    ``calib_glass_beads_straight``: 0.009–6.7 ×); a handful of points with a tiny error then
    decide the refit and resamples jump to a corner of the parameter range.  The bootstrap
    measures how the parameters move when the realizations are redrawn, with the weights of
    the estimator held fixed.
    """
    out = resample.copy()
    if "pair" in resample.columns and "pair" in full.columns:
        errs = full.set_index("pair")[["w_err", "gamma_err"]]
        keep = out["pair"].isin(errs.index).to_numpy()
        out = out[keep].reset_index(drop=True)
        out["w_err"] = errs.loc[out["pair"], "w_err"].to_numpy()
        out["gamma_err"] = errs.loc[out["pair"], "gamma_err"].to_numpy()
    elif len(out) == len(full):
        out["w_err"] = full["w_err"].to_numpy()
        out["gamma_err"] = full["gamma_err"].to_numpy()
    return out


def bound_note(ratios, bounds) -> str:
    """A note when bootstrap refits put σ_r/m_r at a bound of its range ("" when none do):
    the resamples then switch to another valley of χ² and the spread is not a small-error
    estimate."""
    lo, hi = bounds
    at = sum(at_bound(r, lo, hi) for r in ratios)
    if not at:
        return ""
    return (f"bootstrap: {at} of {len(ratios)} refits put σ_r/m_r at a bound of its range "
            f"[{lo:g}, {hi:g}]: resamples of the DEM realizations switch to another χ² valley, "
            f"so the ensemble does not pin the solution (more realizations would)")


def boot_std(df: pd.DataFrame | None, col: str, log: bool = False) -> float:
    """Standard deviation of a bootstrap column.

    Parameters
    ----------
    df : pandas.DataFrame or None
        The bootstrap table of :func:`bootstrap`.
    col : str
        Column name.
    log : bool
        Spread of the log times the geometric mean (for positive scale parameters).

    Returns
    -------
    float
        NaN without at least two refits.
    """
    if df is None or len(df) < 2:
        return math.nan
    v = df[col].to_numpy(float)
    if log and np.all(v > 0):
        return float(np.exp(np.mean(np.log(v))) * np.std(np.log(v), ddof=1))
    return float(np.std(v, ddof=1))
