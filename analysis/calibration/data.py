"""The measured curve: reading (:func:`load_curve`) and checking (:func:`validate_curve`) w(γ).

A curve comes from a CSV (``gamma, w[, w_err]``, w in grain diameters), from a ``splitbottom
analyze`` output directory (``widths.csv`` + ``summary.json``), from a run directory
(``run.json``, read by :mod:`analysis.io.rundir`) whose ``analysis/`` holds those files, or
from an ensemble directory (``ensemble.json``) whose ``analysis/`` holds the pooled curve
(:mod:`analysis.ensemble`; ``w_err`` from the jackknife over realizations; the
per-realization curves: :func:`analysis.ensemble.ensemble_curves`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.io.rundir import flatten_run_json, is_run_dir, read_run_json
from analysis.io.tables import read_table
from dem_cases.ensemble import is_ensemble_dir

__all__ = ["MIN_POINTS", "MIN_WIDTH_D", "load_curve", "validate_curve"]

#: Fewest (γ, w) points a curve may have.
MIN_POINTS = 4


#: the smallest median width [d] a measured curve may have (below: a unit mix-up, w in m)
MIN_WIDTH_D = 0.05


def validate_curve(df: pd.DataFrame, source: str = "curve") -> pd.DataFrame:
    """Check a measured w(γ) table and return it cleaned and sorted by γ.

    Parameters
    ----------
    df : pandas.DataFrame
        Columns ``gamma`` (strain, >= 0), ``w`` (width in grain diameters, > 0) and optionally
        ``w_err`` (> 0; an ensemble's jackknife error of w) and ``gamma_err`` (>= 0).
    source : str
        Name used in error messages.

    Returns
    -------
    pandas.DataFrame
        Columns ``gamma``, ``w``, ``w_err`` (NaN when not given) and ``gamma_err`` (0 when not
        given), sorted by ``gamma``.

    Raises
    ------
    ValueError
        A column is missing, holds non-finite or out-of-range values, or fewer than
        :data:`MIN_POINTS` points remain.
    """
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{source}: expected a table (DataFrame) with columns gamma, w")
    for col in ("gamma", "w"):
        if col not in df.columns:
            raise ValueError(f"{source}: column {col!r} is missing (have {list(df.columns)}); "
                             f"need gamma [1] and w [d], optional w_err [d]")
    out = pd.DataFrame({"gamma": pd.to_numeric(df["gamma"], errors="coerce"),
                        "w": pd.to_numeric(df["w"], errors="coerce")})
    out["w_err"] = pd.to_numeric(df["w_err"], errors="coerce") if "w_err" in df else np.nan
    out["gamma_err"] = pd.to_numeric(df["gamma_err"], errors="coerce") if "gamma_err" in df \
        else 0.0
    for col in ("gamma", "w") + tuple(c for c in ("w_err", "gamma_err") if c in df):
        bad = ~np.isfinite(out[col].to_numpy(float))
        if bad.any():
            raise ValueError(f"{source}: column {col!r} has {int(bad.sum())} non-finite "
                             f"value(s) (first at row {int(np.argmax(bad))}); allowed finite "
                             f"numbers")
    if (out["gamma"] < 0).any():
        raise ValueError(f"{source}: column 'gamma' has negative values; allowed >= 0")
    if (out["w"] <= 0).any():
        raise ValueError(f"{source}: column 'w' has values <= 0; allowed > 0 (grain diameters)")
    w_med = float(out["w"].median())
    if w_med < MIN_WIDTH_D:
        raise ValueError(
            f"{source}: column 'w' has median {w_med:.3g}, but widths are in grain diameters "
            f"and a zone narrower than {MIN_WIDTH_D} d is no shear zone: these look like "
            f"metres (or millimetres) — divide w (and w_err) by the grain diameter d")
    if "w_err" in df and (out["w_err"] <= 0).any():
        raise ValueError(f"{source}: column 'w_err' has values <= 0; allowed > 0")
    if (out["gamma_err"] < 0).any():
        raise ValueError(f"{source}: column 'gamma_err' has values < 0; allowed >= 0")
    if len(out) < MIN_POINTS:
        raise ValueError(f"{source}: {len(out)} point(s); need at least {MIN_POINTS} (gamma, w) "
                         f"points")
    if out["gamma"].nunique() < 2:
        raise ValueError(f"{source}: column 'gamma' spans no range; need distinct strains")
    return out.sort_values("gamma", kind="stable").reset_index(drop=True)


def load_curve(path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a w(γ) curve from a CSV, an ``splitbottom analyze`` directory or a DEM run directory.

    Parameters
    ----------
    path : str or pathlib.Path
        A CSV with ``gamma, w[, w_err]`` (w in d); or a directory with ``widths.csv`` and
        ``summary.json`` (``splitbottom analyze`` output); or a dem_cases run directory
        (``run.json``) whose ``analysis/`` subdirectory holds those files (run
        :func:`analysis.pipelines.analyze.analyze_run` first if it does not); or an ensemble
        directory (``ensemble.json``) analysed by
        :func:`analysis.pipelines.analyze.analyze_ensemble`.

    Returns
    -------
    (pandas.DataFrame, dict)
        The validated curve and metadata: ``source``, and when known ``height_d`` (filling
        height in d), ``w_stationary_d`` (stationary width in d), ``d_m``, ``run_dir``,
        ``geometry`` and (cylinder run directories) ``split_radius_d``; for an ensemble also
        ``ensemble_dir``, ``n_realizations`` and ``realization_analysis_dirs``.
    """
    p = Path(path)
    meta: dict[str, Any] = {"source": str(p)}
    if p.is_file():
        try:
            df = read_table(p, comment="#")
        except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
            raise ValueError(f"{p}: not a readable CSV ({exc})") from exc
        return validate_curve(df, str(p)), meta
    if not p.is_dir():
        raise FileNotFoundError(f"{p}: no such file or directory")
    if is_ensemble_dir(p) or (p.name == "analysis" and is_ensemble_dir(p.parent)):
        return _ensemble_curve(p if is_ensemble_dir(p) else p.parent, meta)
    an = p
    run_dir = p if is_run_dir(p) else (
        p.parent if is_run_dir(p.parent) and (p / "widths.csv").exists() else None)
    if run_dir is not None:  # a run directory, or the analysis/ directory inside one
        meta["run_dir"] = str(run_dir)
        meta.update(_run_meta(read_run_json(run_dir)))
        an = p / "analysis" if run_dir == p else p
        if not (an / "widths.csv").exists():
            raise FileNotFoundError(f"{p}: no analysis/widths.csv; run `splitbottom analyze "
                                    f"{p}` first")
    if not (an / "widths.csv").exists():
        raise FileNotFoundError(f"{an}: no widths.csv (not a `splitbottom analyze` directory, "
                                f"not a run directory with run.json)")
    df = _analysis_curve(an, meta)
    return validate_curve(df, f"{an}/widths.csv"), meta


def _ensemble_curve(ens: Path, meta: dict[str, Any]) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The pooled curve of an analysed ensemble directory (errors: jackknife over
    realizations); ``meta`` gains ``ensemble_dir``, ``n_realizations`` and
    ``realization_analysis_dirs`` (each realization's ``analysis/``)."""
    an = ens / "analysis"
    if not (an / "widths.csv").exists():
        raise FileNotFoundError(f"{ens}: no analysis/widths.csv; run `splitbottom analyze "
                                f"{ens}` first")
    summary = json.loads((an / "summary.json").read_text())
    reals = read_table(an / "realizations.csv")
    dirs = [ens / a for a in reals["analysis_dir"]]  # relative to the ensemble directory
    if is_run_dir(dirs[0].parent):
        meta.update(_run_meta(read_run_json(dirs[0].parent)))
    meta.update(ensemble_dir=str(ens), n_realizations=int(summary["n_realizations"]),
                realization_analysis_dirs=[str(a) for a in dirs])
    df = _analysis_curve(an, meta)
    return validate_curve(df, f"{an}/widths.csv"), meta


def _run_meta(run: dict) -> dict[str, Any]:
    """``height_d``, ``geometry`` and ``split_radius_d`` of a run.json, when it gives them."""
    flat = flatten_run_json(run)
    d = flat.get("d")
    meta: dict[str, Any] = {}
    if flat.get("fill_height") and d:
        meta["height_d"] = float(flat["fill_height"]) / float(d)
    if flat.get("geometry"):
        meta["geometry"] = str(flat["geometry"])
    if flat.get("split_radius") and d:
        meta["split_radius_d"] = float(flat["split_radius"]) / float(d)
    shape = (run.get("case_summary") or {}).get("shape")
    if shape:
        meta["grain_shape"] = str(shape)
    return meta


def _analysis_curve(an: Path, meta: dict[str, Any]) -> pd.DataFrame:
    """The surface w(γ) in d of an analyze directory; adds ``d_m``, ``geometry``,
    ``w_stationary_d`` and ``analysis_dir`` to ``meta``."""
    widths = read_table(an / "widths.csv")
    summary = json.loads((an / "summary.json").read_text()) if (an / "summary.json").exists() \
        else {}
    d = summary.get("params", {}).get("d")
    if not d:
        raise ValueError(f"{an}/summary.json: params.d (grain diameter) is missing")
    meta["d_m"] = float(d)
    meta.setdefault("geometry", summary.get("params", {}).get("geometry", "straight"))
    for col in ("gamma [1]", "surface: w"):
        if col not in widths.columns:
            raise ValueError(f"{an}/widths.csv: column {col!r} is missing")
    wd = widths[widths["surface: ok"].astype(bool)] if "surface: ok" in widths else widths
    df = pd.DataFrame({"gamma": wd["gamma [1]"], "w": wd["surface: w"] / d})
    if "surface: w_err" in wd:
        df["w_err"] = wd["surface: w_err"] / d
    ws = summary.get("stationary_zone", {}).get("w [m]")
    if ws:
        meta["w_stationary_d"] = float(ws) / float(d)
    meta["analysis_dir"] = str(an)
    return df
