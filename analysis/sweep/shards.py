"""Band-model ensembles split into shards of realizations, run on any executor.

Realization ``r`` of an ensemble is seeded from ``(seed, r)`` (:func:`bandmodel.run`), so a
shard of realizations ``r0 .. r0 + n - 1`` runs anywhere with ``first_realization=r0`` and
:func:`bandmodel.merge_results` puts the shards together bit for bit as the single run.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import Executor, as_completed

import bandmodel

__all__ = ["run_shard", "run_sharded", "shard_ranges"]


def shard_ranges(R: int, shards: int) -> list[tuple[int, int]]:
    """``(first realization, count)`` of ``shards`` near-equal shards of ``R`` realizations.

    Parameters
    ----------
    R : int
        Realizations (``>= 1``).
    shards : int
        Shards (``>= 1``; at most ``R`` are made).

    Returns
    -------
    list of (int, int)
    """
    if isinstance(shards, bool) or not isinstance(shards, int) or shards < 1:
        raise ValueError(f"shards must be an integer >= 1, got {shards!r}")
    n = min(shards, R)
    base, extra = divmod(R, n)
    out, r0 = [], 0
    for k in range(n):
        count = base + (1 if k < extra else 0)
        out.append((r0, count))
        r0 += count
    return out


def run_shard(params, seed: int, first: int, count: int):
    """Realizations ``first .. first + count - 1`` of the ensemble ``(params, seed)``.

    Parameters
    ----------
    params : bandmodel.BandParams
        Parameters of the whole ensemble (its ``R`` is replaced by ``count``).
    seed : int
        Ensemble seed.
    first, count : int
        First realization and number of realizations.

    Returns
    -------
    tuple of (int, bandmodel.BandResult)
        ``(first, result)`` as :func:`bandmodel.merge_results` takes it.
    """
    part = dataclasses.replace(params, R=int(count))
    return int(first), bandmodel.run(part, seed=seed, first_realization=int(first))


def run_sharded(params, seed: int = 0, shards: int = 2, executor: Executor | None = None,
                progress=None):
    """Run an ensemble as ``shards`` shards (on ``executor``) and merge them.

    Parameters
    ----------
    params : bandmodel.BandParams
    seed : int
        Ensemble seed.
    shards : int
        Number of shards.
    executor : concurrent.futures.Executor, optional
        Where the shards run (e.g. :meth:`analysis.sweep.engine.Engine.executor`); None runs
        them one after another here.
    progress : callable, optional
        ``progress(done, total)`` in shards.

    Returns
    -------
    bandmodel.BandResult
        Bit for bit ``bandmodel.run(params, seed)``.
    """
    ranges = shard_ranges(params.R, shards)
    total = len(ranges)
    parts = []
    if executor is None:
        for r0, n in ranges:
            parts.append(run_shard(params, seed, r0, n))
            if progress is not None:
                progress(len(parts), total)
    else:
        futs = [executor.submit(run_shard, params, seed, r0, n) for r0, n in ranges]
        for fut in as_completed(futs):
            parts.append(fut.result())
            if progress is not None:
                progress(len(parts), total)
    return bandmodel.merge_results(parts)
