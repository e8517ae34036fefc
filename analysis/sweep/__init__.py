"""Sweeps and ensembles on dask.distributed.

:mod:`~analysis.sweep.engine`
    :class:`~analysis.sweep.engine.Engine`: the dask client (embedded LocalCluster or an
    existing cluster), the ``cores`` resource, retries, per-worker numba caches.
:mod:`~analysis.sweep.shards`
    Band-model ensembles in shards of realizations, merged bit for bit.
:mod:`~analysis.sweep.spec`
    The sweep file (``SWEEP.toml``): base case / band config, grid or list of overrides,
    validated completely before anything runs; its points.
:mod:`~analysis.sweep.runner`
    :func:`~analysis.sweep.runner.run_sweep`: points as tasks, skipping completed ones.
:mod:`~analysis.sweep.table`
    The results table and :func:`~analysis.sweep.table.sweep_status`.
:mod:`~analysis.sweep.tasks`
    The functions run on the workers, and which failures are retried.
"""
