"""The verdict rule: the 2σ interval inside the claim's range, outside it, or across its
boundary; its false-alarm rate and power on Gaussian estimates (binomial tolerances)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.claims.verdict import NOT_REPRODUCED, NOT_RESOLVED, REPRODUCED, verdict
from tests.support.rates import REPORT_SEEDS, SEEDS, check_rate, rule_false_failure, summary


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


#: draws per seed
M = 20000
#: Φ(−2): a Gaussian estimate on the boundary of a one-sided claim, called reproduced
P_BOUNDARY = 0.5 * math.erfc(2 / math.sqrt(2))
#: the rates of :func:`_rates`: (estimate's mean, verdict, its expected rate); σ = 0.1, claim
#: θ ≥ 1.  On the boundary: reproduced at Φ(−2) and refuted as often (by symmetry); 4σ inside:
#: reproduced at Φ(2); the negation 2σ beyond (mean 0.8): refuted half the time
RATES = {"boundary, reproduced": (1.0, REPRODUCED, P_BOUNDARY),
         "boundary, not reproduced": (1.0, NOT_REPRODUCED, P_BOUNDARY),
         "4 sigma inside, reproduced": (1.4, REPRODUCED, 1 - P_BOUNDARY),
         "2 sigma beyond, not reproduced": (0.8, NOT_REPRODUCED, 0.5)}


def _rates(seeds) -> dict:
    """Per rate of :data:`RATES`, per seed, whether each of M Gaussian estimates (σ = 0.1) got
    the rate's verdict against the claim θ ≥ 1."""
    hits = {name: [] for name in RATES}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        calls = {mu: np.array([verdict(v, 0.1, 1.0) for v in rng.normal(mu, 0.1, M)])
                 for mu in sorted({mu for mu, _, _ in RATES.values()})}
        for name, (mu, call, _) in RATES.items():
            hits[name].append(calls[mu] == call)
    return hits


def test_false_alarm_and_power_on_gaussian_estimates():
    """The false-alarm rate and power of the rule on Gaussian estimates (:data:`RATES`), over
    the ten seeds :data:`tests.support.rates.SEEDS`, M = 20000 draws each.

    Each rate passes when at least 9 of the 10 per-seed rates lie within 3 binomial sd of the
    exact rate and the pooled rate over 200000 draws within 3 of its sd
    (:func:`tests.support.rates.check_rate`); a correct rule fails one rate with probability
    ≤ 3.0e-3 (Φ(−2), Φ(2); 3.0e-3 at 0.5; exact binomial, union bound), the test ≤ 1.2e-2.
    Measured over seeds 0–199 (``python -m tests.analysis.claims.test_verdict``): per-seed
    rates with means 0.0226, 0.0228, 0.9772, 0.5002 and sds 0.0010, 0.0010, 0.0010, 0.0035
    (binomial: 0.0011, 0.0011, 0.0011, 0.0035); 799 of the 800 in their bands (seed 178's
    'reproduced' on the boundary: 0.026; 2.1 outside expected)."""
    hits = _rates(SEEDS)
    ff = 0.0
    for name, (_, _, p) in RATES.items():
        check_rate(name, hits[name], p)
        ff += rule_false_failure(p, M)
    assert ff < 1.2e-2, ff  # the false-failure probability stated above


def _report(seeds=REPORT_SEEDS) -> None:
    """Print the per-seed figures quoted in the test (about 15 s)."""
    hits = _rates(seeds)
    for name, (_, _, p) in RATES.items():
        print(summary(name, hits[name], p))
        print(f"  false failure of the rule at p: {rule_false_failure(p, M):.2e}")


if __name__ == "__main__":
    _report()
