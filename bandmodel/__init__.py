"""The fluctuating band model of split-bottom shear (numpy/numba only).

>>> from bandmodel import BandParams, run
>>> res = run(BandParams(H=10, R=4, T=20), seed=1)
>>> res.surface_hist.shape
(20, 40)

The numba flags of every kernel of the suite (``NJIT``, ``NJIT_PARALLEL``) are public here so
that the dump reader's kernels in ``analysis`` compile with the same ones.
"""

from bandmodel._config import NJIT, NJIT_PARALLEL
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
    "NJIT",
    "NJIT_PARALLEL",
    "REFRESH_MODES",
    "SOLVERS",
    "cost_factor",
    "merge_results",
    "minimal_path",
    "run",
    "sample_truncated_gaussian",
    "site_cost",
]
