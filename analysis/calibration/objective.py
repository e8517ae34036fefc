"""χ² of the band model against a measured curve, profiled over the strain scale.

χ² (``n`` data points, strain scale ``s``)::

    χ²(s) = Σ_i (w_i − w_s f(γ_i/s))² / (σ_i² + (w_s σ_f,i)² + (w_s f'(γ_i/s)/s · σ_γ,i)²)

with ``f = w̃/(w̃_s f_tail)`` the model curve (linear between events, the first event's value
below it), ``σ_f`` its ensemble error, ``σ_i`` the curve's ``w_err`` (without it ``σ_i = 1`` and
no model or γ term) and ``σ_γ,i`` its ``gamma_err``.

**The model is normalised where the data are.** ``w_s`` is the data's mean width over the
last third of their γ range (a DEM ensemble's: the fit of its last third of frames), where
the model too may still relax (``f_tail``, the model's mean ``w̃/w̃_s`` over those strains
:attr:`_Objective.g_tail`, is 0.94 at H̃ = 10, σ_r/m_r = 0.33, s = 1 on the demo's γ grid,
and 1.00 at H̃ = 2).  Without the ``f_tail`` the model curve was scaled by the wrong amplitude
and a lattice that relaxes slowly paid for it: an injection at H̃ = 10 had χ² = 50 against its
own truth curve and 100 against that curve scaled to the measured ``w_s``, which favoured
small lattices (the bias of H̃, −25 % over 54 injections at R = 128).  The height term
(:mod:`~analysis.calibration.profile`) already used ``f_tail``.

**w̃_s's error is not a point's error.**  Normalised at the tail, the model's shape is its
widths over their own tail mean, so w̃_s (and its error) cancel; ``σ_f`` is the widths' own
ensemble error.  In the former ``f = w̃/w̃_s`` the error of w̃_s was added to every point's
variance as if independent, though it scales the whole curve: where w̃_s is poorly determined
(H̃ = 2, σ_r/m_r = 0.05: σ(w̃_s)/w̃_s = 4.9 %, 0.66 of the data's error per point) every
point's variance grew and χ² shrank without a better fit — on an injection–recovery target at
R = 1024 (true H̃ = 10, σ_r/m_r = 0.33, s = 1) χ² was 37–51 there over five model seeds against
72–85 at the truth (with the amplitude error above), and 6 of the first 14 targets at R = 1024
were recovered at H̃ = 2 with σ_r/m_r at its grid's lower end.  Now: 54–75 there, 43–50 at the
truth, s = 0.93–1.06 (``python docs/science/objective_check.py`` prints these).  A Gaussian
deviance (χ² + Σ log var/σ²) was tried as the remedy and rejected: it favours lattices whose
model curves are smoother (at R = 96 it moved a synthetic ensemble's H̃ from the true 6 to 9),
while E[χ²] = n at the truth whatever the model's noise.

When the strain scale is fitted, every model curve's χ² is minimised over ``s`` (a log grid,
then a bounded 1-D refinement): a rescaling of γ, no model run.

**Pooled errors.** ``σ_i²`` is not the point's own ``w_err²`` but its running mean over the
``2·POOL_HALF + 1`` neighbouring points (:func:`pooled_variance`: of the relative
variance, times the window's mean w²).  An ensemble's ``w_err`` is
a jackknife over N realizations: each point's variance estimate has only k = N − 1 degrees of
freedom, and with s² ~ σ² χ²_k/k, E[σ²/s²] = k/(k − 2): at N = 4 a correct model has
E[χ²/dof] ≈ 3 with an infinite variance, so the χ²/dof rule refused a correct model about half
the time.  The running mean has about (2·POOL_HALF + 1)·k degrees of freedom (33 at N = 4;
fewer near the ends and with correlated neighbours), so E[χ²/dof] ≈ 1.07 under a correct
model; ``w_err`` itself (the tables, the plots) is unchanged.  Measured by
``tests/analysis/calibration/test_chi2_null.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from analysis.calibration.config import CalibrationConfig
from analysis.calibration.model import ModelCurve, _band_params, model_curve

__all__ = ["POOL_HALF", "pooled_variance", "tail_mask"]

#: Neighbours on each side whose ``w_err²`` the χ²'s variance of a point averages.
POOL_HALF = 5

#: Grid points of the strain-scale scan per model curve, and most refinement evaluations.
_N_SCALE, _MAXITER_SCALE = 41, 25


def tail_mask(gamma) -> np.ndarray:
    """The points in the last third of the γ range, where the data's stationary width w_s is
    measured (the mean w there) and so where the model is normalised (:attr:`_Objective.g_tail`).

    Parameters
    ----------
    gamma : array_like, shape (n,)
        Strains of a curve (any order).

    Returns
    -------
    numpy.ndarray of bool, shape (n,)
    """
    g = np.asarray(gamma, float)
    if g.size == 0:
        return np.zeros(0, bool)
    return g >= g.min() + (2.0 / 3.0) * (g.max() - g.min())


def pooled_variance(err, w, half: int = POOL_HALF) -> np.ndarray:
    """The χ²'s data variance: the relative variance ``(err/w)²`` averaged over ``2·half + 1``
    points, times the square of ``w`` averaged over the same points.

    Relative, because a width's error grows with the width (the transient changes w by tens of
    per cent across a window); the window's mean of w, not the point's own, so that a point's
    weight does not follow its own noise.

    Parameters
    ----------
    err, w : array_like, shape (n,)
        Per-point errors (``w_err``) and values, ordered by γ; all finite, ``w`` > 0.
    half : int
        Points on each side (>= 0; 0 returns ``err²``); the window is cut at the ends.

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    if int(half) < 0:
        raise ValueError(f"pooled_variance: half must be >= 0, got {half}")
    e, v = np.asarray(err, float), np.asarray(w, float)
    if int(half) == 0:
        return e ** 2

    def run(x):
        return (pd.Series(x).rolling(2 * int(half) + 1, center=True, min_periods=1)
                .mean().to_numpy())

    return run((e / v) ** 2) * run(v) ** 2


@dataclass(frozen=True)
class _Space:
    """The searched ranges: σ_r/m_r in ``[r_lo, r_hi]``, log γ0 in ``[lg_lo, lg_hi]``."""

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


def _finite(c2: float) -> float:
    return c2 if math.isfinite(c2) else 1e12


class _Objective:
    """χ² of the model against the data, counting (and caching) every model evaluation.

    ``progress(done, total)`` is called after each evaluation; ``total`` is the expected
    number (:meth:`expect` revises it stage by stage; exact on the last call).  ``g_tail``:
    the strains where ``w_s`` was measured (:func:`tail_mask` of the whole curve, before
    ``gamma_min`` cut it); default the last third of ``data``'s own γ range.
    """

    def __init__(self, data, w_s, cfg, cache, progress, cover=None, g_tail=None):
        self.g = data["gamma"].to_numpy(float)
        self.w = data["w"].to_numpy(float)
        e = data["w_err"].to_numpy(float)
        self.weighted = bool(np.all(np.isfinite(e)))
        # the χ²'s data error: pooled over neighbours (module docstring), in γ order
        order = np.argsort(self.g, kind="stable")
        pooled = np.empty_like(e)
        pooled[order] = (np.sqrt(pooled_variance(e[order], self.w[order])) if self.weighted
                         else 1.0)
        self.e = pooled
        ge = data["gamma_err"].to_numpy(float) if "gamma_err" in data else np.zeros_like(self.g)
        self.ge = np.where(np.isfinite(ge), ge, 0.0)
        self.w_s = float(w_s)
        self.cfg = cfg
        self.cache = cache
        self.progress = progress
        self.cover = float(self.g.max()) if cover is None else float(cover)
        self.rows: list[dict] = []
        self.last_curve: ModelCurve | None = None  # the curve of the last chi2() call
        self.g_tail = (self.g[tail_mask(self.g)] if g_tail is None
                       else np.asarray(g_tail, float))
        self.n_eval = 0
        self.total = 0
        lo, hi = cfg.strain_scale_bounds
        self.log_s = (np.linspace(math.log(lo), math.log(hi), _N_SCALE) if cfg.fit_strain_scale
                      else np.array([math.log(cfg.strain_scale)]))

    def expect(self, k: int) -> None:
        """About ``k`` more evaluations are to come in the next stage."""
        self.total = self.n_eval + int(k)

    def finish(self) -> None:
        """Report the final count (``total = done``)."""
        if self.progress is not None:
            self.progress(self.n_eval, self.n_eval)

    def curve(self, H, ratio, gamma0, seed=None) -> ModelCurve:
        """The model curve (run or cached) at (H̃, σ_r/m_r, γ0), counted as one evaluation."""
        seed = self.cfg.seed if seed is None else seed
        p = _band_params(self.cfg, H, ratio, gamma0, self.cover)
        m = model_curve(p, seed, self.cover, self.cache)
        self.n_eval += 1
        self.total = max(self.total, self.n_eval)
        if self.progress is not None:
            self.progress(self.n_eval, self.total)
        return m

    def f_tail(self, m: ModelCurve, s: float) -> float:
        """``f_tail``: the model's mean ``w̃/w̃_s`` over the data's tail strains
        (:attr:`g_tail`, where ``w_s`` was measured) at strain scale ``s`` (module
        docstring); 1 without tail strains or when the mean is not a positive number."""
        if self.g_tail.size == 0:
            return 1.0
        f = float(np.mean(m.shape_at(self.g_tail, s, w_s_error=False)[0]))
        return f if f > 0 and math.isfinite(f) else 1.0

    def tail_norm(self, m: ModelCurve, s: float) -> float:
        """``1 / f_tail`` (:meth:`f_tail`): the factor of the model's ``w̃/w̃_s``."""
        return 1.0 / self.f_tail(m, s)

    def amplitude(self, m: ModelCurve, s: float) -> float:
        """The model's width where the data's ``w_s`` was measured, ``w̃_s · f_tail`` (lattice
        units, strain scale ``s``): what ``w_s`` is compared with, so a lattice length from the
        widths is ``w_s / amplitude`` (:meth:`f_tail`)."""
        return m.w_s * self.f_tail(m, s)

    def shape(self, m: ModelCurve, g, s: float) -> tuple[np.ndarray, np.ndarray]:
        """The model's ``w/w_s`` at strains ``g`` and its error, as the data's are measured:
        ``w̃(γ/s) / (w̃_s f_tail)``, i.e. the model's widths over their own mean at the tail
        strains, so w̃_s and its error cancel (module docstring)."""
        if self.g_tail.size == 0:
            return m.shape_at(g, s)
        f, fe = m.shape_at(g, s, w_s_error=False)
        k = self.tail_norm(m, s)
        return f * k, fe * k

    def chi2_at(self, m: ModelCurve, s: float) -> float:
        """χ² of model curve ``m`` at strain scale ``s``."""
        f, fe = self.shape(m, self.g, s)
        if not self.weighted:
            return _finite(float(np.sum((self.w - self.w_s * f) ** 2)))
        var = self.e ** 2 + (self.w_s * fe) ** 2
        if np.any(self.ge > 0):
            slope = m.slope_at(self.g, s) * self.tail_norm(m, s)
            var = var + (self.w_s * slope * self.ge) ** 2
        return _finite(float(np.sum((self.w - self.w_s * f) ** 2 / var)))

    def profile(self, m: ModelCurve) -> tuple[float, float]:
        """(min over s of χ², the best s) of one model curve (s fixed when not fitted)."""
        vals = np.array([self.chi2_at(m, math.exp(x)) for x in self.log_s])
        k = int(np.argmin(vals))
        if self.log_s.size == 1:
            return float(vals[0]), math.exp(float(self.log_s[0]))
        lo, hi = self.log_s[max(k - 1, 0)], self.log_s[min(k + 1, self.log_s.size - 1)]
        res = optimize.minimize_scalar(lambda x: self.chi2_at(m, math.exp(x)), bounds=(lo, hi),
                                       method="bounded",
                                       options={"xatol": 1e-4, "maxiter": _MAXITER_SCALE})
        if res.fun <= vals[k]:
            return float(res.fun), math.exp(float(res.x))
        return float(vals[k]), math.exp(float(self.log_s[k]))

    def chi2(self, H, ratio, gamma0, seed=None) -> float:
        """Profiled χ² at (H̃, σ_r/m_r, γ0); the landscape row records the best s."""
        seed = self.cfg.seed if seed is None else seed
        m = self.curve(H, ratio, gamma0, seed)
        self.last_curve = m
        c2, s = self.profile(m)
        self.rows.append({"H_tilde": int(H), "ratio": float(ratio), "gamma0": float(gamma0),
                          "seed": int(seed), "strain_scale": float(s), "chi2": c2})
        return c2

    def rows_frame(self):
        """Every evaluation so far as a table (``H_tilde, ratio, gamma0, seed, strain_scale,
        chi2``; repeated evaluations once)."""
        import pandas as pd

        cols = ["H_tilde", "ratio", "gamma0", "seed", "strain_scale", "chi2"]
        return pd.DataFrame(self.rows, columns=cols).drop_duplicates()

    def best_scale(self, m: ModelCurve) -> float:
        """The best strain scale of model curve ``m``."""
        return self.profile(m)[1]

    def n_below(self, m: ModelCurve, s: float) -> int:
        """Measured points at strains below the model's first event ``s · γ_1``."""
        return int(np.sum(self.g < s * m.gamma_first))
