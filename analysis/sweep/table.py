"""The results table of a sweep and its status (done / running / failed / pending).

One row per point: ``point``, one column per override key, ``status``, ``message``, the
point's directories and its key observables:

``w_s [d]``, ``w_s_err [d]``
    DEM: the stationary zone width of ``analysis/summary.json`` in grain diameters, and the
    standard error of the mean of the fitted surface widths over the same stationary window
    (last ``stationary_fraction`` of the frame pairs).  Band model: ``w_s [lattice]`` and its
    error from the band run's ``summary.json``.
``gamma_min``, ``gamma_max``
    Range of the zone strain γ of the fitted frame pairs.
``phi_zone``, ``phi_zone_err``
    Mean packing fraction in the zone centre over the stationary window (``density.csv``),
    and the standard error of that mean over the window's frames.
``S``
    Mean nematic order of rods over the stationary window (``order.csv``), NaN for spheres.
``wall_s``, ``cpu_s``, ``core_s``
    From ``run.json``: the wall time of the run, the CPU time LIGGGHTS used (user + system
    of every rank, every stage and attempt, measured per process with ``wait4``; NaN for runs
    recorded before it was), and the core-seconds it held (wall time × MPI ranks).
"""

from __future__ import annotations

import importlib.util
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.io.tables import read_table
from analysis.outputs import ensemble_analysis_is_current
from analysis.pipelines.analyze import analyze_ensemble
from dem_cases.ensemble import EnsembleDir, is_ensemble_dir
from dem_cases.errors import RunDirError
from dem_cases.runner import runner_alive
from splitbase.files import atomic_write_text

__all__ = ["STATES", "dem_observables", "point_complete", "results_table", "sweep_status",
           "write_table"]

#: The states of :func:`sweep_status`.
STATES = ("done", "running", "failed", "pending")


def _json(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def _dem_complete(run_dir: Path, analyze: bool) -> bool:
    st = _json(run_dir / "run.json")
    if not st or st.get("status") != "completed":
        return False
    return not analyze or (run_dir / "analysis" / "widths.csv").is_file()


def point_complete(point, out: Path, analyze: bool = True) -> bool:
    """Whether every part of a point (DEM runs and analyses, band run) is on disk."""
    if point.case is not None:
        runs = point.dem_runs(out)
        if not runs or not all(_dem_complete(rd, analyze) for _, rd in runs):
            return False
    bd = point.band_dir(out)
    return bd is None or (bd / "summary.json").is_file()


def _window(df: pd.DataFrame, frac: float) -> pd.DataFrame:
    n = len(df)
    return df.iloc[n - max(1, int(round(frac * n))):] if n else df


def dem_observables(run_dir: Path) -> dict:
    """The key observables of an analysed DEM run directory (NaN where missing)."""
    nan = math.nan
    rec = {"w_s [d]": nan, "w_s_err [d]": nan, "gamma_min": nan, "gamma_max": nan,
           "phi_zone": nan, "phi_zone_err": nan, "S": nan, "wall_s": nan, "cpu_s": nan,
           "core_s": nan}
    st = _json(run_dir / "run.json") or {}
    if "wall_s" in st:
        rec["wall_s"] = float(st["wall_s"])
        rec["core_s"] = rec["wall_s"] * int((st.get("liggghts") or {}).get("np") or 1)
    if st.get("cpu_s"):
        rec["cpu_s"] = float(st["cpu_s"])
    an = run_dir / "analysis"
    summary = _json(an / "summary.json")
    if summary is None:
        return rec
    d = float(summary["params"]["d"])
    frac = float(summary["params"].get("stationary_fraction") or 1 / 3)
    rec["w_s [d]"] = float(summary["stationary_zone"]["w [m]"]) / d
    widths = read_table(an / "widths.csv")
    ok = widths[widths["surface: ok"].astype(bool)]
    if len(ok):
        rec["gamma_min"] = float(ok["gamma [1]"].min())
        rec["gamma_max"] = float(ok["gamma [1]"].max())
        w = _window(ok, frac)["surface: w"].to_numpy(float)
        if len(w) > 1:
            rec["w_s_err [d]"] = float(np.std(w, ddof=1) / np.sqrt(len(w)) / d)
    if (an / "density.csv").is_file():
        phi = _window(read_table(an / "density.csv"), frac)["phi_zone [1]"].to_numpy(float)
        rec["phi_zone"] = float(phi.mean())
        if len(phi) > 1:
            rec["phi_zone_err"] = float(phi.std(ddof=1) / np.sqrt(len(phi)))
    if (an / "order.csv").is_file():
        order = read_table(an / "order.csv")
        if "S [1]" in order:
            rec["S"] = float(_window(order, frac)["S [1]"].mean())
    return rec


def _point_observables(point, out: Path) -> dict:
    """A DEM point's observables; an ensemble: means over its realizations, and the error of
    ``w_s`` from their scatter."""
    runs = [rd for _, rd in point.dem_runs(out)]
    if point.realizations == 1 or not runs:
        return dem_observables(point.run_dir(out))
    recs = pd.DataFrame([dem_observables(rd) for rd in runs])
    rec = recs.mean(numeric_only=True).to_dict()
    for k in ("wall_s", "core_s"):
        rec[k] = float(recs[k].sum())
    # NaN unless every realization recorded its CPU time (a part would understate it)
    rec["cpu_s"] = float(recs["cpu_s"].sum(min_count=len(recs)))
    w = recs["w_s [d]"].dropna()
    if len(w) > 1:
        rec["w_s_err [d]"] = float(w.std(ddof=1) / np.sqrt(len(w)))
    rec["realizations"] = len(runs)
    rec.update(_pooled_observables(point.run_dir(out)))
    return rec


def _pooled_observables(ensemble_dir: Path) -> dict:
    """w_s of the pooled ensemble (:func:`analysis.pipelines.analyze.analyze_ensemble`: one
    profile of all realizations' grains, jackknife error) instead of the mean of the
    realizations' w_s; empty while the ensemble cannot be pooled (realizations missing or not
    analysed)."""
    try:
        if ensemble_analysis_is_current(ensemble_dir):  # pooled already: read, don't redo
            s = json.loads((Path(ensemble_dir) / "analysis" / "summary.json").read_text())
        else:
            s = analyze_ensemble(ensemble_dir)[0].summary()
    except (OSError, ValueError, KeyError, RunDirError):
        return {}
    d, st = float(s["params"]["d"]), s["stationary_zone"]
    return {"w_s [d]": st["w [m]"] / d, "w_s_err [d]": st["w_err [m]"] / d,
            "gamma_max": s["gamma_final"], "pooled": True}


def _band_observables(band_dir: Path) -> dict:
    s = _json(band_dir / "summary.json") or {}
    return {"w_s [lattice]": s.get("w_stationary_lattice", math.nan),
            "w_s_err [lattice]": s.get("w_stationary_err_lattice", math.nan),
            "band_wall_s": s.get("run_time_s", math.nan)}


def results_table(sweep, out) -> pd.DataFrame:
    """The results table of a sweep directory (see the module docstring for the columns).

    Parameters
    ----------
    sweep : analysis.sweep.spec.Sweep
        The sweep.
    out : path-like
        Its directory.

    Returns
    -------
    pandas.DataFrame
    """
    out = Path(out)
    keys = list(dict.fromkeys(k for p in sweep.points for k in p.overrides))
    rows = []
    for p in sweep.points:
        row = {"point": p.index, **{k: p.overrides.get(k) for k in keys}}
        rec = _json(out / "points" / f"{p.index}.json") or {}
        done = p.error is None and point_complete(p, out, sweep.options.analyze)
        row["status"] = "completed" if done else rec.get("status", "pending")
        row["message"] = "" if done else rec.get("message", p.error or "")
        rd, bd = p.run_dir(out), p.band_dir(out)
        if rd is not None:
            row["run_dir"] = str(rd.relative_to(out))
            row.update(_point_observables(p, out))
        if bd is not None:
            row["band_dir"] = str(bd.relative_to(out))
            row.update(_band_observables(bd))
        rows.append(row)
    return pd.DataFrame(rows)


def write_table(table: pd.DataFrame, out) -> dict[str, Path]:
    """``results.csv`` and, when pyarrow is importable (the ``distributed`` extra),
    ``results.parquet`` beside it.

    The parquet file holds the table as the CSV reads back (:func:`pandas.read_csv` of the
    text just written): the same rows, columns and dtypes whichever file a reader opens (a
    column of mixed override values, or of ``None`` for points without that key, is typed by
    the CSV's inference in both).

    Parameters
    ----------
    table : pandas.DataFrame
    out : path-like
        The sweep directory.

    Returns
    -------
    dict
        ``{"csv": path[, "parquet": path]}``.
    """
    out = Path(out)
    files = {"csv": out / "results.csv"}
    text = table.to_csv(index=False)
    atomic_write_text(files["csv"], text)
    if importlib.util.find_spec("pyarrow") is None:
        return files
    files["parquet"] = out / "results.parquet"
    tmp = out / f".results.parquet.{os.getpid()}.tmp"
    pd.read_csv(io.StringIO(text)).to_parquet(tmp, index=False)
    os.replace(tmp, files["parquet"])
    return files


def _run_dirs(rd: Path | None) -> list[Path]:
    """The run directories of a point: its own, or its ensemble's realizations."""
    if rd is None:
        return []
    return EnsembleDir(rd).run_dirs() if is_ensemble_dir(rd) else [rd]


def sweep_status(out) -> dict:
    """Points done / running / failed / pending of a sweep directory.

    ``running``: the point's run directory (or one of its ensemble's) is locked by a live
    runner (its OS file lock, ``dem_cases.runner``); ``failed``: its last outcome
    (``points/<i>.json``) failed and it is not complete; ``pending``: everything else not
    complete.

    Parameters
    ----------
    out : path-like
        A sweep directory (``sweep.json``).

    Returns
    -------
    dict
        ``{"counts": {state: n}, "points": [{"point", "state", "label", "message"}]}``.
    """
    out = Path(out)
    manifest = _json(out / "sweep.json")
    if manifest is None:
        raise FileNotFoundError(f"{out}: no sweep.json (not a sweep directory)")
    analyze = manifest.get("options", {}).get("analyze", True)
    points = []
    for p in manifest["points"]:
        rd = out / p["run_dir"] if p.get("run_dir") else None
        bd = out / p["band_dir"] if p.get("band_dir") else None
        rec = _json(out / "points" / f"{p['index']}.json") or {}
        runs = _run_dirs(rd)
        complete = (p.get("invalid") is None
                    and (rd is None or (bool(runs) and all(_dem_complete(r, analyze)
                                                           for r in runs)))
                    and (bd is None or (bd / "summary.json").is_file()))
        if complete:
            state = "done"
        elif any(runner_alive(r) for r in runs):
            state = "running"
        elif rec.get("status") == "failed" or p.get("invalid"):
            state = "failed"
        else:
            state = "pending"
        label = ", ".join(f"{k}={v!r}" for k, v in p["overrides"].items()) or "base"
        points.append({"point": p["index"], "state": state, "label": label,
                       "message": "" if complete else rec.get("message", p.get("invalid") or "")})
    counts = {s: sum(q["state"] == s for q in points) for s in STATES}
    return {"counts": counts, "points": points}
