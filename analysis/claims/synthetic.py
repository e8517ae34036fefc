"""Synthetic ensembles of w(γ) curves with known onsets, ratios, slopes and jumps (the tests'
and :func:`coverage_report`'s).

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
from scipy.stats import t as student_t

from analysis.claims import estimators as est
from analysis.claims.measure import Curve, CurveSet, jackknife_measure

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


def coverage_report(m: int = 300, n: int = 8, seed: int = 0) -> str:
    """Bias and coverage of the claims' jackknife errors on ``m`` synthetic ensembles of ``n``
    realizations (the numbers of :doc:`/science/claims`; the tests assert them within
    binomial tolerances, ``tests/analysis/claims/test_estimators.py``).

    Returns
    -------
    str
        One line per quantity: truth (the estimator on the noise-free curve), mean, standard
        deviation and mean jackknife error of the estimates, and the fraction of ±2σ intervals
        that contain the truth.
    """
    rng = np.random.default_rng(seed)
    fw, rv = forward_mean(slope=0.3), reverse_mean()
    nff, nfr = noise_free(fw), noise_free(rv)
    g_end = est.decrease_strains(nff.gamma, nff.w, nff.w_s)[1]
    quantities = {
        "gamma_on": lambda f, r: est.decrease_strains(f.gamma, f.w, f.w_s)[0],
        "gamma_end": lambda f, r: est.decrease_strains(f.gamma, f.w, f.w_s)[1],
        "w0/w_s": lambda f, r: est.initial_width(f.gamma, f.w) / f.w_s,
        "late slope": lambda f, r: est.late_slope(f.gamma, f.w, g_end),
        "jump": lambda f, r: est.reversal_jump(r.gamma, r.w, f.gamma, f.w),
        "plateau contrast": lambda f, r: est.reversal_contrast(r.gamma, r.w)}
    sets = [paired_sets(fw, rv, rng, n) for _ in range(m)]
    lines = [f"{m} synthetic ensembles of {n} realizations (sigma 0.7 d, AR(1) rho 0.5); "
             f"nominal coverage of ±2σ with {n - 1} degrees of freedom: "
             f"{_t_coverage(n - 1):.3f}",
             f"{'quantity':18s} {'truth':>8s} {'mean':>8s} {'sd':>8s} {'mean err':>8s} "
             f"{'coverage':>8s}"]
    for name, fn in quantities.items():
        truth = fn(nff, nfr)
        v = np.array([(x.value, x.err) for x in
                      (jackknife_measure(fn, f, r) for f, r in sets)])
        cov = np.mean(np.abs(v[:, 0] - truth) <= 2 * v[:, 1])
        lines.append(f"{name:18s} {truth:8.4f} {v[:, 0].mean():8.4f} {v[:, 0].std():8.4f} "
                     f"{v[:, 1].mean():8.4f} {cov:8.3f}")
    return "\n".join(lines)


def _t_coverage(dof: int) -> float:
    return float(student_t.cdf(2, dof) - student_t.cdf(-2, dof))
