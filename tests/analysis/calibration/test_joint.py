"""The joint calibration of several depths recovers a shared a from two synthetic depths."""

import numpy as np
import pandas as pd
import pytest
from injected_curve import injected_curve

from analysis.calibration import CalibrationConfig
from analysis.calibration.joint import JointTarget, calibrate_joint

A_TRUE, RATIO = 1.5, 0.3


def _depth(H: int, seed: int) -> pd.DataFrame:
    """w(γ) of the model at H̃ = ``H`` (model seed 99, R = 512: not the fit's seeds or R),
    times a = 1.5 d, with 2 % Gaussian noise (rng ``seed``) and that error as w_err."""
    return injected_curve(H, RATIO, A_TRUE, np.geomspace(0.3, 5.0, 20), 0.02, seed)


@pytest.mark.slow
def test_joint_calibration_recovers_a_shared_a_from_two_depths(tmp_path):
    """Depths H = 6 d and 9 d (H̃ = 4 and 6) of one material: the joint 95 % intervals of a
    and σ_r/m_r contain the injected values (a 95 % interval misses with probability 5 %
    when it covers; the seeds are fixed, so the test is deterministic), the depths' H̃ are
    H_i/a, and one a fits both (the Δχ² test's p-value is not small)."""
    targets = [JointTarget(_depth(4, 1), 4 * A_TRUE, name="shallow"),
               JointTarget(_depth(6, 2), 6 * A_TRUE, name="deep")]
    cfg = CalibrationConfig.quick(R=256, fit_strain_scale=False, H_tilde_range=(3, 7),
                                  n_grid=5, n_boot=0)
    r = calibrate_joint(targets, config=cfg, cache_dir=tmp_path / "cache")
    a = r.intervals["a_d"]
    assert a["lo95"] <= A_TRUE <= a["hi95"], a
    ratio = r.intervals["ratio"]
    assert ratio["lo95"] - 0.02 <= RATIO <= ratio["hi95"] + 0.02, ratio
    t = r.targets.set_index("name")
    assert t.loc["deep", "H_tilde"] / t.loc["shallow", "H_tilde"] == pytest.approx(1.5)
    assert t.loc["shallow", "H_tilde"] == pytest.approx(6.0 / r.a_d)
    assert r.p_value > 0.01 and r.delta_dof == 2
    # R = 256, two depths: the verdict is against the measured null (coverage.joint_null_p)
    assert 1 / 37 <= r.p_value_null <= 1 and r.one_a_fits == (r.p_value_null >= 0.05)
    # the joint minimum is never below the separate fits' sum (a constraint cannot help)
    assert r.chi2_tot >= r.chi2_separate - 1e-9
    d = r.to_dict()
    assert d["a_interval"][0] <= r.a_d <= d["a_interval"][1]


def test_joint_calibration_needs_two_depths_and_no_gamma0():
    one = [JointTarget(pd.DataFrame({"gamma": [0.1, 0.2, 0.3, 0.4, 0.5],
                                     "w": [2.0, 1.9, 1.8, 1.8, 1.8]}), 6.0)]
    with pytest.raises(ValueError, match="at least two depths"):
        calibrate_joint(one)
    with pytest.raises(ValueError, match="fit_gamma0"):
        calibrate_joint(one * 2, config=CalibrationConfig.quick(fit_gamma0=True))


@pytest.mark.slow
def test_joint_profile_is_seed_averaged_like_the_single_one(tmp_path):
    """With ``n_seed_boot`` the joint profile carries the single calibration's model-noise
    allowance (profile.seed_profile, the same code): every depth's lattices get an offset and
    an allowance > 0, the joint allowance is theirs in quadrature, its thresholds widen the
    intervals, and the 95 % interval of a still contains the injected a."""
    from analysis.calibration.profile import thresholds

    targets = [JointTarget(_depth(4, 1), 4 * A_TRUE, name="shallow"),
               JointTarget(_depth(6, 2), 6 * A_TRUE, name="deep")]
    cfg = CalibrationConfig.quick(R=128, fit_strain_scale=False, H_tilde_range=(3, 7),
                                  n_grid=5, n_boot=0, n_seed_boot=2)
    r = calibrate_joint(targets, config=cfg, cache_dir=tmp_path / "cache")
    per = r.targets["model_allowance"].to_numpy(float)
    assert np.all(per > 0)
    assert r.model_allowance == pytest.approx(float(np.sqrt(np.sum(per ** 2))))
    assert thresholds(r.model_allowance)["95"] > thresholds(0.0)["95"]
    a = r.intervals["a_d"]
    assert a["lo95"] <= A_TRUE <= a["hi95"], a
    assert r.to_dict()["model_allowance"] == pytest.approx(r.model_allowance)


def test_joint_stationary_error_has_the_single_calibrations_correction():
    """σ(w_s) of a depth with realizations is the bootstrap's spread × √(N/(N − 1)), as in
    the single calibration (bootstrap.stationary_error with N)."""
    from analysis.calibration import CalibrationTarget, mean_pool
    from analysis.calibration.bootstrap import draws, stationary_error
    from analysis.calibration.joint import _Depth
    from analysis.calibration.model import ModelCache

    rng = np.random.default_rng(3)
    g = np.geomspace(0.3, 5.0, 12)
    reals = [pd.DataFrame({"gamma": g, "w": 3.0 * (1 + 0.2 * rng.standard_normal(g.size))})
             for _ in range(4)]
    target = CalibrationTarget(curve=mean_pool(reals), realizations=reals, pool=mean_pool)
    cfg = CalibrationConfig.quick(n_boot=40)
    d = _Depth(JointTarget(target, 9.0), cfg, ModelCache(None), 5.0, None, 0)
    res, _ = draws(target, cfg, None)
    spread = float(np.std([v for _, v in res], ddof=1))
    assert d.ws_err == pytest.approx(spread * np.sqrt(4 / 3), rel=1e-12)
    assert d.ws_err == pytest.approx(stationary_error(d.data, res, d.w_s, 4), rel=1e-12)


@pytest.mark.slow
def test_each_depth_is_seed_averaged_on_the_lattices_it_reaches(tmp_path):
    """A depth's allowance pools the seeds of the lattices its H/a reaches over the a grid, not
    those only the other depth needs: H̃ ≤ 7 gives a from 6/6 = 1 to 6/3 = 2 d, so the
    shallow depth (6 d) reaches H̃ = 3–6 and the deep one (9 d) 4.5–9 (lattices 4–9); the
    tables hold 3–9 for both."""
    targets = [JointTarget(_depth(4, 1), 4 * A_TRUE, name="shallow"),
               JointTarget(_depth(6, 2), 6 * A_TRUE, name="deep")]
    cfg = CalibrationConfig.quick(R=96, fit_strain_scale=False, H_tilde_range=(3, 7),
                                  n_grid=3, n_boot=0, n_seed_boot=2)
    t = calibrate_joint(targets, config=cfg, cache_dir=tmp_path / "cache").targets
    t = t.set_index("name")
    assert (t.loc["shallow", "seed_lattice_lo"], t.loc["shallow", "seed_lattice_hi"]) == (3, 6)
    assert (t.loc["deep", "seed_lattice_lo"], t.loc["deep", "seed_lattice_hi"]) == (4, 9)
