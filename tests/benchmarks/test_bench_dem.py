"""`splitbottom bench dem --quick` runs end to end (a smoke test: speed is never asserted)."""

from __future__ import annotations

import re

import pytest

from analysis.cli import main

pytestmark = pytest.mark.usefixtures("bench_results")  # results into tmp_path (conftest)


@pytest.mark.slow
@pytest.mark.dem
def test_bench_dem_quick_prints_every_figure(capsys, liggghts_bin):
    assert main(["bench", "dem", "--quick"]) == 0
    out = capsys.readouterr().out
    for label in ("bare liggghts -in", "run_case() in-process", "splitbottom dem run (CLI",
                  "surface-only dumps", "full (bulk) dumps", "grain-steps per second"):
        assert label in out, (label, out)
    surface, bulk = (float(x) for x in re.findall(r"dumps\s+([\d.]+) MB", out))
    assert 0 < surface < bulk  # surface-only frames hold fewer grains than full frames
