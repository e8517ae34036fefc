"""The calibration recovers the parameters of a synthetic w(γ) made by the band model itself.

The synthetic curve comes from an independent seed (99) and more realizations than the fit
uses, so its noise is not the fit's (common random numbers would make recovery trivial).
Its strain is the model's at one lattice displacement per event (strain scale 1) and starts
at γ = 0.5, so these fits keep the strain scale fixed at 1 (``FIXED_S``); the fitted strain
scale is tested in test_strain_scale.py.
"""

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import CalibrationConfig, calibrate, model_curve
from analysis.calibration.model import _band_params

A_D = 1.5  # lattice length in grain diameters of the synthetic "experiment"
FIXED_S = {"fit_strain_scale": False, "strain_scale": 1.0}


def synthetic(H, ratio, gamma0=0.0, seed=99):
    cfg = CalibrationConfig.quick()
    p = _band_params(cfg, H, ratio, gamma0, 8.0)
    p["R"] = 256
    m = model_curve(p, seed, 8.0)
    g = np.linspace(0.5, 8.0, 12)
    f, fe = m.shape_at(g)
    df = pd.DataFrame({"gamma": g, "w": A_D * m.w_s * f, "w_err": A_D * m.w_s * fe})
    return df, A_D * m.w_s


@pytest.mark.slow
@pytest.mark.parametrize("truth", [0.15, 0.5])
def test_ratio_recovered_at_fixed_H_tilde(truth):
    df, ws = synthetic(6, truth)
    cfg = CalibrationConfig.quick(**FIXED_S, R=128, n_seed_boot=2)
    r = calibrate(df, height_d=6 * A_D, w_stationary_d=ws, H_tilde=6, config=cfg)
    # the quoted 95 % interval holds the truth (it may be one-sided at the range's lower bound
    # for a truth of 0.15, where ratio_err_total is then NaN) and is informative
    iv = r.intervals["ratio"]
    assert iv["lo95"] <= truth <= iv["hi95"], iv
    assert r.a_d == pytest.approx(A_D, rel=0.1)
    assert r.chi2_red < 3
    # the other half of the range is clearly worse
    far = r.landscape[(r.landscape["ratio"] - truth).abs() > 0.3]
    assert far["chi2"].min() > r.chi2


@pytest.mark.slow
def test_height_condition_recovers_H_tilde_and_a():
    df, ws = synthetic(6, 0.15)
    cfg = CalibrationConfig.quick(**FIXED_S, R=128, n_seed_boot=2)
    r = calibrate(df, height_d=6 * A_D, w_stationary_d=ws, config=cfg)
    assert abs(r.H_tilde - 6) <= 1
    iv = r.intervals["ratio"]  # may be one-sided at the range's lower bound
    assert iv["lo95"] - 0.03 <= 0.15 <= iv["hi95"] + 0.03, iv
    assert r.a_d * r.H_tilde == pytest.approx(6 * A_D, rel=0.2)
    assert [h["H_tilde"] for h in r.history][0] == cfg.H_tilde_range[0]


@pytest.mark.slow
def test_cache_makes_a_rerun_free(tmp_path):
    df, ws = synthetic(5, 0.3)
    cfg = CalibrationConfig.quick(**FIXED_S, R=64)
    r1 = calibrate(df, height_d=7.5, w_stationary_d=ws, H_tilde=5, config=cfg,
                   cache_dir=tmp_path / "cache")
    assert any((tmp_path / "cache").glob("*.npz"))
    r2 = calibrate(df, height_d=7.5, w_stationary_d=ws, H_tilde=5, config=cfg,
                   cache_dir=tmp_path / "cache")
    assert r2.cache_hits == r2.n_eval  # every evaluation came from disk
    assert r2.ratio == r1.ratio and r2.chi2 == r1.chi2


@pytest.mark.slow
def test_two_parameter_fit_with_gamma0():
    """The (σ_r/m_r, γ0) fit returns no worse a point than its own starting grid.

    The claim is about the shape fit, so it is made where the shape χ² is the whole objective:
    H̃ given and no filling height (a from the amplitude). With a height the lattice's point
    minimises χ²_shape/c + the height term (the profile's χ²_tot), and its shape χ² may exceed
    a grid point's (2.5006 against 2.4890 here, with height_d = 7.5): that was the former
    expectation's error, not the optimiser's.
    """
    df, ws = synthetic(5, 0.25, gamma0=1.0)
    cfg = CalibrationConfig.quick(**FIXED_S, R=128, fit_gamma0=True, gamma0_bounds=(0.1, 10.0))
    r = calibrate(df, height_d=None, w_stationary_d=ws, H_tilde=5, config=cfg)
    assert r.fit_gamma0 and 0.1 <= r.gamma0 <= 10.0
    # the fit is at least as good as every grid point, and γ0 = 1 is found within a factor 3
    land = r.landscape
    on_grid = np.isclose(land["ratio"].to_numpy()[:, None],
                         np.linspace(*cfg.ratio_bounds, cfg.n_grid)[None, :]).any(axis=1)
    on_grid &= np.isclose(np.log(land["gamma0"].to_numpy())[:, None],
                          np.linspace(*np.log(cfg.gamma0_bounds), cfg.n_grid)[None, :]).any(axis=1)
    assert on_grid.sum() >= cfg.n_grid ** 2
    assert r.chi2 <= land["chi2"][on_grid].min() + 1e-9
    assert 1 / 3 < r.gamma0 < 3.0
    assert abs(r.ratio - 0.25) < 0.25


def test_cylinder_ratio_recovered():
    cfg = CalibrationConfig.quick(**FIXED_S, R=128, n_seed_boot=2, geometry="cylinder",
                                  split_radius_over_height=7 / 3)
    p = _band_params(cfg, 5, 0.3, 0.0, 8.0)
    assert p["R_tilde"] == pytest.approx(5 * 7 / 3) and p["W"] // 2 < p["R_tilde"]
    p["R"] = 256
    m = model_curve(p, 99, 8.0)
    g = np.linspace(0.5, 8.0, 12)
    f, fe = m.shape_at(g)
    df = pd.DataFrame({"gamma": g, "w": A_D * m.w_s * f, "w_err": A_D * m.w_s * fe})
    r = calibrate(df, height_d=5 * A_D, w_stationary_d=A_D * m.w_s, H_tilde=5, config=cfg)
    assert r.params["geometry"] == "cylinder"
    # the quoted interval (95 %; it may be one-sided at a bound of the ratio's range, when the
    # curvature error of this quick 12-point fit reaches it) holds the truth, and the best
    # value is within 3 of its curvature errors
    iv = r.intervals["ratio"]
    assert iv["lo95"] <= 0.3 <= iv["hi95"], iv
    assert abs(r.ratio - 0.3) < 3 * r.ratio_err + 0.02


def test_cylinder_config_needs_the_split_radius():
    with pytest.raises(ValueError, match="split_radius_over_height"):
        CalibrationConfig(geometry="cylinder")


@pytest.mark.slow
def test_progress_reports_done_and_total():
    df, ws = synthetic(5, 0.3)
    calls = []
    r = calibrate(df, height_d=7.5, w_stationary_d=ws, H_tilde=5,
                  config=CalibrationConfig.quick(**FIXED_S, R=32),
                  progress=lambda done, total: calls.append((done, total)))
    done = [c[0] for c in calls]
    assert done[:-1] == list(range(1, r.n_eval + 1)) and calls[-1] == (r.n_eval, r.n_eval)
    assert all(d <= t for d, t in calls)
