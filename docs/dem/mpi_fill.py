"""Print, per straight-cell run directory, what the 2-rank fill changed (docs/benchmarks.rst,
"Two MPI ranks: the fill"): the zone-centre packing fraction of the analysis
(``analysis.sweep.table.dem_observables``, the stationary window's mean) and the packing
fraction of the grain centres in the fixed slab |y| < 2 d, 1 d < z < 4 d (where the 2-rank
fill's sub-domain face lies) in the first frame (the settled packing) and the last.

    python docs/dem/mpi_fill.py RUN_DIR [RUN_DIR ...]   # analyses a run first if needed
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from analysis.io import read
from analysis.pipelines.analyze import analyze_run
from analysis.sweep.table import dem_observables


def slab_packing(frame, d: float) -> float:
    """Volume of the spheres whose centres lie in |y| < 2 d, d < z < 4 d over the slab's."""
    y, z, r = frame["y"], frame["z"], frame["radius"]
    sel = (np.abs(y) < 2 * d) & (z > d) & (z < 4 * d)
    return float((4 / 3 * math.pi * r[sel] ** 3).sum() / (frame.lengths[0] * 4 * d * 3 * d))


def main(argv: list[str]) -> None:
    for run in map(Path, argv):
        if not (run / "analysis" / "summary.json").is_file():
            analyze_run(run)
        obs = dem_observables(run)
        dumps = sorted((run / "dumps").glob("shear_grains.*.txt"),
                       key=lambda p: int(p.name.split(".")[1]))
        f0, f1 = read(dumps[0])[0], read(dumps[-1])[0]
        d = 2 * float(np.max(f0["radius"]))
        print(f"{run.name}: phi_zone {obs['phi_zone']:.3f} ± {obs['phi_zone_err']:.3f}, "
              f"slab |y| < 2 d: settled {slab_packing(f0, d):.3f}, "
              f"sheared {slab_packing(f1, d):.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
