"""Shared fixtures.  DEM tests (marker ``dem``) need the real ``liggghts`` binary: they fail,
not skip, when it is missing, because ``make test`` installs it.

Under pytest-xdist every worker gets its own copy of the numba cache (``$NUMBA_CACHE_DIR/<worker>``,
copied from the cache that ``make test`` warms before the workers start): numba's on-disk cache
is not safe to write from several processes at once (numba issue #4807), and a kernel compiled for
a new signature by one worker must not race another worker's write. numba reads the variable when
it is first imported, which happens after this module is loaded.

A test not marked ``slow`` that takes longer than 5 s is listed at the end of the session, and
fails it beyond 15 s (``tests/support/slowcheck.py``; ini option ``slow_test_seconds``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import hyp  # noqa: F401  (registers and loads the hypothesis profile: tests/support/hyp.py)
import pytest
from slowcheck import pytest_addoption, pytest_configure  # noqa: F401  (the slow-marker check)

pytest_plugins = ["pytester"]  # tests/test_slow_check.py


def _worker_numba_cache() -> None:
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    base = os.environ.get("NUMBA_CACHE_DIR")
    if not worker or not base:
        return
    mine = Path(base) / "workers" / worker
    if not mine.exists():
        if Path(base).is_dir():
            shutil.copytree(base, mine, ignore=shutil.ignore_patterns("workers"))
        else:
            mine.mkdir(parents=True)
    os.environ["NUMBA_CACHE_DIR"] = str(mine)


_worker_numba_cache()


@pytest.fixture(scope="session")
def liggghts_bin() -> str:
    path = shutil.which("liggghts")
    if path is None:
        pytest.fail("liggghts is not on PATH: run `make test` (it installs the Debian package)")
    return path


@pytest.fixture
def bench_results(tmp_path, monkeypatch) -> Path:
    """Benchmark results go to a temporary directory, never into benchmarks/results/."""
    out = tmp_path / "bench_results"
    monkeypatch.setenv("SPLITBOTTOM_BENCH_RESULTS", str(out))
    return out


@pytest.fixture(scope="session")
def tiny_ensemble(liggghts_bin, tmp_path_factory):
    """Two realizations of ``tiny_spheres_straight`` run with the real LIGGGHTS, in parallel on
    a thread pool (the executor path of :func:`dem_cases.ensemble.run_ensemble`); about 12 s
    of CPU each.  Returns the :class:`~dem_cases.ensemble.EnsembleResult`."""
    from concurrent.futures import ThreadPoolExecutor

    from dem_cases.case import Case
    from dem_cases.ensemble import run_ensemble

    root = tmp_path_factory.mktemp("tiny_ensemble")
    case = Case.from_preset("tiny_spheres_straight")
    with ThreadPoolExecutor(max_workers=2) as pool:
        res = run_ensemble(case, root / "ens", n=2, executor=pool, binary=liggghts_bin,
                           cache_dir=root / ".cache")
    assert res.status == "completed", res.summary_lines()
    return res
