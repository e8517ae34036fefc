"""The seed rule of the statistical tests (coverage, false-alarm rate, power).

A rate is measured over k seeds chosen by rule (:data:`SEEDS`, the first ten: never picked by
the outcome), m independent trials per seed, so one seed's rate is Binomial(m, p)/m. The rule:
at least k − 1 of the k per-seed rates in the band of the expected rate p (p ± :data:`Z`
binomial sd, or only the upper bound for a rate that must not exceed p), and the pooled rate
over the k·m trials in its own band. :func:`rule_false_failure` is the chance that a correct
estimator fails the rule (exact binomial, union bound over its two parts), so that each test
states its false-failure probability; :func:`summary` prints the per-seed figures a test quotes
when it is run over many seeds (the tests' ``__main__``).

When p is itself measured (a coverage that is not a t's, over ``n_ref`` trials), its binomial
variance is added to the band's; evaluated at the measured p, the false-failure probability is
then approximate.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import binom

#: the seeds of the statistical tests: the first ten, by rule (not chosen by outcome)
SEEDS = range(10)
#: the seeds the per-seed figures quoted in the tests' docstrings are measured over
REPORT_SEEDS = range(200)
#: half-width of a band in binomial standard deviations
Z = 3.0
#: Φ(−Z): the chance that a one-sided Z-sd check fails at its boundary
PHI_Z = 0.5 * math.erfc(Z / math.sqrt(2))


def band(p: float, m: int, one_sided: bool = False, n_ref: int = 0) -> tuple[float, float]:
    """The band of a rate over ``m`` trials: p ± Z binomial sd (lower bound −inf when
    ``one_sided``); with p measured over ``n_ref`` trials its variance added (conservative when
    the reference holds the tested trials)."""
    tol = Z * math.sqrt(p * (1 - p) * (1 / m + (1 / n_ref if n_ref else 0.0)))
    return (-math.inf if one_sided else p - tol), p + tol


def band_probability(p: float, m: int, lo: float, hi: float) -> float:
    """P(lo ≤ k/m ≤ hi) for k ~ Binomial(m, p)."""
    a = max(math.ceil(lo * m - 1e-9), 0) if math.isfinite(lo) else 0
    b = math.floor(hi * m + 1e-9)
    return float(binom.cdf(b, m, p) - binom.cdf(a - 1, m, p))


def rule_false_failure(p: float, m: int, k: int = len(SEEDS), one_sided: bool = False,
                       n_ref: int = 0) -> float:
    """The chance that a rate whose true value is ``p`` fails :func:`check_rate` over ``k``
    seeds of ``m`` trials: ≥ 2 of the k seeds outside their band, or the pooled rate outside
    its band (each exact binomial; their sum bounds the union)."""
    per_seed = 1 - band_probability(p, m, *band(p, m, one_sided, n_ref))
    pooled = 1 - band_probability(p, k * m, *band(p, k * m, one_sided, n_ref))
    return float(1 - binom.cdf(1, k, per_seed) + pooled)


def check_rate(name: str, hits, p: float, one_sided: bool = False, n_ref: int = 0) -> None:
    """Assert the rule: ``hits`` holds one boolean array of m trials per seed."""
    k, m = len(hits), len(hits[0])
    rates = np.array([np.mean(h) for h in hits])
    lo, hi = band(p, m, one_sided, n_ref)
    assert np.sum((rates >= lo) & (rates <= hi)) >= k - 1, (name, p, rates)
    lo, hi = band(p, k * m, one_sided, n_ref)
    pooled = float(np.mean(np.concatenate(hits)))
    assert lo <= pooled <= hi, (name, p, pooled, (lo, hi))


def summary(name: str, hits, p: float, one_sided: bool = False, n_ref: int = 0) -> str:
    """One line of per-seed figures: mean and sd of the per-seed rates (and the binomial sd
    at p), the pooled rate, how many seeds lie in the band and which do not."""
    m = len(hits[0])
    rates = np.array([np.mean(h) for h in hits])
    lo, hi = band(p, m, one_sided, n_ref)
    out = np.flatnonzero((rates < lo) | (rates > hi))
    return (f"{name}: {rates.size} seeds x {m}: per-seed rate mean {rates.mean():.4f}, sd "
            f"{rates.std(ddof=1):.4f} (binomial at p = {p:.4f}: "
            f"{math.sqrt(p * (1 - p) / m):.4f}); pooled {np.mean(np.concatenate(hits)):.4f}; "
            f"{rates.size - out.size} in [{lo:.3f}, {hi:.3f}]; outside: "
            f"{dict(zip(out.tolist(), rates[out].round(3).tolist(), strict=True))}")
