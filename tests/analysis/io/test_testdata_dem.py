"""The shipped LIGGGHTS inputs still run and produce dumps like the shipped ones (real LIGGGHTS)."""

from __future__ import annotations

import shutil
import subprocess

import datafiles as D
import numpy as np
import pytest

import analysis

INPUTS = D.DATA_DIR / "inputs"


def _run(liggghts_bin, case, tmp_path):
    work = tmp_path / case
    work.mkdir()
    shutil.copy(INPUTS / f"{case}.in", work)
    proc = subprocess.run(
        [liggghts_bin, "-in", f"{case}.in", "-screen", "run.screen", "-log", "log.liggghts"],
        cwd=work, capture_output=True, text=True, timeout=300)
    screen = (work / "run.screen").read_text(errors="replace")
    assert proc.returncode == 0, screen[-2000:]
    assert "ERROR" not in screen
    return work


def _same_structure(new, shipped):
    a, b = analysis.read(new), analysis.read(shipped)
    assert tuple(a.timesteps) == tuple(b.timesteps)
    assert a.columns == b.columns
    for f, g in zip(a, b, strict=True):
        assert f.n == g.n
        np.testing.assert_array_equal(f.box, g.box)
        assert f.periodic == g.periodic


@pytest.mark.dem
@pytest.mark.parametrize("case, outputs", [
    ("insert", {"dump.insert": D.INSERT}),
    ("rods", {"dump.rods": D.RODS, "dump.rods_local": D.RODS_LOCAL}),
])
def test_inputs_regenerate_the_test_dumps(liggghts_bin, tmp_path, case, outputs):
    work = _run(liggghts_bin, case, tmp_path)
    for name, shipped in outputs.items():
        _same_structure(work / name, shipped)
