"""The profile over H̃ and its intervals: one-sided at a bound, the identifiable flag, and an
injected H̃ that the profile's interval contains where a single lattice's error excluded it."""

import math

import numpy as np
import pandas as pd
import pytest
from injected_curve import injected_curve

from analysis.calibration import CalibrationConfig, calibrate
from analysis.calibration.profile import (
    DCHI2,
    IDENT_FACTOR,
    _crossings,
    height_entry,
    interval_entry,
    mirrored,
    thresholds,
)


def test_crossings_interpolate_linearly_between_points():
    x = np.array([3.0, 4.0, 5.0, 6.0])
    q = np.array([4.0, 0.0, 2.0, 10.0])
    lo, hi = _crossings(x, q, 1.0)
    assert lo == pytest.approx(3.75) and hi == pytest.approx(4.5)
    # below the threshold at the first point: the interval starts there
    lo, hi = _crossings(x, np.array([0.0, 0.5, 3.0, 9.0]), 1.0)
    assert lo == 3.0 and hi == pytest.approx(4.2)
    assert all(math.isnan(v) for v in _crossings(x, q + 5, 1.0))


def _table(tot):
    h = np.arange(3, 3 + len(tot))
    return pd.DataFrame({"H_tilde": h, "chi2_tot": np.asarray(tot, float)})


def test_interval_at_the_range_bound_is_one_sided_and_not_identifiable():
    # the profile's minimum is at the range's lower bound H̃ = 3 and rises upward
    e = height_entry(_table([10.0, 10.5, 12.0, 20.0, 40.0]), (3, 40))
    assert e["best"] == 3 and e["lo95"] == 3 and e["one_sided"] == "lower"
    assert not e["identifiable"]
    assert e["hi95"] == pytest.approx(5 + (10 + DCHI2["95"] - 12.0) / 8.0)
    # a = H/H̃ of it: open towards large a (the range's upper bound of a)
    a = mirrored(e, lambda h: 15.6 / h, (15.6 / 40, 15.6 / 3))
    assert a["one_sided"] == "upper" and a["hi95"] == pytest.approx(15.6 / 3)
    assert a["lo95"] == pytest.approx(15.6 / e["hi95"]) and not a["identifiable"]


def test_interval_inside_the_range_is_two_sided_and_identifiable_when_narrow():
    e = height_entry(_table([30.0, 12.0, 10.0, 13.0, 30.0]), (3, 40))
    assert e["one_sided"] is None and e["lo95"] < 5 < e["hi95"]
    assert e["lo68"] > e["lo95"] and e["hi68"] < e["hi95"]
    assert e["identifiable"] and e["hi95"] <= IDENT_FACTOR * e["lo95"]
    # a flat profile over a wide range is two-sided but spans more than the factor
    wide = height_entry(pd.DataFrame({"H_tilde": np.arange(3, 21),
                                      "chi2_tot": [20.0] + [10.0] * 16 + [20.0]}), (3, 40))
    assert wide["one_sided"] is None and wide["hi95"] > IDENT_FACTOR * wide["lo95"]
    assert not wide["identifiable"]
    # every admissible lattice (χ²_tot <= min + 3.84) lies inside the 95 % interval
    t = _table([30.0, 12.0, 10.0, 13.0, 30.0])
    ok = t["H_tilde"][t["chi2_tot"] <= 10.0 + DCHI2["95"]]
    assert ok.min() >= e["lo95"] and ok.max() <= e["hi95"]


def test_a_fixed_parameter_is_not_identifiable_and_not_one_sided():
    e = interval_entry(5.0, (5.0, 5.0), (5.0, 5.0), (5.0, 5.0), fixed=True)
    assert e["one_sided"] is None and not e["identifiable"]


# ---------------------------------------------------------------------- injection
H_TRUE, A_TRUE, RATIO = 5, 3.12, 0.33  # the paper's beads at H/d = 15.6


def _injected(seed: int) -> pd.DataFrame:
    """w(γ) of the model at H̃ = 5 (model seed 99, R = 512: not the fit's), on a γ grid like
    the demo's (0.1 .. 2.5), with 4 % Gaussian noise (about the demo ensemble's) and that
    error as w_err."""
    return injected_curve(H_TRUE, RATIO, A_TRUE, np.geomspace(0.1, 2.5, 24), 0.04, seed)


@pytest.mark.slow
def test_profile_interval_contains_an_injected_H_tilde_the_single_lattice_error_excluded():
    """The best lattice alone says a = w_s/w̃_s ± (w_s's and w̃_s's errors): that excludes
    the injected a by more than 2σ, while the profile's 95 % intervals of H̃ and a (which
    hold every lattice the data admit, with the model-noise allowance of two further model
    seeds) contain the injected H̃ and a.  R = 1024 as the default: at R = 128-256 the
    model's own noise moves a lattice's χ² by more than the thresholds."""
    cfg = CalibrationConfig.quick(R=1024, H_tilde_range=(3, 9), n_boot=0, n_seed_boot=2,
                                  allow_unreliable=True)
    r = calibrate(_injected(seed=1), height_d=H_TRUE * A_TRUE, config=cfg)
    best = r.profile.set_index("H_tilde").loc[r.H_tilde]
    a_single = best["a_amplitude_d"]
    sig = a_single * math.hypot(best["w_s_model_err"] / best["w_s_model"],
                                r.w_stationary_err_d / r.w_stationary_d)
    assert abs(a_single - A_TRUE) > 2 * sig  # the single lattice's error excludes the truth
    lo, hi = r.H_tilde_interval95
    assert lo <= H_TRUE <= hi
    lo, hi = r.a_interval95
    assert lo <= A_TRUE <= hi
    # and the result's intervals hold every admissible lattice
    thr = thresholds(r.model_allowance)["95"]
    ok = r.profile["H_tilde"][r.profile["chi2_tot"] <= r.profile["chi2_tot"].min() + thr]
    assert r.intervals["H_tilde"]["lo95"] <= ok.min() and ok.max() <= r.intervals["H_tilde"]["hi95"]


def test_seed_profile_is_the_further_seeds_mean_and_its_allowance_their_pooled_spread():
    from analysis.calibration.profile import seed_profile

    best = [{"chi2": 20.0, "height_term": 1.0}, {"chi2": 30.0, "height_term": 0.0}]
    seeds = [[(24.0, 1.0), (26.0, 1.0)], [(20.0, 4.0), (28.0, 2.0)]]  # (χ²_shape, height)
    tot, allowance = seed_profile(best, seeds, c=2.0)
    v = [np.array([13.0, 14.0]), np.array([14.0, 16.0])]  # the fit's seed's 11, 15 left out
    assert tot == pytest.approx([v[0].mean(), v[1].mean()])
    pooled = math.sqrt(sum(float(np.sum((x - x.mean()) ** 2)) for x in v) / 2)
    assert allowance == pytest.approx(math.sqrt(2) * pooled / math.sqrt(2))
    # without further seeds: the fit's seed's values, no allowance
    tot, allowance = seed_profile(best, [], c=2.0)
    assert tot == pytest.approx([11.0, 15.0]) and allowance == 0.0


def test_seed_profile_allowance_estimates_the_noise_of_a_difference_of_lattices():
    """Lattices whose χ²_tot carries model noise of σ = 6 (the size measured at R = 128 on
    the bench's targets) over 3 further seeds, the fit's seed's value biased low by 8 (its
    selection): the allowance estimates σ of a difference of two lattices' means, √2 · 6/√3
    = 4.90, the bias left out.  Over 400 profiles of 8 lattices the mean allowance is within
    3 % of that (a pooled σ from 16 dof has relative σ ≈ 1/√32 = 0.18 per profile, /√400 →
    0.9 %; its bias, E[s] < σ, is 1.6 % at 16 dof)."""
    from analysis.calibration.profile import seed_profile

    rng = np.random.default_rng(5)
    got, diffs = [], []
    for _ in range(400):
        truth = rng.uniform(20, 60, 8)
        noise = 6.0 * rng.standard_normal((8, 4))
        best = [{"chi2": t + n[0] - 8.0, "height_term": 0.0}
                for t, n in zip(truth, noise, strict=True)]
        seeds = [[(t + x, 0.0) for x in n[1:]] for t, n in zip(truth, noise, strict=True)]
        tot, allowance = seed_profile(best, seeds, c=1.0)
        got.append(allowance)
        diffs.append((tot[0] - truth[0]) - (tot[1] - truth[1]))
    expect = math.sqrt(2) * 6.0 / math.sqrt(3)
    assert np.mean(got) == pytest.approx(expect, rel=0.03)
    # and the actual spread of a difference of two lattices' means is that σ (400 draws:
    # relative σ of a standard deviation 1/√800 = 3.5 %; 4 σ)
    assert np.std(diffs, ddof=1) == pytest.approx(expect, rel=0.14)


def test_stationary_error_of_a_bootstrap_is_the_standard_error_of_the_mean():
    """The bootstrap's σ of a mean of N realizations is √((N−1)/N) of the standard error
    s/√N; with N given, stationary_error returns the standard error (2000 resamples: σ of a
    standard deviation 1/√4000 = 1.6 %; 5 % tolerance)."""
    from analysis.calibration.bootstrap import stationary_error

    vals = np.array([2.6, 2.9, 2.75, 3.05])
    rng = np.random.default_rng(3)
    res = [(None, float(vals[rng.integers(0, 4, 4)].mean())) for _ in range(2000)]
    se = vals.std(ddof=1) / 2.0
    assert stationary_error(pd.DataFrame(), res, 2.8, 4) == pytest.approx(se, rel=0.05)
    assert stationary_error(pd.DataFrame(), res, 2.8) == pytest.approx(
        se * math.sqrt(3 / 4), rel=0.05)


@pytest.mark.parametrize("allowance", [0.0, 0.7, 2.0, 6.0])
def test_noisy_threshold_is_the_quantile_of_chi2_plus_model_noise(allowance):
    # the reference: the same quantile from a million draws of χ²₁ + N(0, A²); its binomial
    # error in probability is sqrt(p(1-p)/n) <= 5e-4, i.e. the drawn quantile lies within
    # ~2e-3 / density of the exact one (checked through the probability: 4 sigma)
    from analysis.calibration.profile import thresholds

    rng = np.random.default_rng(11)
    n = 1_000_000
    x = rng.chisquare(1, n) + allowance * rng.standard_normal(n)
    for lev, p in (("68", 0.6826894921370859), ("95", 0.95)):
        t = thresholds(allowance)[lev]
        frac = np.mean(x <= t)
        assert abs(frac - p) < 4 * np.sqrt(p * (1 - p) / n), (lev, t, frac)
    if allowance == 0.0:
        assert thresholds(0.0) == pytest.approx({"68": 1.0, "95": 3.841458820694124})
    else:  # never below χ²₁'s own, never above the sum of the one-sided terms
        t = thresholds(allowance)
        assert 1.0 < t["68"] < 1.0 + allowance and 3.84 < t["95"] < 3.85 + 1.96 * allowance


def test_an_infinite_bound_does_not_make_an_interval_one_sided():
    """a at a fixed H̃ has the range (0, ∞): a two-sided [1.69, 1.95] must not read "a ≤ 1.95,
    one-sided" (the infinite span made the finite bound's tolerance infinite)."""
    from analysis.calibration.profile import gaussian_entry
    e = gaussian_entry(1.82, 0.066, (0.0, math.inf))
    assert e["one_sided"] is None and e["identifiable"]
    assert interval_entry(0.0, (0.0, 1.0), (0.0, 2.0), (0.0, math.inf))["one_sided"] == "lower"
    assert interval_entry(5.0, (4.0, 9.0), (3.0, 1e9), (2.0, math.inf))["one_sided"] is None


def test_the_noisy_chi2_survival_function_is_that_of_chi2_plus_normal_noise():
    """noisy_chi2_sf against draws of X + ε (X ~ χ²_k, ε ~ N(0, A²)); A = 0 is χ²'s own; with
    one dof it inverts noisy_chi2_quantile."""
    from scipy import stats as st

    from analysis.calibration.profile import noisy_chi2_quantile, noisy_chi2_sf

    rng = np.random.default_rng(23)
    n = 200_000
    for k, a, x in ((2, 0.0, 3.0), (2, 3.0, 6.0), (4, 8.0, 2.0), (2, 12.0, 20.0)):
        got = noisy_chi2_sf(x, k, a)
        draws = rng.chisquare(k, n) + a * rng.standard_normal(n)
        emp = float(np.mean(draws >= x))
        # 5 binomial σ of the empirical fraction (a false failure ~ 6e-7 per case)
        assert abs(got - emp) <= 5 * math.sqrt(emp * (1 - emp) / n) + 1e-4, (k, a, x, got, emp)
    assert noisy_chi2_sf(3.0, 2, 0.0) == pytest.approx(st.chi2.sf(3.0, 2))
    # (the quantile's fixed Gauss–Hermite rule is 4e-4 off at A = 0.5, where Φ((t − Z²)/A)
    # is steep; exact to 1e-11 from A = 2)
    for a, tol in ((0.5, 1e-3), (2.0, 1e-6), (10.0, 1e-6)):
        for p in (0.6826894921370859, 0.95):
            assert noisy_chi2_sf(noisy_chi2_quantile(p, a), 1, a) == pytest.approx(1 - p,
                                                                                 abs=tol)
