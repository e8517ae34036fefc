"""Smoke test of ``splitbottom bench estimator --quick`` (the table and its JSON)."""

from __future__ import annotations

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


@pytest.mark.slow
def test_bench_estimator_quick_prints_the_table_and_writes_json(capsys, bench_results):
    assert main(["bench", "estimator", "--quick", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "erf weighted" in out and "(default)" in out
    (path,) = bench_results.glob("estimator-*-quick.json")
    rec = json.loads(path.read_text())
    assert rec["bench"] == "estimator" and rec["quick"]
    assert {"commit", "hostname", "command"} <= set(rec)
    rows = rec["figures"]["table"]
    assert {r["estimator"] for r in rows} >= {"erf weighted", "erf unweighted"}
    assert all(r["n"] == 60 and r["failed"] == 0 for r in rows)
    # two cases of 60 profiles: the default's bias lies within 3 of its standard errors of
    # the measured ±1 % band (a smoke check, the real test is tests/analysis/test_erffit.py)
    for r in rows:
        if "(default)" in r["estimator"]:
            assert abs(r["bias"]) < 0.01 + 3 * r["bias_se"]


@pytest.mark.slow
def test_bench_estimator_cylinder_compares_the_cut_of_noisy_ends(capsys, bench_results):
    assert main(["bench", "estimator", "--cylinder", "--quick", "--seed", "1"]) == 0
    assert "no cut of noisy ends" in capsys.readouterr().out
    (path,) = bench_results.glob("estimator_cylinder-*-quick.json")
    rows = json.loads(path.read_text())["figures"]["table"]
    by = {(r["w [d]"], r["estimator"]): r for r in rows}
    for w in (2.0, 3.0):  # the axis side's noise: most profiles fail without the cut
        assert by[w, "default"]["failed"] <= 1 < 30 < by[w, "no cut of noisy ends"]["failed"]
        assert abs(by[w, "default"]["bias"]) < 0.03 + 3 * by[w, "default"]["bias_se"]
    # the cost of the cut, side by side: the screen skips the erf fit on quiet ends (the
    # band model's profiles: 1.4x the uncut moments, measured; 7-10x without the screen)
    cost = {(r["profiles"], r["estimator"]): r["ratio_to_no_cut"]
            for r in json.loads(path.read_text())["figures"]["cost"]}
    assert cost["band model, exact covariance, R = 256", "cut of noisy ends"] < 3.0
    assert cost["cylinder, noisy axis side", "cut of noisy ends"] > 3.0  # there the erf fit runs


@pytest.mark.slow
def test_bench_estimator_straight_cut_counts_every_pool_and_pair(tmp_path, capsys, bench_results):
    # the full pool and each leave-one-out pool, every pair: widths with and without the
    # cylinder's cut of noisy ends, the pairs where it acts listed (the demo's: 6 of 305)
    import synthetic_ensemble as syn

    from analysis.ensemble.pool import EnsembleProfiles, fit_bin_width, read_realization
    from analysis.erffit import EDGE_NOISE, fit_width

    tables, _ = syn.ensemble(5, 3, n_pairs=4, n_grains=150, noise=0.6)
    ens = tmp_path / "ens"
    for k, t in enumerate(tables):
        an = ens / "realizations" / f"{k:03d}" / "analysis"
        an.mkdir(parents=True)
        t.profiles.to_csv(an / "profiles.csv", index=False)
        t.widths.to_csv(an / "widths.csv", index=False)
        (an / "summary.json").write_text(json.dumps(t.summary))
    assert main(["bench", "estimator", "--straight-cut", str(ens)]) == 0
    (path,) = bench_results.glob("estimator_straight_cut-*.json")
    res = json.loads(path.read_text())["figures"]
    assert res["pools"] == 4 and res["fits"] == 16 and res["cut"] == len(res["rows"])
    # the counted pairs, recomputed from the full pool's own fits
    prof = EnsembleProfiles.from_tables([read_realization(p) for p in
                                         sorted((ens / "realizations").glob("*/analysis"))])
    surf, b = prof.pool()["surface"], fit_bin_width(prof)
    acts = [k for k in range(4)
            if fit_width(prof.x / prof.d, surf["D"][k], surf["D_err"][k], bin_width=b / prof.d,
                         edge_noise=EDGE_NOISE).w
            != fit_width(prof.x / prof.d, surf["D"][k], surf["D_err"][k], bin_width=b / prof.d).w]
    assert [r["pair"] for r in res["rows"] if r["pool"] == "all"] == acts
    assert f"the cut acts in {res['cut']} of 16 fits" in capsys.readouterr().out
