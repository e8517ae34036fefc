"""The observables of one run that a regression baseline records.

:func:`run_observables` reads a completed :mod:`dem_cases` run directory — its ``run.json``,
its LIGGGHTS logs and its analysis (``RUN/analysis/``, written by
:func:`analysis.pipelines.analyze.analyze_run` when missing or stale) — and returns one number per
observable.  Lengths are in grain diameters ``d``.

============================  =====  =============================================================
observable                    unit   what
============================  =====  =============================================================
``n_grains``                  1      flowing grains at the end of the shear (thermo ngrain)
``lost_grains``               1      grains inserted minus grains left at the end
``settle_time``               s      time the settle took (the KE criterion was met)
``ke_settled``                J      kinetic energy per grain at the end of the settle
``ke_sheared``                J      mean kinetic energy per grain, 2nd half of the shear
``drive_force``               N      mean Σ f_x of the grains on the moving half-bottom, 2nd half
                                     of the shear (straight cells; ``drive_torque`` in N m for
                                     cylinders); runs whose inputs record it (thermo ``fdrive``)
``phi_bulk_settled``          1      packing fraction of the bulk (1 d from the bottom and from
                                     the nominal fill height) in the first frame
``phi_bulk_sheared``          1      the same in the last frame
``phi(z=Z)``                  1      packing fraction against height (last frame), bin centre
                                     ``Z`` d above the bottom, bins inside the fill height
``w(gamma=G)``, ``y0(...)``   d      surface zone width and centre at strain ``G``
                                     (interpolated in γ between frame pairs)
``gamma_final``               1      strain reached at the end of the shear
``w_s``, ``y0_s``             d      stationary zone width and centre
``S_final``, ``theta_av``     1, °   rods: nematic order and director angle, last frame
============================  =====  =============================================================

Which strains ``G`` are used is the baseline's choice (:func:`gamma_points`), so a check
interpolates the same strains as its baseline.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.io.tables import read_table
from analysis.pipelines.analyze import analyze_run
from dem_cases.liggghts.log import parse_log
from dem_cases.rundir import read_run_json

__all__ = ["OBSERVABLE_UNITS", "gamma_points", "observable_unit", "run_observables",
           "thermo_observables"]

#: units of the fixed observables (the generated ones: :func:`observable_unit`)
OBSERVABLE_UNITS = {
    "n_grains": "1", "lost_grains": "1", "settle_time": "s", "ke_settled": "J",
    "ke_sheared": "J", "drive_force": "N", "drive_torque": "N m", "phi_bulk_settled": "1",
    "phi_bulk_sheared": "1", "gamma_final": "1", "w_s": "d", "y0_s": "d", "S_final": "1",
    "theta_av": "deg",
}


def observable_unit(name: str) -> str:
    """The unit of an observable name (``w(gamma=0.2)`` -> ``d``)."""
    if name in OBSERVABLE_UNITS:
        return OBSERVABLE_UNITS[name]
    if name.startswith(("w(", "y0(")):
        return "d"
    if name.startswith("phi("):
        return "1"
    return "?"


def gamma_points(gamma_final: list[float], fractions=(0.25, 0.5, 0.75)) -> list[float]:
    """The strains at which w and y0 are recorded: fractions of the smallest final strain of
    the realizations, rounded to 0.01 (so that a check interpolates inside its range too)."""
    g = [x for x in gamma_final if x is not None and math.isfinite(x) and x > 0]
    if not g:
        return []
    return sorted({round(f * min(g), 2) for f in fractions if round(f * min(g), 2) > 0})


def _logs(run_dir: Path, meta: dict, stage: str) -> list[Path]:
    """The logs of a stage's attempts, in order; for a settle from the packing cache, the log
    stored with the cached packing."""
    st = (meta.get("stages") or {}).get(stage) or {}
    logs = [run_dir / a["log"] for a in st.get("attempts", []) if a.get("log")]
    logs = [p for p in logs if p.is_file()]
    if not logs and stage == "settle":
        src = (meta.get("packing_cache") or {}).get("source")
        if src and (Path(src).parent / "log.settle").is_file():
            logs = [Path(src).parent / "log.settle"]
    return logs


def _rows(logs: list[Path]) -> pd.DataFrame:
    """Every thermo row of these logs (later rows of a repeated step win)."""
    frames = []
    for p in logs:
        for b in parse_log(p).blocks:
            if b.rows:
                frames.append(pd.DataFrame(b.rows, columns=b.columns))
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    return df.drop_duplicates("Step", keep="last").sort_values("Step", kind="stable")


def thermo_observables(run_dir: str | Path) -> dict[str, float]:
    """Observables from the thermo output of the settle and shear logs (see the module)."""
    run_dir = Path(run_dir)
    meta = read_run_json(run_dir)
    out: dict[str, float] = {}
    settle = _rows(_logs(run_dir, meta, "settle"))
    shear = _rows(_logs(run_dir, meta, "shear"))
    if not settle.empty:
        # in seconds, not timesteps: a stiffer material (smaller timestep) is not a slower settle
        out["settle_time"] = float(settle["Step"].iloc[-1]) * float(meta["timestep"])
        out["ke_settled"] = float(settle["kegrain"].iloc[-1])
        inserted = float(settle["ngrain"].max())
    else:
        inserted = math.nan
    if not shear.empty:
        out["n_grains"] = float(shear["ngrain"].iloc[-1])
        if math.isfinite(inserted):
            out["lost_grains"] = inserted - out["n_grains"]
        disp = shear["disp"].to_numpy(float) if "disp" in shear else None
        late = (np.abs(disp) >= 0.5 * np.abs(disp).max()) if disp is not None \
            else np.arange(len(shear)) >= len(shear) // 2
        out["ke_sheared"] = float(shear["kegrain"].to_numpy(float)[late].mean())
        if "fdrive" in shear:
            name = "drive_torque" if (meta.get("geometry") or {}).get("kind") == "cylinder" \
                else "drive_force"
            out[name] = float(shear["fdrive"].to_numpy(float)[late].mean())
    return out


def _interp(g: np.ndarray, v: np.ndarray, at: float) -> float:
    ok = np.isfinite(g) & np.isfinite(v)
    if ok.sum() < 2 or not g[ok].min() <= at <= g[ok].max():
        return math.nan
    order = np.argsort(g[ok])
    return float(np.interp(at, g[ok][order], v[ok][order]))


def _phi_columns(df: pd.DataFrame) -> list[str]:
    return [c for c in df.columns if c.startswith("phi [1]")]


def analysis_observables(analysis_dir: str | Path, meta: dict,
                         gammas: list[float] | None) -> dict[str, float]:
    """Observables from a run's analysis directory (widths, density, order, summary)."""
    an = Path(analysis_dir)
    geo = meta.get("geometry") or {}
    d = float(geo.get("d") or meta.get("case_summary", {}).get("grain_diameter_m"))
    out: dict[str, float] = {}
    summary = json.loads((an / "summary.json").read_text())
    zone = summary.get("stationary_zone") or {}
    for key, name in (("w [m]", "w_s"), ("y0 [m]", "y0_s")):
        v = zone.get(key)
        out[name] = math.nan if v is None else float(v) / d
    out["gamma_final"] = float(summary.get("gamma_final", math.nan))
    widths = read_table(an / "widths.csv")
    if "surface: w" in widths:
        ok = widths["surface: ok"].astype(str).str.lower() == "true" \
            if "surface: ok" in widths else np.ones(len(widths), bool)
        g = widths["gamma [1]"].to_numpy(float)
        for gp in gammas or []:
            for col, name in (("surface: w", "w"), ("surface: y0", "y0")):
                v = np.where(ok, widths[col].to_numpy(float), np.nan)
                out[f"{name}(gamma={gp:.2f})"] = _interp(g, v, gp) / d
    height = an / "density_height.csv"
    if height.is_file():
        dh = read_table(height)
        cols = _phi_columns(dh)
        zb = float(geo.get("z_bottom", 0.0))
        fill = float(geo.get("fill_height", math.nan))
        z = (dh["z [m]"].to_numpy(float) - zb) / d
        h = fill / d
        bulk = (z >= 1.0) & (z <= h - 1.0)
        if cols and bulk.any():
            out["phi_bulk_settled"] = float(dh[cols[0]].to_numpy(float)[bulk].mean())
            out["phi_bulk_sheared"] = float(dh[cols[-1]].to_numpy(float)[bulk].mean())
        inside = (z > 0) & (z < h)
        for zi, v in zip(z[inside], dh[cols[-1]].to_numpy(float)[inside], strict=True):
            out[f"phi(z={zi:.2f}d)"] = float(v)
    order = an / "order.csv"
    if order.is_file():
        o = read_table(order)
        if len(o):
            out["S_final"] = float(o["S [1]"].iloc[-1])
            out["theta_av"] = float(o["theta_av [deg]"].iloc[-1])
    return out


def run_observables(run_dir: str | Path, gammas: list[float] | None = None,
                    analyse: bool = True) -> dict[str, float]:
    """Every observable of one completed run (see the module docstring).

    Parameters
    ----------
    run_dir : path-like
        A completed :mod:`dem_cases` run directory.
    gammas : list of float, optional
        Strains at which the surface w and y0 are interpolated (none when omitted).
    analyse : bool
        Analyse the run first when its analysis is missing or stale
        (:func:`analysis.pipelines.analyze.analyze_run`).

    Returns
    -------
    dict
        ``{name: value}``; NaN where a value could not be measured (a failed fit, a strain
        beyond the run's range).

    Raises
    ------
    FileNotFoundError
        No ``run.json``.
    ValueError
        The run has not completed.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "run.json").is_file():
        raise FileNotFoundError(f"{run_dir}: no run.json (not a dem_cases run directory)")
    meta = read_run_json(run_dir)
    if meta.get("status") != "completed":
        raise ValueError(f"{run_dir}: run status {meta.get('status')!r}, not completed: "
                         f"finish it with `splitbottom dem run {run_dir}`")
    if analyse:
        analyze_run(run_dir)
    out = thermo_observables(run_dir)
    out.update(analysis_observables(run_dir / "analysis", meta, gammas))
    return out
