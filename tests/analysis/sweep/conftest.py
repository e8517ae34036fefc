"""A real 2-worker dask LocalCluster on the loopback interface, shared by the sweep tests."""

from __future__ import annotations

import pytest

from analysis.sweep.engine import Engine
from analysis.sweep.runner import run_sweep
from analysis.sweep.spec import load_sweep


@pytest.fixture(scope="session")
def engine():
    """Two worker processes, one thread and one core each."""
    with Engine(n_workers=2, threads_per_worker=1, processes=True) as eng:
        yield eng


SWEEP = """
[sweep]
case = "tiny_spheres_straight"
[grid]
material.friction = [0.4, 0.5]
[[points]]
material.friction = -0.2
"""


@pytest.fixture(scope="session")
def swept(engine, tmp_path_factory, liggghts_bin):
    """The friction sweep (0.4, 0.5 and an invalid -0.2) run once on the 2 workers."""
    root = tmp_path_factory.mktemp("sweep")
    path = root / "friction.toml"
    path.write_text(SWEEP)
    sw = load_sweep(path)
    seen = []
    res = run_sweep(sw, root / "out", engine, keep_going=True,
                    progress=lambda d, t: seen.append((d, t)))
    return sw, res, seen
