"""`splitbottom bench read --quick` runs (speed is never asserted: this keeps the script alive)."""

from analysis.cli import main


def test_bench_read_quick(capsys):
    assert main(["bench", "read", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "numpy.loadtxt" in out and "MB/s" in out
    assert "memory growth" in out
