"""An ensemble as a calibration target: the pooled curve plus the pool that re-pools any
resample of its realizations (the calibration's bootstrap over realizations).

The resample is pooled exactly as the ensemble is (:func:`analysis.ensemble.pool.estimate`:
grains of the chosen realizations binned together, the one erf fit), with jackknife errors
over the drawn realizations as ``w_err`` and the pairs a leave-one-out fit failed at left out,
so every bootstrap refit sees the same estimator as the fit of the full ensemble.  The
bootstrap then weights each resample with the full ensemble's errors
(:func:`analysis.calibration.bootstrap.resample_curve`): a resample's own jackknife errors,
from a few repeated draws, are far noisier than the weights of the fit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from analysis.calibration.target import CalibrationTarget
from analysis.ensemble.pool import EnsembleProfiles, estimate, read_realization
from analysis.ensemble.stats import jackknife_errors

__all__ = ["ensemble_target", "pooled_curve"]


def pooled_curve(ens: EnsembleProfiles, members: Sequence[int]) -> pd.DataFrame:
    """The surface w(γ) [d] of the pool of ``members`` (a realization may appear twice).

    Parameters
    ----------
    ens : EnsembleProfiles
    members : sequence of int
        Realization indices.

    Returns
    -------
    pandas.DataFrame
        ``pair``, ``gamma``, ``w``, ``w_err`` (jackknife over ``members``; NaN for one
        member) in grain diameters; the failed fits and, as in the ensemble's own widths table,
        the pairs a leave-one-out fit failed at are left out.
    """
    members = [int(i) for i in members]
    est = estimate(ens, members, layers=["surface"])
    ok = est.ok["surface"] & np.isfinite(est.w["surface"]) & np.isfinite(est.gamma)
    if len(members) > 1:
        jk = jackknife_errors(ens, members, layers=["surface"], full=est)
        w_err, g_err = jk.w["surface"], jk.gamma
        # the ensemble's own rule (EnsembleAnalysis.widths): a pair whose leave-one-out fit
        # failed has no error and is not used
        ok &= jk.complete["surface"] & np.isfinite(w_err) & np.isfinite(g_err)
    else:
        w_err = g_err = np.full(ens.n_pairs, np.nan)
    d = ens.d
    return pd.DataFrame({"pair": np.flatnonzero(ok), "gamma": est.gamma[ok],
                         "w": est.w["surface"][ok] / d, "w_err": w_err[ok] / d,
                         "gamma_err": g_err[ok]}).reset_index(drop=True)


def ensemble_target(curve: pd.DataFrame, meta: dict) -> CalibrationTarget:
    """The calibration target of an analysed ensemble (``meta`` from
    :func:`analysis.calibration.load_curve`, with ``realization_analysis_dirs``).

    Parameters
    ----------
    curve : pandas.DataFrame
        The pooled curve ``load_curve`` read.
    meta : dict

    Returns
    -------
    analysis.calibration.target.CalibrationTarget
        With the realization indices and :func:`pooled_curve` as the pool.
    """
    dirs = meta.get("realization_analysis_dirs")
    if not dirs:
        raise ValueError(f"{meta.get('source', 'curve')}: not an ensemble (no "
                         f"realization_analysis_dirs)")
    ens = EnsembleProfiles.from_tables([read_realization(a) for a in dirs])
    return CalibrationTarget(curve=curve, realizations=list(range(ens.n_realizations)),
                             pool=lambda picks: pooled_curve(ens, picks), meta=dict(meta))
