"""`splitbottom bench read --quick` runs (speed is never asserted: this keeps the script alive)."""

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


def test_bench_read_quick(capsys):
    assert main(["bench", "read", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "numpy.loadtxt" in out and "MB/s" in out
    assert "memory growth" in out
