"""Synthetic ensembles of w(γ) curves with known onsets, ratios, slopes and jumps.

A realization's forward curve on the strain grid ``GAMMA`` is
``w(γ) = w_s + Δ (1 − F(γ)) + rise(γ) + slope · max(γ − γ_b, 0)`` with ``F`` a smoothstep in
ln γ from γ_a (F = 0) to γ_b (F = 1), so F = 0.1 and F = 0.9 (the estimators' 10 % levels)
are known in closed form; ``rise`` a sin² bump of height ``rise`` between the second pair and
γ_a.  The reversed curve jumps to ``w_s + jump_rel`` at γ = 0, relaxes by γ = 0.1 to a
plateau, stays flat until 0.5 and decays to w_s by 1.5.  Noise is per realization, AR(1)
along the pairs (correlation ``rho`` between neighbours, as consecutive pooled fits share
grains) of standard deviation ``sigma`` (d): the DEM beads' ensemble at H = 24 d has a
jackknife error of ≈ 0.25 d at N = 8, i.e. ≈ 0.7 d per realization.  Pooling is the mean over
realizations; the pooled stationary width is the mean over the last third of the pooled curve
(the ensemble's rule: the last third of the pairs).
"""

from __future__ import annotations

import numpy as np

from analysis.claims.measure import Curve, CurveSet

GAMMA = np.arange(1, 61) * 0.05


def smoothstep_log(g, ga, gb):
    t = np.clip((np.log(g) - np.log(ga)) / (np.log(gb) - np.log(ga)), 0, 1)
    return t * t * (3 - 2 * t)


def level_strain(f: float, ga: float, gb: float) -> float:
    """The γ at which the smoothstep reaches ``f`` (closed form of its inverse)."""
    # t²(3 − 2t) = f: the root in [0, 1]
    roots = np.roots([-2, 3, 0, -f])
    t = float(next(r.real for r in roots if abs(r.imag) < 1e-12 and 0 <= r.real <= 1))
    return float(np.exp(np.log(ga) + t * (np.log(gb) - np.log(ga))))


def forward_mean(w_s=4.5, delta=2.5, ga=0.1, gb=1.0, slope=0.0, rise=0.0, g=GAMMA):
    w = w_s + delta * (1 - smoothstep_log(g, ga, gb)) + slope * np.clip(g - gb, 0, None)
    if rise:
        w = w + rise * np.sin(np.pi * np.clip((g - g[1]) / (ga - g[1]), 0, 1)) ** 2 \
            * (g < ga)
    return w


def reverse_mean(w_s=4.5, jump=12.0, plateau=1.5, g=GAMMA):
    fast = plateau + (jump - plateau) * np.clip(1 - g / 0.1, 0, 1) ** 2
    decay = np.where(g <= 0.5, 1.0, np.clip(1 - (g - 0.5) / 1.0, 0, 1) ** 2)
    return w_s + np.where(g < 0.1, fast, plateau * decay)


def ar1(rng, n_real, n_pairs, sigma, rho):
    e = rng.standard_normal((n_real, n_pairs))
    out = np.empty_like(e)
    out[:, 0] = e[:, 0]
    for k in range(1, n_pairs):
        out[:, k] = rho * out[:, k - 1] + np.sqrt(1 - rho**2) * e[:, k]
    return sigma * out


def curve_set(mean, rng, n=8, sigma=0.7, rho=0.5, g=GAMMA) -> CurveSet:
    """An ensemble of ``n`` noisy realizations of ``mean``, pooled and left-one-out."""
    reals = mean[None, :] + ar1(rng, n, g.size, sigma, rho)
    return CurveSet(_pool(reals, g), [_pool(np.delete(reals, i, 0), g) for i in range(n)])


def noise_free(mean, g=GAMMA) -> Curve:
    """The N → ∞ limit of the pooled curve."""
    return _pool(mean[None, :], g)


def _pool(reals, g) -> Curve:
    w = reals.mean(0)
    return Curve(g, w, float(w[-(g.size // 3):].mean()))


def paired_sets(fwd, rev, rng, n=8, sigma=0.7, rho=0.5):
    """Forward and reversed branches of the same n realizations (independent noise)."""
    return curve_set(fwd, rng, n, sigma, rho), curve_set(rev, rng, n, sigma, rho)
