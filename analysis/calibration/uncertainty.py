"""Errors of a calibration: curvature of χ², the model-seed spread and the strain scale's.

- σ_r/m_r (1-D): a parabola through the coarse-grid points within two spacings of the best
  (``Δχ² = scale``); with γ0 (2-D): a fixed-step finite-difference Hessian of χ².  χ² is
  profiled over the strain scale, so these are marginal over s.
- The seed spread: the 1-D refit over ``n_seed_boot`` further model seeds (model noise).
- The strain scale ``s``: the curvature of χ²(log s) at the best curve (conditional on
  σ_r/m_r) plus the ratio's error propagated through the slope of the best ``log s`` against
  σ_r/m_r over the evaluated curves: ``σ²(log s) = σ²_cond + (d log s / d ratio)² σ²_ratio``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

__all__ = ["errors"]

#: Most evaluations of one seed refit.
_MAXITER_SEED = 15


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


def _seed_spread(obj, sp, H, ratio, gamma0, chi2_best=math.nan) -> tuple[float, float]:
    """Standard deviations of the best σ_r/m_r and of the minimum χ² over the seed and
    ``n_seed_boot`` further ones (NaN, NaN when off)."""
    cfg = obj.cfg
    if cfg.n_seed_boot <= 0:
        return math.nan, math.nan
    fits, mins = [], []
    for s in range(cfg.seed + 1, cfg.seed + 1 + cfg.n_seed_boot):
        res = optimize.minimize_scalar(lambda r, s=s: obj.chi2(H, r, gamma0, seed=s),
                                       bounds=(max(sp.r_lo, ratio - 0.3 * (sp.r_hi - sp.r_lo)),
                                               min(sp.r_hi, ratio + 0.3 * (sp.r_hi - sp.r_lo))),
                                       method="bounded", options={"maxiter": _MAXITER_SEED})
        fits.append(float(res.x))
        mins.append(float(res.fun))
    return float(np.std(fits + [ratio], ddof=1)), float(np.std(mins + [chi2_best], ddof=1))


def _scale_error(obj, H, ratio, gamma0, s_best, ratio_err, scale) -> float:
    """σ of the strain scale s (see the module docstring); NaN when not fitted or unknown."""
    if not obj.cfg.fit_strain_scale:
        return math.nan
    m = obj.curve(H, ratio, gamma0)
    x0 = math.log(s_best)
    xs = x0 + 0.05 * np.arange(-3, 4)
    ys = np.array([obj.chi2_at(m, math.exp(x)) for x in xs])
    sig_cond = _parabola_err(xs, ys, x0, scale)
    if not math.isfinite(sig_cond):
        return math.nan
    rows = [r for r in obj.rows if r["H_tilde"] == H and r["seed"] == obj.cfg.seed
            and math.isclose(r["gamma0"], gamma0) and r["chi2"] < 1e11]
    slope = 0.0
    if math.isfinite(ratio_err) and len({round(r["ratio"], 6) for r in rows}) >= 3:
        rr = np.array([r["ratio"] for r in rows])
        ls = np.log([r["strain_scale"] for r in rows])
        near = np.abs(rr - ratio) <= max(3 * ratio_err, 1e-6)
        if len(np.unique(rr[near])) >= 3:
            slope = float(np.polyfit(rr[near], ls[near], 1)[0])
    sig = math.hypot(sig_cond, slope * (ratio_err if math.isfinite(ratio_err) else 0.0))
    return s_best * sig


def errors(obj, sp, H, ratio, gamma0, s_best, dof, notes, seed_refits: bool = True):
    """χ² and the errors at the best (H̃, ratio, γ0, s).

    ``seed_refits`` False skips the refits over the further model seeds (their spreads are
    NaN): with H̃ profiled, the profile's own seeds at every lattice hold the model's noise
    and nothing else uses the refits, which cost ``n_seed_boot × ~15`` model runs at the best
    lattice (14 of 239 s of the demo's calibration at R = 1024).

    Returns
    -------
    (float, float, float, float, (float, float))
        χ², σ ratio, σ γ0, σ s (curvature) and the model-seed spreads of the ratio and of
        the minimum χ².
    """
    cfg = obj.cfg
    n_err = 9 if cfg.fit_gamma0 else 6  # Hessian or parabola points
    obj.expect(3 + n_err + (cfg.n_seed_boot * (_MAXITER_SEED + 1) if seed_refits else 0))
    chi2_best = obj.chi2(H, ratio, gamma0)
    chi2_red = chi2_best / dof
    scale = max(chi2_red, 1.0) if obj.weighted else chi2_red
    ratio_err, gamma0_err = _curvature_errors(obj, sp, H, ratio, gamma0, scale, notes)
    s_err = _scale_error(obj, H, ratio, gamma0, s_best, ratio_err, scale)
    seed_std, seed_chi2_std = (_seed_spread(obj, sp, H, ratio, gamma0, chi2_best)
                               if seed_refits else (math.nan, math.nan))
    return chi2_best, ratio_err, gamma0_err, s_err, (seed_std, seed_chi2_std)
