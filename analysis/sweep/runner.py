"""Run a sweep: each point a task on the engine, completed points skipped.

Directory layout of ``splitbottom sweep SWEEP.toml -o DIR``::

    DIR/sweep.json              manifest: the sweep file, its digest, every point and its key
    DIR/sweep.toml              a copy of the sweep file
    DIR/runs/<name>-<hash>/     one content-addressed DEM run directory per point (+ analysis/)
    DIR/runs/.cache/            the packing cache the points share
    DIR/band/<digest>/          one directory per band-model point (write_run's files)
    DIR/points/<index>.json     the last outcome of each point (status, message)
    DIR/results.csv             the results table (and results.parquet, the same rows and dtypes,
                                with pyarrow)

A point whose run directory is complete (``run.json`` completed and, with ``analyze``,
``analysis/widths.csv``) or whose band directory has its ``summary.json`` is skipped, so a
sweep started again after an interruption runs only what is missing.

As each point ends, and again when the sweep ends, its directories are recorded in the run
index (:func:`analysis.runs.record_quietly`): the index of the nearest ancestor of ``DIR`` holding
one, else ``DIR/.splitbottom-runs.sqlite``.
"""

from __future__ import annotations

import functools
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import bandmodel
from analysis.band.config import parse_config
from analysis.runs import record_quietly
from bandmodel.warm import warm_if_cold
from splitbase.environment import available_cores
from splitbase.extras import optional
from splitbase.files import write_json
from splitbase.provenance import utc_now

from . import tasks
from .shards import shard_ranges
from .spec import Point, Sweep, SweepError
from .table import point_complete, results_table, write_table

__all__ = ["SweepResult", "check_cores", "kernel_warmup", "run_sweep"]

Progress = Callable[[int, int], None]


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    out : Path
        The sweep directory.
    table : pandas.DataFrame
        The results table (one row per point).
    ran : int
        Points run by this call.
    skipped : int
        Points found complete.
    failed : int
        Points that failed (validation, physics, or retries exhausted).
    wall_s : float
        Wall time of the call.
    files : dict
        ``{"csv": path, "parquet": path}`` (parquet only with pyarrow).
    """

    out: Path
    table: object
    ran: int
    skipped: int
    failed: int
    wall_s: float
    files: dict


def _manifest(sweep: Sweep, out: Path) -> None:
    try:
        old = json.loads((out / "sweep.json").read_text())
    except (OSError, ValueError):
        old = {}
    write_json(out / "sweep.json", {
        "sweep": sweep.name, "file": str(sweep.path.resolve()), "digest": sweep.digest,
        "created": old.get("created", utc_now()), "updated": utc_now(),
        "options": sweep.options.model_dump(),
        "points": [{"index": p.index, "overrides": p.overrides, "key": p.key,
                    "run_dir": _rel(p.run_dir(out), out), "band_dir": _rel(p.band_dir(out), out),
                    "invalid": p.error} for p in sweep.points]})
    if not (out / "sweep.toml").exists() or not (out / "sweep.toml").samefile(sweep.path):
        shutil.copyfile(sweep.path, out / "sweep.toml")


def _rel(path: Path | None, out: Path) -> str | None:
    return None if path is None else str(path.relative_to(out))


def _record(out: Path, point: Point, rec: dict) -> dict:
    rec = {"index": point.index, "key": point.key, "updated": utc_now(), **rec}
    write_json(out / "points" / f"{point.index}.json", rec)
    for d in (point.run_dir(out), point.band_dir(out)):  # the run index, as each point ends
        if d is not None and d.is_dir():
            record_quietly(d, out)
    return rec


def _band_point(engine, point: Point, out: Path, shards: int) -> list:
    """Submit the shards of a band-model point; the caller merges them."""
    cfg = parse_config(point.band, source=str(point.band_dir(out)))
    ranges = shard_ranges(cfg.params.R, shards)
    return [engine.submit(tasks.run_band_point, point.band, str(point.band_dir(out)), r,
                          cores=1) for r in ranges]


def _finish_band(point: Point, out: Path, parts: list, t0: float) -> dict:
    return tasks.write_band_point(point.band, point.band_dir(out), bandmodel.merge_results(parts),
                                  time.perf_counter() - t0)


def _safe(fn, *args) -> dict:
    """``fn(*args)`` in this process; any failure is the point's record (no retries here)."""
    try:
        return fn(*args)
    except Exception as exc:
        return tasks.failure_record(exc)


def _band_here(p: Point, out: Path) -> dict:
    t0 = time.perf_counter()
    part = tasks.run_band_point(p.band, str(p.band_dir(out)))
    if isinstance(part, dict):
        return part
    return _finish_band(p, out, [part], t0)


def _dem_args(sweep: Sweep, out: Path) -> tuple:
    opts = sweep.options
    return opts.np, opts.analyze, str(out / "runs" / ".cache")


def _sequential(sweep: Sweep, todo: list[Point], out: Path, progress, done: int,
                total: int) -> int:
    """Run the points here, one after another (``engine=None``)."""
    failed = 0
    for p in todo:
        rec = {"status": "completed"}
        for case_dict, rd in p.dem_runs(out, prepare=True):
            rec = _safe(tasks.run_dem_point, case_dict, str(rd), *_dem_args(sweep, out))
            if rec["status"] != "completed":
                break
        if p.realizations > 1:
            p.dem_runs(out, prepare=True)  # the ensemble's manifest sees the finished runs
        if p.band is not None and rec["status"] == "completed":
            rec = _safe(_band_here, p, out)
        failed += rec["status"] != "completed"
        _record(out, p, rec)
        done += 1
        if progress is not None:
            progress(done, total)
    return failed


@dataclass
class _Group:
    """The tasks of one part of a point (its DEM runs, or its band shards) still running."""

    kind: str
    pending: int
    parts: list
    failure: dict | None = None


def _distributed(engine, sweep: Sweep, todo: list[Point], out: Path, progress, done: int,
                 total: int) -> int:
    """Run the points as tasks on ``engine``; record each as it ends."""
    with optional("distributed", "a sweep on the dask engine"):
        from distributed import as_completed

    owner: dict = {}
    groups: dict[int, _Group] = {}
    started = {p.index: time.perf_counter() for p in todo}
    ac = as_completed()

    def submit(p: Point, kind: str, futs: list) -> None:
        groups[p.index] = _Group(kind, len(futs), [])
        for f in futs:
            owner[f.key] = p
            ac.add(f)

    for p in todo:
        if p.case is not None:
            submit(p, "dem", [engine.submit(tasks.run_dem_point, case_dict, str(rd),
                                            *_dem_args(sweep, out), cores=sweep.options.np)
                              for case_dict, rd in p.dem_runs(out, prepare=True)])
        else:
            submit(p, "shard", _band_point(engine, p, out, sweep.options.shards))
    failed = 0
    for fut in ac:
        p = owner.pop(fut.key)
        g = groups[p.index]
        try:
            res = fut.result()
        except Exception as exc:  # retries exhausted, or the worker was lost too often
            res = tasks.failure_record(exc)
        g.pending -= 1
        if isinstance(res, dict) and res.get("status") != "completed":
            g.failure = g.failure or res
        else:
            g.parts.append(res)
        if g.pending:
            continue
        if g.kind == "dem" and p.realizations > 1:
            p.dem_runs(out, prepare=True)  # the ensemble's manifest sees the finished runs
        if g.kind == "dem" and p.band is not None and g.failure is None:
            submit(p, "shard", _band_point(engine, p, out, sweep.options.shards))
            continue
        if g.failure is not None:
            res = g.failure
        elif g.kind == "shard":
            res = _safe(_finish_band, p, out, g.parts, started[p.index])
        else:
            res = {"status": "completed", "runs": len(g.parts),
                   "wall_s": time.perf_counter() - started[p.index]}
        failed += res.get("status") != "completed"
        _record(out, p, res)
        done += 1
        if progress is not None:
            progress(done, total)
    return failed


def check_cores(sweep: Sweep, engine=None) -> None:
    """Refuse a sweep whose DEM points ask for more cores (``[sweep].np``) than any worker of
    ``engine`` has (``None``: than this machine gives this process).

    Raises
    ------
    SweepError
        Naming the sweep file, ``[sweep].np``, the points and the cores there are.
    """
    dem = [p.index for p in sweep.points if p.case is not None]
    np_ = sweep.options.np
    if not dem:
        return
    if engine is None:
        have, where = available_cores(), "this machine gives this process"
    else:
        cores = engine.worker_cores()
        have, where = (max(cores.values()) if cores else np_), "the largest worker has"
    if np_ > have:
        pts = ", ".join(str(i) for i in dem[:8]) + (", ..." if len(dem) > 8 else "")
        raise SweepError(
            f"{sweep.path}: [sweep].np = {np_} (MPI ranks, so cores, of each DEM point: "
            f"points {pts}) but {where} {have:g} cores; expected np <= {have:g} (or --np), "
            f"or a cluster whose workers have --resources cores={np_}")


def kernel_warmup(sweep: Sweep) -> Callable[[], object] | None:
    """What the engine runs here before its workers start: compiling the band-model kernels
    that the sweep's band-model points run into the base numba cache when it is cold
    (:func:`bandmodel.warm.warm_if_cold` of their parameters), for a sweep with band-model
    points; None for a sweep of DEM points only.

    Every worker starts from a copy of the base cache (:class:`analysis.sweep.engine.
    NumbaCachePlugin`): warmed here once, no worker compiles; cold, each worker compiled the
    kernels itself, at once, and the copies back into the base were lost whenever workers
    were killed at shutdown.  Only the points' kernels: every kernel
    (:func:`bandmodel.warm.warm`) is more than a direct ``band run`` of a point compiles.
    """
    params = [parse_config(p.band, source=str(sweep.path)).params for p in sweep.points
              if p.band is not None and p.error is None]
    return functools.partial(warm_if_cold, params) if params else None


def run_sweep(sweep: Sweep, out, engine=None, *, keep_going: bool = False,
              progress: Progress | None = None) -> SweepResult:
    """Run every point of a sweep that is not complete, and write the results table.

    Parameters
    ----------
    sweep : Sweep
        From :func:`analysis.sweep.spec.load_sweep`.
    out : path-like
        The sweep directory (see the module docstring for its layout).
    engine : analysis.sweep.engine.Engine, optional
        Where the points run (started); None runs them here one after another.
    keep_going : bool
        Run the valid points even when some are invalid (those are recorded ``failed`` with
        their message); False raises :class:`~analysis.sweep.spec.SweepError` listing them
        before anything runs.
    progress : callable, optional
        ``progress(done, total)`` in points (completed ones count as done at once).

    Returns
    -------
    SweepResult
    """
    t0 = time.perf_counter()
    if not keep_going:
        sweep.check()
    check_cores(sweep, engine)  # before anything runs
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _manifest(sweep, out)
    total, done, failed, todo = len(sweep.points), 0, 0, []
    for p in sweep.points:
        if p.error is not None:
            _record(out, p, {"status": "failed", "reason": "invalid", "error": "SweepError",
                             "message": p.error})
            failed += 1
            done += 1
        elif point_complete(p, out, sweep.options.analyze):
            done += 1
        else:
            todo.append(p)
    skipped = done - failed
    if progress is not None:
        progress(done, total)
    if todo:
        run = _sequential if engine is None else _distributed
        args = (sweep, todo, out, progress, done, total)
        failed += run(*args) if engine is None else run(engine, *args)
    table = results_table(sweep, out)
    files = write_table(table, out)
    record_quietly(out, out)  # every run, ensemble and band point into the run index
    return SweepResult(out, table, len(todo), skipped, failed, time.perf_counter() - t0, files)
