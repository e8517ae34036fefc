"""The sweep results table: an ensemble point's observables come from the pooled ensemble."""

from __future__ import annotations

import pytest

from tests.support.band_sweep import write_band_sweep


@pytest.mark.slow
@pytest.mark.dem
def test_an_ensemble_point_reports_the_pooled_w_s(tiny_ensemble):
    """An ensemble point's w_s is the pooled ensemble's (one profile of every realization's
    grains) with its jackknife error, not the mean of the realizations' w_s."""
    from analysis.pipelines.analyze import analyze_ensemble
    from analysis.sweep.table import _pooled_observables

    rec = _pooled_observables(tiny_ensemble.ensemble_dir)
    result, _ = analyze_ensemble(tiny_ensemble.ensemble_dir)
    st = result.summary()["stationary_zone"]
    assert rec["pooled"] and rec["w_s [d]"] == pytest.approx(st["w [m]"] / result.profiles.d)
    assert rec["w_s_err [d]"] > 0
    # a current pooled analysis is read, not redone
    summary = tiny_ensemble.ensemble_dir / "analysis" / "summary.json"
    stamp = summary.stat().st_mtime_ns
    assert _pooled_observables(tiny_ensemble.ensemble_dir) == rec
    assert summary.stat().st_mtime_ns == stamp
    assert _pooled_observables(tiny_ensemble.ensemble_dir / "nowhere") == {}


@pytest.mark.slow  # compiles the band kernels when numba's cache is cold
def test_results_parquet_holds_the_rows_and_dtypes_of_results_csv(tmp_path):
    """results.parquet beside results.csv: the same rows, columns and dtypes, also for a
    column a point lacks (model.sigma_r of the H = 8 point, model.H of the grid points)."""
    import pandas as pd

    from analysis.sweep.runner import run_sweep
    from analysis.sweep.spec import load_sweep

    path = write_band_sweep(tmp_path / "band.toml", points=[{"model.H": 8}])
    res = run_sweep(load_sweep(path), tmp_path / "out", None)
    assert set(res.files) == {"csv", "parquet"}
    assert res.files["parquet"] == tmp_path / "out" / "results.parquet"
    csv = pd.read_csv(res.files["csv"])
    pq = pd.read_parquet(res.files["parquet"])
    assert len(csv) == 3 and list(csv["status"]) == ["completed"] * 3
    assert list(pq.columns) == list(csv.columns)
    assert dict(pq.dtypes) == dict(csv.dtypes)
    pd.testing.assert_frame_equal(pq, csv)
    assert pq["w_s [lattice]"].dtype.kind == "f" and pq["w_s [lattice]"].notna().all()
    assert pq["model.H"].isna().sum() == 2 and pq["model.sigma_r"].isna().sum() == 1
    assert not list(tmp_path.glob("out/.results.parquet.*"))  # no temporary left behind
