"""The functions sweeps run on the workers (module-level, picklable).

A task either returns a record (a dict with ``status``) or raises.  A raised exception is
retried by dask (a LIGGGHTS crash, a lost lock, an I/O error: the retry resumes the run from
its restarts); a failure that a retry would only repeat is returned as a ``failed`` record
instead (:func:`guarded`): invalid input, a blow-up, lost grains, double integration, an
ERROR line of LIGGGHTS, a missing binary.
"""

from __future__ import annotations

import time
from pathlib import Path

from analysis.band import BandRun
from analysis.band.config import parse_config
from analysis.pipelines.analyze import analyze_run
from analysis.pipelines.band import write_band
from analysis.sweep.shards import run_shard
from dem_cases.case import Case
from dem_cases.errors import (
    BlowUpError,
    DoubleIntegrationError,
    LiggghtsInputError,
    LiggghtsNotFound,
    LostGrainsError,
)
from dem_cases.runner import run_case

__all__ = ["FINAL_ERRORS", "failure_record", "guarded", "run_band_point", "run_dem_point"]

#: Failures that are recorded, not retried (a retry would fail the same way).
FINAL_ERRORS = (ValueError, TypeError, BlowUpError, LostGrainsError, DoubleIntegrationError,
                LiggghtsInputError, LiggghtsNotFound)


def failure_record(exc: BaseException) -> dict:
    """The ``failed`` record of an exception (status, reason, error type, message)."""
    reason = getattr(exc, "reason", None) or type(exc).__name__
    message = getattr(exc, "message", None) or str(exc)
    return {"status": "failed", "reason": reason, "error": type(exc).__name__,
            "message": message}


def guarded(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``; a failure of :data:`FINAL_ERRORS` is returned as a record.

    Parameters
    ----------
    fn : callable
        The work.
    *args, **kwargs
        Its arguments.

    Returns
    -------
    object
        What ``fn`` returns, or :func:`failure_record` of a final failure.
    """
    try:
        return fn(*args, **kwargs)
    except FINAL_ERRORS as exc:
        return failure_record(exc)


def run_dem_point(case_dict: dict, run_dir: str, np: int = 1, analyze: bool = True,
                  cache_dir: str | None = None) -> dict:
    """Run (or resume, or find complete) one DEM point and analyse it, on a worker.

    Parameters
    ----------
    case_dict : dict
        The point's raw case (validated again here).
    run_dir : str
        Its content-addressed run directory.
    np : int
        MPI ranks.
    analyze : bool
        Run :func:`analysis.pipelines.analyze.analyze_run` after the run.
    cache_dir : str, optional
        Packing cache shared by the points.

    Returns
    -------
    dict
        ``status`` (``completed``), ``run_dir``, ``wall_s``, ``resumed``; final failures are
        returned as :func:`failure_record` (see :func:`guarded`); others raise.
    """
    return guarded(_dem_point, case_dict, run_dir, np, analyze, cache_dir)


def _dem_point(case_dict, run_dir, np, analyze, cache_dir) -> dict:
    t0 = time.perf_counter()
    case = Case.from_dict(case_dict)
    res = run_case(case, run_dir, np=np, cache_dir=cache_dir)
    if analyze:
        analyze_run(run_dir)
    return {"status": res.status, "run_dir": str(res.run_dir), "resumed": res.resumed,
            "wall_s": time.perf_counter() - t0}


def run_band_point(config: dict, out_dir: str, shard: tuple[int, int] | None = None) -> dict:
    """A band-model point, or one shard of it, on a worker.

    Parameters
    ----------
    config : dict
        The point's band configuration (``[model]``, ``[run]``, ``[analysis]`` tables).
    out_dir : str
        The point's directory.
    shard : (int, int), optional
        ``(first realization, count)``: run only these and return them (the caller merges).

    Returns
    -------
    tuple or dict
        ``(first, BandResult)`` (all realizations without ``shard``), or the
        :func:`failure_record` of a final failure.
    """
    return guarded(_band_shard, config, out_dir, shard)


def _band_shard(config, out_dir, shard):
    cfg = parse_config(config, source=str(out_dir))
    return run_shard(cfg.params, cfg.seed, *(shard or (0, cfg.params.R)))


def write_band_point(config: dict, out_dir: str | Path, result, elapsed_s: float) -> dict:
    """Write a (merged) band-model point (:func:`analysis.pipelines.band.write_band`).

    Parameters
    ----------
    config : dict
        The point's band configuration.
    out_dir : path-like
        Its directory.
    result : bandmodel.BandResult
        The merged result.
    elapsed_s : float
        Wall time of its shards.

    Returns
    -------
    dict
        The point's record (``status``, ``out_dir``, ``w_s``, ``w_s_err``).
    """
    cfg = parse_config(config, source=str(out_dir))
    brun = BandRun(result, cfg.params, stationary_fraction=cfg.analysis.stationary_fraction)
    st = write_band(brun, cfg, out_dir, elapsed_s).stationary
    return {"status": "completed", "out_dir": str(out_dir), "w_s": st.w, "w_s_err": st.w_err,
            "wall_s": elapsed_s}
