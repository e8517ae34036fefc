"""Smoke run of ``splitbottom bench band --quick`` so the benchmark never rots (no timing is
asserted)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


@pytest.mark.slow  # 2 s with a warm numba cache, 21 s in a fresh clone (the bench's kernels)
def test_bench_band_quick_runs(bench_results):
    """Every section's figures reach the JSON record (the printed tables are made from them)."""
    assert main(["bench", "band", "--quick"]) == 0
    (path,) = bench_results.glob("band-*-quick.json")
    rec = json.loads(path.read_text())
    assert rec["bench"] == "band" and rec["quick"]
    fig = rec["figures"]
    thr = fig["throughput"]
    assert thr["solvers_agree"] is True  # both solvers on a common run (60 events x 4)
    names = [s["solver"] for s in thr["solvers"]]
    assert "exact, 1 thread" in names and any(n.startswith("dijkstra (binary heap)")
                                             for n in names)
    assert all(s["paths_per_s"] > 0 and s["cpu_us_per_path"] > 0 for s in thr["solvers"])
    assert thr["cpu_bound_rate_paths_per_s"] > 0 and len(thr["busiest_thread_cpu_s"]) >= 1
    table = fig["scaling"]["table"]  # time per event vs H
    assert len(table) >= 2 and all(r["cpu_us_per_event"] > 0 for r in table)
    assert [r["H"] for r in table] == sorted(r["H"] for r in table)
    err = fig["wgamma_error"]  # run time vs error of w(gamma)
    assert err["table"] and all(r["wall_s"] > 0 and r["rms_error"] >= 0 for r in err["table"])
    prof = fig["profile"]  # one event by piece, and the search's loops
    us = prof["us_per_event"]
    assert {"path search", "refresh draws", "crossing-bound update", "whole event",
            "bookkeeping (the rest)"} == set(us) and us["path search"] > 0
    assert prof["labelled_sites"] > 0 and prof["loops"][0]["iterations_per_event"] > 0
    assert prof["loops"][0]["function"] == "sweep_solve"
    cal = fig["calibration"]  # the calibration's runs, H = 4 .. 30
    assert [r["H"] for r in cal] == [4, 8, 12, 15, 30]
    assert all(r["cpu_us_per_event"] > 0 and r["W"] == 4 * r["H"] for r in cal)


@pytest.mark.slow  # the baseline tree's kernels compile into their own cache entries
def test_bench_band_times_a_baseline_tree_beside_this_one(bench_results):
    """``--baseline`` with this very tree: the same kernel, so bit for bit the same results."""
    from pathlib import Path

    tree = Path(__file__).resolve().parents[2]
    assert main(["bench", "band", "--quick", "--baseline", str(tree)]) == 0
    (path,) = bench_results.glob("band-*-quick.json")
    fig = json.loads(path.read_text())["figures"]
    thr = fig["throughput"]
    assert thr["baseline_bit_identical"] is True and thr["baseline_tree"] == str(tree)
    assert thr["speedup_over_baseline_cpu"] > 0
    sc = fig["scaling"]  # the time per event vs H of both trees, and the baseline's exponent
    assert sc["baseline_tree"] == str(tree) and np.isfinite(sc["baseline_growth_exponent_fit"])
    assert all(r["baseline_cpu_us_per_event"] > 0 and r["speedup_over_baseline"] > 0
               for r in sc["table"])


def test_bench_band_window_quick_runs(capsys, bench_results):
    assert main(["bench", "band_window", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "pruned window" in out
    row = out.strip().splitlines()[-1].split()
    assert row[0] == "50" and int(row[-3]) > 0  # strips recomputed at least once
    # the same figures as JSON, with the commit and machine, in the redirected directory
    (path,) = bench_results.glob("band_window-*-quick.json")
    rec = json.loads(path.read_text())
    assert rec["bench"] == "band_window" and rec["quick"] and rec["cpu_count"] >= 1
    assert {"commit", "hostname", "load_average", "timestamp", "command"} <= set(rec)
    assert rec["figures"]["window"][0]["H"] == 50


def test_bench_band_scaling_only_for_chosen_heights(capsys):
    assert main(["bench", "band", "--quick", "--H", "12", "50"]) == 0
    out = capsys.readouterr().out
    assert "time per event vs H" in out and "exact minimal paths per second" not in out
    rows = [ln.split() for ln in out.splitlines() if ln.strip()[:2] in ("12", "50")]
    assert [r[0] for r in rows] == ["12", "50"] and rows[1][-1].endswith("x")


def test_bench_band_chunks_quick_runs(bench_results):
    assert main(["bench", "band_chunks", "--quick"]) == 0
    (path,) = bench_results.glob("band_chunks-*-quick.json")
    fig = json.loads(path.read_text())["figures"]
    assert [r["H"] for r in fig["events"]] == [10, 20]
    assert all(r["estimate_s"] > 0 and r["mean_rest_s"] > 0 for r in fig["events"])
    (sp,) = fig["chunk_speed"]
    assert sp["wall_ratio"] > 0 and sp["calls"]["one call"] == 1
