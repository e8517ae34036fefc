"""The coarse-grained fields (``splitbottom fields``), the ParaView files (``splitbottom
export``) and the HTML report (``splitbottom report``) of a run, an ensemble or a calibration,
each into its own claimed directory."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from analysis.export import export as export_files
from analysis.fields import FieldOptions, check_run_fields, run_fields, write_fields
from analysis.fields.series_files import write_field_series
from analysis.fields.windows import check_field_series, field_series
from analysis.io.rundir import is_run_dir
from analysis.outputs import open_output, target_inputs
from analysis.pipelines.analyze import ensure_analysis
from analysis.report import write_html_report
from analysis.report.build import MAP_SPACING
from dem_cases.ensembledir import is_ensemble_dir

__all__ = ["export", "fields", "report"]


def fields(target, out, options: FieldOptions | None = None, *, stress: bool = True,
           overwrite: bool = False, arguments: Mapping | None = None,
           progress: Callable | None = None, windows=None):
    """Coarse-grain a run (or the completed realizations of an ensemble, pooled) and write
    the fields into ``out``; with ``windows``, also one average per γ window
    (:func:`analysis.fields.windows.field_series`, files of
    :func:`analysis.fields.series_files.write_field_series`).

    Parameters
    ----------
    target : path-like
        A run directory (``run.json``) or an ensemble directory (``ensemble.json``).
    out : path-like
        Output directory.
    options : FieldOptions, optional
        Kernel, width, grid and velocity source.
    stress : bool
        Also the contact stress and μ = τ/p (when the run has a contact dump).
    overwrite : bool
        Replace another command's or another target's results in ``out``.
    arguments : mapping, optional
        The command's arguments, recorded in ``out/manifest.json``.
    progress : callable, optional
        ``(done, total)`` over the samples.
    windows : None, "pairs", int or sequence of float
        The γ windows (:func:`analysis.fields.windows.gamma_windows`: ``"pairs"`` those of
        the w(γ) frame pairs, an int that many equal windows, or the edges); None: the time
        average only.  The target must be analysed (its frames' γ).

    Returns
    -------
    (RunFields, list of pathlib.Path)
        The fields (:func:`analysis.fields.run_fields`; with windows the series'
        :attr:`~analysis.fields.windows.FieldSeries.total`, the same average) and the files
        written.
    """
    options = options or FieldOptions()
    if windows is None:
        check_run_fields(target, options, stress)  # inputs, frames, grid: before the output
    else:
        check_field_series(target, options, windows, stress)  # and the windows
    with open_output(out, "fields", arguments or {"target": str(target),
                                                  "windows": windows},
                     target_inputs(target), overwrite=overwrite):
        if windows is None:
            rf = run_fields(target, options, stress=stress, progress=progress)
            return rf, write_fields(rf, out)
        series = field_series(target, options, windows, stress=stress, progress=progress)
        paths = write_fields(series.total, out) + write_field_series(series, out)
    return series.total, paths


def export(target, out, fmt: str = "vtp", *, every: int = 1, with_fields: bool = True,
           options: FieldOptions | None = None, overwrite: bool = False,
           arguments: Mapping | None = None, progress: Callable | None = None) -> list[Path]:
    """Write a run (or every realization of an ensemble) as ParaView files into ``out``
    (:func:`analysis.export.export`): frames as ``fmt`` (``"vtp"`` or ``"vtu"``) with a
    ``.pvd`` series, and (``with_fields``) the coarse-grained fields of ``options`` as
    ``fields.vtr``; ``progress(done, total)`` over the frames.  Returns the ``.pvd`` files."""
    if with_fields:
        check_run_fields(target, options)  # before the output is claimed
    with open_output(out, "export", arguments or {"target": str(target)},
                     target_inputs(target), overwrite=overwrite):
        return export_files(target, out, fmt=fmt, every=every, with_fields=with_fields,
                            field_options=options, progress=progress)


def report(target, out, options: FieldOptions | None = None, *, overwrite: bool = False,
           arguments: Mapping | None = None, progress: Callable | None = None) -> Path:
    """Write ``out/index.html`` for a run, an ensemble or a calibration directory
    (:func:`analysis.report.write_html_report`), a run or an ensemble analysed first when its
    analysis is missing or stale (``progress`` wraps that analysis's frame loop); returns the
    page's path."""
    if is_run_dir(target) or is_ensemble_dir(target):
        check_run_fields(target, options or FieldOptions(spacing=MAP_SPACING))
    ensure_analysis(target, progress=progress)  # a calibration directory needs none
    with open_output(out, "report", arguments or {"target": str(target)},
                     target_inputs(target), overwrite=overwrite):
        return Path(write_html_report(target, out, field_options=options))
