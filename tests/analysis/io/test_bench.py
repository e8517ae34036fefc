"""`splitbottom bench read --quick` runs (speed is never asserted: this keeps the script alive)."""

import pytest

from analysis.cli import main


@pytest.fixture(autouse=True)
def _bench_results_in_tmp(tmp_path, monkeypatch):
    """Benchmark results go to a temporary directory, never into benchmarks/results/."""
    out = tmp_path / "bench_results"
    monkeypatch.setenv("SPLITBOTTOM_BENCH_RESULTS", str(out))
    return out


def test_bench_read_quick(capsys):
    assert main(["bench", "read", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "numpy.loadtxt" in out and "MB/s" in out
    assert "memory growth" in out
