"""The claims' estimators on synthetic curves with known onsets, ratios, slopes and jumps:
exact recovery without noise, bias and coverage of the jackknife errors with realistic noise
(:mod:`synthetic_claims`: 8 realizations, 0.7 d per realization, AR(1) ρ = 0.5 along the pairs,
the DEM beads' ensemble at H = 24 d).

Tolerances.  M = 300 synthetic ensembles per quantity.  With N = 8 realizations the delete-one
jackknife error has N − 1 = 7 degrees of freedom, so a ±2σ interval of a smooth statistic
covers with P(|t_7| < 2) = 0.914 (not 0.954); the measured coverage must lie within
3 binomial standard deviations of it, ±3·sqrt(0.914 · 0.086 / 300) = ±0.049.  The first-crossing
strains (onset, end) are not smooth functions of the curve (the crossing moves from one pair
interval to the next) and their jackknife undercovers: measured 0.81–0.83; the test requires
≥ 0.70 and states it (the verdicts of claims 2 and 6 are therefore looser than 2σ).  Bias:
|mean − truth| ≤ 0.25 · (mean error) + 3 · sd / sqrt(M) (a bias of a quarter σ moves a 2σ
verdict's false-alarm rate from 2.3 % to at most 3.6 %); the truth is the estimator on the
noise-free pooled curve (the N → ∞ limit), which the first test ties to the closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from analysis.claims import estimators as est
from analysis.claims import synthetic as sc
from analysis.claims.measure import Curve, CurveSet, Measured, combine, jackknife_measure
from analysis.claims.verdict import REPRODUCED, verdict

M = 300
N = 8
P_T7 = 0.9144  # P(|t_7| < 2)
COV_TOL = 3 * math.sqrt(P_T7 * (1 - P_T7) / M)


def _on(c):
    return est.decrease_strains(c.gamma, c.w, c.w_s)[0]


def _end(c):
    return est.decrease_strains(c.gamma, c.w, c.w_s)[1]


def _ratio(c):
    return est.initial_width(c.gamma, c.w) / c.w_s


def _stats(fn, sets, truth):
    v = np.array([(m.value, m.err) for m in (jackknife_measure(fn, *s) for s in sets)])
    assert np.isfinite(v).all(), "an estimator failed on a synthetic ensemble"
    cov = float(np.mean(np.abs(v[:, 0] - truth) <= 2 * v[:, 1]))
    return v[:, 0].mean(), v[:, 0].std(), v[:, 1].mean(), cov


def _check_bias(mean, sd, err, truth):
    assert abs(mean - truth) <= 0.25 * err + 3 * sd / math.sqrt(M), (mean, truth, err)


def test_noise_free_strains_match_the_closed_form():
    g = np.arange(1, 3001) * 1e-3
    nf = sc.noise_free(sc.forward_mean(ga=0.1, gb=1.0, g=g), g)
    on, end = est.decrease_strains(nf.gamma, nf.w, nf.w_s)
    assert on == pytest.approx(sc.level_strain(0.1, 0.1, 1.0), abs=2e-3)
    assert end == pytest.approx(sc.level_strain(0.9, 0.1, 1.0), abs=2e-3)
    nf2 = sc.noise_free(sc.forward_mean(ga=0.2, gb=2.0, g=g), g)
    assert est.decrease_strains(nf2.gamma, nf2.w, nf2.w_s)[0] == pytest.approx(2 * on, rel=0.02)
    assert _ratio(nf) == pytest.approx(7.0 / 4.5, rel=1e-3)


def test_no_decrease_gives_nan():
    g = sc.GAMMA
    assert all(math.isnan(x) for x in est.decrease_strains(g, np.full(g.size, 3.0), 3.0))
    assert math.isnan(est.late_slope(g, np.ones(g.size), math.nan))
    assert math.isnan(est.early_rise(g, np.ones(g.size), math.nan))


def test_slope_is_exact_on_a_line():
    g = sc.GAMMA
    assert est.slope(g, 2 + 0.3 * g, 1.0) == pytest.approx(0.3)
    assert math.isnan(est.slope(g, g, 10.0))


@pytest.mark.slow
def test_forward_estimators_bias_and_coverage():
    rng = np.random.default_rng(11)
    mean = sc.forward_mean(slope=0.3)
    nf = sc.noise_free(mean)
    g_end = _end(nf)
    sets = [(sc.curve_set(mean, rng, N),) for _ in range(M)]
    for fn, smooth_stat in ((_on, False), (_end, False), (_ratio, True),
                            (lambda c: est.late_slope(c.gamma, c.w, g_end), True)):
        truth = fn(nf)
        m, sd, err, cov = _stats(fn, sets, truth)
        _check_bias(m, sd, err, truth)
        if smooth_stat:
            assert abs(cov - P_T7) <= COV_TOL, cov
        else:
            assert 0.70 <= cov <= P_T7 + COV_TOL, cov


#: the seeds of the reversal coverage test: the first ten, by rule (not chosen by outcome)
REVERSAL_SEEDS = range(10)


def _reversal_coverage(seeds):
    """The truths of the jump and the contrast, and per seed the (value, err) of M synthetic
    ensembles of N realizations."""
    fw, rv = sc.forward_mean(), sc.reverse_mean()
    nff, nfr = sc.noise_free(fw), sc.noise_free(rv)
    jump = lambda r, f: est.reversal_jump(r.gamma, r.w, f.gamma, f.w)  # noqa: E731
    contrast = lambda r: est.reversal_contrast(r.gamma, r.w)  # noqa: E731
    values = {"jump": [], "contrast": []}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        pairs = [sc.paired_sets(fw, rv, rng, N) for _ in range(M)]
        for name, fn, args in (("jump", jump, [(r, f) for f, r in pairs]),
                               ("contrast", contrast, [(r,) for _, r in pairs])):
            values[name].append(np.array([(m.value, m.err) for m in
                                          (jackknife_measure(fn, *a) for a in args)]))
    return {"jump": jump(nfr, nff), "contrast": contrast(nfr)}, values


def _report(seeds=range(200)) -> None:
    """Print the per-seed coverage statistics quoted in the reversal test (about 7 min)."""
    truths, values = _reversal_coverage(seeds)
    for name, per_seed in values.items():
        cov = np.array([np.mean(np.abs(v[:, 0] - truths[name]) <= 2 * v[:, 1])
                        for v in per_seed])
        bad = np.flatnonzero(np.abs(cov - P_T7) > COV_TOL)
        print(f"{name}: {len(cov)} seeds x {M}: per-seed coverage mean {cov.mean():.4f}, sd "
              f"{cov.std(ddof=1):.4f} (binomial {math.sqrt(P_T7 * (1 - P_T7) / M):.4f}); "
              f"{len(cov) - bad.size} in P_T7 ± {COV_TOL:.3f}; outside: "
              f"{dict(zip(bad.tolist(), cov[bad].round(3).tolist(), strict=True))}")


def _seed_band_probability(p: float, m: int, tol: float) -> float:
    """P(|k/m − p| ≤ tol) for k ~ Binomial(m, p): one seed's chance to pass the band."""
    lo, hi = math.ceil((p - tol) * m - 1e-9), math.floor((p + tol) * m + 1e-9)
    return float(binom.cdf(hi, m, p) - binom.cdf(lo - 1, m, p))


@pytest.mark.slow
def test_reversal_jump_and_plateau_bias_and_coverage():
    """Coverage of the reversal jump and the plateau contrast over the ten seeds
    :data:`REVERSAL_SEEDS`, M = 300 ensembles each.

    One seed's coverage is Binomial(300, p)/300; with p = P(|t_7| < 2) it lies in the band
    P_T7 ± COV_TOL (3 binomial sd) with probability q = 0.9973 (exact binomial,
    :func:`_seed_band_probability`), so a correct estimator fails one seed in about 370.
    Measured over seeds 0–199 (``python -m tests.analysis.claims.test_estimators``): the
    contrast's per-seed coverage has mean 0.9152 and sd 0.0162 (binomial: 0.0162), 199 of 200
    seeds in the band (seed 12: 0.860, the one that made an earlier version of this test pick
    its seed); the jump's mean 0.9143, sd 0.0170, 198 of 200 in the band (0.54 outside
    expected).  The test requires (a) at least 9 of the 10 seeds in the band — ≥ 2 of 10 fail
    with probability 1 − F_Binom(1; 10, 1 − q) = 3.2e-4 when the errors are right — and (b) the
    pooled coverage over the 3000 ensembles within 3 of its binomial sd (±0.015) of P_T7,
    which fails a correct estimator with probability 0.27 % and a jackknife covering 0.88
    (6.7 pooled sd low) almost surely."""
    truths, values = _reversal_coverage(REVERSAL_SEEDS)
    assert truths["jump"] > 0
    assert truths["contrast"] == pytest.approx(1.5, rel=0.05)  # flat, then a fall of 1.5 d/γ
    q = _seed_band_probability(P_T7, M, COV_TOL)
    assert q == pytest.approx(0.9973, abs=1e-4)
    k = len(REVERSAL_SEEDS)
    assert 1 - binom.cdf(1, k, 1 - q) < 1e-3  # (a)'s false-failure rate, stated above
    pooled_tol = 3 * math.sqrt(P_T7 * (1 - P_T7) / (k * M))
    for name, per_seed in values.items():
        truth = truths[name]
        cov = np.array([np.mean(np.abs(v[:, 0] - truth) <= 2 * v[:, 1]) for v in per_seed])
        assert np.sum(np.abs(cov - P_T7) <= COV_TOL) >= k - 1, (name, cov)
        v = np.concatenate(per_seed)
        assert np.isfinite(v).all()
        assert abs(np.mean(np.abs(v[:, 0] - truth) <= 2 * v[:, 1]) - P_T7) <= pooled_tol, name
        assert abs(v[:, 0].mean() - truth) <= 0.25 * v[:, 1].mean() \
            + 3 * v[:, 0].std() / math.sqrt(v.shape[0]), name


@pytest.mark.slow
def test_early_rise_false_alarm_and_power():
    """A flat start is called a rise at most at the nominal rate; a rise is found (the power,
    stated: about a quarter for a 0.8 d bump at 0.7 d noise per realization and N = 8)."""
    rng = np.random.default_rng(13)
    p_fa = 0.5 * math.erfc(2 / math.sqrt(2))  # Φ(−2)
    for rise, lo, hi in ((0.0, 0.0, p_fa + 3 * math.sqrt(p_fa * (1 - p_fa) / M)),
                         (0.8, 0.12, 0.40)):
        mean = sc.forward_mean(ga=0.4, gb=2.0, rise=rise)
        nf = sc.noise_free(mean)
        g_on = _on(nf)
        fn = lambda c, g_on=g_on: est.early_rise(c.gamma, c.w, g_on)  # noqa: E731
        ms = [jackknife_measure(fn, sc.curve_set(mean, rng, N)) for _ in range(M)]
        called = np.mean([verdict(m.value, m.err, 0.0) == REPRODUCED for m in ms])
        assert lo <= called <= hi, (rise, called)
        m, sd, err, _ = _stats(fn, [(sc.curve_set(mean, rng, N),) for _ in range(50)],
                               fn(nf))
        assert abs(m - fn(nf)) <= 0.25 * err + 3 * sd / math.sqrt(50)


def test_jackknife_measure_pairs_branches_and_checks_lengths():
    c = Curve(sc.GAMMA, np.ones(sc.GAMMA.size), 1.0)
    a, b = CurveSet(c, [c] * 4), CurveSet(c, [c] * 3)
    with pytest.raises(ValueError, match="leave-one-out"):
        jackknife_measure(lambda x, y: 0.0, a, b)
    m = jackknife_measure(lambda x: x.w_s, CurveSet(c, []))
    assert m.value == 1.0 and math.isnan(m.err)


def test_combine_propagates_independent_errors():
    rng = np.random.default_rng(3)
    a, b = Measured(2.0, 0.1, 8), Measured(4.0, 0.2, 8)
    r = combine(lambda x, y: x / y, a, b)
    assert r.value == 0.5
    assert r.err == pytest.approx(0.5 * math.hypot(0.1 / 2, 0.2 / 4), rel=1e-6)
    draws = rng.normal(2, 0.1, 20000) / rng.normal(4, 0.2, 20000)
    assert r.err == pytest.approx(draws.std(), rel=0.03)  # MC sd of the sd: 0.5 %·√2
    assert math.isnan(combine(lambda x: x, Measured(1.0, math.nan)).err)


if __name__ == "__main__":
    _report()
