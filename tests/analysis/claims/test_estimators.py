"""The claims' estimators on synthetic curves with known onsets, ratios, slopes and jumps:
exact recovery without noise, bias and coverage of the jackknife errors with realistic noise
(:mod:`analysis.claims.synthetic`: 8 realizations, 0.7 d per realization, AR(1) ρ = 0.5
along the pairs, the DEM beads' ensemble at H = 24 d).

Tolerances.  Every rate — a coverage, a false-alarm rate, a power — is measured over the
ten seeds :data:`tests.support.rates.SEEDS` (the first ten, by rule: never picked by the
outcome), M = 300 synthetic ensembles each, and passes by one rule
(:func:`tests.support.rates.check_rate`): at least 9 of the 10 per-seed rates within
3 binomial standard deviations of the reference rate, and the pooled rate over the 3000 within
3 of its own.  Each test states the chance that correct errors fail it (exact binomial, union
bound: :func:`tests.support.rates.rule_false_failure`), and ``python -m
tests.analysis.claims.test_estimators [forward|reversal|rise|combine]`` prints the per-seed
figures over 200 seeds that its docstring quotes.  With N = 8 realizations the delete-one
jackknife error has N − 1 = 7 degrees of freedom, so a ±2σ interval of a smooth statistic
covers with P(|t_7| < 2) = 0.914 (not 0.954): the reference of the smooth quantities, ±0.049
per seed, ±0.015 pooled.  The first-crossing strains (onset, end) are not smooth functions of
the curve (the crossing moves from one pair interval to the next) and their jackknife
undercovers: their reference is their coverage measured over the 200 seeds (:data:`P_ON`,
:data:`P_END`; the verdicts of claims 2 and 6 are therefore looser than 2σ).  Bias, pooled
over the 3000 ensembles: |mean − truth| ≤ 0.25 · (mean error) + 3 · sd / sqrt(3000) (a bias
of a quarter σ moves a 2σ verdict's false-alarm rate from 2.3 % to at most 3.6 %; at that
bias the check fails with Φ(−3) = 0.13 %); the truth is the estimator on the noise-free pooled
curve (the N → ∞ limit), which the first test ties to the closed form.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from scipy import integrate
from scipy.stats import kurtosis, norm
from scipy.stats import t as student_t

from analysis.claims import estimators as est
from analysis.claims import synthetic as sc
from analysis.claims.measure import Curve, CurveSet, Measured, combine, jackknife_measure
from analysis.claims.verdict import REPRODUCED, verdict
from tests.support.rates import (
    PHI_Z,
    REPORT_SEEDS,
    SEEDS,
    Z,
    band,
    band_probability,
    check_rate,
    rule_false_failure,
    summary,
)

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


#: coverage of the first-crossing strains' ±2σ intervals (not a t's: measured over
#: REPORT_SEEDS, 200 × 300 ensembles, ``python -m tests.analysis.claims.test_estimators forward``)
P_ON = 0.8369
P_END = 0.8385
N_REF = len(REPORT_SEEDS) * M
#: the reference coverage of each forward quantity and the trials it is measured over (0: exact)
FORWARD_COVERAGE = {"gamma_on": (P_ON, N_REF), "gamma_end": (P_END, N_REF),
                    "w0/w_s": (P_T7, 0), "late slope": (P_T7, 0)}


def _measure(fn, args) -> np.ndarray:
    """(value, err) of ``fn`` jackknifed over each tuple of curve sets in ``args``."""
    v = np.array([(m.value, m.err) for m in (jackknife_measure(fn, *a) for a in args)])
    assert np.isfinite(v).all(), "an estimator failed on a synthetic ensemble"
    return v


def _covers(v, truth) -> np.ndarray:
    """Whether each ±2σ interval of ``v`` (rows of value, err) contains ``truth``."""
    return np.abs(v[:, 0] - truth) <= 2 * v[:, 1]


def _check_pooled_bias(name, per_seed, truth) -> None:
    """|mean − truth| ≤ a quarter of the mean error + Z sd of the mean, over all seeds."""
    v = np.concatenate(per_seed)
    assert abs(v[:, 0].mean() - truth) <= 0.25 * v[:, 1].mean() \
        + Z * v[:, 0].std() / math.sqrt(v.shape[0]), (name, v[:, 0].mean(), truth)


def _bias_summary(name, per_seed, truth) -> str:
    v = np.concatenate(per_seed)
    return (f"  {name}: truth {truth:.4f}, pooled mean {v[:, 0].mean():.4f} (bias "
            f"{(v[:, 0].mean() - truth) / v[:, 1].mean():+.3f} of the mean error "
            f"{v[:, 1].mean():.4f}), sd {v[:, 0].std():.4f}")


def _forward_values(seeds):
    """The truths of γ_on, γ_end, w0/w_s and the late slope, and per seed the (value, err)
    of M synthetic ensembles of N realizations."""
    mean = sc.forward_mean(slope=0.3)
    nf = sc.noise_free(mean)
    g_end = _end(nf)
    fns = {"gamma_on": _on, "gamma_end": _end, "w0/w_s": _ratio,
           "late slope": lambda c: est.late_slope(c.gamma, c.w, g_end)}
    values = {name: [] for name in fns}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        sets = [(sc.curve_set(mean, rng, N),) for _ in range(M)]
        for name, fn in fns.items():
            values[name].append(_measure(fn, sets))
    return {name: fn(nf) for name, fn in fns.items()}, values


@pytest.mark.slow
def test_forward_estimators_bias_and_coverage():
    """Coverage and bias of γ_on, γ_end, w0/w_s and the late slope over the ten seeds
    :data:`SEEDS`, M = 300 ensembles each (:func:`tests.support.rates.check_rate`: ≥ 9 of
    10 per-seed coverages within 3 binomial sd of the reference, the pooled 3000 within 3 of
    theirs; :data:`FORWARD_COVERAGE`).

    The references: P(|t_7| < 2) = 0.9144 for w0/w_s and the late slope (±0.049 per seed,
    ±0.015 pooled); for γ_on and γ_end their coverage measured over seeds 0–199 (60000
    ensembles), 0.8369 and 0.8385, whose own binomial sd is added (±0.064 per seed, ±0.021
    pooled).  Measured over seeds 0–199 (``python -m tests.analysis.claims.test_estimators
    forward``), per-seed coverage mean and sd (binomial sd at the reference): γ_on 0.8369,
    0.0211 (0.0213), 200 of 200 seeds in the band; γ_end 0.8385, 0.0207 (0.0212), 199 (seed
    6: 0.773); w0/w_s 0.9174, 0.0167 (0.0162), 199 (seed 189: 0.850); late slope 0.9157,
    0.0159 (0.0162), 199 (seed 34: 0.860) — 2.1 outside expected.  Pooled biases in units of
    the mean error: +0.19, +0.09, +0.01, −0.004.  A correct estimator fails a coverage with
    probability 2.4e-3 (γ_on, γ_end) or 3.1e-3 (w0/w_s, slope) — ≥ 2 of 10 seeds out, or the
    pooled rate out — and a bias of a quarter σ its check with 1.3e-3: 1.6e-2 for the test."""
    truths, values = _forward_values(SEEDS)
    assert truths["late slope"] == pytest.approx(0.19, abs=0.01)  # the 0.3 d/γ tail, smoothed
    ff = 0.0
    for name, (p, n_ref) in FORWARD_COVERAGE.items():
        check_rate(name, [_covers(v, truths[name]) for v in values[name]], p, n_ref=n_ref)
        _check_pooled_bias(name, values[name], truths[name])
        ff += rule_false_failure(p, M, n_ref=n_ref) + PHI_Z
    assert ff < 1.7e-2, ff  # the test's false-failure probability, stated above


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
        values["jump"].append(_measure(jump, [(r, f) for f, r in pairs]))
        values["contrast"].append(_measure(contrast, [(r,) for _, r in pairs]))
    return {"jump": jump(nfr, nff), "contrast": contrast(nfr)}, values


@pytest.mark.slow
def test_reversal_jump_and_plateau_bias_and_coverage():
    """Coverage of the reversal jump and the plateau contrast over the ten seeds
    :data:`SEEDS`, M = 300 ensembles each.

    One seed's coverage is Binomial(300, p)/300; with p = P(|t_7| < 2) it lies in the band
    P_T7 ± COV_TOL (3 binomial sd) with probability q = 0.9973 (exact binomial,
    :func:`tests.support.rates.band_probability`), so a correct estimator fails one seed in
    about 370.  Measured over seeds 0–199 (``python -m tests.analysis.claims.test_estimators
    reversal``): the contrast's per-seed coverage has mean 0.9152 and sd 0.0162 (binomial:
    0.0162), 199 of 200 seeds in the band (seed 12: 0.860, the one that made an earlier
    version of this test pick its seed); the jump's mean 0.9143, sd 0.0170, 198 of 200 in the
    band (0.54 outside expected).  The test requires (a) at least 9 of the 10 seeds in the
    band — ≥ 2 of 10 fail with probability 1 − F_Binom(1; 10, 1 − q) = 3.2e-4 when the
    errors are right — and (b) the pooled coverage over the 3000 ensembles within 3 of its
    binomial sd (±0.015) of P_T7, which fails a correct estimator with probability 0.27 %
    and a jackknife covering 0.88 (6.7 pooled sd low) almost surely; (c) the pooled bias
    within a quarter of the mean error (fails at that bias with Φ(−3) = 0.13 %): 8.8e-3 for
    the two quantities in all."""
    truths, values = _reversal_coverage(SEEDS)
    assert truths["jump"] > 0
    assert truths["contrast"] == pytest.approx(1.5, rel=0.05)  # flat, then a fall of 1.5 d/γ
    assert band_probability(P_T7, M, P_T7 - COV_TOL, P_T7 + COV_TOL) \
        == pytest.approx(0.9973, abs=1e-4)
    assert band(P_T7, len(SEEDS) * M)[1] - P_T7 == pytest.approx(0.015, abs=5e-4)
    ff = 0.0
    for name, per_seed in values.items():
        check_rate(name, [_covers(v, truths[name]) for v in per_seed], P_T7)
        _check_pooled_bias(name, per_seed, truths[name])
        ff += rule_false_failure(P_T7, M) + PHI_Z
    assert ff < 9e-3, ff  # (a) + (b) + (c), stated above


#: the early rise's synthetic starts: flat (its false alarms) and a 0.8 d bump (its power)
RISES = {"false alarm": 0.0, "power": 0.8}
#: the bound of the false-alarm rate and the measured power (REPORT_SEEDS, 200 × 300
#: ensembles, ``python -m tests.analysis.claims.test_estimators rise``)
P_FALSE_ALARM = float(student_t.sf(2, N - 1))  # P(t_7 > 2) = 0.0428: a truth on the boundary
P_POWER = 0.2674


def _rise_values(seeds):
    """The truths of the early rise of a flat and of a bumped start, and per seed the
    (value, err) of M synthetic ensembles of each."""
    means, fns, truths = {}, {}, {}
    for name, rise in RISES.items():
        means[name] = sc.forward_mean(ga=0.4, gb=2.0, rise=rise)
        nf = sc.noise_free(means[name])
        g_on = _on(nf)
        fns[name] = lambda c, g_on=g_on: est.early_rise(c.gamma, c.w, g_on)
        truths[name] = fns[name](nf)
    values = {name: [] for name in RISES}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        for name in RISES:
            sets = [(sc.curve_set(means[name], rng, N),) for _ in range(M)]
            values[name].append(_measure(fns[name], sets))
    return truths, values


def _called(v) -> np.ndarray:
    """Whether each (value, err) row is called a rise (the claim's verdict: w − w0 > 0)."""
    return np.array([verdict(x, e, 0.0) == REPRODUCED for x, e in v])


@pytest.mark.slow
def test_early_rise_false_alarm_and_power():
    """The early rise's verdict (w − w0 > 0 by 2σ) over the ten seeds :data:`SEEDS`, M = 300
    ensembles each of a flat start and of a start with a 0.8 d bump (:data:`RISES`; 0.7 d of
    noise per realization, N = 8).

    False alarms: a flat start is called a rise at most at the nominal rate of a truth on the
    boundary with a jackknife error of 7 degrees of freedom, P(t_7 > 2) = 0.0428 (Φ(−2) =
    0.023 holds for a known error only): rule one-sided, at most 0.078 per seed and 0.054
    pooled.  The estimator's truth (the noise-free curve) is −0.021 d, 0.09 σ below the
    boundary (the window ends at the onset), so fewer are expected.  Power: the 0.8 d bump is
    called with the rate measured over seeds 0–199, 0.2674 (±0.077 per seed, ±0.025 pooled,
    its own sd added).  Measured over seeds 0–199 (``python -m
    tests.analysis.claims.test_estimators rise``): false alarms per seed mean 0.0355, sd
    0.0116 (binomial at 0.0428: 0.0117), 199 of 200 seeds under the bound (seed 121: 0.080);
    power mean 0.2674, sd 0.0235 (binomial 0.0256), 200 of 200 in the band; (w − truth)/err
    exceeds 2 in 4.2 % of the flat starts, as a t_7 does.  Pooled biases: −0.002 and +0.012
    of the mean error.  A correct estimator fails the false alarms with probability 2.3e-3,
    the power with 2.4e-3 and a bias check (at a quarter σ) with 1.3e-3: 7.4e-3 in all."""
    truths, values = _rise_values(SEEDS)
    assert truths["false alarm"] < 0 < truths["power"]
    check_rate("false alarm", [_called(v) for v in values["false alarm"]], P_FALSE_ALARM,
               one_sided=True)
    check_rate("power", [_called(v) for v in values["power"]], P_POWER, n_ref=N_REF)
    ff = rule_false_failure(P_FALSE_ALARM, M, one_sided=True) \
        + rule_false_failure(P_POWER, M, n_ref=N_REF)
    for name, per_seed in values.items():
        _check_pooled_bias(name, per_seed, truths[name])
        ff += PHI_Z
    assert ff < 7.5e-3, ff  # stated above


def test_jackknife_measure_pairs_branches_and_checks_lengths():
    c = Curve(sc.GAMMA, np.ones(sc.GAMMA.size), 1.0)
    a, b = CurveSet(c, [c] * 4), CurveSet(c, [c] * 3)
    with pytest.raises(ValueError, match="leave-one-out"):
        jackknife_measure(lambda x, y: 0.0, a, b)
    m = jackknife_measure(lambda x: x.w_s, CurveSet(c, []))
    assert m.value == 1.0 and math.isnan(m.err)


def _ratio_sd_exact() -> float:
    """The sd of x/y for independent x ~ N(2, 0.1), y ~ N(4, 0.2), by quadrature:
    E[(x/y)^k] = E[x^k] E[y^−k], y over ±10σ (the rest, 1.5e-23 of the mass, is never drawn;
    over all y the moments of 1/y do not exist)."""
    inv = [integrate.quad(lambda y, k=k: norm.pdf(y, 4, 0.2) * y ** -k, 2, 6,
                          epsabs=1e-14, epsrel=1e-12)[0] for k in (1, 2)]
    return math.sqrt((2**2 + 0.1**2) * inv[1] - (2 * inv[0]) ** 2)


def _ratio_sd_z(seeds, n=20000) -> np.ndarray:
    """Per seed, (sd of n draws of x/y − the exact sd) in units of its own sd, the sd of a
    sample sd: s·sqrt((κ − 1)/(4n)) with κ the draws' kurtosis."""
    exact, z = _ratio_sd_exact(), []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        d = rng.normal(2, 0.1, n) / rng.normal(4, 0.2, n)
        z.append((d.std() - exact) / (exact * math.sqrt((kurtosis(d, fisher=False) - 1)
                                                        / (4 * n))))
    return np.array(z)


def test_combine_propagates_independent_errors():
    """First-order propagation: exact on the formula, and for x/y with 5 % errors 0.69 % below
    the exact sd (quadrature, :func:`_ratio_sd_exact`).  That exact sd is checked against
    draws over the seeds :data:`SEEDS`, 20000 each: at least 9 of the 10 sample sds within
    Z = 3 of their own sd (0.51 %) of it — ≥ 2 of 10 out with probability 3.2e-4 (each out
    with 2.7e-3, normal) — and the z of their mean within 3/√10 (2.7e-3): 3.0e-3 in all.
    Over seeds 0–199 (``python -m tests.analysis.claims.test_estimators combine``) the
    per-seed z has mean 0.07, sd 0.97 (1 expected), max |z| 2.54."""
    a, b = Measured(2.0, 0.1, 8), Measured(4.0, 0.2, 8)
    r = combine(lambda x, y: x / y, a, b)
    assert r.value == 0.5
    assert r.err == pytest.approx(0.5 * math.hypot(0.1 / 2, 0.2 / 4), rel=1e-6)
    assert r.err == pytest.approx(_ratio_sd_exact(), rel=0.01)  # first order: 0.69 % low
    z = _ratio_sd_z(SEEDS)
    assert np.sum(np.abs(z) <= Z) >= len(z) - 1, z
    assert abs(z.mean()) <= Z / math.sqrt(len(z)), z
    assert math.isnan(combine(lambda x: x, Measured(1.0, math.nan)).err)


def _report(parts, seeds=REPORT_SEEDS) -> None:
    """Print the per-seed figures quoted in the tests' docstrings, for ``parts`` of
    forward (about 6 CPU-min), reversal (7), rise (2), combine (1 s)."""
    if "forward" in parts:
        truths, values = _forward_values(seeds)
        for name, (p, n_ref) in FORWARD_COVERAGE.items():
            print(summary(name, [_covers(v, truths[name]) for v in values[name]], p,
                          n_ref=n_ref))
            print(_bias_summary(name, values[name], truths[name]))
    if "reversal" in parts:
        truths, values = _reversal_coverage(seeds)
        for name, per_seed in values.items():
            print(summary(name, [_covers(v, truths[name]) for v in per_seed], P_T7))
            print(_bias_summary(name, per_seed, truths[name]))
    if "rise" in parts:
        truths, values = _rise_values(seeds)
        for name, p, one_sided in (("false alarm", P_FALSE_ALARM, True),
                                   ("power", P_POWER, False)):
            print(summary(name, [_called(v) for v in values[name]], p, one_sided=one_sided,
                          n_ref=0 if one_sided else N_REF))
            print(_bias_summary(name, values[name], truths[name]))
        v = np.concatenate(values["false alarm"])
        above = np.mean(v[:, 0] - truths["false alarm"] > 2 * v[:, 1])
        print(f"  flat starts with (w - truth)/err > 2: {above:.4f} "
              f"(P(t_7 > 2) = {P_FALSE_ALARM:.4f})")
    if "combine" in parts:
        z = _ratio_sd_z(seeds)
        print(f"combine: {z.size} seeds x 20000 draws of x/y: z of the sample sd against the "
              f"exact {_ratio_sd_exact():.6f} (first order {0.5 * math.hypot(0.05, 0.05):.6f})"
              f": mean {z.mean():.3f}, sd {z.std(ddof=1):.3f}, max |z| {np.abs(z).max():.2f}, "
              f"{np.sum(np.abs(z) > Z)} beyond {Z:g}")


if __name__ == "__main__":
    _report(sys.argv[1:] or ("forward", "reversal", "rise", "combine"))
