"""The fit: σ_r/m_r (and optionally γ0), H̃ and a of the band model against a measured w(γ).

Following the paper ("Model results"), the *shape* of ``w/w_s`` against γ fixes the refresh
distribution through ``σ_r/m_r`` (``m_r`` fixed, default 0.8) and optionally the
strain-dependent refresh ``γ0``; the lattice length ``a`` (in grain diameters ``d``) then
follows from the stationary width, ``w_s[d] = w̃_s · a``, and the reduced height from the
filling height, ``H̃ = H[d] / a``.  Because ``w̃_s`` depends on ``H̃`` (and on σ_r/m_r) the
two conditions are solved together by a scan: at each integer ``H̃`` the shape is fitted, and
``H̃`` is the integer that best satisfies ``H̃ = H[d] · w̃_s(H̃) / w_s[d]``.

Each model evaluation is a stochastic ensemble; all parameter values use the same seeds
(common random numbers), so the χ² landscape is smooth enough for a coarse grid scan followed
by a bounded refinement (:func:`scipy.optimize.minimize_scalar` in 1-D, Nelder–Mead with
bounds in 2-D).  Evaluations are cached on disk (:class:`~analysis.calibration.model.ModelCache`),
so a rerun or an interrupted calibration resumes without recomputing.

χ² (``n`` data points)::

    χ² = Σ_i (w_i − w_s · f(γ_i))² / (σ_i² + (w_s · σ_f,i)²)

with ``f = w̃/w̃_s`` the model curve interpolated (linearly in γ) to the data's strains,
``σ_f`` its ensemble error and ``σ_i`` the data error (``w_err``; without it ``σ_i = 1`` and
the parameter errors are scaled by the residuals, as ``curve_fit(absolute_sigma=False)``).
Parameter errors come from the curvature of χ² at the minimum (``Δχ² = 1``, scaled by
``χ²/dof`` when that exceeds 1) and, optionally, from the spread of the best fit over
``n_seed_boot`` further seeds (model noise).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.calibration.config import CalibrationConfig
from analysis.calibration.data import MIN_POINTS, validate_curve
from analysis.calibration.model import ModelCache, ModelCurve, _band_params, model_curve
from analysis.calibration.result import CalibrationResult

__all__ = ["calibrate"]

#: Most evaluations of one bounded 1-D refinement, one 2-D refinement, one seed refit.
_MAXITER_1D, _MAXFEV_2D, _MAXITER_SEED = 20, 40, 15


@dataclass(frozen=True)
class _Space:
    """The searched parameter ranges: σ_r/m_r in ``[r_lo, r_hi]``, log γ0 in ``[lg_lo, lg_hi]``."""

    r_lo: float
    r_hi: float
    lg_lo: float
    lg_hi: float

    @classmethod
    def of(cls, cfg: CalibrationConfig) -> _Space:
        return cls(*cfg.ratio_bounds, math.log(cfg.gamma0_bounds[0]),
                   math.log(cfg.gamma0_bounds[1]))

    def ratio_grid(self, n: int) -> np.ndarray:
        return np.linspace(self.r_lo, self.r_hi, n)

    def log_gamma0_grid(self, n: int) -> np.ndarray:
        return np.linspace(self.lg_lo, self.lg_hi, n)


class _Objective:
    """χ² of the model against the data, counting (and caching) every model evaluation.

    ``progress(done, total)`` is called after each evaluation; ``total`` is the expected
    number (:meth:`expect` revises it stage by stage; exact on the last call).
    """

    def __init__(self, data, w_s, cfg, cache, progress):
        self.g = data["gamma"].to_numpy(float)
        self.w = data["w"].to_numpy(float)
        e = data["w_err"].to_numpy(float)
        self.weighted = bool(np.all(np.isfinite(e)))
        self.e = e if self.weighted else np.ones_like(self.w)
        self.w_s = float(w_s)
        self.cfg = cfg
        self.cache = cache
        self.progress = progress
        self.cover = float(self.g.max())
        self.rows: list[dict] = []
        self.n_eval = 0
        self.total = 0
        self.mask = np.ones(self.g.size, bool)

    def expect(self, k: int) -> None:
        """About ``k`` more evaluations are to come in the next stage."""
        self.total = self.n_eval + int(k)

    def finish(self) -> None:
        """Report the final count (``total = done``)."""
        if self.progress is not None:
            self.progress(self.n_eval, self.n_eval)

    def set_mask(self, m: ModelCurve) -> None:
        """Use only the data strains the model resolves: γ >= strain after its first event."""
        g1 = float(m.gamma[0]) if m.gamma.size else 0.0
        mask = self.g >= g1
        if mask.sum() < MIN_POINTS:  # keep the largest strains
            mask = self.g >= np.sort(self.g)[-MIN_POINTS]
        self.mask = mask

    def curve(self, H, ratio, gamma0, seed):
        p = _band_params(self.cfg, H, ratio, gamma0, self.cover)
        m = model_curve(p, seed, self.cover, self.cache)
        self.n_eval += 1
        self.total = max(self.total, self.n_eval)
        if self.progress is not None:
            self.progress(self.n_eval, self.total)
        return m

    def chi2(self, H, ratio, gamma0, seed=None) -> float:
        seed = self.cfg.seed if seed is None else seed
        m = self.curve(H, ratio, gamma0, seed)
        f, fe = m.shape_at(self.g)
        if self.weighted:
            var = self.e ** 2 + (self.w_s * fe) ** 2
        else:
            var = np.ones_like(self.w)
        c2 = float(np.sum(((self.w - self.w_s * f) ** 2 / var)[self.mask]))
        if not math.isfinite(c2):
            c2 = 1e12
        self.rows.append({"H_tilde": int(H), "ratio": float(ratio), "gamma0": float(gamma0),
                          "seed": int(seed), "chi2": c2})
        return c2


def _parabola_err(x, y, xbest, scale):
    """σ from a parabola through the points nearest the minimum (Δχ² = scale)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    order = np.argsort(np.abs(x - xbest))[: min(7, x.size)]
    if order.size < 3:
        return math.nan
    c = np.polyfit(x[order], y[order], 2)
    if c[0] <= 0:
        return math.nan
    return math.sqrt(scale / c[0])


def _hessian_cov(fun, x0, h, scale):
    """Covariance 2·scale·H⁻¹ from a central finite-difference Hessian of χ²."""
    # Kept by hand instead of scipy.differentiate.hessian, for a measured reason.  χ² here is
    # a band-model ensemble (model noise; one evaluation ≈ 0.3-1 s) and needs one large, fixed
    # step h on a 9-point stencil.  scipy's hessian is adaptive (nested jacobians, Richardson
    # steps shrinking towards the noise).  Measured on the `--fit gamma0` calibration of
    # examples/wgamma_glass_beads_dem.csv (README numbers; 2-core machine under load):
    #   this stencil: 9 points, σ(σ_r/m_r) = 0.0299, σ(γ0) = 0.347, corr −0.05;
    #   hessian(order=2, maxiter=1, initial_step=h/2) (the nearest fixed stencil; its cross
    #   term then uses h/2): 13 points (8 new model runs, 9.4 s), 0.0359, 0.417, corr +0.55
    #   (the cross term is model noise);
    #   hessian() with its defaults: 1265 points (1252 new model runs, 660 s), and the result
    #   is not positive definite (no errors at all).

    x0 = np.asarray(x0, float)
    n = x0.size
    f0 = fun(x0)
    hess = np.zeros((n, n))
    for i in range(n):
        ei = np.zeros(n)
        ei[i] = h[i]
        hess[i, i] = (fun(x0 + ei) - 2 * f0 + fun(x0 - ei)) / h[i] ** 2
        for j in range(i + 1, n):
            ej = np.zeros(n)
            ej[j] = h[j]
            hess[i, j] = hess[j, i] = (fun(x0 + ei + ej) - fun(x0 + ei - ej)
                                       - fun(x0 - ei + ej) + fun(x0 - ei - ej)) / (4 * h[i] * h[j])
    try:
        cov = 2.0 * scale * np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        return None
    if np.any(np.diag(cov) <= 0):
        return None
    return cov


# ----------------------------------------------------------------------------- inputs
def _check_inputs(curve, height_d, w_stationary_d, H_tilde):
    """The validated curve, the filling height (NaN when only H̃ is given) and w_s [d]."""
    data = validate_curve(curve)
    if H_tilde is not None and (int(H_tilde) != H_tilde or H_tilde < 2):
        raise ValueError(f"H_tilde = {H_tilde!r} is invalid: allowed an integer >= 2")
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


def _tail(data: pd.DataFrame):
    """The points in the last third of the γ range."""
    g = data["gamma"]
    return g >= g.min() + (2.0 / 3.0) * (g.max() - g.min())


# ----------------------------------------------------------------------------- shape fit
def _fit_ratio(obj: _Objective, sp: _Space, H: int, gamma0: float):
    """Grid scan + bounded refinement of σ_r/m_r at fixed H̃, γ0: (ratio, gamma0, χ²)."""
    from scipy import optimize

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
    from scipy import optimize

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
    obj.expect(n_fit + 2)  # + the mask curve before, the best curve after
    obj.set_mask(obj.curve(H, ratio, gamma0, cfg.seed))
    if cfg.fit_gamma0:
        return _fit_ratio_gamma0(obj, sp, H)
    return _fit_ratio(obj, sp, H, gamma0)


# ----------------------------------------------------------------------------- H̃ scan
def _scan_height(obj, sp, height_d, H_tilde, notes):
    """Solve the height condition by a scan over H̃: (H̃, {H̃: (ratio, γ0, χ², mismatch)},
    history).

    At each H̃ the shape fit gives (σ_r/m_r, γ0) and w̃_s; the height condition
    H̃ = H_d · w̃_s / w_s (i.e. H̃·a = H_d) picks H̃.  The mismatch H̃ − H_d·w̃_s/w_s grows
    with H̃ (w̃_s ∝ H̃^0.6), so the scan stops after its first sign change.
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
        mis = H - height_d * m.w_s / obj.w_s if math.isfinite(height_d) else math.nan
        fits[H] = (ratio, gamma0, c2, mis)
        history.append({"H_tilde": H, "ratio": ratio, "gamma0": gamma0, "chi2": c2,
                        "mismatch_lattice": mis, "w_s_model": m.w_s,
                        "n_fitted": int(obj.mask.sum())})
        if mis > 0:
            break
    if H_tilde is not None:
        return int(H_tilde), fits, history
    H = min(fits, key=lambda k: abs(fits[k][3]))
    mis_all = [v[3] for v in fits.values()]
    if all(v > 0 for v in mis_all) or all(v < 0 for v in mis_all):
        notes.append(f"H̃ = {H} is at the edge of the scanned range {cfg.H_tilde_range}: "
                     f"the measured w_s/H = {obj.w_s / height_d:.3f} is outside "
                     f"what the model gives there (H̃·a ≠ H)")
    return H, fits, history


def _range_notes(obj, sp, H, ratio, gamma0, n_data, notes) -> None:
    """Notes on fitted values at a bound of their range and on data left out of χ²."""
    cfg = obj.cfg
    for name, val, lo, hi in (("σ_r/m_r", ratio, sp.r_lo, sp.r_hi),) + (
            (("γ0", gamma0, *cfg.gamma0_bounds),) if cfg.fit_gamma0 else ()):
        if min(abs(val - lo), abs(val - hi)) <= 1e-3 * (hi - lo):
            notes.append(f"{name} = {val:.3g} is at a bound of its range [{lo:g}, {hi:g}]: the "
                         f"data do not bracket a minimum there")
    n = int(obj.mask.sum())
    if n < n_data:
        notes.append(f"{n_data - n} point(s) at γ below the model's strain per event "
                     f"({obj.g[obj.mask].min():.3g} at H̃ = {H}) are not fitted (used = False)")


# ----------------------------------------------------------------------------- errors
def _curvature_errors(obj, sp, H, ratio, gamma0, scale, notes):
    """(σ of σ_r/m_r, σ of γ0) from the curvature of χ² at the minimum (NaN when unknown)."""
    cfg = obj.cfg
    if not cfg.fit_gamma0:
        # parabola through the coarse-grid points within two spacings of the best (the
        # refinement points lie too close together to measure a curvature in a noisy χ²)
        grid = sp.ratio_grid(cfg.n_grid)
        near = grid[np.abs(grid - ratio) <= 2.01 * (grid[1] - grid[0])]
        xs = np.concatenate([near, [ratio]])
        ys = np.array([obj.chi2(H, r, gamma0) for r in xs])
        ratio_err = _parabola_err(xs, ys, ratio, scale)
        if not math.isfinite(ratio_err):
            notes.append("χ² not convex near the minimum: no curvature error for σ_r/m_r "
                         "(use n_seed_boot for the seed spread)")
        return ratio_err, math.nan
    h = np.array([0.1 * (sp.r_hi - sp.r_lo), 0.15 * (sp.lg_hi - sp.lg_lo)])
    x0 = np.array([np.clip(ratio, sp.r_lo + h[0], sp.r_hi - h[0]),
                   np.clip(math.log(gamma0), sp.lg_lo + h[1], sp.lg_hi - h[1])])
    cov = _hessian_cov(lambda x: obj.chi2(H, x[0], math.exp(x[1])), x0, h, scale)
    if cov is None:
        notes.append("χ² Hessian not positive definite: no curvature errors (flat or "
                     "noisy landscape; try more realizations R)")
        return math.nan, math.nan
    return float(math.sqrt(cov[0, 0])), float(gamma0 * math.sqrt(cov[1, 1]))


def _seed_spread(obj, sp, H, ratio, gamma0) -> float:
    """Standard deviation of the best σ_r/m_r over the seed and ``n_seed_boot`` further ones."""
    from scipy import optimize

    cfg = obj.cfg
    if cfg.n_seed_boot <= 0:
        return math.nan
    fits = []
    for s in range(cfg.seed + 1, cfg.seed + 1 + cfg.n_seed_boot):
        res = optimize.minimize_scalar(lambda r, s=s: obj.chi2(H, r, gamma0, seed=s),
                                       bounds=(max(sp.r_lo, ratio - 0.3 * (sp.r_hi - sp.r_lo)),
                                               min(sp.r_hi, ratio + 0.3 * (sp.r_hi - sp.r_lo))),
                                       method="bounded", options={"maxiter": _MAXITER_SEED})
        fits.append(float(res.x))
    return float(np.std(fits + [ratio], ddof=1))


def _errors(obj, sp, H, ratio, gamma0, n_data, notes):
    """χ², dof and the errors at the best (H̃, ratio, γ0): (χ², dof, σ ratio, σ γ0, seed std)."""
    cfg = obj.cfg
    n_err = 9 if cfg.fit_gamma0 else 6  # Hessian or parabola points
    obj.expect(3 + n_err + cfg.n_seed_boot * (_MAXITER_SEED + 1))
    obj.set_mask(obj.curve(H, ratio, gamma0, cfg.seed))
    _range_notes(obj, sp, H, ratio, gamma0, n_data, notes)
    n_par = 2 if cfg.fit_gamma0 else 1
    dof = max(int(obj.mask.sum()) - n_par, 1)
    chi2_best = obj.chi2(H, ratio, gamma0)
    chi2_red = chi2_best / dof
    scale = max(chi2_red, 1.0) if obj.weighted else chi2_red
    ratio_err, gamma0_err = _curvature_errors(obj, sp, H, ratio, gamma0, scale, notes)
    seed_std = _seed_spread(obj, sp, H, ratio, gamma0)
    return chi2_best, dof, ratio_err, gamma0_err, seed_std


# ----------------------------------------------------------------------------- result
def _tables(obj, data, best: ModelCurve, a: float, chi2_red: float):
    """The data-and-model table on the data's γ, and the best model on its own events."""
    w_s = obj.w_s
    f, fe = best.shape_at(data["gamma"])
    curve_df = pd.DataFrame({
        "gamma": data["gamma"], "w": data["w"], "w_err": data["w_err"],
        "w_model": w_s * f, "w_model_err": w_s * fe,
        "w_over_ws": data["w"] / w_s, "w_model_over_ws": f,
    })
    curve_df["pull"] = (curve_df["w"] - curve_df["w_model"]) / np.sqrt(
        (obj.e if obj.weighted else np.full(len(data), math.sqrt(max(chi2_red, 1e-12)))) ** 2
        + (curve_df["w_model_err"] if obj.weighted else 0) ** 2)
    curve_df["used"] = obj.mask
    good = np.isfinite(best.w)
    model_df = pd.DataFrame({"gamma": best.gamma[good], "w_d": a * best.w[good],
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


def calibrate(
    curve: pd.DataFrame,
    height_d: float,
    *,
    w_stationary_d: float | None = None,
    H_tilde: int | None = None,
    config: CalibrationConfig | None = None,
    cache_dir=None,
    progress: Callable[[int, int], None] | None = None,
) -> CalibrationResult:
    """Fit σ_r/m_r (and optionally γ0), H̃ and a of the band model to a measured w(γ).

    Parameters
    ----------
    curve : pandas.DataFrame
        ``gamma`` [1], ``w`` [d], optional ``w_err`` [d] (see
        :func:`~analysis.calibration.data.validate_curve`).
    height_d : float
        Filling height of the cell in grain diameters (> 0).
    w_stationary_d : float, optional
        Stationary width in d; default the mean ``w`` of the points in the last third of the
        γ range.
    H_tilde : int, optional
        Fix H̃ instead of solving ``H̃ = H[d] · w̃_s(H̃) / w_s[d]`` (``height_d`` is then only
        reported).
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
        The best parameters, their errors and the tables.

    Raises
    ------
    ValueError
        Invalid curve, height or stationary width.
    """
    cfg = config or CalibrationConfig()
    data, height_d, w_stationary_d = _check_inputs(curve, height_d, w_stationary_d, H_tilde)
    cache = ModelCache(cache_dir)
    obj = _Objective(data, w_stationary_d, cfg, cache, progress)
    sp = _Space.of(cfg)
    notes: list[str] = []
    H, fits, history = _scan_height(obj, sp, height_d, H_tilde, notes)
    ratio, gamma0, _, _ = fits[H]
    chi2_best, dof, ratio_err, gamma0_err, seed_std = _errors(obj, sp, H, ratio, gamma0,
                                                              len(data), notes)
    chi2_red = chi2_best / dof
    best = obj.curve(H, ratio, gamma0, cfg.seed)
    obj.finish()
    if not best.stationary_ok:
        notes.append("the best model run is not stationary by the band-model test")
    a, a_err = _lattice_length(data, w_stationary_d, best)
    curve_df, model_df = _tables(obj, data, best, a, chi2_red)
    return CalibrationResult(
        ratio=ratio, ratio_err=float(ratio_err), ratio_seed_std=seed_std,
        ratio_err_total=float(np.sqrt(np.nansum([ratio_err ** 2, seed_std ** 2]))
                              if np.isfinite([ratio_err, seed_std]).any() else math.nan),
        gamma0=float(gamma0), gamma0_err=float(gamma0_err), fit_gamma0=cfg.fit_gamma0,
        H_tilde=int(H), a_d=float(a), a_err_d=float(a_err),
        w_stationary_d=float(w_stationary_d), w_s_model=float(best.w_s),
        height_d=height_d, height_mismatch=float(H * a - height_d),
        chi2=float(chi2_best), dof=int(dof), chi2_red=float(chi2_red), weighted=obj.weighted,
        params=dict(best.params), curve=curve_df, model=model_df,
        landscape=pd.DataFrame(obj.rows).drop_duplicates(), history=history,
        n_eval=obj.n_eval, cache_hits=cache.hits, notes=notes,
        config={k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.model_dump().items()},
    )
