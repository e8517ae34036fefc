"""The truncated-Gaussian sampler against scipy.stats.truncnorm (scipy: test dependency)."""

from __future__ import annotations

import naive
import numpy as np
import pytest
from scipy import stats

from bandmodel import sample_truncated_gaussian
from bandmodel._rng import seed_states


@pytest.mark.parametrize("ratio", [-10.0, -5.0, -2.0, -0.5, 0.0, 0.3, 1.0, 2.0, 5.0, 10.0])
@pytest.mark.parametrize("sigma", [0.2, 3.0])
def test_moments_and_ks(ratio, sigma):
    m = ratio * sigma
    n = 40_000
    x = sample_truncated_gaussian(m, sigma, n, seed=int(1000 * (ratio + 20) + sigma * 10))
    ref = stats.truncnorm(-m / sigma, np.inf, loc=m, scale=sigma)
    assert np.all(x >= 0)
    se = ref.std() / np.sqrt(n)
    assert abs(x.mean() - ref.mean()) < 5 * se
    assert x.var() == pytest.approx(ref.var(), rel=0.05)
    assert stats.kstest(x, ref.cdf).pvalue > 1e-3


def test_ks_detects_a_wrong_distribution():
    """The KS check above is able to fail: the untruncated law is rejected."""
    x = sample_truncated_gaussian(0.0, 1.0, 40_000, seed=3)
    assert stats.kstest(x, stats.norm(0, 1).cdf).pvalue < 1e-6


def test_sigma_zero_is_degenerate():
    np.testing.assert_array_equal(sample_truncated_gaussian(0.7, 0.0, 10), np.full(10, 0.7))
    np.testing.assert_array_equal(sample_truncated_gaussian(-0.7, 0.0, 10), np.zeros(10))


def test_deep_truncation_and_tiny_sigma():
    sigma = 1e-9
    x = sample_truncated_gaussian(-50 * sigma, sigma, 20_000, seed=5)
    assert np.all(np.isfinite(x)) and np.all(x >= 0)
    # for a = 50 the law is nearly exponential with mean sigma / a
    assert x.mean() == pytest.approx(sigma / 50, rel=0.03)
    x = sample_truncated_gaussian(-1.0, 1e-300, 100, seed=5)  # a beyond 1e100: limit law
    assert np.all(np.isfinite(x)) and np.all(x >= 0)
    x = sample_truncated_gaussian(1.0, 1e-300, 100, seed=5)
    np.testing.assert_allclose(x, 1.0)


def test_python_replica_draws_the_same_numbers():
    """tests/naive.py re-implements generator and sampler: identical streams."""
    for seed, m, sigma in [(0, 1.5, 0.85), (9, -3.0, 0.5), (2**40 + 3, 0.8, 0.2)]:
        x = sample_truncated_gaussian(m, sigma, 200, seed=seed)
        rng = naive.Xoshiro(seed, 0)
        y = [naive.trunc_normal(rng, m, sigma) for _ in range(200)]
        np.testing.assert_allclose(x, y, rtol=1e-14)


def test_streams_differ_between_realizations():
    s = seed_states(1, 0, 4)
    assert len({tuple(r) for r in s.tolist()}) == 4
    assert not np.array_equal(seed_states(1, 0, 1), seed_states(2, 0, 1))
