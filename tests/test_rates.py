"""The seed rule of the statistical tests (``tests/support/rates.py``): its bands, its exact
binomial probabilities, and its stated false-failure probability against the rule itself
applied to simulated per-seed counts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from tests.support.rates import SEEDS, band, band_probability, check_rate, rule_false_failure

P, M = 0.9144, 300


def test_band_probability_is_the_binomial_sum():
    for lo, hi in ((0.87, 0.96), (0.9, 0.9), (-math.inf, 0.95)):
        ks = np.arange(M + 1)
        want = binom.pmf(ks[(ks / M >= lo - 1e-12) & (ks / M <= hi + 1e-12)], M, P).sum()
        assert band_probability(P, M, lo, hi) == pytest.approx(want, rel=1e-9)
    lo, hi = band(P, M)
    assert hi - P == pytest.approx(3 * math.sqrt(P * (1 - P) / M))
    assert band(P, M, one_sided=True)[0] == -math.inf
    assert band(P, M, n_ref=M)[1] - P == pytest.approx(math.sqrt(2) * (hi - P))


def test_check_rate_fails_two_bad_seeds_and_a_bad_pool():
    good = [np.arange(M) < round(P * M) for _ in SEEDS]
    check_rate("good", good, P)
    one_bad = [np.arange(M) < 240] + good[1:]  # 0.80: one seed out, the pool still in
    check_rate("one bad seed", one_bad, P)
    with pytest.raises(AssertionError, match="two bad seeds"):
        check_rate("two bad seeds", one_bad[:1] * 2 + good[2:], P)
    low = [np.arange(M) < 267 for _ in SEEDS]  # 0.89 each: every seed in, the pool 5σ out
    with pytest.raises(AssertionError, match="low pool"):
        check_rate("low pool", low, P)
    with pytest.raises(AssertionError, match="too many"):
        check_rate("too many", [np.arange(M) < 30 for _ in SEEDS], 0.05, one_sided=True)


def test_rule_false_failure_bounds_the_simulated_rule():
    """The rule applied to 200000 simulated sets of ten Binomial(300, 0.9144) counts fails at
    the union bound's rate or below it, and above its larger part.  The simulated rate is
    Binomial(200000, r)/200000 with r ≈ 3e-3 (sd 1.2e-4): the check allows 4 sd either side
    (a correct bound fails it with probability 6e-5)."""
    k = len(SEEDS)
    counts = np.random.default_rng(SEEDS[0]).binomial(M, P, size=(200_000, k))
    lo, hi = band(P, M)
    seeds_out = np.sum((counts < lo * M - 1e-9) | (counts > hi * M + 1e-9), axis=1) >= 2
    lo, hi = band(P, k * M)
    pooled = counts.sum(1) / (k * M)
    fails = seeds_out | (pooled < lo) | (pooled > hi)
    rate, sd = fails.mean(), math.sqrt(fails.mean() * (1 - fails.mean()) / fails.size)
    bound = rule_false_failure(P, M)
    pooled_part = 1 - band_probability(P, k * M, lo, hi)
    assert pooled_part - 4 * sd <= rate <= bound + 4 * sd, (rate, pooled_part, bound)
    assert bound == pytest.approx(3.06e-3, abs=1e-5)
