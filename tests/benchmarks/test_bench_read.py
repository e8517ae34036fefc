"""`splitbottom bench read --quick` runs (speed is never asserted: this keeps the script alive)."""

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


@pytest.mark.slow  # 9 to 17 s on the shared 2-core machine (every section once, loadtxt)
def test_bench_read_quick(bench_results):
    assert main(["bench", "read", "--quick"]) == 0  # 1: the peak memory grew with the frames
    (path,) = bench_results.glob("read-*-quick.json")
    rec = json.loads(path.read_text())
    assert rec["bench"] == "read" and rec["quick"] and rec["figures"]["input"]["generated"]
    plain = rec["figures"]["plain"]
    readers = [r["reader"] for r in plain["readers"]]
    assert "index scan (analysis.read)" in readers
    assert "numpy.loadtxt per frame (1 run)" in readers  # the baseline of the speed-up
    assert all(r["wall_s"] > 0 and r["mb_per_s"] > 0 for r in plain["readers"])
    assert plain["speedup_over_loadtxt_wall"] > 0 and plain["subset_speedup_wall"] > 0
    assert plain["n_frames"] >= 3 and plain["file_mb"] > 0
    gz = rec["figures"]["gzip"]
    names = [r["reader"] for r in gz["readers"]]
    assert "zlib (standard library) alone" in names and "isal (ISA-L) alone" in names
    assert "rapidgzip first pass (the index pass) alone" in names
    assert gz["all_vs_fastest_inflater"] > 0 and gz["random_frame_ms"] > 0
    assert gz["sequential_to_frame_ms"] > 0
    assert plain["speedup_over_pandas_wall"] > 0 and plain["threads"] >= 1
    steps = [r["step"] for r in rec["figures"]["profile"]]  # the kernel's steps, cumulative
    assert steps[0].startswith("tokenize only") and steps[-1].endswith("(read_frame)")
    assert all(r["ms"] > 0 and r["mb_per_s"] > 0 for r in rec["figures"]["profile"])
    memory = rec["figures"]["memory"]  # streaming: the peak does not grow with the frames
    assert 0 < memory["growth"] <= 1.5 and memory["peak_all_mb"] > 0
