"""Compile the band-model kernels into numba's on-disk cache: ``python -m bandmodel.warm``.

``make bootstrap`` runs it, so that the first ``splitbottom band run`` or demo loads the kernels
instead of compiling them; a sweep with band-model points calls :func:`warm_if_cold` before its
workers start, so that they all copy one warm cache (:class:`analysis.sweep.engine.Engine`).
A cold cache is announced by one line on stderr (:func:`bandmodel._cache.announce`).
"""

from __future__ import annotations

import time

from bandmodel._cache import cache_is_cold
from bandmodel.model import minimal_path, run, sample_truncated_gaussian, site_cost
from bandmodel.params import BandParams

__all__ = ["cache_is_cold", "warm", "warm_if_cold"]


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


def warm_if_cold() -> float | None:
    """:func:`warm` when :func:`cache_is_cold`.

    Returns
    -------
    float or None
        The wall time of :func:`warm`, or None when the kernels were warm already.
    """
    return warm() if cache_is_cold() else None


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
