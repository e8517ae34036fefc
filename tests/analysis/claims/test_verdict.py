"""The verdict rule: the 2σ interval inside the claim's range, outside it, or across its
boundary; its false-alarm rate and power on Gaussian estimates (binomial tolerances)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.claims.verdict import NOT_REPRODUCED, NOT_RESOLVED, REPRODUCED, verdict


@pytest.mark.parametrize(("value", "err", "lo", "hi", "expected"), [
    (1.5, 0.1, 1.0, math.inf, REPRODUCED),          # 1.3 .. 1.7 inside (1, inf)
    (1.1, 0.1, 1.0, math.inf, NOT_RESOLVED),        # 0.9 .. 1.3 straddles 1
    (0.5, 0.1, 1.0, math.inf, NOT_REPRODUCED),      # 0.3 .. 0.7 below
    (4.0, 0.4, 3.0, 6.0, REPRODUCED),
    (6.5, 0.1, 3.0, 6.0, NOT_REPRODUCED),
    (5.5, 0.4, 3.0, 6.0, NOT_RESOLVED),
    (2.0, 2.0, 1.9, 2.1, NOT_RESOLVED),             # wider than the range itself
    (1.5, math.nan, 1.0, math.inf, NOT_RESOLVED),   # no error: cannot tell
    (math.nan, 0.1, 1.0, math.inf, NOT_RESOLVED),
])
def test_rule(value, err, lo, hi, expected):
    assert verdict(value, err, lo, hi) == expected


def test_bad_range():
    with pytest.raises(ValueError, match="lo <= hi"):
        verdict(1.0, 0.1, 2.0, 1.0)


def test_false_alarm_and_power_on_gaussian_estimates():
    """True value on the boundary: 'reproduced' at Φ(−2) = 2.3 % and 'not reproduced' as
    often; 4σ inside: 'reproduced' at Φ(2) = 97.7 %.  3 binomial sd over 20000 draws."""
    rng = np.random.default_rng(5)
    m = 20000
    p = 0.5 * math.erfc(2 / math.sqrt(2))
    tol = 3 * math.sqrt(p * (1 - p) / m)
    est = rng.normal(1.0, 0.1, m)
    calls = np.array([verdict(v, 0.1, 1.0) for v in est])
    assert abs(np.mean(calls == REPRODUCED) - p) <= tol
    assert abs(np.mean(calls == NOT_REPRODUCED) - p) <= tol  # refuted as often, by symmetry
    est = rng.normal(1.4, 0.1, m)
    calls = np.array([verdict(v, 0.1, 1.0) for v in est])
    assert abs(np.mean(calls == REPRODUCED) - (1 - p)) <= tol
    est = rng.normal(0.8, 0.1, m)  # the negation, 2σ beyond: refuted half the time
    calls = np.array([verdict(v, 0.1, 1.0) for v in est])
    assert abs(np.mean(calls == NOT_REPRODUCED) - 0.5) <= 3 * math.sqrt(0.25 / m)
