"""Unit mix-ups a factor of 1000 makes likely are refused by name (issue 11)."""

from __future__ import annotations

import pytest

import analysis
from analysis.cli import main
from analysis.observables.cell import check_diameter
from tests.support import datafiles as df


def test_d_in_millimetres_is_refused_naming_the_dump_diameter(tmp_path, capsys):
    frame = analysis.read(df.RODS)[0]
    check_diameter(2e-3, frame)  # the dump's own scale passes
    with pytest.raises(ValueError, match=r"d = 2 m, but the grains of .*dump\.rods .*diameter "
                                         r"0\.00\d+ m.*metres given as millimetres"):
        check_diameter(2.0, frame)
    with pytest.raises(ValueError, match="millimetres given as metres"):
        check_diameter(2e-6, frame)
    common = ["--geometry", "straight", "--timestep", "1e-5", "--no-progress",
              "--speed", "0.1", "--stationary-zone", "0.008", "0.004"]
    assert main(["analyze", df.RODS, "--d", "2", "-o", str(tmp_path / "o"), *common]) == 2
    err = capsys.readouterr().err
    assert "d = 2 m" in err and "--d 0.00" in err and "no stationary zone" not in err
