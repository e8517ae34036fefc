"""The statistics of a regression check: the tests, Holm, and the false-alarm rate they give."""

from __future__ import annotations

import itertools
import math

import naive
import numpy as np
import pytest
from scipy import stats

from analysis.regress.stats import EXACT, SPREAD_P, Summary, compare, holm, spread_p


@pytest.mark.parametrize("seed", range(20))
def test_holm_matches_definition(seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, 1, rng.integers(1, 15)) ** 2
    np.testing.assert_allclose(holm(p), naive.holm(p))


def test_holm_leaves_nan_out():
    adj = holm([0.01, math.nan, 0.02])
    assert math.isnan(adj[1])
    np.testing.assert_allclose(adj[[0, 2]], [0.02, 0.02])


def test_student_matches_scipy():
    rng = np.random.default_rng(1)
    a, b = rng.normal(0, 1, 6), rng.normal(0.5, 2, 3)
    rows = compare({"c": {"x": Summary.of(a)}}, {"c": {"x": Summary.of(b)}})
    ref = stats.ttest_ind(b, a, equal_var=True)
    assert rows[0].test == "student"
    assert rows[0].z == pytest.approx(ref.statistic)
    assert rows[0].p == pytest.approx(ref.pvalue)


def test_one_realization_is_the_prediction_interval():
    base = Summary(10.0, 1.0, 5)
    rows = compare({"c": {"x": base}}, {"c": {"x": Summary(13.0, 0.0, 1)}})
    z = 3.0 / math.sqrt(1 + 1 / 5)
    assert rows[0].z == pytest.approx(z)
    assert rows[0].p == pytest.approx(2 * stats.t.sf(z, 4))


def test_exact_observables():
    b = {"c": {"n_grains": Summary(481.0, 0.0, 6)}}
    same = compare(b, {"c": {"n_grains": Summary(481.0, 0.0, 2)}})[0]
    moved = compare(b, {"c": {"n_grains": Summary(480.0, 0.0, 2)}})[0]
    assert "n_grains" in EXACT
    assert (same.test, same.verdict, same.p) == ("exact", "ok", 1.0)
    assert (moved.test, moved.verdict, moved.p) == ("exact", "REGRESSION", 0.0)
    assert moved.z == -math.inf


def test_constant_observable_uses_fisher():
    """A constant that is not fixed by the case (settle time) changes with a seed now and
    then: one differing realization must not be a regression, many must."""
    b = {"c": {"settle_time": Summary(0.16, 0.0, 6)}}
    one = compare(b, {"c": {"settle_time": Summary(0.17, 0.0, 1)}})[0]
    many = compare(b, {"c": {"settle_time": Summary(0.17, 0.0, 6)}})[0]
    assert one.test == "fisher" and one.verdict == "ok"
    assert one.p == pytest.approx(stats.fisher_exact([[6, 0], [0, 1]]).pvalue)
    assert many.verdict == "REGRESSION"  # p = 1 / C(12, 6)


def test_untested_observables_are_reported_not_passed():
    b = {"c": {"x": Summary(1.0, 0.1, 4), "y": Summary(1.0, 0.1, 4)}}
    rows = compare(b, {"c": {"x": Summary(1.0, 0.1, 3)}})
    y = next(r for r in rows if r.observable == "y")
    assert y.verdict == "untested" and "check" in y.note
    only_one = compare({"c": {"x": Summary(1.0, 0.0, 1)}}, {"c": {"x": Summary(2.0, 0.0, 1)}})
    assert only_one[0].verdict == "untested"


def test_bad_alpha():
    with pytest.raises(ValueError, match="alpha"):
        compare({}, {}, alpha=1.5)


def _false_alarms(n_b, m, alpha, n_checks, n_obs, seed, equal_var=True):
    """Family-wise false-alarm rate and raw p-values of checks of normal noise against
    baselines of the same ensembles (independent observables of very different scales)."""
    rng = np.random.default_rng(seed)
    scales = np.geomspace(1e-9, 1e3, n_obs)
    b = rng.normal(1.0, 1.0, (n_checks, n_b, n_obs)) * scales
    c = rng.normal(1.0, 1.0, (n_checks, m, n_obs)) * scales
    if not equal_var:  # Welch's test, vectorised (the test compare() no longer uses)
        p = stats.ttest_ind(c, b, axis=1, equal_var=False).pvalue
        return float(np.mean((np.apply_along_axis(holm, 1, p) <= alpha).any(axis=1))), p
    alarms, raw = 0, []
    for k in range(n_checks):
        rows = compare({"c": {f"o{j}": Summary.of(b[k, :, j]) for j in range(n_obs)}},
                       {"c": {f"o{j}": Summary.of(c[k, :, j]) for j in range(n_obs)}}, alpha)
        alarms += any(r.verdict == "REGRESSION" for r in rows)
        raw += [r.p for r in rows]
    return alarms / n_checks, np.asarray(raw)


@pytest.mark.parametrize(("n_b", "m"), [(6, 2), (8, 1), (3, 3)])
def test_family_wise_false_alarm_rate_on_normal_noise(n_b, m):
    """The Holm-corrected check of the unchanged case flags at most alpha (within 3 binomial
    errors over 600 checks), close to it, and the single tests are calibrated."""
    alpha, n = 0.05, 600
    rate, raw = _false_alarms(n_b, m, alpha, n, 10, seed=12)
    err = math.sqrt(alpha * (1 - alpha) / n)
    assert 0.5 * alpha < rate <= alpha + 3 * err
    frac = np.mean(raw < 0.05)
    assert abs(frac - 0.05) < 3 * math.sqrt(0.05 * 0.95 / raw.size)


def test_welch_would_overstate_confidence_with_two_realizations():
    """Why compare() pools the variances: Welch's test with 6 + 2 realizations flags far
    more than the stated rate (the check's null hypothesis has equal variances anyway)."""
    rate, _ = _false_alarms(6, 2, 0.05, 4000, 10, seed=5, equal_var=False)
    assert rate > 0.08


def test_power_on_a_shifted_mean():
    """A shift of 3 standard deviations in one of 20 observables is found with 4 + 4."""
    rng = np.random.default_rng(3)
    found = 0
    for _ in range(200):
        b = rng.normal(0, 1, (4, 20))
        c = rng.normal(0, 1, (4, 20))
        c[:, 7] += 3.0
        rows = compare({"c": {f"o{j}": Summary.of(b[:, j]) for j in range(20)}},
                       {"c": {f"o{j}": Summary.of(c[:, j]) for j in range(20)}}, 0.05)
        found += any(r.verdict == "REGRESSION" and r.observable == "o7" for r in rows)
    assert found / 200 > 0.2


def test_summary_ignores_nan():
    s = Summary.of([1.0, math.nan, 3.0])
    assert (s.mean, s.n) == (2.0, 2)
    assert s.std == pytest.approx(math.sqrt(2))
    assert Summary.of([math.nan]).n == 0


def test_holm_every_order():
    for perm in itertools.permutations([0.001, 0.01, 0.02, 0.5]):
        np.testing.assert_allclose(holm(perm), naive.holm(perm))


def test_spread_p_matches_scipy():
    b, c = Summary(2.0, 0.1, 4), Summary(2.0, 0.5, 3)
    assert spread_p(b, c) == pytest.approx(stats.f.sf(25.0, 2, 3), rel=1e-12)
    assert math.isnan(spread_p(Summary(1.0, 0.0, 3), c))  # no spread: no F-test
    assert math.isnan(spread_p(b, Summary(2.0, 0.3, 1)))


@pytest.mark.parametrize(("n_b", "n_c"), [(2, 2), (4, 2), (8, 2)])
def test_spread_note_rate_on_normal_noise(n_b, n_c):
    """Under one normal scatter the note appears for a fraction SPREAD_P of the rows (within
    4 binomial standard errors over 2000 rows)."""
    rng = np.random.default_rng(7)
    n = 2000
    b, c = rng.normal(0, 1, (n, n_b)), rng.normal(0, 1, (n, n_c))
    rows = compare({"c": {f"o{k}": Summary.of(b[k]) for k in range(n)}},
                   {"c": {f"o{k}": Summary.of(c[k]) for k in range(n)}}, 0.05)
    rate = np.mean([r.spread_suspect for r in rows])
    assert abs(rate - SPREAD_P) < 4 * math.sqrt(SPREAD_P * (1 - SPREAD_P) / n)


def test_spread_note_on_a_bimodal_observable():
    """A two-mode observable (as w_s of tiny_spheres_straight looked over 9 seeds, though not
    over 19: modes ~1.6 d and ~2.3 d, each with ~0.05 d scatter): a 4-realization baseline
    from one mode against 4 check realizations from both is noted far more often than
    SPREAD_P."""
    rng = np.random.default_rng(11)
    found = 0
    for _ in range(400):
        b = rng.normal(2.3, 0.05, 4)
        c = np.r_[rng.normal(2.3, 0.05, 2), rng.normal(1.6, 0.05, 2)]
        (row,) = compare({"c": {"w_s": Summary.of(b)}}, {"c": {"w_s": Summary.of(c)}}, 0.01)
        found += row.spread_suspect
    assert found / 400 > 0.9
