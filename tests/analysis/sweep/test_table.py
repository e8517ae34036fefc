"""The sweep results table: an ensemble point's observables come from the pooled ensemble."""

from __future__ import annotations

import pytest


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
