"""A real 2-worker dask LocalCluster on the loopback interface, shared by the sweep tests."""

from __future__ import annotations

import pytest

from analysis.sweep.engine import Engine


@pytest.fixture(scope="session")
def engine():
    """Two worker processes, one thread and one core each."""
    with Engine(n_workers=2, threads_per_worker=1, processes=True) as eng:
        yield eng
