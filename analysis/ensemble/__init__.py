"""The w(γ) transient of an ensemble of DEM realizations, pooled as the band model's is.

An ensemble directory (:mod:`dem_cases.ensemble`) ties N realizations of one case together.
Each realization is analysed as a single run (``<run>/analysis/``); then, for every strain
increment (frame pair), the displacement profiles of all realizations (surface layer and each
slice) are pooled into one profile before the erf fit, the stationary zone comes from the
pooled stationary profile and γ from the pooled increments; the errors of w, y0, γ and w_s come
from the spread over realizations (delete-one jackknife).  Modules:

``pool``
    Reading the realizations' tables, pooling any subset exactly, the pooled estimate.
``stats``
    Jackknife errors, the error against N, the centre wander.
``frames``, ``target``
    Frame-by-frame means over realizations; the calibration target of an ensemble.
``results``
    :class:`EnsembleAnalysis`, its files, :func:`ensemble_curves`.

The pipeline that analyses every realization and writes the pooled files is
:func:`analysis.pipelines.analyze.analyze_ensemble`.
"""

from analysis.ensemble.pool import EnsembleProfiles, PoolEstimate, estimate, read_realization
from analysis.ensemble.results import (
    EnsembleAnalysis,
    ensemble_curves,
    write_ensemble_results,
)
from analysis.ensemble.stats import centre_wander, error_vs_n, jackknife_errors

__all__ = ["EnsembleAnalysis", "EnsembleProfiles", "PoolEstimate", "centre_wander",
           "ensemble_curves", "error_vs_n", "estimate", "jackknife_errors",
           "read_realization", "write_ensemble_results"]
