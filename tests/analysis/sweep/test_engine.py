"""The engine on a real 2-worker LocalCluster: cores resource, retries, numba caches."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from analysis.sweep import tasks
from analysis.sweep.engine import QUIET_CONFIG, Engine
from dem_cases.errors import BlowUpError, LiggghtsCrash


def _pid_sleep(dt: float):
    t0 = time.time()
    time.sleep(dt)
    return os.getpid(), t0, time.time()


def _rendezvous(me: str, other: str, folder: str, timeout: float = 60.0):
    """Mark ``me`` and wait for ``other``'s mark: True only if the two tasks ran at the same
    time (run one after the other, the first one waits in vain until ``timeout``)."""
    Path(folder, me).touch()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if Path(folder, other).exists():
            return os.getpid(), True
        time.sleep(0.05)
    return os.getpid(), False


@pytest.mark.slow
def test_two_workers_run_tasks_in_parallel(engine, tmp_path):
    """Concurrency by a rendezvous, not by timing (a loaded machine started the second of two
    2 s sleeps 2.04 s after the first): each task waits for the other's mark."""
    assert sorted(engine.worker_cores().values()) == [1.0, 1.0]
    futs = [engine.submit(_rendezvous, me, other, str(tmp_path))
            for me, other in (("a", "b"), ("b", "a"))]
    res = [f.result() for f in futs]
    assert len({pid for pid, _ in res}) == 2
    assert all(met for _, met in res)


def test_a_task_holding_more_cores_than_a_worker_is_refused(engine):
    with pytest.raises(ValueError, match="asks for 2 cores but the largest worker has 1"):
        engine.submit(_pid_sleep, 0.0, cores=2)


def _numba_threads(_):
    import numba

    return numba.get_num_threads(), os.environ.get("NUMBA_NUM_THREADS")


def test_numba_threads_of_a_worker_are_its_threads_not_the_machines_cores(engine):
    """Two 1-thread workers on this machine: numba's prange kernels use one thread each, not
    one per core each (which would oversubscribe the cores twice)."""
    out = [f.result() for f in engine.map(_numba_threads, [0, 1])]
    assert out == [(1, "1"), (1, "1")]


def _dask_settings():
    import dask

    return {k: dask.config.get(k) for k in QUIET_CONFIG}


def _own_cpu_s():
    import psutil

    t = psutil.Process().cpu_times()  # this worker process only, not its children
    return t.user + t.system


def test_workers_of_the_embedded_cluster_stay_quiet_while_tasks_wait(engine):
    """The workers run with QUIET_CONFIG (passed on by their nannies), and a worker whose task
    waits (as one waiting on LIGGGHTS does) spends under 4 % of a core on dask itself (dask's
    defaults: 7-9 %, measured; QUIET_CONFIG: < 1 %)."""
    assert engine.client.run(_dask_settings) == {w: QUIET_CONFIG
                                                  for w in engine.client.run(_own_cpu_s)}
    before = engine.client.run(_own_cpu_s)
    t0 = time.perf_counter()
    [f.result() for f in engine.map(_pid_sleep, [3.0, 3.0])]
    wall = time.perf_counter() - t0
    after = engine.client.run(_own_cpu_s)
    shares = {w: (after[w] - before[w]) / wall for w in before}
    assert all(s < 0.04 for s in shares.values()), shares


def test_executor_is_a_concurrent_futures_executor(engine):
    from concurrent.futures import Executor

    ex = engine.executor(cores=1)
    assert isinstance(ex, Executor)
    assert list(ex.map(pow, [2, 3], [3, 2])) == [8, 9]


def _started_at(i: int):
    t0 = time.time()
    time.sleep(0.02)
    return i, t0


def test_tasks_start_in_the_order_they_were_submitted():
    """dask alone runs equal-priority tasks newest first; a study that submits its base
    ensemble first must run it first (through submit and through the executor)."""
    with Engine(n_workers=1, threads_per_worker=1, processes=False) as eng:
        by_submit = [f.result() for f in [eng.submit(_started_at, i) for i in range(10)]]
        with eng.executor(cores=1) as ex:
            by_executor = [f.result() for f in [ex.submit(_started_at, i) for i in range(10)]]
    for res in (by_submit, by_executor):
        assert [i for i, _ in sorted(res, key=lambda r: r[1])] == list(range(10))


def test_cores_are_never_oversubscribed():
    """One worker with 2 cores: tasks holding 2 cores run one at a time, 1-core tasks two."""
    with Engine(n_workers=1, threads_per_worker=2, processes=False) as eng:
        two = [f.result() for f in [eng.submit(_pid_sleep, 0.3, cores=2) for _ in range(2)]]
        one = [f.result() for f in [eng.submit(_pid_sleep, 0.3, cores=1) for _ in range(2)]]
    (_, a0, a1), (_, b0, b1) = sorted(two, key=lambda x: x[1])
    assert b0 >= a1 - 0.01  # the second started after the first ended
    (_, a0, a1), (_, b0, b1) = sorted(one, key=lambda x: x[1])
    assert b0 < a1  # overlapped


def _counted_failure(path: str, kind: str):
    with open(path, "a") as fh:
        fh.write("x")
    if kind == "crash":
        raise LiggghtsCrash("LIGGGHTS died of SIGSEGV", returncode=-11, signal_name="SIGSEGV")
    raise BlowUpError("kinetic energy exploded")


def test_a_crash_is_retried_a_physics_failure_is_not(engine, tmp_path):
    crash, blow = tmp_path / "crash", tmp_path / "blow"
    f1 = engine.submit(tasks.guarded, _counted_failure, str(crash), "crash", retries=2)
    f2 = engine.submit(tasks.guarded, _counted_failure, str(blow), "blow", retries=2)
    with pytest.raises(LiggghtsCrash):
        f1.result()
    out = f2.result()
    assert crash.read_text() == "xxx"  # 1 + 2 retries
    assert blow.read_text() == "x"  # once
    assert out["status"] == "failed" and out["reason"] == "blow-up"
    assert "kinetic energy exploded" in out["message"]


def _numba_on_worker(seed: int):
    import bandmodel
    from bandmodel.model import trunc_normal_array

    x = bandmodel.sample_truncated_gaussian(0.8, 0.3, 1000, seed=seed)  # cached numba kernels
    cache = os.environ.get("NUMBA_CACHE_DIR")
    hits = sum(trunc_normal_array.stats.cache_hits.values())
    return cache, len(list(Path(cache).rglob("*.nbi"))), x, hits


@pytest.mark.slow
def test_cold_start_of_two_workers_compiling_numba_is_safe(tmp_path, monkeypatch):
    """Empty cache, two worker processes compiling the same cached kernels at once: each
    writes its own cache directory, both give the in-process result."""
    import bandmodel

    base = tmp_path / "numba"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(base))
    def shared():
        return sorted(f.relative_to(base) for f in base.rglob("*.nbi")
                      if "workers" not in f.relative_to(base).parts)

    with Engine(n_workers=2, processes=True, numba_cache=str(base)) as eng:
        out = [f.result() for f in [eng.submit(_numba_on_worker, s) for s in (1, 2)]]
        assert shared() == []  # while they run nothing is written into the shared base
    dirs = [Path(d) for d, _, _, _ in out]
    assert len(set(dirs)) == 2 and all(d.parent == base / "workers" for d in dirs)
    assert all(n > 0 and hits == 0 for _, n, _, hits in out)  # each compiled into its own
    for s, (_, _, x, _) in zip((1, 2), out, strict=True):
        np.testing.assert_array_equal(x, bandmodel.sample_truncated_gaussian(0.8, 0.3, 1000, s))
    # on close the kernels they compiled were merged back and their copies removed, so the
    # next engine starts warm and compiles nothing
    assert shared() and not [p for p in (base / "workers").iterdir()]
    with Engine(n_workers=1, processes=True, numba_cache=str(base)) as eng:
        d, n, x, hits = eng.submit(_numba_on_worker, 3).result()
    assert hits > 0  # loaded from the copy of the base, not compiled anew
    np.testing.assert_array_equal(x, bandmodel.sample_truncated_gaussian(0.8, 0.3, 1000, 3))


def test_merge_cache_adds_missing_entries_whole_and_never_replaces_one(tmp_path):
    """An entry is an index (.nbi) with its data files (.N.nbc): a missing entry is copied
    whole; an entry the base already has is left as it is; no temporary file remains."""
    from analysis.sweep.engine import merge_cache

    mine, base = tmp_path / "base" / "workers" / "w-1", tmp_path / "base"
    for name, text in (("pkg_abc/f-10.py311.nbi", "new index"), ("pkg_abc/f-10.py311.1.nbc", "d1"),
                       ("pkg_abc/f-10.py311.2.nbc", "d2"), ("pkg_abc/g-20.py311.nbi", "mine"),
                       ("pkg_abc/g-20.py311.1.nbc", "mine data")):
        (mine / name).parent.mkdir(parents=True, exist_ok=True)
        (mine / name).write_text(text)
    (base / "pkg_abc").mkdir(parents=True, exist_ok=True)
    (base / "pkg_abc/g-20.py311.nbi").write_text("base index")
    (base / "pkg_abc/g-20.py311.1.nbc").write_text("base data")
    added = merge_cache(mine, base)
    assert added == [base / "pkg_abc/f-10.py311.nbi"]
    assert (base / "pkg_abc/f-10.py311.1.nbc").read_text() == "d1"
    assert (base / "pkg_abc/f-10.py311.2.nbc").read_text() == "d2"
    assert (base / "pkg_abc/f-10.py311.nbi").read_text() == "new index"
    assert (base / "pkg_abc/g-20.py311.nbi").read_text() == "base index"  # never replaced
    assert (base / "pkg_abc/g-20.py311.1.nbc").read_text() == "base data"
    assert not list(base.rglob("*.tmp"))
    assert merge_cache(mine, base) == []  # idempotent


def test_the_dashboard_link_serves_the_dask_dashboard(engine):
    """The embedded cluster's dashboard answers at its link with bokeh's page, not with
    "Dask needs bokeh>=3.1.0" (bokeh is in the distributed extra)."""
    import re
    import urllib.request

    link = engine.dashboard_link
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+/status", link), link
    with urllib.request.urlopen(link, timeout=30) as r:
        assert r.status == 200
        page = r.read().decode("utf-8", "replace")
    assert "needs bokeh" not in page and "bokeh" in page.lower()
