"""`splitbottom bench runs --quick` runs (speed is never asserted: this keeps it alive)."""

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


@pytest.mark.slow
def test_bench_runs_quick(bench_results):
    assert main(["bench", "runs", "--quick"]) == 0
    (path,) = bench_results.glob("runs-*-quick.json")
    rec = json.loads(path.read_text())
    steps = [r["step"] for r in rec["figures"]["steps"]]
    assert steps[0] == "rebuild" and "find (no refresh)" in steps
    assert all(r["wall_s"] > 0 for r in rec["figures"]["steps"])
    assert rec["figures"]["setup"]["runs"] == 50
