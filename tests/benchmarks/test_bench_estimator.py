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
    assert cost["band model, exact covariance, R = 256", "default"] < 3.0
    assert cost["cylinder, noisy axis side", "default"] > 3.0  # there the erf fit runs
