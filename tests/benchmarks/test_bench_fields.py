"""`splitbottom bench fields --quick` runs and checks its implementations agree (speed is
never asserted: this keeps the script alive)."""

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


def test_bench_fields_quick(bench_results):
    assert main(["bench", "fields", "--quick"]) == 0
    (path,) = bench_results.glob("fields-*-quick.json")
    rec = json.loads(path.read_text())
    assert rec["bench"] == "fields" and rec["quick"] and rec["args"]["grains"] == 1000
    setup = rec["figures"]["setup"]
    assert setup["grains"] == 1000 and setup["grid points"] > 0
    assert setup["max relative difference numba/dense"] < 1e-10
    assert setup["max relative difference windowed/dense"] < 1e-10
    rows = rec["figures"]["timings"]
    assert [r["implementation"] for r in rows] == ["numba deposit", "numpy dense",
                                                    "numpy windowed"]
    assert all(r["s/frame"] > 0 and r["ns/grain/frame"] > 0 and r["speed-up"] > 0
               for r in rows)
