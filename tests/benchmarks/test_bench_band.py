"""Smoke run of ``splitbottom bench band --quick`` so the benchmark never rots (no timing is
asserted)."""

from __future__ import annotations

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


def test_bench_band_quick_runs(capsys):
    assert main(["bench", "band", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "exact, 1 thread" in out and "dijkstra (binary heap)" in out
    assert "CPU s of the" in out and "CPU-bound rate" in out
    assert "solvers agree on a common run (60 events x 4): True" in out
    assert "time per event vs H" in out
    assert "run time vs error of w(gamma)" in out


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
