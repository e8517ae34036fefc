"""`splitbottom bench digest --quick` runs (speed is never asserted: this keeps it alive)."""

import json

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


def test_bench_digest_quick(bench_results):
    assert main(["bench", "digest", "--quick"]) == 0
    (path,) = bench_results.glob("digest-*-quick.json")
    rec = json.loads(path.read_text())
    methods = [r["method"] for r in rec["figures"]["methods"]]
    assert methods[0] == "sha256 (file_digest)" and "os.stat only" in methods
    assert all(r["wall_s"] > 0 for r in rec["figures"]["methods"])
    assert rec["figures"]["input"]["file_mb"] > 15
