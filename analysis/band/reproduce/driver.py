"""The reproduce driver: every part for one refresh mode, or both, and the comparison table."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.band.reproduce.big import _part_big
from analysis.band.reproduce.cases import _Progress, _write
from analysis.band.reproduce.parts import _part_mr, _part_ratio, _part_same, _part_size
from analysis.band.reproduce.scales import PARTS, REFRESH_DIRS, SCALES, Report, Scale
from splitbase.files import atomic_write_text, json_clean
from splitbase.provenance import provenance


def _comparison(rep: Report) -> pd.DataFrame:
    n = rep.numbers

    def fmt(v, e=None):
        if v is None or (isinstance(v, float) and not np.isfinite(v)):
            return "n/a"
        return f"{v:.3g} ± {e:.2g}" if e is not None and np.isfinite(e) else f"{v:.3g}"

    rows = []
    if "alpha" in n:
        rows.append(("α (w_s ∝ H̃^α)", "0.6", fmt(n["alpha"], n["alpha_err"])))
        rows.append(("β (collapse of w/w_s vs γ/H̃^β)", "1.0",
                     fmt(n["beta_collapse"], n["beta_collapse_err"])))
        rows.append(("β (decay strain γ_c ∝ H̃^β)", "1.0", fmt(n["beta_c"], n["beta_c_err"])))
        rows.append(("β (γ_min ∝ H̃^β)", "1.0", fmt(n["beta_min"], n["beta_min_err"])))
        rows.append(("ν (decay event count n_c ∝ H̃^ν)", "—", fmt(n["nu_c"], n["nu_c_err"])))
    if "<mu_eff> in zone" in n:
        rows.append(("⟨μ_eff⟩ in zone", "0.83", fmt(n["<mu_eff> in zone"])))
        rows.append(("std μ_eff in zone", "0.058", fmt(n["std mu_eff in zone"])))
    if "same: any minimum" in n:
        rows.append(("minimum when P_p = P_r", "no",
                     f"{'yes' if n['same: any minimum'] else 'no'} "
                     f"(min w/w_s = {n['same: r_min (deepest, P_p=P_r)']:.3f})"))
    for key in [k for k in n if k.startswith("same: w_s")]:
        rows.append((key.replace("same: ", "stationary width ratio "), "1 (same width)",
                     fmt(n[key])))
    for key in [k for k in n if k.startswith("mr: depth")]:
        rows.append((key.replace("mr: ", "P_p=G(0.8,0.7) series: "),
                     "0 at m_r=0.8, growing as m_r falls", fmt(n[key])))
    for key in [k for k in n if k.startswith("ratio: rms")]:
        rows.append((key.replace("ratio: ", "σ_r/m_r collapse: "), "collapse", fmt(n[key])))
    if "<mu_eff> refreshed zone sites" in n:
        rows.append(("⟨μ_eff⟩, std of refreshed zone sites", "0.83, 0.058",
                     f"{n['<mu_eff> refreshed zone sites']:.3g}, "
                     f"{n['std mu_eff refreshed zone sites']:.3g}"))
    if "std over realizations of zone-mean mu_eff" in n:
        rows.append(("std over realizations of the zone mean μ_eff", "(0.058?)",
                     fmt(n["std over realizations of zone-mean mu_eff"])))
    for key in [k for k in n if k.startswith("bulk: rms")]:
        rows.append((key.replace("bulk: rms(w/w_top − quarter circle)",
                                 "bulk w/w_top vs quarter circle, rms"),
                     "quarter circle", fmt(n[key])))
    return pd.DataFrame(rows, columns=["quantity", "paper", "this model"])


def _total_events(sc: Scale, parts) -> int:
    """Events (realizations × events) of all runs of the given parts."""
    total = 0
    if "size" in parts:
        total += sum(sc.R // sc.K * sc.K * sc.T(H) for H in sc.sizes)
    if "same" in parts:
        total += sum(sc.R // sc.K * sc.K * sc.T(H) for H in sc.same_sizes)
    if "ratio" in parts:
        total += 2 * len(sc.ratio_mr) * sc.R // sc.K * sc.K * sc.T(sc.H_cases)
    if "mr" in parts:
        total += len(sc.mr_series) * sc.R // sc.K * sc.K * sc.T(sc.H_cases)
    if {"snapshots", "mu", "bulk"} & set(parts):
        total += sc.R_big * sc.T_big
    return total


def _shifted(progress, offset: int, total: int):
    """``progress`` of one mode as part of the count over all modes (None stays None)."""
    if progress is None or progress is False:
        return None
    if not callable(progress):
        raise TypeError(f"progress must be a callable progress(done, total) or None, "
                        f"got {progress!r}")

    def cb(done: int, _total: int) -> None:
        progress(offset + int(done), total)

    return cb


def reproduce_one(outdir: str | Path, quick: bool = False, seed: int = 0,
                  progress: Callable[[int, int], None] | None = None,
                  only: list[str] | None = None, scale: Scale | None = None) -> Report:
    """Run the paper's model cases for one refresh mode and write PNG + CSV per part.

    Parameters
    ----------
    outdir : path
        Output directory (created).
    quick : bool
        Small H̃, R, T (:data:`QUICK_NEIGHBOURS`), a smoke run of every code path.
    seed : int
        Base seed; every case derives its own.
    progress : callable, optional
        Called as ``progress(done, total)`` with the events (realizations × events) done so
        far over all runs of this call and their total; None reports nothing.
    only : list of str, optional
        Subset of :data:`PARTS`.
    scale : Scale, optional
        Run sizes and refresh mode (default: the model's default refresh ``path+neighbours``,
        :data:`FULL_NEIGHBOURS`, or :data:`QUICK_NEIGHBOURS` when ``quick``).

    Returns
    -------
    Report
    """
    parts = list(PARTS) if not only else list(only)
    bad = set(parts) - set(PARTS)
    if bad:
        raise ValueError(f"unknown part(s) {sorted(bad)}; known: {', '.join(PARTS)}")
    sc = scale or SCALES[("path+neighbours", quick)]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(out, quick, sc.refresh)
    total = _total_events(sc, parts)
    prog = _Progress(total, progress)
    t0 = time.perf_counter()
    try:
        size_cases = _part_size(sc, seed, prog, out, rep) if "size" in parts else None
        if "same" in parts:
            _part_same(sc, seed, prog, out, rep, size_cases)
        if "ratio" in parts:
            _part_ratio(sc, seed, prog, out, rep)
        if "mr" in parts:
            _part_mr(sc, seed, prog, out, rep)
        big = [p for p in ("snapshots", "mu", "bulk") if p in parts]
        if big:
            _part_big(sc, seed, prog, out, rep, big, size_cases)
    finally:
        prog.close()
    rep.run_time_s = time.perf_counter() - t0
    rep.numbers["run time (s)"] = rep.run_time_s
    comp = _comparison(rep)
    _write(rep, out, "comparison", comp)
    # json_clean turns NaN into None; json.dumps as before (ASCII escapes, no final newline)
    summary = json_clean({"quick": quick, "seed": seed, "scale": sc.__dict__,
                          "numbers": rep.numbers, "provenance": provenance()})
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=str))
    rep.files.append(out / "summary.json")
    return rep


def reproduce(outdir: str | Path, quick: bool = False, seed: int = 0,
              progress: Callable[[int, int], None] | None = None,
              only: list[str] | None = None, refresh: str = "both") -> Report:
    """The paper's model results for one or both refresh modes.

    Each mode writes its parts into ``outdir/refresh_path`` or ``outdir/refresh_neighbours``
    (see :func:`reproduce_one`); ``outdir/comparison.csv`` puts the paper's values next to
    each mode's.

    Parameters
    ----------
    refresh : {"both", "path", "path+neighbours"}
        Which refresh modes to run (the model default ``path+neighbours`` refreshes the path's
        sites and their 8 neighbours; ``path`` only the path's sites).
    outdir, quick, seed, only
        As for :func:`reproduce_one`.
    progress : callable, optional
        ``progress(done, total)``, counted over all modes together.

    Returns
    -------
    Report
        Numbers prefixed by the mode, the merged comparison table and all files.
    """
    modes = ["path", "path+neighbours"] if refresh == "both" else [refresh]
    if any(m not in REFRESH_DIRS for m in modes):
        raise ValueError(f"refresh must be 'both', 'path' or 'path+neighbours', got {refresh!r}")
    if only and set(only) - set(PARTS):
        raise ValueError(f"unknown part(s) {sorted(set(only) - set(PARTS))}; "
                         f"known: {', '.join(PARTS)}")
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(out, quick, refresh)
    t0 = time.perf_counter()
    comp = None
    parts = list(PARTS) if not only else list(only)
    totals = [_total_events(SCALES[(m, quick)], parts) for m in modes]
    for i, m in enumerate(modes):
        sub = reproduce_one(out / REFRESH_DIRS[m], quick=quick, seed=seed,
                            progress=_shifted(progress, sum(totals[:i]), sum(totals)),
                            only=only, scale=SCALES[(m, quick)])
        rep.files += sub.files
        rep.numbers.update({f"[{m}] {k}": v for k, v in sub.numbers.items()})
        c = sub.tables["comparison"].rename(columns={"this model": f"refresh = {m}"})
        comp = c if comp is None else comp.merge(c, on=["quantity", "paper"], how="outer",
                                                 sort=False)
    rep.run_time_s = time.perf_counter() - t0
    rep.numbers["total run time (s)"] = rep.run_time_s
    _write(rep, out, "comparison", comp.fillna("—"))
    return rep
