"""The power a statistical check states, tested on synthetic normal data.

:func:`~analysis.regress.stats.detectable_change` claims: a shift of that size is flagged with
probability 0.8 by the pooled Student test at level alpha / m, and Holm over m observables
flags it at least that often (its first step is that test) and at most as often as the test at
level alpha.  Each claim is checked over K simulated checks with a binomial tolerance: four
standard errors of a proportion, sqrt(p (1 - p) / K), so that a correct formula fails one
case in ~16 000.  Normal scatter is what the formula assumes; what real observables do is
measured on DEM by ``splitbottom bench regress_power`` (docs/dem/regress.rst).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from analysis.regress.stats import (
    KEY_EFFECTS,
    POWER_LEVEL,
    Summary,
    compare,
    detectable_change,
    holm,
    power,
    state_power,
)

K = 4000


def _tol(p: float, k: int = K) -> float:
    return 4 * math.sqrt(p * (1 - p) / k)


def _pvalues(rng, n_b: int, n_c: int, shift: float, k: int = K, m: int = 1) -> np.ndarray:
    """Two-sided pooled Student p-values of k checks of m observables (sigma = 1); the first
    observable shifted by ``shift``."""
    b = rng.normal(0.0, 1.0, (k, m, n_b))
    c = rng.normal(0.0, 1.0, (k, m, n_c))
    c[:, 0, :] += shift
    return stats.ttest_ind(c, b, axis=2, equal_var=True).pvalue


@pytest.mark.parametrize(("n_b", "n_c", "alpha", "m"), [
    (8, 1, 0.01, 1), (4, 2, 0.05, 1), (2, 2, 0.01, 10), (6, 4, 0.01, 27)])
def test_power_at_the_detectable_change_is_the_stated_level(n_b, n_c, alpha, m):
    rng = np.random.default_rng(n_b * 100 + n_c)
    delta = detectable_change(1.0, n_b, n_c, alpha, m)
    assert power(delta, 1.0, n_b, n_c, alpha, m) == pytest.approx(POWER_LEVEL, abs=1e-8)
    p = _pvalues(rng, n_b, n_c, delta)[:, 0]
    rate = float(np.mean(p <= alpha / m))
    assert abs(rate - POWER_LEVEL) <= _tol(POWER_LEVEL), (rate, delta)
    # half the shift is detected less often, as the formula says
    half = power(delta / 2, 1.0, n_b, n_c, alpha, m)
    rate_half = float(np.mean(_pvalues(rng, n_b, n_c, delta / 2)[:, 0] <= alpha / m))
    assert abs(rate_half - half) <= _tol(half), (rate_half, half)


@pytest.mark.parametrize(("n_b", "n_c", "alpha"), [(8, 1, 0.05), (2, 2, 0.1), (4, 4, 0.01)])
def test_false_alarm_rate_at_no_change(n_b, n_c, alpha):
    """The formula's test at zero shift flags at its level: power(0) = alpha / m."""
    rng = np.random.default_rng(7 + n_b)
    assert power(0.0, 1.0, n_b, n_c, alpha) == pytest.approx(alpha, rel=1e-9)
    rate = float(np.mean(_pvalues(rng, n_b, n_c, 0.0)[:, 0] <= alpha))
    assert abs(rate - alpha) <= _tol(alpha), rate


def test_holm_over_many_observables_keeps_the_stated_power_and_rate():
    """m = 8 observables, one shifted by the detectable change for m: Holm flags it at least
    with the stated power (within the tolerance) and at most with the power at level alpha;
    with no shift it flags anything at most alpha of the time."""
    n_b, n_c, alpha, m, k = 6, 2, 0.05, 8, 2000
    rng = np.random.default_rng(11)
    delta = detectable_change(1.0, n_b, n_c, alpha, m)
    p = _pvalues(rng, n_b, n_c, delta, k=k, m=m)
    adj = np.array([holm(row) for row in p])
    rate = float(np.mean(adj[:, 0] <= alpha))
    upper = power(delta, 1.0, n_b, n_c, alpha, 1)
    assert POWER_LEVEL - _tol(POWER_LEVEL, k) <= rate <= upper + _tol(upper, k), (rate, upper)
    p0 = _pvalues(rng, n_b, n_c, 0.0, k=k, m=m)
    fwer = float(np.mean([holm(row).min() <= alpha for row in p0]))
    assert fwer <= alpha + _tol(alpha, k), fwer


def test_detectable_change_scales_with_the_spread_and_shrinks_with_realizations():
    d = detectable_change(1.0, 4, 2, 0.01, 27)
    assert detectable_change(3.0, 4, 2, 0.01, 27) == pytest.approx(3 * d)
    sizes = [detectable_change(1.0, m, n, 0.01, 27) for m, n in [(2, 1), (2, 2), (4, 2),
                                                                 (8, 4), (8, 8)]]
    assert sizes == sorted(sizes, reverse=True)
    assert sizes[0] > 100 * sizes[-1]  # one degree of freedom is almost no test
    assert math.isnan(detectable_change(0.0, 4, 2, 0.01))  # no spread: not defined
    assert math.isnan(power(1.0, 1.0, 1, 1, 0.01))  # no degree of freedom


def test_state_power_fills_rows_by_test():
    base = {"c": {"n_grains": Summary(481.0, 0.0, 4), "settle_time": Summary(0.16, 0.0, 4),
                  "w_s": Summary(2.0, 0.2, 4), "phi_bulk_sheared": Summary(0.6, 0.002, 4),
                  "drive_force": Summary(-0.005, 0.0007, 4),
                  "ke_settled": Summary(math.nan, math.nan, 0)}}
    now = {"c": {k: Summary(s.mean, s.std, 2) for k, s in base["c"].items()}}
    rows = {r.observable: r for r in state_power(compare(base, now, 0.01), 0.01)}
    m = 5  # tested: all but the unmeasured one
    assert rows["n_grains"].detectable == 0.0  # exact: any change
    assert math.isnan(rows["settle_time"].detectable)  # Fisher, 1/C(6,2) > alpha/m: none
    assert rows["w_s"].detectable == pytest.approx(detectable_change(0.2, 4, 2, 0.01, m))
    assert rows["w_s"].detectable_relative == pytest.approx(rows["w_s"].detectable / 2.0)
    for k in ("w_s", "phi_bulk_sheared", "drive_force"):
        r = rows[k]
        assert r.key_effect == KEY_EFFECTS[k]
        assert r.key_power == pytest.approx(power(KEY_EFFECTS[k] * abs(r.baseline.mean),
                                                  r.baseline.std, 4, 2, 0.01, m))
    assert math.isnan(rows["ke_settled"].detectable) and rows["ke_settled"].verdict == \
        "untested"


def test_detectable_change_does_not_depend_on_the_unit():
    """Kinetic energies are ~1e-11 J: the formula must be scale-free (a regression of the
    first version, which tested a shift of 1 unit to decide whether power was defined)."""
    d = detectable_change(1.0, 2, 2, 0.01, 27)
    assert detectable_change(7e-13, 2, 2, 0.01, 27) == pytest.approx(7e-13 * d)
    assert power(7e-13 * d, 7e-13, 2, 2, 0.01, 27) == pytest.approx(POWER_LEVEL)
