"""`splitbottom bench field_series --quick` runs on the shipped run and checks the series'
time average against run_fields (speed is never asserted: this keeps the script alive)."""

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


@pytest.mark.slow
def test_bench_field_series_quick(bench_results):
    assert main(["bench", "field_series", "--quick"]) == 0
    (path,) = bench_results.glob("field_series-*-quick.json")
    rec = json.loads(path.read_text())
    setup = rec["figures"]["setup"]
    assert setup["windows"] == 4 and setup["samples"] == 4 and setup["contact frames"] == 5
    assert setup["max relative difference total/run_fields"] <= 1e-9
    rows = rec["figures"]["timings"]
    assert [r["step"] for r in rows] == ["time average (run_fields)",
                                         "series + time average (field_series)"]
    assert all(r["s"] > 0 and r["ratio"] > 0 for r in rows)
