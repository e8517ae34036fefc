"""The README's Python snippet ("From Python") runs as it stands, pasted into a fresh
interpreter in an empty directory: it defines every name it uses, and its numbers are those its
comments promise."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def readme_snippets() -> list[str]:
    """The ```` ```python ```` blocks of README.md."""
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_the_readme_has_one_python_snippet():
    assert len(readme_snippets()) == 1


@pytest.mark.slow  # the band-model ensemble of the snippet: ~10 s with a warm numba cache
def test_the_readme_snippet_runs_in_a_fresh_interpreter(tmp_path):
    (snippet,) = readme_snippets()
    # what the snippet computed, printed after it: the promises of its comments
    check = ("\nprint(len(traj), f.n, round(fit.w, 3), round(fit.y0, 3), "
             "len(band.wgamma(n_log=200)))\n")
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in os.environ.get(
                   "PYTHONPATH", "").split(os.pathsep) if p]))
    env.pop("PYTEST_CURRENT_TEST", None)
    run = subprocess.run([sys.executable, "-c", snippet + check], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-4000:]
    frames, grains, w, y0, points = run.stdout.split()[-5:]
    assert int(frames) == 9 and int(grains) > 0
    assert abs(float(w) - 2.5) < 0.01 and abs(float(y0)) < 0.01  # the erf's width and centre
    assert int(points) > 10
    assert list(tmp_path.iterdir()) == []  # it wrote nothing
