"""An ensemble as a calibration target: the bootstrap's pool re-pools resamples exactly as the
ensemble is pooled (synthetic ensembles, no LIGGGHTS)."""

from __future__ import annotations

import numpy as np
import pytest
import synthetic_ensemble as syn

from analysis.calibration.target import CalibrationTarget
from analysis.ensemble import EnsembleProfiles, estimate, jackknife_errors
from analysis.ensemble.target import ensemble_target, pooled_curve
from analysis.pipelines.analyze import calibration_target


@pytest.fixture(scope="module")
def ens():
    tables, _ = syn.ensemble(5, 4)
    return EnsembleProfiles.from_tables(tables)


def test_pooled_curve_is_the_pooled_estimate_in_grain_diameters(ens):
    cur = pooled_curve(ens, range(4))
    est = estimate(ens, list(range(4)), layers=["surface"])
    k = cur["pair"].to_numpy()
    assert len(cur) >= 0.8 * ens.n_pairs
    np.testing.assert_allclose(cur["w"], est.w["surface"][k] / ens.d, rtol=1e-12)
    np.testing.assert_allclose(cur["gamma"], est.gamma[k], rtol=1e-12)
    assert np.all(cur["w_err"] > 0) and np.all(np.isfinite(cur["w_err"]))


def test_a_realization_drawn_twice_pools_like_itself(ens):
    # duplicated grains leave every bin mean unchanged: the pool of [2, 2] is realization 2's
    # up to the weights (the per-bin variances' n − 1 differs from 2n − 1: relative 1e-4)
    twice, once = pooled_curve(ens, [2, 2]), pooled_curve(ens, [2])
    np.testing.assert_allclose(twice["w"], once["w"], rtol=2e-3)
    other = pooled_curve(ens, [1])
    assert np.max(np.abs(other["w"].to_numpy() / once["w"].to_numpy() - 1)) > 2e-2


def test_ensemble_meta_gives_a_target_that_can_bootstrap(tmp_path, ens):
    dirs = []
    tables, _ = syn.ensemble(5, 4)
    for i, t in enumerate(tables):
        a = tmp_path / f"r{i}" / "analysis"
        a.mkdir(parents=True)
        t.profiles.to_csv(a / "profiles.csv", index=False)
        t.widths.to_csv(a / "widths.csv", index=False)
        (a / "summary.json").write_text(__import__("json").dumps(t.summary))
        dirs.append(str(a))
    curve = pooled_curve(ens, range(4))
    target = calibration_target(curve, {"realization_analysis_dirs": dirs, "source": "syn"})
    assert isinstance(target, CalibrationTarget) and target.can_bootstrap
    assert target.n_realizations == 4
    np.testing.assert_allclose(target.pool([0, 1, 2, 3])["w"], curve["w"], rtol=1e-12)
    # a single run stays a bare curve
    assert calibration_target(curve, {"source": "run"}) is curve
    with pytest.raises(ValueError, match="not an ensemble"):
        ensemble_target(curve, {"source": "x"})


@pytest.fixture(scope="module")
def noisy():
    # few, noisy grains: single realizations' fits fail at some pairs, as in a real ensemble
    tables, _ = syn.ensemble(5, 4, noise=1.5, n_grains=120, n_pairs=30)
    return EnsembleProfiles.from_tables(tables)


def test_a_resample_drawing_a_realization_twice_leaves_out_one_copy_at_a_time(noisy):
    # the textbook delete-one jackknife of the resample [0, 0, 1, 3], written out: leave out
    # each position in turn (leaving out "realization 0" would drop both copies)
    members = [0, 0, 1, 3]
    full = estimate(noisy, members, layers=["surface"])
    loo = np.array([estimate(noisy, members[:i] + members[i + 1:], ["surface"]).w["surface"]
                    for i in range(4)])
    ref = np.sqrt(3 / 4 * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))
    jk = jackknife_errors(noisy, members, layers=["surface"], full=full)
    fine = np.isfinite(ref)
    assert fine.sum() >= 10
    np.testing.assert_allclose(jk.w["surface"][fine], ref[fine], rtol=1e-12)
    # value-wise deletion would differ (it drops both copies of 0): the test can tell them apart
    loo_v = np.array([estimate(noisy, [m for m in members if m != r], ["surface"]).w["surface"]
                      for r in members])
    ref_v = np.sqrt(3 / 4 * np.sum((loo_v - loo_v.mean(axis=0)) ** 2, axis=0))
    both = fine & np.isfinite(ref_v)
    assert np.max(np.abs(ref_v[both] / ref[both] - 1)) > 0.05


@pytest.mark.slow
def test_every_bootstrap_resample_of_a_noisy_ensemble_is_a_valid_curve(noisy):
    # pairs a leave-one-out fit failed at have no error and are left out, as in the ensemble's
    # widths table (they made resamples fail validation: 7 of 20 skipped on corundum)
    from analysis.calibration.data import validate_curve
    rng = np.random.default_rng(0)
    for _ in range(10):
        pick = [int(i) for i in rng.integers(0, 4, 4)]
        if len(set(pick)) == 1:
            continue
        cur = validate_curve(pooled_curve(noisy, pick), "resample")
        assert np.all(np.isfinite(cur["w_err"])) and np.all(cur["w_err"] > 0)
    full = pooled_curve(noisy, range(4))
    jk = jackknife_errors(noisy, list(range(4)), layers=["surface"])
    est = estimate(noisy, list(range(4)), layers=["surface"])
    kept = est.ok["surface"] & jk.complete["surface"]
    assert 0 < kept.sum() < noisy.n_pairs  # some pairs are left out, most are kept
    np.testing.assert_array_equal(full["pair"], np.flatnonzero(kept))
