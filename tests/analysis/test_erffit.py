import numpy as np
import pytest
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.erffit import erf_profile, fit_erf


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
    assert abs(fit.w - w) < 0.15 * w + 5 * noise + 0.05


def test_zone_outside_the_profile_is_flagged():
    # only the rising foot of a zone centred far right of the data: no zone inside the profile
    y = np.linspace(-10, 5.5, 32)
    fit = fit_erf(y, erf_profile(y, 6.0, 2.0))  # D rises to 0.4 only
    assert not fit.ok and "zone outside" in fit.reason
