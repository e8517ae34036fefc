"""The fit: σ_r/m_r (and optionally γ0), the strain scale s, H̃ and a against a measured w(γ).

Following the paper ("Model results"), the *shape* of ``w/w_s`` against γ fixes the refresh
distribution through ``σ_r/m_r`` (``m_r`` fixed, default 0.8) and optionally the
strain-dependent refresh ``γ0``; the lattice length ``a`` (in grain diameters ``d``) then
follows from the stationary width, ``w_s[d] = w̃_s · a``, and the reduced height from the
filling height, ``H̃ = H[d] / a``.  Because ``w̃_s`` depends on ``H̃`` (and on σ_r/m_r) the
two conditions are solved together by a scan: at each integer ``H̃`` the shape is fitted, and
among the integers that satisfy ``H̃ = H[d] · w̃_s(H̃) / w_s[d]`` within half a row the one whose
shape fits best is ``H̃`` (:func:`select_height`).

The paper never defines the model's strain.  Here the measured γ is ``s`` times the model's
zone strain at one lattice displacement per event (``δ = 1``): ``s`` is the model's δ, pure
bookkeeping in this model (an event's path and refresh do not depend on δ; with γ0 the model
runs with ``γ0/s``), fitted for free by rescaling every model curve in γ
(:mod:`~analysis.calibration.objective`).  Below the model's first event its width is the first
event's; :mod:`~analysis.calibration.checks` fails a calibration whose curve lies mostly there.

Each model evaluation is a stochastic ensemble; all parameter values use the same seeds
(common random numbers), so the χ² landscape is smooth enough for a coarse grid scan followed
by a bounded refinement (:func:`scipy.optimize.minimize_scalar` in 1-D, Nelder–Mead with
bounds in 2-D).  Evaluations are cached on disk (:class:`~analysis.calibration.model.ModelCache`),
so a rerun or an interrupted calibration resumes without recomputing.  Errors:
:mod:`~analysis.calibration.uncertainty` (curvature, model seeds) and
:mod:`~analysis.calibration.bootstrap` (over the DEM realizations, when the target has them).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pandas as pd
from scipy import optimize

from analysis.calibration.bootstrap import _candidates, boot_std, bootstrap
from analysis.calibration.checks import Verdict, at_bound
from analysis.calibration.config import CalibrationConfig
from analysis.calibration.data import validate_curve
from analysis.calibration.model import ModelCache, ModelCurve
from analysis.calibration.objective import _Objective, _Space
from analysis.calibration.result import CalibrationResult
from analysis.calibration.target import as_target
from analysis.calibration.uncertainty import errors

__all__ = ["calibrate", "choice_note", "select_height"]

#: Most evaluations of one bounded 1-D refinement, one 2-D refinement.
_MAXITER_1D, _MAXFEV_2D = 20, 40


# ----------------------------------------------------------------------------- inputs
def _check_inputs(curve, height_d, w_stationary_d, H_tilde):
    """The validated curve, the filling height (NaN when only H̃ is given) and w_s [d]."""
    data = validate_curve(curve)
    if H_tilde is not None and (int(H_tilde) != H_tilde or H_tilde < 4):
        raise ValueError(f"H_tilde = {H_tilde!r} is invalid: allowed an integer >= 4 (a "
                         f"lattice of 2-3 rows is no model of a cell)")
    if height_d is None and H_tilde is not None:
        height_d = math.nan
    elif height_d is None or not (math.isfinite(float(height_d)) and float(height_d) > 0):
        raise ValueError(f"height_d = {height_d!r} is invalid: allowed a finite filling height "
                         f"> 0 in grain diameters (pass --height-d)")
    height_d = float(height_d)
    if w_stationary_d is None:
        w_stationary_d = float(data["w"][_tail(data)].mean())
    if not (math.isfinite(w_stationary_d) and w_stationary_d > 0):
        raise ValueError(f"w_stationary_d = {w_stationary_d!r} is invalid: allowed > 0 (d)")
    return data, height_d, w_stationary_d


def _fitted(data: pd.DataFrame, gamma_min: float, source: str = "") -> pd.DataFrame:
    """The points at γ >= ``gamma_min`` (all when it is 0); at least 5 are needed."""
    if gamma_min <= 0:
        return data
    out = data[data["gamma"].to_numpy(float) >= gamma_min].reset_index(drop=True)
    if len(out) < 5:
        raise ValueError(f"{source + ': ' if source else ''}gamma_min = {gamma_min:g} leaves "
                         f"{len(out)} of {len(data)} points (γ up to {data['gamma'].max():.3g}):"
                         f" at least 5 are needed; lower --gamma-min")
    return out


def _tail(data: pd.DataFrame):
    """The points in the last third of the γ range."""
    g = data["gamma"]
    return g >= g.min() + (2.0 / 3.0) * (g.max() - g.min())


# ----------------------------------------------------------------------------- shape fit
def _fit_ratio(obj: _Objective, sp: _Space, H: int, gamma0: float):
    """Grid scan + bounded refinement of σ_r/m_r at fixed H̃, γ0: (ratio, gamma0, χ²)."""
    cfg = obj.cfg
    grid = sp.ratio_grid(cfg.n_grid)
    vals = [obj.chi2(H, r, gamma0) for r in grid]
    k = int(np.argmin(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    res = optimize.minimize_scalar(lambda r: obj.chi2(H, r, gamma0),
                                   bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-3 * (sp.r_hi - sp.r_lo),
                                            "maxiter": _MAXITER_1D})
    if res.fun <= vals[k]:
        return float(res.x), gamma0, float(res.fun)
    return float(grid[k]), gamma0, float(vals[k])


def _fit_ratio_gamma0(obj: _Objective, sp: _Space, H: int):
    """Grid scan + Nelder–Mead of (σ_r/m_r, log γ0) at fixed H̃: (ratio, gamma0, χ²)."""
    cfg = obj.cfg
    gr = sp.ratio_grid(cfg.n_grid)
    gg = sp.log_gamma0_grid(cfg.n_grid)
    vals = np.array([[obj.chi2(H, r, math.exp(lg)) for lg in gg] for r in gr])
    i, j = np.unravel_index(int(np.argmin(vals)), vals.shape)
    res = optimize.minimize(
        lambda x: obj.chi2(H, x[0], math.exp(x[1])),
        x0=[gr[i], gg[j]], method="Nelder-Mead",
        bounds=[(sp.r_lo, sp.r_hi), (sp.lg_lo, sp.lg_hi)],
        options={"xatol": 1e-3, "fatol": 1e-3, "maxfev": _MAXFEV_2D,
                 "initial_simplex": [[gr[i], gg[j]],
                                     [gr[i] + 0.5 * (gr[1] - gr[0]), gg[j]],
                                     [gr[i], gg[j] + 0.5 * (gg[1] - gg[0])]]})
    if res.fun <= vals[i, j]:
        return float(res.x[0]), float(math.exp(res.x[1])), float(res.fun)
    return float(gr[i]), float(math.exp(gg[j])), float(vals[i, j])


def _fit_at(obj: _Objective, sp: _Space, H: int, ratio: float, gamma0: float):
    """The shape fit at fixed H̃, started at (ratio, gamma0): (ratio, gamma0, χ²)."""
    cfg = obj.cfg
    n_fit = cfg.n_grid ** 2 + _MAXFEV_2D if cfg.fit_gamma0 else cfg.n_grid + _MAXITER_1D
    obj.expect(n_fit + 1)  # + the best curve after
    if cfg.fit_gamma0:
        return _fit_ratio_gamma0(obj, sp, H)
    return _fit_ratio(obj, sp, H, gamma0)


# ----------------------------------------------------------------------------- H̃ scan
#: A lattice satisfies the height condition when the condition's root lies within half a row
#: of it (H̃ is an integer): ``|mismatch| <= 0.5``.
_HALF_ROW = 0.5


def _admissible(fits: dict[int, tuple]) -> list[int]:
    """The scanned lattices that satisfy the height condition within half a row, ascending."""
    return sorted(h for h, v in fits.items() if abs(v[3]) <= _HALF_ROW)


def select_height(fits: dict[int, tuple]) -> int:
    """The H̃ a height scan chooses, from ``{H̃: (ratio, γ0, χ², mismatch in rows)}``.

    Among the lattices that satisfy the height condition as well as an integer H̃ can
    (``|mismatch| <= 0.5``), the one whose transient shape fits best (lowest χ²; ties to the
    smaller H̃); when none does, the one nearest the condition's root.  The height condition
    tells neighbouring lattices apart only weakly (the shape fit's σ_r/m_r moves with H̃, so
    the mismatch need not even be monotonic: corundum's ran −0.28, −0.84, −0.90, −0.43, +0.14
    rows over H̃ = 4…8); the shape's χ² is the information left to choose with.
    """
    ok = _admissible(fits)
    if ok:
        return min(ok, key=lambda h: (fits[h][2], h))
    return min(fits, key=lambda h: abs(fits[h][3]))


def choice_note(fits: dict[int, tuple], H: int) -> str:
    """A note when several lattices satisfy the height condition: their mismatches and χ²,
    and by how much the chosen ``H`` fits better than the next ("" when only one does)."""
    ok = _admissible(fits)
    if len(ok) < 2 or H not in ok:
        return ""
    rows = ", ".join(f"{h} ({fits[h][3]:+.2f}, {fits[h][2]:.1f})" for h in ok)
    nxt = min((h for h in ok if h != H), key=lambda h: fits[h][2])
    return (f"lattices that satisfy the height condition within half a row (mismatch in rows, "
            f"χ²): H̃ = {rows}; the transient's shape fits best at H̃ = {H} (the next, "
            f"H̃ = {nxt}, has Δχ² = {fits[nxt][2] - fits[H][2]:+.1f})")


def _scan_height(obj, sp, height_d, H_tilde):
    """Solve the height condition by a scan over H̃.

    At each H̃ the shape fit gives (σ_r/m_r, γ0, s) and w̃_s; the height condition
    H̃ = H_d · w̃_s / w_s (i.e. H̃·a = H_d) has the mismatch H̃ − H_d·w̃_s/w_s in rows, which
    grows with H̃ on the whole (w̃_s ∝ H̃^0.65); the scan stops at the first lattice beyond
    half a row above the root, and :func:`select_height` chooses among the scanned ones.

    Returns
    -------
    (int, dict, list, bool)
        H̃, ``{H̃: (ratio, γ0, χ², mismatch)}``, the history rows, and whether the
        mismatch changed sign inside the range (always True for a fixed H̃).
    """
    cfg = obj.cfg
    ratio = float(np.clip(0.25, sp.r_lo, sp.r_hi))
    gamma0 = cfg.gamma0 if not cfg.fit_gamma0 else (
        cfg.gamma0 if cfg.gamma0 > 0 else math.sqrt(cfg.gamma0_bounds[0] * cfg.gamma0_bounds[1]))
    hmin, hmax = (int(v) for v in cfg.H_tilde_range)
    history = []
    fits: dict[int, tuple] = {}
    H_scan = [int(H_tilde)] if H_tilde is not None else range(hmin, hmax + 1)
    for H in H_scan:
        ratio, gamma0, c2 = _fit_at(obj, sp, H, ratio, gamma0)
        m = obj.curve(H, ratio, gamma0, cfg.seed)
        s = obj.best_scale(m)
        mis = H - height_d * m.w_s / obj.w_s if math.isfinite(height_d) else math.nan
        fits[H] = (ratio, gamma0, c2, mis)
        history.append({"H_tilde": H, "ratio": ratio, "gamma0": gamma0, "strain_scale": s,
                        "chi2": c2, "mismatch_lattice": mis, "w_s_model": m.w_s,
                        "n_below_first_event": obj.n_below(m, s)})
        if mis > _HALF_ROW:
            break
    if H_tilde is not None:
        return int(H_tilde), fits, history, True
    H = select_height(fits)
    mis_all = [v[3] for v in fits.values()]
    bracketed = not (all(v > 0 for v in mis_all) or all(v < 0 for v in mis_all))
    return H, fits, history, bracketed


def reach_note(obj, H: int, height_d: float, ratio: float, gamma0: float, dof: int) -> str:
    """What the model gives at H̃ = ``H`` against the measured ``w_s/H``, from the curves the
    shape fit evaluated there: its w̃_s/H̃ at the best σ_r/m_r, and the σ_r/m_r (interpolated
    between evaluated curves) at which it would equal the measured ratio, with the shape's
    χ²/dof there — how far the data's transient is from a consistent calibration."""
    if not math.isfinite(height_d):
        return ""
    c = sorted((r, m) for r, g0, m in _candidates(obj, H)
               if math.isclose(g0, gamma0, rel_tol=1e-9, abs_tol=1e-12))
    if len(c) < 2:
        return ""
    r = np.array([x for x, _ in c])
    q = np.array([m.w_s / H for _, m in c])  # the model's w̃_s/H̃ = w_s/H with a = H/H̃
    c2 = np.array([obj.profile(m)[0] for _, m in c])
    target = obj.w_s / height_d
    q_best = float(np.interp(ratio, r, q))
    text = (f"at H̃ = {H} the model gives w_s/H = {q_best:.3f} at the best-fitting σ_r/m_r = "
            f"{ratio:.3g}")
    # the crossings of q = target between neighbouring evaluated ratios (q is noisy, not
    # always monotonic), interpolated linearly; the one nearest the best ratio is quoted
    d = q - target
    cross = [r[i] + (r[i + 1] - r[i]) * d[i] / (d[i] - d[i + 1])
             for i in range(len(r) - 1) if d[i] == 0 or d[i] * d[i + 1] < 0]
    if cross:
        r_need = float(min(cross, key=lambda x: abs(x - ratio)))
        c2_need = float(np.interp(r_need, r, c2))
        return (text + f" and {target:.3f} at σ_r/m_r ≈ {r_need:.3g}, where the shape fits with "
                f"χ²/dof ≈ {c2_need / dof:.2f} (against {float(c2.min()) / dof:.2f} at best)")
    return (text + f"; over σ_r/m_r in [{r.min():.3g}, {r.max():.3g}] it spans "
            f"{q.min():.3f}–{q.max():.3f}")


def _range_notes(obj, sp, ratio, gamma0, s, notes) -> None:
    """Notes on fitted values at a bound of their range."""
    cfg = obj.cfg
    checks = [("σ_r/m_r", ratio, sp.r_lo, sp.r_hi, False)]
    if cfg.fit_gamma0:
        checks.append(("γ0", gamma0, *cfg.gamma0_bounds, True))
    if cfg.fit_strain_scale:
        checks.append(("the strain scale s", s, *cfg.strain_scale_bounds, True))
    for name, val, lo, hi, log in checks:
        if at_bound(val, lo, hi, log):
            notes.append(f"{name} = {val:.3g} is at a bound of its range [{lo:g}, {hi:g}]: the "
                         f"data do not bracket a minimum there")


# ----------------------------------------------------------------------------- result
def _tables(obj, data, best: ModelCurve, s: float, a: float, chi2_red: float):
    """The data-and-model table on the data's γ, and the best model on its own events."""
    w_s = obj.w_s
    f, fe = best.shape_at(data["gamma"], s)
    curve_df = pd.DataFrame({
        "gamma": data["gamma"], "w": data["w"], "w_err": data["w_err"],
        "gamma_err": data["gamma_err"], "w_model": w_s * f, "w_model_err": w_s * fe,
        "w_over_ws": data["w"] / w_s, "w_model_over_ws": f,
    })
    e = (data["w_err"].to_numpy(float) if obj.weighted
         else np.full(len(data), math.sqrt(max(chi2_red, 1e-12))))
    curve_df["pull"] = (curve_df["w"] - curve_df["w_model"]) / np.sqrt(
        e ** 2 + (curve_df["w_model_err"] if obj.weighted else 0) ** 2)
    curve_df["used"] = data["gamma"].to_numpy(float) >= obj.cfg.gamma_min
    curve_df["below_first_event"] = data["gamma"].to_numpy(float) < s * best.gamma_first
    good = np.isfinite(best.w)
    model_df = pd.DataFrame({"gamma": s * best.gamma[good], "w_d": a * best.w[good],
                             "w_over_ws": best.w[good] / best.w_s})
    return curve_df, model_df


def _lattice_length(data, w_stationary_d: float, best: ModelCurve) -> tuple[float, float]:
    """a = w_s / w̃_s [d] and its error (model w̃_s error and the data's tail scatter)."""
    a = w_stationary_d / best.w_s
    tail = _tail(data)
    ws_err_data = (float(data["w"][tail].std(ddof=1) / math.sqrt(max(int(tail.sum()), 1)))
                   if tail.sum() > 1 else math.nan)
    a_err = a * math.hypot(best.w_s_err / best.w_s,
                           (ws_err_data / w_stationary_d) if math.isfinite(ws_err_data) else 0)
    return a, a_err


def _height_spread(history, H: int, height_d: float, w_s: float, ws_rel_err: float,
                   best: ModelCurve, chi2_red: float) -> tuple[float, float]:
    """(σ of H̃, the resulting σ of a) from the choice among the scanned lattices.

    A lattice competes with H̃ when its height mismatch lies within half a row plus the
    mismatch's error, ``σ_mis = (H_d w̃_s / w_s) · hypot(σ_w̃s/w̃_s, σ_ws/w_s)`` (the relative
    errors of H̃'s best curve and of w_s), and :func:`select_height` chooses among them by the
    shape's χ².  Each competitor is weighted by its likelihood against H̃'s,
    ``exp(−Δχ² / (2 max(χ²/dof, 1)))`` (the errors scaled by sqrt(χ²/dof) when it exceeds 1,
    as the parameter errors are); σ_H̃ and σ_a are the weighted RMS distances of their H̃ and
    of their ``a = w_s / w̃_s`` from H̃'s.  Zero when the shape's χ² leaves no competitor a
    weight; NaN when H̃ was fixed or only one lattice was scanned.
    """
    rows = {h["H_tilde"]: h for h in history}
    if len(rows) < 2 or H not in rows or not math.isfinite(height_d):
        return math.nan, math.nan
    rel = math.hypot(best.w_s_err / best.w_s, ws_rel_err if math.isfinite(ws_rel_err) else 0)
    scale = 2.0 * max(chi2_red, 1.0) if math.isfinite(chi2_red) else 2.0
    a_H = w_s / rows[H]["w_s_model"]
    num_h = num_a = 0.0
    norm = 1.0  # H̃ itself, at distance 0
    for h, row in rows.items():
        sig_mis = (h - row["mismatch_lattice"]) * rel  # H_d w̃_s(h) / w_s = h − mismatch
        if h == H or abs(row["mismatch_lattice"]) > _HALF_ROW + abs(sig_mis):
            continue
        wgt = math.exp(-max(row["chi2"] - rows[H]["chi2"], 0.0) / scale)
        norm += wgt
        num_h += wgt * (h - H) ** 2
        num_a += wgt * (w_s / row["w_s_model"] - a_H) ** 2
    return float(math.sqrt(num_h / norm)), float(math.sqrt(num_a / norm))


def _a_error(obj, data, w_s, best, boot, history, H, height_d, ratio, gamma0, ratio_err,
             chi2_red):
    """(a, σ_a, σ_H̃): a = w_s/w̃_s with the errors of w̃_s (model noise), of w_s (bootstrap,
    else the tail's standard error), of σ_r/m_r through d ln w̃_s / d(σ_r/m_r) over the
    evaluated curves, and of H̃ (:func:`_height_spread`), in quadrature (conservative: the
    bootstrap's spread of a already holds part of the ratio's)."""
    a, a_err = _lattice_length(data, w_s, best)
    a_boot = boot_std(boot, "a_d")
    tail = _tail(data)
    ws_rel = (float(data["w"][tail].std(ddof=1)) / math.sqrt(int(tail.sum())) / w_s
              if tail.sum() > 1 else math.nan)
    if math.isfinite(a_boot):  # the data part from the bootstrap, the model's w̃_s error kept
        a_err = math.hypot(a * best.w_s_err / best.w_s, a_boot)
        ws_rel = boot_std(boot, "w_stationary_d") / w_s
    cfg = obj.cfg
    window = 2.01 * (cfg.ratio_bounds[1] - cfg.ratio_bounds[0]) / (cfg.n_grid - 1)
    c = [(r, m.w_s) for r, g0, m in _candidates(obj, H)
         if math.isclose(g0, gamma0, rel_tol=1e-9, abs_tol=1e-12) and abs(r - ratio) <= window]
    if len({round(r, 9) for r, _ in c}) >= 3 and math.isfinite(ratio_err):
        dln = float(np.polyfit([r for r, _ in c], np.log([w for _, w in c]), 1)[0])
        a_err = math.hypot(a_err, a * abs(dln) * ratio_err)
    H_err, a_err_H = _height_spread(history, H, height_d, w_s, ws_rel, best, chi2_red)
    if math.isfinite(a_err_H):
        a_err = math.hypot(a_err, a_err_H)
    return a, a_err, H_err


def _quote(curv: float, boot: float, seed: float) -> float:
    """The error to quote: the data part (bootstrap when done, else curvature) and the
    model-seed spread in quadrature (NaN when neither is known)."""
    data = boot if math.isfinite(boot) else curv
    parts = [v for v in (data, seed) if math.isfinite(v)]
    return float(math.hypot(*parts)) if parts else math.nan


def calibrate(
    curve,
    height_d: float,
    *,
    w_stationary_d: float | None = None,
    H_tilde: int | None = None,
    config: CalibrationConfig | None = None,
    cache_dir=None,
    progress: Callable[[int, int], None] | None = None,
) -> CalibrationResult:
    """Fit σ_r/m_r (optionally γ0), the strain scale, H̃ and a of the band model to a w(γ).

    Parameters
    ----------
    curve : pandas.DataFrame or CalibrationTarget
        ``gamma`` [1], ``w`` [d], optional ``w_err`` [d] and ``gamma_err`` [1] (see
        :func:`~analysis.calibration.data.validate_curve`); or a
        :class:`~analysis.calibration.target.CalibrationTarget` (the pooled curve with its
        realizations and pool, for the bootstrap over realizations).
    height_d : float
        Filling height of the cell in grain diameters (> 0).
    w_stationary_d : float, optional
        Stationary width in d; default the mean ``w`` of the points in the last third of the
        γ range.
    H_tilde : int, optional
        Fix H̃ (>= 4) instead of solving ``H̃ = H[d] · w̃_s(H̃) / w_s[d]``.
    config : CalibrationConfig, optional
        Settings; the defaults of
        :class:`~analysis.calibration.config.CalibrationConfig` when None.
    cache_dir : path-like, optional
        Directory of the model-evaluation cache (reruns reuse it); None = memory only.
    progress : callable, optional
        ``progress(done, total)`` after each model evaluation: ``done`` evaluations so far,
        ``total`` the expected number (revised as the fit goes: the H̃ scan stops early;
        ``total == done`` on the last call).

    Returns
    -------
    CalibrationResult
        The best parameters, their errors, the tables, ``reliable`` and ``notes``.

    Raises
    ------
    ValueError
        Invalid curve, height or stationary width.
    CalibrationError
        The calibration is not meaningful (see :mod:`~analysis.calibration.checks`), unless
        ``config.allow_unreliable``.
    """
    cfg = config or CalibrationConfig()
    target = as_target(curve)
    data, height_d, w_s = _check_inputs(target.curve, height_d, w_stationary_d, H_tilde)
    fitted = _fitted(data, cfg.gamma_min)
    cache = ModelCache(cache_dir)
    obj = _Objective(fitted, w_s, cfg, cache, progress)
    sp = _Space.of(cfg)
    notes: list[str] = []
    verdict = Verdict(cfg.allow_unreliable, notes)
    H, fits, history, bracketed = _scan_height(obj, sp, height_d, H_tilde)
    if not bracketed and abs(fits[H][3]) <= _HALF_ROW:
        # no sign change, but a lattice satisfies the condition within half a row
        bracketed = True
        edge = min(fits) if fits[min(fits)][3] > 0 else max(fits)
        if abs(fits[edge][3]) <= _HALF_ROW:
            notes.append(f"the height condition's root H̃ = {edge - fits[edge][3]:.2f} lies "
                         f"just outside the scanned range {tuple(cfg.H_tilde_range)}, within "
                         f"half a row of H̃ = {edge}")
    if H_tilde is None and (note := choice_note(fits, H)):
        notes.append(note)
    reach = "" if bracketed else reach_note(
        obj, H, height_d, fits[H][0], fits[H][1],
        max(obj.g.size - 1 - int(cfg.fit_gamma0) - int(cfg.fit_strain_scale), 1))
    verdict.edge(bracketed, H, cfg.H_tilde_range, w_s, height_d, reach)
    verdict.settle()  # nothing else is meaningful at the edge: fail before the error runs
    return _assess(obj, sp, target, data, cache, (H, fits, history), height_d, w_s,
                   w_stationary_d, verdict)


def _assess(obj, sp, target, data, cache, scan, height_d, w_s, w_stationary_d,
            verdict) -> CalibrationResult:
    """Errors, bootstrap, the failure rules and the result, at the scan's best H̃."""
    cfg, notes = obj.cfg, verdict.notes
    H, fits, history = scan
    ratio, gamma0, _, _ = fits[H]
    best = obj.curve(H, ratio, gamma0)
    s = obj.best_scale(best)
    n_par = 1 + int(cfg.fit_gamma0) + int(cfg.fit_strain_scale)
    dof = max(obj.g.size - n_par, 1)
    _range_notes(obj, sp, ratio, gamma0, s, notes)
    chi2_best, ratio_err, gamma0_err, s_err, seed_std = errors(obj, sp, H, ratio, gamma0, s,
                                                               dof, notes)
    boot = bootstrap(obj, target, H, w_stationary_d, notes)
    obj.finish()
    if not best.stationary_ok:
        notes.append("the best model run is not stationary by the band-model test")
    ratio_boot = boot_std(boot, "ratio")
    a, a_err, H_err = _a_error(obj, data, w_s, best, boot, history, H, height_d, ratio,
                               gamma0, _quote(ratio_err, ratio_boot, seed_std),
                               chi2_best / dof)
    verdict.height(H, a, a_err, height_d, cfg.height_tolerance_sigma, cfg.max_height_mismatch)
    verdict.below_first_event(obj.n_below(best, s), obj.g.size, s * best.gamma_first, H,
                              cfg.max_below_first_event)
    verdict.chi2(chi2_best, dof, obj.weighted, cfg.max_chi2_red)
    verdict.settle()
    chi2_red = chi2_best / dof
    curve_df, model_df = _tables(obj, data, best, s, a, chi2_red)
    return CalibrationResult(
        ratio=ratio, ratio_err=float(ratio_err), ratio_seed_std=seed_std,
        ratio_boot_std=ratio_boot, ratio_err_total=_quote(ratio_err, ratio_boot, seed_std),
        gamma0=float(gamma0), gamma0_err=_quote(gamma0_err, boot_std(boot, "gamma0", True),
                                                math.nan),
        fit_gamma0=cfg.fit_gamma0, strain_scale=float(s),
        strain_scale_err=_quote(s_err, boot_std(boot, "strain_scale", True), math.nan),
        fit_strain_scale=cfg.fit_strain_scale, gamma_first_event=float(s * best.gamma_first),
        n_below_first_event=obj.n_below(best, s),
        H_tilde=int(H), H_tilde_err=H_err, a_d=float(a), a_err_d=float(a_err),
        w_stationary_d=float(w_s), w_s_model=float(best.w_s),
        height_d=height_d, height_mismatch=float(H * a - height_d),
        chi2=float(chi2_best), dof=int(dof), chi2_red=float(chi2_red), weighted=obj.weighted,
        reliable=verdict.reliable, failures=list(verdict.failures),
        n_realizations=target.n_realizations, n_boot=0 if boot is None else len(boot),
        bootstrap=[] if boot is None else boot.to_dict("records"),
        params=dict(best.params), curve=curve_df, model=model_df,
        landscape=pd.DataFrame(obj.rows).drop_duplicates(), history=history,
        n_eval=obj.n_eval, cache_hits=cache.hits, notes=notes,
        config={k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.model_dump().items()},
    )
