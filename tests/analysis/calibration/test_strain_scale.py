"""The strain scale s (the model's δ) and its recovery from a synthetic DEM ensemble.

The synthetic "DEM" curve is the band model itself at known parameters (independent seed 99,
R = 256, more than the fit's), its strain multiplied by a known s and its length by a known
a; 16 "realizations" get a relative noise of 30 % each (the per-pair scatter of one DEM run
is ±40-50 %, issue 9), so the pooled curve's errors are about 7.5 %, as for an ensemble of
16 DEM runs.  The points start at γ = 0.03, below the model's first event.
"""

import math

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import (
    CalibrationConfig,
    CalibrationTarget,
    calibrate,
    mean_pool,
    model_curve,
)
from analysis.calibration.model import _band_params

A_D = 1.5


def _truth(H, ratio, gamma0=0.0, seed=99, R=256):
    p = _band_params(CalibrationConfig.quick(), H, ratio, gamma0, 8.0)
    p["R"] = R
    return model_curve(p, seed, 8.0)


def _ensemble(m, s, n=16, noise=0.3, seed=1, g=None):
    g = np.geomspace(0.03, 5.0, 30) if g is None else g
    f, _ = m.shape_at(g, s)
    rng = np.random.default_rng(seed)
    return [pd.DataFrame({"gamma": g, "w": A_D * m.w_s * f * (1 + noise * rng.standard_normal(
        g.size))}) for _ in range(n)]


def test_strain_scale_is_the_models_delta():
    """A model run with δ = s is the δ = 1 run with every strain multiplied by s (same
    events, same widths): fitting s rescales model curves instead of running the model."""
    base = {"H": 5, "R": 16, "T": 40, "m_p": 1.5, "sigma_p": 0.85, "m_r": 0.8,
            "sigma_r": 0.24}
    one = model_curve(dict(base), 3, 2.0)
    s = 0.37
    scaled = model_curve(dict(base, delta=s), 3, 2.0)
    n = 20  # events 1..20 are fitted in both (δ = s needs more events to cover γ = 2)
    np.testing.assert_allclose(scaled.gamma[:n], s * one.gamma[:n], rtol=1e-9)
    np.testing.assert_allclose(scaled.w[:n], one.w[:n], rtol=1e-9)
    assert scaled.w_s == pytest.approx(one.w_s, rel=1e-9)
    g = np.array([0.01, 0.05, 0.2, 0.6, 1.5])
    np.testing.assert_allclose(one.shape_at(g, s)[0], scaled.shape_at(g)[0], rtol=1e-9)
    # below the first event the model's width is the first event's
    assert one.shape_at([1e-4], s)[0][0] == pytest.approx(one.w[0] / one.w_s)


@pytest.mark.slow
def test_synthetic_ensemble_recovers_ratio_strain_scale_and_a():
    H, ratio, s = 6, 0.3, 0.35
    m = _truth(H, ratio)
    reals = _ensemble(m, s)
    target = CalibrationTarget(curve=mean_pool(reals), realizations=reals, pool=mean_pool)
    r = calibrate(target, height_d=H * A_D, config=CalibrationConfig.quick(n_boot=10))
    assert r.reliable and not r.failures
    assert r.n_realizations == 16 and r.n_boot == 10
    assert math.isfinite(r.ratio_boot_std) and r.ratio_boot_std > 0
    # H̃ and a are only weakly identified one by one: at σ_r/m_r = 0.3 the model's w̃_s/H̃ is
    # 0.215, 0.205, 0.201 at H̃ = 4, 5, 6 (R = 128), a change within the pooled w_s's error,
    # so the height condition fixes their product H̃·a = H, not each (measured: H̃ = 4,
    # a = 2.16 d for this truth at H̃ = 6, a = 1.5 d; H̃·a = 8.6 d against H = 9 d)
    assert abs(r.H_tilde - H) <= 2
    # (a_err_d is NaN when the interval is one-sided: the scan ends at floor(H/d), a >= d)
    assert abs(r.H_tilde * r.a_d - H * A_D) <= (0.5 * r.a_d
                                               + 2 * r.H_tilde * np.nan_to_num(r.a_err_d))
    # quick: no seed refits, so the ratio's interval is at least its curvature error (the
    # profile's crossings among jagged fixed-seed χ² values gave ±0.0002; profile.at_least)
    assert r.ratio_err_total >= r.ratio_err * (1 - 1e-9)
    assert abs(r.ratio - ratio) < 3 * r.ratio_err_total
    # the invariant of the strain scale is the measured strain of the model's first event
    # (s · γ_1; γ_1 depends on H̃): compare it when H̃ is off by one
    g1_true = s * m.gamma_first
    assert abs(r.gamma_first_event - g1_true) < 3 * r.strain_scale_err / r.strain_scale \
        * r.gamma_first_event
    if r.H_tilde == H:
        assert abs(r.strain_scale - s) < 3 * r.strain_scale_err
    if r.H_tilde == H:  # a_err_d is NaN for a one-sided interval: then the interval's 95 %
        iv = r.intervals["a_d"]
        assert iv["lo95"] <= A_D <= iv["hi95"]
    assert 0.3 < r.chi2_red < 2.0


@pytest.mark.slow
def test_bootstrap_spread_grows_with_the_realizations_noise(tmp_path):
    """The bootstrap over realizations measures the DEM ensemble's error: 4× the noise per
    realization gives a clearly larger spread of σ_r/m_r (the model curves come from the
    cache the second time).  At R = 96 (quick's): at R = 32 the model curves' own noise —
    each candidate normalised by its own tail mean — pinned the resamples' minima and hid the
    data's (measured spreads 0.029 / 0.014 / 0.034 at noise 0.1 / 0.2 / 0.4; 0.005 / 0.025 /
    0.054 at R = 96)."""
    m = _truth(5, 0.3)
    cfg = CalibrationConfig.quick(R=96, n_boot=16, allow_unreliable=True)
    spread = []
    for noise in (0.1, 0.4):
        reals = _ensemble(m, 0.5, noise=noise, seed=7)
        target = CalibrationTarget(curve=mean_pool(reals), realizations=reals, pool=mean_pool)
        r = calibrate(target, height_d=5 * A_D, H_tilde=5, config=cfg,
                      cache_dir=tmp_path / "cache")
        assert r.n_boot == 16
        spread.append(r.ratio_boot_std)
    assert spread[1] > 2 * spread[0]
