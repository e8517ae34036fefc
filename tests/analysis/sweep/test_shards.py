"""Sharded band-model ensembles: bit for bit the single-process run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import bandmodel
from analysis.sweep.shards import run_sharded, shard_ranges


def _assert_same(a: bandmodel.BandResult, b: bandmodel.BandResult) -> None:
    assert a.params == b.params and a.seed == b.seed
    for name in ("surface_hist", "bulk_hist", "bulk_events", "path_cost", "mu_final",
                 "gamma_loc_final"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert x.tobytes() == y.tobytes(), name  # bit for bit
    assert a.snapshots.keys() == b.snapshots.keys()
    for k in a.snapshots:
        assert a.snapshots[k].tobytes() == b.snapshots[k].tobytes()


P = bandmodel.BandParams(H=8, R=7, T=30, refresh="path+neighbours", bulk_every=5,
                         zone_stats=True, snapshot_events=(0, 10))


def test_shard_ranges_cover_the_realizations():
    assert shard_ranges(7, 3) == [(0, 3), (3, 2), (5, 2)]
    assert shard_ranges(2, 5) == [(0, 1), (1, 1)]
    with pytest.raises(ValueError, match="shards must be an integer >= 1"):
        shard_ranges(4, 0)


def test_sharded_in_process_equals_unsharded():
    _assert_same(run_sharded(P, seed=5, shards=3), bandmodel.run(P, seed=5))


@pytest.mark.slow
def test_sharded_on_two_workers_equals_unsharded(engine):
    ref = bandmodel.run(P, seed=11)
    got = run_sharded(P, seed=11, shards=4, executor=engine.executor(cores=1))
    _assert_same(got, ref)


def test_a_shard_is_the_slice_of_the_realizations():
    part = bandmodel.run(dataclasses.replace(P, R=2), seed=3, first_realization=4)
    full = bandmodel.run(P, seed=3)
    np.testing.assert_array_equal(part.path_cost, full.path_cost[4:6])


def test_merge_refuses_gaps_and_other_parameters():
    a = bandmodel.run(dataclasses.replace(P, R=2), seed=3)
    c = bandmodel.run(dataclasses.replace(P, R=2), seed=3, first_realization=3)
    with pytest.raises(ValueError, match="expected one starting at 2, got 3"):
        bandmodel.merge_results([(0, a), (3, c)])
    d = bandmodel.run(dataclasses.replace(P, R=2, T=31), seed=3, first_realization=2)
    with pytest.raises(ValueError, match="differ in parameters"):
        bandmodel.merge_results([(0, a), (2, d)])
    with pytest.raises(ValueError, match="first_realization must be an integer >= 0"):
        bandmodel.run(P, seed=0, first_realization=-1)
