"""The profile over H̃ and the intervals a calibration reports.

At every scanned lattice H̃ the shape fit gives the best σ_r/m_r (and γ0), s, the shape's χ²
and the model's stationary width w̃_s.  The lattice length is ``a = H/H̃`` (the filling height
H is known: the height condition ``H̃ · a = H`` holds exactly), and the model then *predicts*
the stationary width ``a · w̃_s``; the height term measures that prediction against the
measured ``w_s`` in rows::

    mismatch(H̃)   = H̃ − H · w̃_s(H̃) / w_s
    σ_mismatch(H̃) = (H · w̃_s / w_s) · hypot(σ(w̃_s)/w̃_s, σ(w_s)/w_s)
    χ²_tot(H̃)     = χ²_shape(H̃) / c + (mismatch / σ_mismatch)²,   c = max(1, min χ²_shape/dof)

(``c = min χ²_shape/dof`` without ``w_err``: the shape's χ² has no scale then).  σ(w_s) is the
spread of w_s over the bootstrap over realizations when the target has them; else the tail's
``w_err`` taken as fully correlated (a pooled curve's points share the realizations), see
:func:`~analysis.calibration.bootstrap.stationary_error`.

The model's finite ensemble (one seed for every curve of a lattice, R paths) moves a
lattice's χ²_tot by far more than these thresholds: the model curve's noise is correlated
along γ, which the per-point model error in the χ² variance does not describe (measured on
one bench target at R = 128: the same lattice's χ²_tot over 4 model seeds 40 / 59 / 20 / 24 at
H̃ = 6, 33 / 50 / 54 / 38 at H̃ = 4).  So with ``n_seed_boot`` > 0 each scanned lattice's
χ²_tot is the mean over ``n_seed_boot`` further seeds at the lattice's best point (the fit's
seed, which chose the point, left out; ``seed_offset`` the mean's difference from the fit's
seed's value), and the
*model-noise allowance* is the σ of a difference of two lattices' means from their spread
pooled over the lattices (:func:`seed_profile`; with a fixed H̃
the seed refits' spread at that lattice).

Intervals (68 % and 95 %: ``Δχ²_tot`` up to the quantiles of χ²₁ plus the model's normal noise
of σ = the model-noise allowance, 1 and 3.84 without it; :func:`thresholds`): H̃'s from
χ²_tot interpolated linearly between lattices (so the interval contains every admissible
lattice, ``χ²_tot ≤ min + t95``),
a's ``= H / H̃``'s; σ_r/m_r's, s's (and γ0's) the union over the admissible lattices of each
lattice's own interval, ``χ²_shape(H̃, ·)/c + height term(H̃) + seed_offset(H̃) ≤ min χ²_tot
+ Δ`` over the evaluated model curves there.  An interval whose 95 % end reaches a bound of the
searched range is *one-sided* (``"lower"``: open towards the range's lower bound, i.e. the data
give only an upper limit; ``"upper"`` the opposite; ``"both"`` when it spans the range).  A
parameter is *identifiable* when its 95 % interval is two-sided and ``hi95 ≤``
:data:`IDENT_FACTOR` ``· lo95``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from analysis.calibration.config import MIN_H_TILDE

__all__ = ["DCHI2", "IDENT_FACTOR", "PARAM_DISPLAY", "at_model_floor", "interval_entry",
           "profile_intervals"]

#: How a calibrated parameter is written (notes, summaries, coverage notes, plots): interval
#: name -> (symbol, unit, number format).
PARAM_DISPLAY = {"H_tilde": ("H̃", "", ".3g"), "a_d": ("a", "d", ".3g"),
                 "ratio": ("σ_r/m_r", "", ".3f"), "strain_scale": ("s", "", ".3g"),
                 "gamma0": ("γ0", "", ".3g")}

#: Δχ² of the 68 % and 95 % intervals of one parameter.
DCHI2 = {"68": 1.0, "95": 3.841458820694124}

#: The normal quantiles of the two levels (a curvature error's z · σ).
_Z = {"68": 1.0, "95": 1.959963984540054}

#: The probability content of the two levels.
_P = {"68": 0.6826894921370859, "95": 0.95}

#: Gauss–Hermite nodes and weights (probabilists', normalised) for E over a standard normal.
_GH_Z, _GH_W = np.polynomial.hermite_e.hermegauss(96)
_GH_W = _GH_W / _GH_W.sum()


def noisy_chi2_quantile(p: float, allowance: float) -> float:
    """The ``p`` quantile of ``X + ε``, X ~ χ²₁ (the data's Δχ² at the truth) and ε ~ N(0, A²)
    (the model's finite-ensemble noise of a difference of two lattices' χ²_tot, A the
    allowance): ``P(X + ε ≤ t) = E_Z[Φ((t − Z²)/A)]``, Z standard normal, by Gauss–Hermite
    quadrature and a root in t.  ``A = 0`` gives χ²₁'s own quantile (1 and 3.84)."""
    from scipy import optimize, stats

    a = float(allowance)
    if not a > 0:
        return float(stats.chi2.ppf(p, 1))
    z2 = _GH_Z ** 2

    def f(t):
        return float(np.sum(_GH_W * stats.norm.cdf((t - z2) / a))) - p

    lo, hi = -10.0 * a, float(stats.chi2.ppf(p, 1)) + 10.0 * a
    return float(optimize.brentq(f, lo, hi, xtol=1e-10))


def noisy_chi2_sf(x: float, dof: int, allowance: float) -> float:
    """``P(X + ε ≥ x)``, X ~ χ² with ``dof`` degrees of freedom and ε ~ N(0, A²) (the model's
    finite-ensemble noise, as in :func:`noisy_chi2_quantile`): ``E_Z[sf(x − A Z)]``, Z
    standard normal; the survival function is 1 for ``Z > x/A``, which gives ``Φ̄(x/A)``, and
    the rest is one quadrature (``scipy.integrate.quad``: the kink at ``x/A`` defeats a fixed
    Gauss–Hermite rule, 1.5 % off at A = 10).  ``A = 0`` gives χ²'s own survival function."""
    from scipy import integrate, stats

    a, x = float(allowance), float(x)
    if not a > 0:
        return float(stats.chi2.sf(x, dof))
    edge = x / a
    rest, _ = integrate.quad(lambda z: stats.norm.pdf(z) * stats.chi2.sf(x - a * z, dof),
                             -np.inf, edge)
    return float(np.clip(stats.norm.sf(edge) + rest, 0.0, 1.0))


def thresholds(allowance: float = 0.0) -> dict:
    """Δχ²_tot of the 68 % and 95 % intervals: the quantiles of the data's Δχ² (χ²₁) plus the
    model's noise of a difference of two lattices' χ²_tot (normal, σ = ``allowance``; 0 =
    none), :func:`noisy_chi2_quantile`.  (Until 2026-12-24 ``Δχ² + z · allowance``, which adds
    the two as if they were one-sided at once: 3.0 instead of 2.0 at allowance 2 for 68 %.)"""
    return {lev: noisy_chi2_quantile(_P[lev], allowance) for lev in DCHI2}

#: A parameter is identifiable when its 95 % interval is two-sided and spans at most this
#: factor (hi95 / lo95).
IDENT_FACTOR = 2.0


def _crossings(x: np.ndarray, q: np.ndarray, thr: float) -> tuple[float, float]:
    """The lowest and highest x where ``q <= thr``, ``q`` linear between the points ``x``
    (sorted); (NaN, NaN) when no point is below."""
    below = q <= thr
    if not below.any():
        return math.nan, math.nan
    i, j = int(np.argmax(below)), int(len(q) - 1 - np.argmax(below[::-1]))
    lo = x[i] if i == 0 else x[i - 1] + (x[i] - x[i - 1]) * (thr - q[i - 1]) / (q[i] - q[i - 1])
    hi = x[j] if j == len(q) - 1 else x[j] + (x[j + 1] - x[j]) * (q[j] - thr) / (q[j] - q[j + 1])
    return float(lo), float(hi)


def _side(lo: float, hi: float, bounds, tol: float = 1e-6) -> str | None:
    """Which side of ``bounds`` the interval [lo, hi] reaches."""
    b_lo, b_hi = bounds
    # an infinite bound (a's (0, ∞) at a fixed H̃) is never reached, and it must not make the
    # tolerance of the finite one infinite: relative to the finite bound's size then
    span = abs(b_hi - b_lo) if math.isfinite(b_hi - b_lo) else max(
        [abs(b) for b in bounds if math.isfinite(b)] + [1.0])
    span = max(span, 1e-12)
    at_lo = math.isfinite(lo) and math.isfinite(b_lo) and lo <= b_lo + tol * span
    at_hi = math.isfinite(hi) and math.isfinite(b_hi) and hi >= b_hi - tol * span
    return "both" if at_lo and at_hi else "lower" if at_lo else "upper" if at_hi else None


def interval_entry(best: float, i68, i95, bounds, fixed: bool = False) -> dict:
    """One parameter's entry of ``CalibrationResult.intervals``.

    Parameters
    ----------
    best : float
    i68, i95 : (float, float)
        The 68 % and 95 % intervals.
    bounds : (float, float)
        The searched range (one-sidedness is judged against it).
    fixed : bool
        The parameter was not fitted (its intervals are the value itself; not identifiable).

    Returns
    -------
    dict
        ``best, lo68, hi68, lo95, hi95, one_sided, identifiable``.
    """
    lo68, hi68 = (float(v) for v in i68)
    lo95, hi95 = (float(v) for v in i95)
    side = None if fixed else _side(lo95, hi95, bounds)
    ident = (not fixed and side is None and math.isfinite(lo95) and lo95 > 0
             and hi95 <= IDENT_FACTOR * lo95)
    return {"best": float(best), "lo68": lo68, "hi68": hi68, "lo95": lo95, "hi95": hi95,
            "one_sided": side, "identifiable": bool(ident)}


def mirrored(entry: dict, fun, bounds) -> dict:
    """The entry of a decreasing function ``fun`` of a parameter (a = H/H̃ of H̃'s entry)."""
    flip = {None: None, "lower": "upper", "upper": "lower", "both": "both"}
    out = interval_entry(fun(entry["best"]), (fun(entry["hi68"]), fun(entry["lo68"])),
                         (fun(entry["hi95"]), fun(entry["lo95"])), bounds)
    out["one_sided"] = flip[entry["one_sided"]]
    out["identifiable"] = bool(out["identifiable"] and entry["one_sided"] is None)
    return out


def height_entry(table: pd.DataFrame, scanned_range, allowance: float = 0.0) -> dict:
    """H̃'s entry from the profile table (``H_tilde``, ``chi2_tot``), χ²_tot linear between
    lattices; one-sided against ``scanned_range`` (the range's bound, or the scan's last
    lattice when the scan reached the range's upper bound)."""
    t = table.sort_values("H_tilde")
    x = t["H_tilde"].to_numpy(float)
    q = t["chi2_tot"].to_numpy(float)
    k = int(np.argmin(q))
    out = {}
    for lev, d in thresholds(allowance).items():
        out[lev] = _crossings(x, q, q[k] + d)
    return interval_entry(x[k], out["68"], out["95"], scanned_range)


def _lattice_interval(rows: pd.DataFrame, scale: float, thr: float, col: str,
                      one_d: bool) -> tuple[float, float]:
    """One lattice's interval of ``col`` (ratio, strain_scale or gamma0) where
    ``chi2/scale + height_term <= thr`` over its evaluated model curves."""
    q = rows["chi2"].to_numpy(float) / scale + rows["height_term"].to_numpy(float)
    if one_d and col in ("ratio", "strain_scale"):
        r = rows["ratio"].to_numpy(float)
        lo, hi = _crossings(r, q, thr)
        if col == "ratio" or not math.isfinite(lo):
            return lo, hi
        # s along the ratio interval: interpolated in log s at its ends, and every point in it
        ls = np.log(rows["strain_scale"].to_numpy(float))
        inside = np.exp(ls[(r >= lo) & (r <= hi)])
        ends = np.exp(np.interp([lo, hi], r, ls))
        vals = np.concatenate([inside, ends])
        return float(vals.min()), float(vals.max())
    sel = q <= thr
    if not sel.any():
        return math.nan, math.nan
    v = rows[col].to_numpy(float)[sel]
    return float(v.min()), float(v.max())


def union_intervals(points: pd.DataFrame, table: pd.DataFrame, scale: float, col: str,
                    fit_gamma0: bool, extra=None, allowance: float = 0.0) -> dict:
    """The union over the admissible lattices of each lattice's own interval of ``col``.

    ``points``: every evaluated model curve of the scanned lattices (``H_tilde, ratio,
    gamma0, strain_scale, chi2, height_term``).  ``extra(H, thr) -> (lo, hi)``, when given,
    widens a lattice's interval (the strain scale's conditional width at the lattice's best
    curve).  Returns ``{"68": (lo, hi), "95": (lo, hi)}``.
    """
    best = float(table["chi2_tot"].min())
    out = {}
    for lev, d in thresholds(allowance).items():
        thr = best + d
        los, his = [], []
        for row in table.itertuples():
            if row.chi2_tot > thr:
                continue
            # the lattice's points carry the fit's seed's noise; its profile value is the
            # mean over the model seeds: shift the threshold by the difference
            thr_i = thr - float(getattr(row, "seed_offset", 0.0))
            rows = points[(points["H_tilde"] == row.H_tilde) & (points["chi2"] < 1e11)]
            if not fit_gamma0:
                rows = rows[np.isclose(rows["gamma0"], row.gamma0, rtol=1e-9, atol=1e-12)]
            rows = rows.drop_duplicates("ratio" if not fit_gamma0 else ["ratio", "gamma0"])
            rows = rows.sort_values("ratio")
            lo, hi = _lattice_interval(rows, scale, thr_i, col, not fit_gamma0)
            if extra is not None:
                e_lo, e_hi = extra(int(row.H_tilde), thr_i - row.height_term)
                lo, hi = np.nanmin([lo, e_lo]), np.nanmax([hi, e_hi])
            best_v = getattr(row, col)
            los += [lo, best_v]
            his += [hi, best_v]
        out[lev] = (float(np.nanmin(los)), float(np.nanmax(his)))
    return out


def profile_intervals(points, table, scale, cfg, scanned_range, height_d, best_row,
                      s_extra=None, allowance: float = 0.0) -> dict:
    """``CalibrationResult.intervals`` of a scanned calibration (see the module docstring).

    Parameters
    ----------
    points : pandas.DataFrame
        Every evaluated curve of the scanned lattices (:func:`union_intervals`).
    table : pandas.DataFrame
        The profile (one row per lattice: ``H_tilde, ratio, gamma0, strain_scale, chi2,
        height_term, chi2_tot``).
    scale : float
        c, the shape χ²'s scale.
    cfg : CalibrationConfig
    scanned_range : (int, int)
        The range H̃ could take (one-sidedness of H̃ and a).
    height_d : float
        H [d] (a = H/H̃).
    best_row : namedtuple or dict-like
        The best lattice's row.
    s_extra : callable, optional
        See :func:`union_intervals`.
    allowance : float
        The model-noise allowance (:func:`thresholds`).

    Returns
    -------
    dict
        name -> :func:`interval_entry`.
    """
    out = {"H_tilde": height_entry(table, scanned_range, allowance)}
    lo_h, hi_h = scanned_range
    out["a_d"] = mirrored(out["H_tilde"], lambda h: height_d / h,
                          (height_d / hi_h, height_d / lo_h))
    r = union_intervals(points, table, scale, "ratio", cfg.fit_gamma0,
                        allowance=allowance)
    out["ratio"] = interval_entry(best_row["ratio"], r["68"], r["95"], cfg.ratio_bounds)
    if cfg.fit_strain_scale:
        s = union_intervals(points, table, scale, "strain_scale", cfg.fit_gamma0,
                            s_extra, allowance)
        out["strain_scale"] = interval_entry(best_row["strain_scale"], s["68"], s["95"],
                                             cfg.strain_scale_bounds)
    else:
        v = float(cfg.strain_scale)
        out["strain_scale"] = interval_entry(v, (v, v), (v, v), (v, v), fixed=True)
    if cfg.fit_gamma0:
        g = union_intervals(points, table, scale, "gamma0", True,
                            allowance=allowance)
        out["gamma0"] = interval_entry(best_row["gamma0"], g["68"], g["95"], cfg.gamma0_bounds)
    return out


def gaussian_entry(best: float, sigma: float, bounds, fixed: bool = False) -> dict:
    """An entry from a value and a standard error (``± 1σ``, ``± 1.96σ``; a fixed H̃'s
    a and the parameters of a calibration without a profile)."""
    if not math.isfinite(sigma):
        return interval_entry(best, (math.nan,) * 2, (math.nan,) * 2, bounds, fixed)
    z = math.sqrt(DCHI2["95"])
    return interval_entry(best, (best - sigma, best + sigma), (best - z * sigma,
                                                               best + z * sigma), bounds, fixed)


def half_width(entry: dict) -> float:
    """Half the 68 % interval (the ``*_err`` fields); NaN when the 95 % one is one-sided."""
    if entry["one_sided"] is not None:
        return math.nan
    return 0.5 * (entry["hi68"] - entry["lo68"])


def describe(name: str, entry: dict, unit: str = "", fmt: str = ".3g",
             model_floor: bool = False) -> str:
    """One line of the intervals in words (one-sided said as such).  ``model_floor``: the
    one-sided end is the band model's smallest lattice (H̃ = 2, a = H/2), not a choice of the
    scan."""
    u = f" {unit}" if unit else ""
    side = entry["one_sided"]
    b = format(entry["best"], fmt)
    i68 = f"[{entry['lo68']:{fmt}}, {entry['hi68']:{fmt}}]"
    i95 = f"[{entry['lo95']:{fmt}}, {entry['hi95']:{fmt}}]"
    text = f"{name} = {b}{u}: 68 % {i68}{u}, 95 % {i95}{u}"
    where = {"lower": "the searched range's lower bound", "upper": "the searched range's upper "
             "bound"}
    if model_floor:
        where = {"lower": "the band model's smallest lattice", "upper": "the band model's "
                 "smallest lattice (a = H/2)"}
    if side == "lower":
        text += (f" — one-sided: the data admit values down to {where['lower']}, "
                 f"{name} ≤ {entry['hi95']:{fmt}}{u} (95 %)")
    elif side == "upper":
        text += (f" — one-sided: the data admit values up to {where['upper']}, "
                 f"{name} ≥ {entry['lo95']:{fmt}}{u} (95 %)")
    elif side == "both":
        text += " — the data admit the whole searched range"
    if not entry["identifiable"]:
        text += "; not identifiable"
    return text


def seed_profile(best: list[dict], seeds: list[list], c: float) -> tuple[np.ndarray, float]:
    """The profile over H̃ from the further model seeds, and the model-noise allowance.

    Per lattice, χ²_tot of its best point with each further seed (:func:`_seed_values`); the
    profile value is their mean.  The fit's seed's own value is left out: that seed chose the
    point, so its value is biased low (the winner's curse of a minimum over noisy curves) and
    would inflate the spread too.  The model noise of one χ²_tot, σ_seed, is the spread over
    the further seeds pooled over the lattices (``L · (n_seed_boot − 1)`` degrees of freedom: a
    per-lattice spread from 2-3 seeds is itself ±50 % noisy); the allowance is the σ of a
    difference of two lattices' means, ``√2 · σ_seed / √n_seed_boot``.  With one further seed
    its values and the spread of its offsets from the fit's seed's (an upper bound: that
    holds the selection's bias); without any, the fit's seed's values and allowance 0.
    """
    tot0 = np.array([b["chi2"] / c + b["height_term"] for b in best])
    if not seeds or not seeds[0]:
        return tot0, 0.0
    vals = [np.array([c2 / c + h for c2, h in sv]) for sv in seeds]
    mean = np.array([v.mean() for v in vals])
    n = vals[0].size
    if n == 1:
        d = mean - tot0
        sigma = float(np.std(d, ddof=1)) / math.sqrt(2.0) if d.size >= 2 else 0.0
    else:
        ss = sum(float(np.sum((v - v.mean()) ** 2)) for v in vals)
        sigma = math.sqrt(ss / sum(v.size - 1 for v in vals))
    return mean, math.sqrt(2.0) * sigma / math.sqrt(n)


def refit_allowance(seed_chi2_std: float, scale: float) -> float:
    """σ of a difference of two lattices' χ²_tot due to the model's finite ensemble:
    ``√2 · σ_seed(χ²_min) / c``, σ_seed the spread of the best lattice's minimum χ² over the
    model seeds (``n_seed_boot``; 0 without them).  The model's per-point ensemble error in χ²
    does not hold it: the model curve's noise is correlated along γ (measured at H̃ = 5, R =
    1024, one synthetic target: χ²_min 17.6 / 10.8 / 15.0 for model seeds 0 / 99 / 5)."""
    if not math.isfinite(seed_chi2_std):
        return 0.0
    return math.sqrt(2.0) * seed_chi2_std / scale


def at_least(entry: dict, sigma: float, bounds) -> dict:
    """The entry with each side reaching at least ``z · sigma`` from the best value (``z`` = 1
    and 1.96), clipped to ``bounds``; ``sigma`` is the parameter's curvature error (σ_r/m_r's a
    parabola through the coarse grid, :func:`~analysis.calibration.uncertainty.errors`).

    At fixed model seed χ² is jagged in σ_r/m_r (the model's events move with it: measured on
    a synthetic 16-realization target at H̃ = 5, R = 96, χ² 19.7 / 23.5 / 27.4 at σ_r/m_r =
    0.2830 / 0.2835 / 0.2875), so the Δχ² crossings among the refinement's points bracket the
    noise dip the minimum sits in, not the data's error (±0.0002 there against a curvature
    error of 0.021 and a bootstrap spread over the realizations of 0.018).  The smoothed
    curvature measures the data's noise; without seed refits nothing else would.
    """
    if not math.isfinite(sigma) or sigma <= 0:
        return entry
    b = entry["best"]
    out = {}
    for lev, z in _Z.items():
        out[lev] = (max(bounds[0], min(entry[f"lo{lev}"], b - z * sigma)),
                    min(bounds[1], max(entry[f"hi{lev}"], b + z * sigma)))
    return interval_entry(b, out["68"], out["95"], bounds)


def at_model_floor(key: str, intervals: dict) -> bool:
    """Whether ``intervals[key]`` (H̃'s, or a's) is one-sided at the band model's smallest
    lattice, :data:`~analysis.calibration.config.MIN_H_TILDE`."""
    h = intervals.get("H_tilde")
    return (key in ("H_tilde", "a_d") and h is not None and h["one_sided"] in ("lower", "both")
            and h["lo95"] <= MIN_H_TILDE)
