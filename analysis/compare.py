"""A dem_cases run directory's analysis outputs (:func:`analyze_run`).

The comparison of a measured w(γ) with the calibrated band model (tables, plots, files) is in
:mod:`analysis.calibration.compare`.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["analyze_run"]


def analyze_run(run_dir, progress=None, force: bool = False) -> Path:
    """Write ``RUN_DIR/analysis/`` (widths.csv, summary.json, plots) unless it exists.

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory (``run.json``) whose run completed.
    progress : callable, optional
        Wraps the frame iterator (e.g. a tqdm factory ``frames -> iterable``).
    force : bool
        Recompute even when ``analysis/widths.csv`` exists.

    Returns
    -------
    pathlib.Path
        The analysis directory.
    """
    from analysis.cli.analyze import _find_inputs
    from analysis.io import read
    from analysis.observables.series import CellParams, ShearSeries
    from analysis.report import write_report

    run_dir = Path(run_dir)
    if not (run_dir / "run.json").exists():
        raise FileNotFoundError(f"{run_dir}: no run.json (not a dem_cases run directory)")
    out = run_dir / "analysis"
    if (out / "widths.csv").exists() and not force:
        return out
    dumps, meta, _ = _find_inputs(str(run_dir))
    params = CellParams.from_mapping(meta)
    series = ShearSeries(params).compute(read(dumps), progress=progress)
    write_report(series, out)
    return out
