"""Every gallery script of ``docs/examples/`` runs as a reader downloads it: copied alone into
an empty temporary directory and run there with ``python plot_....py``, with splitbottom
importable (the checkout under test on ``PYTHONPATH``, as an installed package would be) and
nothing of the source tree around; its data come from the package (:mod:`analysis.exampledata`).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = sorted((ROOT / "docs" / "examples").glob("plot_*.py"))
#: one script's limit; each takes 5-40 s on a loaded 2-core machine with a warm numba cache
TIMEOUT_S = 600


def test_the_gallery_has_its_scripts():
    assert {p.name for p in SCRIPTS} >= {"plot_band_wgamma.py", "plot_calibration.py",
                                         "plot_dem_profile.py", "plot_report.py"}


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_a_gallery_script_runs_from_a_temporary_directory(script, tmp_path):
    work = tmp_path / "download"
    work.mkdir()
    shutil.copy(script, work / script.name)
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in os.environ.get(
                   "PYTHONPATH", "").split(os.pathsep) if p]))
    env.pop("PYTEST_CURRENT_TEST", None)
    run = subprocess.run([sys.executable, script.name], cwd=work, env=env, capture_output=True,
                         text=True, timeout=TIMEOUT_S)
    assert run.returncode == 0, run.stderr[-4000:]
    assert run.stdout.strip(), "the example printed nothing"
    # it wrote nothing beside itself (temporary files go to the system's temporary directory)
    assert sorted(p.name for p in work.iterdir()) == [script.name]
