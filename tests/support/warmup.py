"""Compile every numba kernel of the suite once, into ``$NUMBA_CACHE_DIR``.

``make test`` runs this before the pytest-xdist workers start, so that each worker starts from a
warm cache copy (see ``tests/conftest.py``) and none of them compiles the common kernels.
Run: ``python tests/support/warmup.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data"


def warm() -> None:
    import analysis
    import bandmodel

    for solver in ("exact", "dijkstra"):
        for geometry in ("straight", "cylinder"):
            for refresh in ("path", "path+neighbours"):
                p = bandmodel.BandParams(H=6, R=2, T=5, solver=solver, geometry=geometry,
                                         refresh=refresh, bulk_every=2, zone_stats=True,
                                         snapshot_events=(0, 5))
                bandmodel.run(p, seed=0)
    p = bandmodel.BandParams(H=50, R=1, T=3)  # H >= 48: the strip-bound kernels
    bandmodel.run(p, seed=0)
    c = bandmodel.site_cost(p, np.ones((p.H, p.W)))
    bandmodel.minimal_path(c)
    bandmodel.minimal_path(c, solver="dijkstra")
    bandmodel.sample_truncated_gaussian(0.8, 0.2, 10)
    for name in ("dump.spheres", "dump.spheres.gz"):
        with analysis.read(DATA / name) as traj:
            for frame in traj:
                frame.positions()


if __name__ == "__main__":
    t0 = time.perf_counter()
    warm()
    print(f"numba kernels compiled or loaded from the cache in {time.perf_counter() - t0:.1f} s")
