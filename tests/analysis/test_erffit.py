import importlib.util
import sys
from pathlib import Path

import naive
import numpy as np
import pytest
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.erffit import EDGE_NOISE, edge_noise_for, erf_profile, fit_erf, fit_width


def test_exact_profile_recovered():
    y = np.linspace(-10, 10, 41)
    fit = fit_erf(y, erf_profile(y, 1.3, 2.2))
    assert fit.ok and fit.reason == ""
    assert fit.w == pytest.approx(2.2, rel=1e-6)
    assert fit.y0 == pytest.approx(1.3, abs=1e-6)


def test_noisy_profile_within_standard_error():
    rng = np.random.default_rng(7)
    y = np.linspace(-12, 12, 49)
    noise = 0.02
    hits = 0
    trials = 200
    for _ in range(trials):
        d = erf_profile(y, -0.5, 3.0) + rng.normal(0, noise, y.size)
        fit = fit_erf(y, d, sigma=np.full(y.size, noise))
        assert fit.ok
        hits += abs(fit.w - 3.0) < fit.w_err
    # a one-sigma error bar covers the truth in ~68 % of trials
    assert 0.58 < hits / trials < 0.78


@pytest.mark.parametrize(
    "d, reason",
    [
        (np.zeros(20), "flat"),
        (np.full(20, 0.5), "flat"),
        (np.array([0.0, 1.0, 1.0]), "too few"),
        (np.full(20, np.nan), "too few"),
    ],
)
def test_profiles_without_zone_are_flagged(d, reason):
    fit = fit_erf(np.arange(d.size, dtype=float), d)
    assert not fit.ok
    assert reason in fit.reason
    assert np.isnan(fit.w) and np.isnan(fit.y0)


def test_shape_mismatch_raises_named_error():
    with pytest.raises(ValueError, match="equal length"):
        fit_erf(np.arange(5.0), np.arange(4.0))


@settings(max_examples=examples(60), deadline=None)
@given(
    y0=st.floats(-5, 5),
    w=st.floats(0.3, 6),
    noise=st.floats(0, 0.05),
    seed=st.integers(0, 2**31),
)
def test_fit_never_raises_and_is_close(y0, w, noise, seed):
    rng = np.random.default_rng(seed)
    y = np.linspace(-15, 15, 61)
    fit = fit_erf(y, erf_profile(y, y0, w) + rng.normal(0, noise, y.size))
    assert fit.ok
    # a systematic allowance (sub-bin widths, the erf's own discretisation) plus 5 of the fit's
    # own standard errors: hypothesis' search finds the rare noise draw (y0 = -2, w = 2, noise
    # 0.047, seed 92282: w = 2.61 ± 0.15, 4.1 σ) that a fixed tolerance alone fails; a 5 σ
    # miss has probability 6e-7 per example
    assert abs(fit.w - w) < 0.15 * w + 5 * noise + 0.05 + 5 * fit.w_err


def test_zone_outside_the_profile_is_flagged():
    # only the rising foot of a zone centred far right of the data: no zone inside the profile
    y = np.linspace(-10, 5.5, 32)
    fit = fit_erf(y, erf_profile(y, 6.0, 2.0))  # D rises to 0.4 only
    assert not fit.ok and "zone outside" in fit.reason


# ---------------------------------------------------------------- the one width: fit_width
BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_estimator.py"


@pytest.fixture(scope="module")
def bench():
    """The estimator benchmark's synthetic profiles and candidates (benchmarks/)."""
    spec = importlib.util.spec_from_file_location("bench_estimator", BENCH)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_estimator"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_fit_width_matches_the_naive_moments():
    rng = np.random.default_rng(11)
    for _ in range(6):
        y = np.sort(rng.uniform(-10, 10, 21)) if rng.random() < 0.3 else np.arange(-10., 11.)
        # zones of 1.5-3 on ±10: the tails beyond the span are completed (3.3-6 w)
        d = erf_profile(y, rng.uniform(-1, 1), rng.uniform(1.5, 3)) + rng.normal(0, 0.01, y.size)
        s = rng.uniform(0.005, 0.02, y.size)
        b = 1.0 if rng.random() < 0.5 else None
        fit = fit_width(y, d, s, bin_width=b)
        w, y0, w_err = naive.moment_width(y, d, bin_width=b, sigma=s)
        assert fit.ok
        assert fit.w == pytest.approx(w, rel=1e-9)
        assert fit.y0 == pytest.approx(y0, abs=1e-9)
        assert fit.w_err == pytest.approx(w_err, rel=1e-4)


@pytest.mark.parametrize("b, w", [(2.0, 1.5), (1.0, 1.0), (1.0, 2.4)])
def test_fit_width_is_exact_on_bin_averaged_erf_profiles(b, w):
    # the std of dD/dy of an erf profile is its w: the box averages of the bins add b²/12,
    # the differences of samples b apart another b²/12; both are removed
    centres, box = naive.bin_averaged_erf(14, b, 0.3, w)
    raw, fixed = fit_width(centres, box), fit_width(centres, box, bin_width=b)
    assert raw.w**2 - w**2 == pytest.approx(b * b / 12, rel=0.01)
    assert fixed.w == pytest.approx(w, rel=1e-3) and fixed.y0 == pytest.approx(0.3, abs=1e-3)


def test_fit_width_flags_profiles_without_a_zone():
    y = np.arange(-10.0, 11.0)
    assert not fit_width(y, np.zeros_like(y)).ok
    half = fit_width(y, erf_profile(y, 9.0, 2.0))  # the zone runs off the profile
    assert not half.ok and "outside" in half.reason
    assert not fit_width(y, erf_profile(y, 0.0, 0.2), bin_width=4.0).ok


def test_fit_width_error_covers_with_independent_points():
    # the propagated error is right for independent points (DEM pairs are not: see
    # tests/analysis/observables/test_estimator.py for the pair scatter)
    rng = np.random.default_rng(5)
    y = np.arange(-15.0, 16.0)
    # a pooled profile's noise (relative error of w ~ 5 %, where the propagation is linear)
    s = 0.002 + 0.04 * np.sqrt(erf_profile(y, 0, 3) * (1 - erf_profile(y, 0, 3)))
    trials = 400
    hits = sum(abs(fit_width(y, erf_profile(y, 0.2, 3.0) + s * rng.standard_normal(y.size),
                             s).w - 3.0) < fit_width(y, erf_profile(y, 0.2, 3.0), s).w_err
               for _ in range(trials))
    # binomial: 0.683 ± 3 sqrt(0.683 · 0.317 / 400) = 0.683 ± 0.070
    assert 0.61 < hits / trials < 0.75


# ---------------------------------------------------------------- noisy ends (a cylinder's axis)
@pytest.mark.slow
def test_fit_width_cuts_noisy_ends_as_the_naive_moments(bench):
    rng = np.random.default_rng(4)
    for w in (2.0, 3.0, 2.5):
        r, d, s = bench.noisy_axis_profile(rng, w)
        fit = fit_width(r, d, s, edge_noise=EDGE_NOISE)
        ref_w, ref_y0, ref_err = naive.moment_width(r, d, sigma=s, edge_noise=EDGE_NOISE)
        assert fit.ok
        assert fit.w == pytest.approx(ref_w, rel=1e-9)
        assert fit.y0 == pytest.approx(ref_y0, abs=1e-9)
        assert fit.w_err == pytest.approx(ref_err, rel=1e-4)
        uncut = fit_width(r, d, edge_noise=EDGE_NOISE)  # without errors nothing is cut
        assert not uncut.ok or abs(uncut.w - fit.w) > 0.01 * w
        default = fit_width(r, d, s)  # nor by default (the straight cell's)
        assert default.ok == uncut.ok and (not default.ok or default.w == uncut.w)


def test_the_cut_of_noisy_ends_is_the_cylinders():
    assert edge_noise_for("cylinder") == EDGE_NOISE and edge_noise_for("straight") == np.inf
    with pytest.raises(ValueError, match="geometry"):
        edge_noise_for("annulus")


def _axis_noise_profile(rng, amp, w):
    """A cylinder-like profile: quiet floor, noise growing as 1/r² towards the axis (r < 8)."""
    r = np.arange(0.5, 20.0, 1.0)
    sd = 0.003 + amp * (4.0 / r) ** 2 * (r < 8)
    return r, erf_profile(r, 12.0, w) + sd * rng.standard_normal(r.size), sd


def test_the_screen_of_noisy_ends_changes_no_width(bench, monkeypatch):
    # the screen (_may_cut) skips the erf fit only where the rule cuts nothing: with it and
    # with the erf fit forced on every profile, widths and errors agree bit for bit.  The
    # axis-noise family spans the rule's threshold (about half its profiles are cut; a
    # screen with half its margin already misses one, measured), plus DEM-like straight
    # profiles and the bench's noisy-axis ones
    import analysis.erffit as ef

    rng = np.random.default_rng(0)
    cases = [_axis_noise_profile(rng, amp, w) for amp in np.geomspace(1e-6, 0.03, 40)
             for w in (2.0, 3.0, 4.0)]
    cases += [bench.noisy_axis_profile(rng, w) for w in (2.0, 3.86) for _ in range(5)]
    for pairs in (1, 4):
        for _ in range(5):
            y, d, edges, _ = bench.synthetic_pairs(rng, pairs, 3.5, 1.6)
            mean, sem, _ = bench.binned_mean(y, d, edges)
            cases.append((0.5 * (edges[1:] + edges[:-1]), mean, sem))
    screened = [fit_width(*c, edge_noise=EDGE_NOISE) for c in cases]
    skipped = sum(not ef._may_cut(*ef._sorted_inputs(*c, None)[:3], ef.EDGE_NOISE)
                  for c in cases[:120])
    uncut = [fit_width(*c, edge_noise=np.inf) for c in cases[:120]]
    monkeypatch.setattr(ef, "_may_cut", lambda *a: True)
    forced = [fit_width(*c, edge_noise=EDGE_NOISE) for c in cases]
    n_cut = sum(f.ok != u.ok or (f.ok and f.w != u.w)
                for f, u in zip(forced[:120], uncut, strict=True))
    assert 30 <= n_cut <= 90 and skipped >= 20  # the family spans the threshold
    for f, g in zip(screened, forced, strict=True):
        assert f.ok == g.ok and (not f.ok or (f.w, f.w_err, f.y0) == (g.w, g.w_err, g.y0))


def test_the_screen_skips_the_erf_fit_on_quiet_ends(bench, monkeypatch):
    # a pooled straight profile (4 pairs) and a band-model profile have quiet ends: the
    # erf fit behind the cut of noisy ends is not run (it costs 10-20 times the moments)
    import analysis.erffit as ef

    calls = []
    real = ef.fit_erf
    monkeypatch.setattr(ef, "fit_erf", lambda *a, **k: calls.append(1) or real(*a, **k))
    rng = np.random.default_rng(3)
    y, d, edges, _ = bench.synthetic_pairs(rng, 4, 3.5, 2.0)
    mean, sem, _ = bench.binned_mean(y, d, edges)
    assert fit_width(0.5 * (edges[1:] + edges[:-1]), mean, sem, edge_noise=EDGE_NOISE).ok
    assert not calls
    r, dn, s = bench.noisy_axis_profile(rng, 3.0)
    fit_width(r, dn, s)
    assert not calls  # no cut asked: no fit
    assert fit_width(r, dn, s, edge_noise=EDGE_NOISE).ok
    assert calls  # a noisy axis side is fitted


@pytest.mark.parametrize("w", [2.0, 3.0])
def test_fit_width_is_unbiased_with_an_honest_error_on_noisy_axis_profiles(bench, w):
    # without the cut of noisy ends: 84-86 % of these profiles fail, the rest err by 17-75 %
    # (splitbottom bench estimator --cylinder)
    rng = np.random.default_rng(int(10 * w))
    n = 300
    fits = [fit_width(*bench.noisy_axis_profile(rng, w), edge_noise=EDGE_NOISE)
            for _ in range(n)]
    ok = [f for f in fits if f.ok]
    assert len(ok) >= 0.98 * n
    rel = np.array([f.w / w - 1.0 for f in ok])
    z = np.array([(f.w - w) / f.w_err for f in ok])
    # bias: measured -0.7 / -0.9 % (se 0.5 %, spread 9 %); accepted within 3 se of 0 and 2 %
    assert abs(rel.mean()) < min(0.02, 3 * rel.std(ddof=1) / np.sqrt(rel.size))
    # coverage of w ± w_err: binomial 0.683 ± 3 sqrt(0.683 · 0.317 / 300) = 0.683 ± 0.081
    assert abs(np.mean(np.abs(z) < 1.0) - 0.683) < 3 * np.sqrt(0.683 * 0.317 / z.size)


def _bias(bench, estimator, w, beta, pairs, n, seed, s_zone=None, s_floor=None):
    rng = np.random.default_rng(seed)
    res = bench.run_case(rng, n, w, beta, pairs, {"e": estimator},
                         bench.S_ZONE if s_zone is None else s_zone,
                         s_floor=bench.S_FLOOR if s_floor is None else s_floor)["e"]
    assert res["failed"] <= 0.01 * n
    return res["bias"], res["bias_se"]


# DEM-like noise (measured, bench estimator --noise): erf (β = 2) and the heavier-tailed
# pooled shape (β = 1.6), a narrow and the demo's zone, a pooled ensemble γ point (4 pairs)
BIAS_CASES = [(2.0, 2.0), (3.5, 2.0), (2.0, 1.6), (3.5, 1.6)]


@pytest.mark.slow
@pytest.mark.parametrize("w, beta", BIAS_CASES)
def test_default_width_bias_below_one_percent_on_dem_like_profiles(bench, w, beta):
    # 300 profiles: the bias's standard error is spread/sqrt(300) ≈ 0.2 % (spread 3-4 %);
    # the claim |bias| < 1 % is accepted when the 2-se upper bound of |bias| is below 1 %
    # (a one-sided 2.3 % test against |bias| = 1 %)
    bias, se = _bias(bench, bench.ESTIMATORS[bench.DEFAULT], w, beta, 4, 300, seed=int(10 * w))
    assert abs(bias) + 2 * se < 0.01, (bias, se)


@pytest.mark.slow
def test_the_bias_test_rejects_the_erf_fits(bench):
    # the same criterion fails for the unweighted erf on the heavier-tailed shape, and for
    # the weighted erf when the noise is not concentrated in the zone (its estimand moves
    # with the noise), so the test above can fail
    bias, se = _bias(bench, bench.ESTIMATORS["erf unweighted"], 3.5, 1.6, 4, 300, seed=1)
    assert abs(bias) + 2 * se > 0.01 and bias < -0.02
    bias, se = _bias(bench, bench.ESTIMATORS["erf weighted"], 3.5, 1.6, 4, 300, seed=2,
                     s_zone=0.0, s_floor=0.1)
    assert abs(bias) + 2 * se > 0.01 and bias < -0.02
