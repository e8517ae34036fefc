"""The fluctuating band model of split-bottom shear (numpy/numba only).

>>> from bandmodel import BandParams, run
>>> res = run(BandParams(H=10, R=4, T=20), seed=1)
>>> res.surface_hist.shape
(20, 40)
"""

from bandmodel.model import (
    BandResult,
    cost_factor,
    merge_results,
    minimal_path,
    run,
    sample_truncated_gaussian,
    site_cost,
)
from bandmodel.params import GEOMETRIES, REFRESH_MODES, SOLVERS, BandParams

__all__ = [
    "BandParams",
    "BandResult",
    "GEOMETRIES",
    "REFRESH_MODES",
    "SOLVERS",
    "cost_factor",
    "merge_results",
    "minimal_path",
    "run",
    "sample_truncated_gaussian",
    "site_cost",
]
