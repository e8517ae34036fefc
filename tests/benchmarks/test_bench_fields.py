"""`splitbottom bench fields --quick` runs and checks its implementations agree (speed is
never asserted: this keeps the script alive)."""

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


def test_bench_fields_quick(capsys, bench_results):
    assert main(["bench", "fields", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "numba deposit" in out and "numpy dense" in out and "ns/grain/frame" in out
    assert list(bench_results.glob("fields-*-quick.json"))
