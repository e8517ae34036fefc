"""Synthetic calibration targets: the band model at known parameters, with a DEM ensemble's noise.

An injection (:class:`Injection`: σ_r/m_r, the strain scale s, H̃ and the filling height, so
``a = H/H̃``) is turned into the curve the DEM would give if the model were true:

- the *truth* is one band-model ensemble at the injected parameters with a seed the
  calibration never uses (:data:`TRUTH_SEED_BASE` + index) and many paths (``R_truth``), put
  on the measured γ grid of a real ensemble as ``w(γ) = a · w̃(γ/s)`` (:meth:`ModelCurve.shape_at`);
- each of ``n_realizations`` *realizations* is the truth times ``1 + ε_r(γ)``, with ε_r a
  Gaussian AR(1) series along γ whose standard deviation at each point and lag-1 correlation
  are those measured between the DEM realizations (:class:`NoiseModel`,
  :func:`noise_from_realizations`);
- the target's pool is :func:`~analysis.calibration.target.mean_pool` (the mean of the
  realizations' widths, its standard error as ``w_err``: for a mean the jackknife over
  realizations the DEM pool uses is exactly this standard error), so the bootstrap over
  realizations re-pools resamples as it does on DEM.

Why not each realization a model run with few paths: at the demo's depth the measured γ range
(up to 2.5) holds only 5–15 model events, so a few-path model run's noise is one value per
event, linearly interpolated across the ~4–10 DEM points between events (correlation along γ
≈ 1 over that span), while the DEM realizations' scatter is nearly independent from point to
point (lag-1 correlation 0.14 on the demo ensemble; :func:`noise_from_realizations` measures
it).  The model-run noise would make the injected data's χ² wrong for a reason the DEM does
not have.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from analysis.calibration.config import CalibrationConfig
from analysis.calibration.model import ModelCache, _band_params, model_curve
from analysis.calibration.target import CalibrationTarget, mean_pool

__all__ = ["TRUTH_SEED_BASE", "Injection", "NoiseModel", "noise_from_realizations",
           "synthetic_target"]

#: Seeds of the truth curves start here: far from the calibration's (0 and 1..n_seed_boot).
TRUTH_SEED_BASE = 100_000


@dataclass(frozen=True)
class Injection:
    """Known parameters of a synthetic target.

    Attributes
    ----------
    H_tilde : int
    ratio : float
        σ_r/m_r (m_r and the other band-model settings from the calibration's config).
    strain_scale : float
        s: measured γ = s × the model's strain.
    height_d : float
        Filling height H [d]; the lattice length is ``a = H / H̃``.
    """

    H_tilde: int
    ratio: float
    strain_scale: float
    height_d: float

    @property
    def a_d(self) -> float:
        """The injected lattice length a = H/H̃ [d]."""
        return self.height_d / self.H_tilde

    def to_dict(self) -> dict:
        return {**asdict(self), "a_d": self.a_d}


@dataclass(frozen=True)
class NoiseModel:
    """Relative scatter between realizations of one ensemble on its γ grid.

    Attributes
    ----------
    gamma : ndarray
        The ensemble's γ grid.
    rel_sd : ndarray
        Standard deviation of ``w_r/w̄ − 1`` over realizations at each point (smoothed: the
        running RMS over 7 points).
    lag1 : float
        Correlation of neighbouring points' relative residuals.
    source : str
    """

    gamma: np.ndarray
    rel_sd: np.ndarray
    lag1: float
    source: str = ""

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` realizations of ε (shape ``(n, len(gamma))``): AR(1) along γ, unit
        marginal variance scaled by :attr:`rel_sd`."""
        rho = float(np.clip(self.lag1, -0.95, 0.95))
        z = rng.standard_normal((n, self.gamma.size))
        e = np.empty_like(z)
        e[:, 0] = z[:, 0]
        q = math.sqrt(1.0 - rho * rho)
        for i in range(1, self.gamma.size):
            e[:, i] = rho * e[:, i - 1] + q * z[:, i]
        return e * self.rel_sd


def _running_rms(x: np.ndarray, half: int) -> np.ndarray:
    """sqrt of the running mean of x² (window 2·half + 1): an unbiased variance per point
    from few realizations' standard deviations (a running median of them is ~0.89 σ with 4
    realizations, the median of a χ with 3 degrees of freedom)."""
    return np.array([math.sqrt(np.mean(x[max(0, i - half):i + half + 1] ** 2))
                     for i in range(x.size)])


def noise_from_realizations(curves: Sequence[pd.DataFrame], source: str = "",
                            smooth: int = 3) -> NoiseModel:
    """The :class:`NoiseModel` of per-realization curves of one ensemble.

    Parameters
    ----------
    curves : sequence of pandas.DataFrame
        Each realization's own w(γ) (``pair``, ``gamma``, ``w``), e.g.
        :func:`analysis.ensemble.target.pooled_curve` of one member; at least 3.
    source : str
        For the record.
    smooth : int
        Half-width of the running RMS applied to the pointwise relative standard deviation
        (one per point from a few realizations is itself noisy: with 4, ±40 %).

    Returns
    -------
    NoiseModel
        On the pairs every realization has.
    """
    if len(curves) < 3:
        raise ValueError(f"noise_from_realizations: {len(curves)} curve(s); at least 3 are "
                         f"needed for a scatter and its correlation")
    pairs = sorted(set.intersection(*[set(c["pair"]) for c in curves]))
    w = np.array([c.set_index("pair").loc[pairs, "w"].to_numpy(float) for c in curves])
    g = np.mean([c.set_index("pair").loc[pairs, "gamma"].to_numpy(float) for c in curves],
                axis=0)
    rel = w / w.mean(axis=0) - 1.0
    sd = rel.std(axis=0, ddof=1)
    lag1 = float(np.mean([np.corrcoef(r[:-1], r[1:])[0, 1] for r in rel]))
    return NoiseModel(gamma=g, rel_sd=_running_rms(sd, smooth), lag1=lag1, source=source)


def truth_curve(inj: Injection, cfg: CalibrationConfig, gamma: np.ndarray, seed: int,
                R_truth: int, cache: ModelCache | None = None) -> tuple[np.ndarray, float]:
    """The noise-free w(γ) [d] of ``inj`` on ``gamma`` and the model's stationary width [d]."""
    cover = float(np.max(gamma)) / inj.strain_scale
    p = _band_params(cfg, inj.H_tilde, inj.ratio, cfg.gamma0, cover)
    p["R"] = int(R_truth)
    m = model_curve(p, seed, cover, cache)
    f, _ = m.shape_at(gamma, inj.strain_scale)
    return inj.a_d * m.w_s * f, inj.a_d * m.w_s


def synthetic_target(inj: Injection, noise: NoiseModel, n_realizations: int, index: int,
                     cfg: CalibrationConfig | None = None, R_truth: int = 4096,
                     cache: ModelCache | None = None) -> CalibrationTarget:
    """A :class:`CalibrationTarget` of ``n_realizations`` synthetic realizations of ``inj``.

    Parameters
    ----------
    inj : Injection
    noise : NoiseModel
        The γ grid and the scatter between realizations.
    n_realizations : int
        >= 2 (the bootstrap needs two).
    index : int
        The target's number: the truth's seed is ``TRUTH_SEED_BASE + index`` and the noise's
        generator is seeded by it.
    cfg : CalibrationConfig, optional
        The band-model settings (m_r, refresh, ...) of the truth.
    R_truth : int
        Paths of the truth's model ensemble (its own noise is not in any error: keep it large).
    cache : ModelCache, optional

    Returns
    -------
    CalibrationTarget
        ``curve`` the pool of all realizations (``gamma``, ``w``, ``w_err``, ``gamma_err`` = 0,
        ``pair``), ``realizations`` the per-realization curves, ``pool`` :func:`pool_curves`,
        ``meta`` the injection, the truth's stationary width and seed.
    """
    if n_realizations < 2:
        raise ValueError(f"n_realizations = {n_realizations}: at least 2 are needed")
    cfg = cfg or CalibrationConfig()
    seed = TRUTH_SEED_BASE + int(index)
    w_true, ws_true = truth_curve(inj, cfg, noise.gamma, seed, R_truth, cache)
    rng = np.random.default_rng([int(index), 23])
    eps = noise.draw(rng, n_realizations)
    pair = np.arange(noise.gamma.size)
    reals = [pd.DataFrame({"pair": pair, "gamma": noise.gamma, "w": w_true * (1.0 + e)})
             for e in eps]
    return CalibrationTarget(curve=pool_curves(reals), realizations=reals, pool=pool_curves,
                             meta={"injection": inj.to_dict(), "truth_seed": seed,
                                   "w_stationary_true_d": ws_true, "R_truth": int(R_truth),
                                   "n_realizations": int(n_realizations),
                                   "noise_source": noise.source})


def pool_curves(curves: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """The pool of synthetic realizations: :func:`mean_pool` with the ``pair`` kept (the
    bootstrap matches a resample's points to the full pool's by it)."""
    out = mean_pool(curves)
    out.insert(0, "pair", np.asarray(curves[0]["pair"]))
    out["gamma_err"] = 0.0
    return out
