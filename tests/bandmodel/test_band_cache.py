"""A cold numba cache is announced once, on stderr; a warm one is silent (real compilations)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from bandmodel._cache import MESSAGE

ROOT = Path(__file__).resolve().parents[2]
# a run that calls the ensemble kernels twice in one process: the line comes at most once
RUN = ("import bandmodel\n"
       "p = bandmodel.BandParams(H=6, W=9, R=2, T=3)\n"
       "bandmodel.run(p, seed=0)\n"
       "bandmodel.run(p, seed=1)\n")


def _run(cache: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True, text=True,
                          timeout=900, check=True)


@pytest.mark.slow
def test_a_fresh_cache_says_so_once_and_a_warm_one_is_silent(tmp_path):
    cache = tmp_path / "numba"
    first = _run(cache)
    assert first.stderr.count(MESSAGE) == 1, first.stderr
    assert first.stdout == ""
    assert any(cache.rglob("*run_chunk*.nbi"))  # numba wrote the kernel's index there
    second = _run(cache)
    assert MESSAGE not in second.stderr, second.stderr


def test_a_warm_cache_in_this_process_is_not_cold():
    import bandmodel
    from bandmodel import _cache

    bandmodel.run(bandmodel.BandParams(H=6, W=9, R=1, T=2), seed=0)
    assert not _cache.cache_is_cold()
    assert not _cache.announce()


def test_a_run_in_chunks_calls_the_kernel_the_warm_up_compiled():
    # bandmodel.warm's tiny runs make one kernel call that covers every event; a real run is
    # cut into chunks (T larger than one call).  Both must call the ensemble kernel with the
    # same argument types, one compiled signature: a chunk's slice of the path costs used to
    # be non-contiguous (numba layout 'A' against the warm-up's 'C'), so every chunked run
    # after the warm-up compiled the kernel again (~40 s; in a sweep, on every worker).
    import bandmodel
    from bandmodel import _events

    p = bandmodel.BandParams(H=6, W=9, R=3, T=12)
    whole = bandmodel.run(p, seed=0, chunk=p.T)  # one call per batch, as the warm-up's
    chunked = bandmodel.run(p, seed=0, chunk=5)
    assert len(_events.run_chunk.signatures) == 1, _events.run_chunk.signatures
    assert len(_events.prepare.signatures) == 1
    assert chunked.path_cost.tobytes() == whole.path_cost.tobytes()  # the copy is complete
    assert chunked.surface_hist.tobytes() == whole.surface_hist.tobytes()


def test_warm_for_compiles_what_the_runs_call():
    # a sweep warms only its band points' kernels (bandmodel.warm.warm_for, one realization
    # and one event per kind of point); the full runs after it then find every kernel
    # compiled: nothing new for the ensemble kernels in this process
    import bandmodel
    from bandmodel import _events
    from bandmodel.warm import warm_for

    points = [bandmodel.BandParams(H=7, W=9, R=3, T=9, bulk_every=3, zone_stats=True,
                                   snapshot_events=(0, 4)),
              bandmodel.BandParams(H=6, W=11, R=2, T=4, refresh="path")]
    assert warm_for(points) >= 0.0
    for p in points:
        bandmodel.run(p, seed=1, chunk=2)
    assert len(_events.run_chunk.signatures) == 1, _events.run_chunk.signatures
    assert len(_events.prepare.signatures) == 1
