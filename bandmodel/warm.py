"""Compile the band-model kernels into numba's on-disk cache: ``python -m bandmodel.warm``.

``make bootstrap`` runs it, so that the first ``splitbottom band run`` or demo loads the kernels
instead of compiling them; a sweep with band-model points calls :func:`warm_if_cold` with its
points' parameters before its workers start (compiling only what those points run, as a direct
``band run`` would), so that they all copy one warm cache (:class:`analysis.sweep.engine.
Engine`).
A cold cache is announced by one line on stderr (:func:`bandmodel._cache.announce`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable

from bandmodel._cache import cache_is_cold
from bandmodel.model import minimal_path, run, sample_truncated_gaussian, site_cost
from bandmodel.params import BandParams

__all__ = ["cache_is_cold", "warm", "warm_for", "warm_if_cold"]


def warm() -> float:
    """Compile (or load) every band-model kernel.

    Runs a tiny ensemble of each solver (the refresh modes and geometries are run-time flags
    of the same compiled kernel), one with the strip bounds (H >= 48), and the single-path
    solvers of :func:`bandmodel.minimal_path`.

    Returns
    -------
    float
        Wall time, seconds.
    """
    import numpy as np

    t0 = time.perf_counter()
    for solver in ("exact", "dijkstra"):
        run(BandParams(H=6, R=2, T=5, solver=solver, bulk_every=2, zone_stats=True,
                       snapshot_events=(0, 5)), seed=0)
    p = BandParams(H=50, R=1, T=3)  # H >= 48: the strip bounds
    run(p, seed=0)
    c = site_cost(p, np.ones((p.H, p.W)))
    minimal_path(c)
    minimal_path(c, solver="dijkstra")
    sample_truncated_gaussian(0.8, 0.2, 10)
    return time.perf_counter() - t0


def warm_for(params: Iterable[BandParams]) -> float:
    """Compile (or load) the kernels that :func:`bandmodel.run` of each ``params`` calls, only.

    One tiny ensemble (one realization, one event) per solver, geometry, refresh mode and
    strip-bound regime among ``params``: the kernels' argument types do not depend on the
    sizes, so these compile exactly the signatures the full runs call (:func:`warm` also
    compiles the single-path kernels' entry points).

    Parameters
    ----------
    params : iterable of BandParams

    Returns
    -------
    float
        Wall time, seconds.
    """
    from bandmodel._events import STRIP_MIN_H

    t0 = time.perf_counter()
    kinds = {}
    for p in params:
        kinds.setdefault((p.solver, p.geometry, p.refresh, p.H >= STRIP_MIN_H), p)
    for p in kinds.values():
        run(dataclasses.replace(p, R=1, T=1, snapshot_events=(), bulk_every=0,
                                zone_stats=False), seed=0)
    return time.perf_counter() - t0


def warm_if_cold(params: Iterable[BandParams] | None = None) -> float | None:
    """:func:`warm` (or :func:`warm_for` of ``params``) when :func:`cache_is_cold`.

    Parameters
    ----------
    params : iterable of BandParams, optional
        Compile only what these runs call (default: every kernel).

    Returns
    -------
    float or None
        The wall time of the warm-up, or None when the kernels were warm already.
    """
    if not cache_is_cold():
        return None
    return warm() if params is None else warm_for(params)


def main() -> int:
    """``python -m bandmodel.warm``: compile the kernels into ``$NUMBA_CACHE_DIR``."""
    import logging
    import os

    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    cold = cache_is_cold()
    dt = warm()
    where = os.environ.get("NUMBA_CACHE_DIR") or "numba's default cache (beside the sources)"
    print(f"band-model kernels {'compiled' if cold else 'loaded'} in {dt:.0f} s ({where})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
