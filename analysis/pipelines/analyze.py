"""Analyse dumps, a run or an ensemble; load the w(γ) a calibration fits.

:func:`analyze` is ``splitbottom analyze``: a dump, a dump pattern or a run directory
(:func:`analyze_dumps`) or an ensemble directory (:func:`analyze_ensemble`).
:func:`analyze_run` is the default analysis of a run directory, reused while it is current
(what the ensemble analysis, the calibration, the sweep tasks and the regression checks run).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from analysis.calibration import load_curve
from analysis.ensemble.pool import EnsembleProfiles, read_realization
from analysis.ensemble.results import EnsembleAnalysis, write_ensemble_results
from analysis.ensemble.target import ensemble_target
from analysis.io import read
from analysis.io.rundir import branch_inputs, find_inputs, is_surface_dump_name
from analysis.observables.cell import CellParams
from analysis.observables.series import NonFiniteFrameWarning, ShearSeries
from analysis.outputs import (
    analysis_inputs,
    analysis_is_current,
    ensemble_state,
    open_output,
    run_state,
    target_inputs,
)
from analysis.pipelines.status import needs_analysis, partial_run_note, run_status
from analysis.results import write_run_results
from analysis.runs import kind_of, record_quietly, runs_root_of
from dem_cases.ensemble import EnsembleDir, is_ensemble_dir
from splitbase.provenance import describe_input

__all__ = ["LOCAL_KEYS", "RunAnalysis", "analyze", "analyze_dumps", "analyze_ensemble",
           "branch_analysis_dir",
           "analyze_realizations", "analyze_run", "calibration_target", "ensure_analysis",
           "load_target"]

#: keys of ``local_names`` (arguments of :func:`analysis.observables.axes_from_local_frame`)
LOCAL_KEYS = {"ex", "ey", "ez", "inertia", "body_id", "xcm"}


def branch_analysis_dir(run_dir, branch: str = "forward") -> Path:
    """A run's own analysis directory of a branch: ``RUN/analysis`` (forward) or
    ``RUN/analysis-reverse``."""
    return Path(run_dir) / ("analysis" if branch == "forward" else f"analysis-{branch}")


def _branch_options(run_dir, branch: str) -> tuple[str, CellParams, dict]:
    """(dumps, parameters, analysis options) of a run's branch.  The forward options are the
    run's defaults (what :func:`analysis.outputs.ensemble_state` records); the reversed
    branch's differ (drive sign, start) and name the branch."""
    dumps, meta = branch_inputs(run_dir, branch)
    params = CellParams.from_mapping(meta)
    options = params.as_dict() | ({} if branch == "forward" else {"branch": branch})
    return dumps, params, options


def analyze_run(run_dir, progress=None, force: bool = False, *, branch: str = "forward",
                out=None) -> Path:
    """Write ``RUN_DIR/analysis/`` (widths.csv, summary.json, plots, manifest.json) unless it
    is current.

    The analysis is reused only when its ``manifest.json`` says it was completed from the
    run's present frames, case hash and (default) analysis options
    (:func:`analysis.outputs.analysis_is_current`); an analysis of an interrupted run that was
    resumed since, of a run started afresh, or without a manifest is recomputed, its old files
    removed first.

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory (``run.json``).
    progress : callable, optional
        Wraps the frame iterator (``frames -> iterable``, e.g. a progress bar).
    force : bool
        Recompute even when the analysis is current.
    branch : {"forward", "reverse"}
        The forward shear, or the branch after the reversal (γ from the reversal:
        :func:`analysis.io.rundir.branch_inputs`), written to ``RUN/analysis-reverse``.
    out : path-like, optional
        Write elsewhere than the run's own directory (:func:`branch_analysis_dir`); e.g. for
        a run directory that must stay untouched.

    Returns
    -------
    pathlib.Path
        The analysis directory.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "run.json").exists():
        raise FileNotFoundError(f"{run_dir}: no run.json (not a dem_cases run directory)")
    own = out is None
    out = branch_analysis_dir(run_dir, branch) if own else Path(out)
    dumps, params, options = _branch_options(run_dir, branch)
    if not force and analysis_is_current(run_dir, options, out):
        return out
    args = {"target": str(run_dir)} | ({} if branch == "forward" else {"branch": branch})
    manifest = open_output(out, "analyze", args,
                           [describe_input(run_dir, "target")], overwrite=own,
                           extra={"run_state": run_state(run_dir, options)})
    with manifest:
        series = ShearSeries(params).compute(read(dumps), progress=progress)
        write_run_results(series, out, run=run_status(run_dir))
    return out


@dataclass
class RunAnalysis:
    """What :func:`analyze_dumps` computed and wrote.

    Attributes
    ----------
    series : ShearSeries
        The computed observables.
    trajectory : Trajectory
        The dumps read.
    n_frames : int
        Frames analysed (after ``every``).
    params : CellParams
        The run parameters used.
    out : pathlib.Path
        The output directory.
    files : list of pathlib.Path
        The files written.
    skipped : list of str
        One message per frame skipped for non-finite values (``skip_nonfinite``).
    partial : str or None
        :func:`~analysis.pipelines.status.partial_run_note` of the target.
    """

    series: ShearSeries
    trajectory: object
    n_frames: int
    params: CellParams
    out: Path
    files: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    partial: str | None = None


def analyze_dumps(target, out=None, *, cell: Mapping | None = None, format: str | None = None,
                  periodic: tuple[bool, bool, bool] | None = None, local=None,
                  local_names: Mapping[str, str] | None = None, skip_nonfinite: bool = False,
                  overwrite: bool = False, arguments: Mapping | None = None,
                  progress: Callable | None = None) -> RunAnalysis:
    """Analyse a dump, a dump pattern or a run directory into ``out``.

    Parameters
    ----------
    target : str or path-like
        A dump file, a glob pattern of dump files or a run directory.  Dumps named as the
        surface dumps are (:func:`~analysis.io.rundir.is_surface_dump_name`, e.g.
        ``shear_surface.*.txt``), like a run whose run.json records only a surface dump, give
        no packing fraction (``complete_dump = False``) unless ``cell`` says otherwise.
    out : path-like, optional
        Output directory (default ``<run dir or the dumps' dir>/analysis``).
    cell : mapping, optional
        Run parameters and analysis choices that override run.json's
        (keywords of :meth:`~analysis.observables.cell.CellParams.from_mapping`; None values
        are ignored).
    format : str, optional
        Dump format (default: detected).
    periodic : (bool, bool, bool), optional
        Override the periodicity read from the dumps.
    local : str, optional
        A ``dump local`` of the multisphere bodies (rod axes and moments).
    local_names : mapping, optional
        Its column names (keys :data:`LOCAL_KEYS`).
    skip_nonfinite : bool
        Skip frames with non-finite values (listed in :attr:`RunAnalysis.skipped`) instead
        of refusing the dump.
    overwrite : bool
        Replace another command's or another input's results in ``out``.
    arguments : mapping, optional
        The command's arguments, recorded in ``out/manifest.json``.
    progress : callable, optional
        ``progress(frames, total=None)`` wraps the frame iterator (e.g.
        :meth:`analysis.cli._progress.Counter.wrap`).

    Returns
    -------
    RunAnalysis
    """
    if local_names and not set(local_names) <= LOCAL_KEYS:
        raise ValueError(f"local_names: keys must be among {sorted(LOCAL_KEYS)}, got "
                         f"{sorted(local_names)}")
    dumps, meta, default_out = find_inputs(target)
    params = CellParams.from_mapping(meta, **{k: v for k, v in (cell or {}).items()
                                              if v is not None})
    if cell and "types" in cell and cell["types"] is None:
        params = params.model_copy(update={"types": None})
    if not Path(target).is_dir() and (cell or {}).get("complete_dump") is None \
            and is_surface_dump_name(dumps):  # a surface dump given by name: no φ from it
        params = params.model_copy(update={"complete_dump": False})
    traj = read(dumps, format=format, periodic=periodic)
    # the default output of a run directory is the run's own: its old analysis is replaced
    own = out is None and (default_out.parent / "run.json").is_file()
    out = Path(out) if out is not None else default_out
    n = len(traj[:: params.every]) if params.every > 1 else len(traj)
    local_frames = read(local, format="local") if local else None
    inputs, extra = analysis_inputs(target, params.as_dict(), local)
    manifest = open_output(out, "analyze", arguments or {"target": str(target)}, inputs,
                           extra=extra, overwrite=overwrite or own)
    with manifest, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonFiniteFrameWarning)
        series = ShearSeries(params).compute(
            traj, progress=None if progress is None else (lambda fr: progress(fr, n)),
            local=local_frames, local_names=local_names, skip_nonfinite=skip_nonfinite)
        files = write_run_results(series, out, run=run_status(target))
    skipped = []
    for w in caught:
        if issubclass(w.category, NonFiniteFrameWarning):
            skipped.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return RunAnalysis(series, traj, n, params, out, files, skipped, partial_run_note(target))


def analyze_ensemble(ensemble_dir, out=None, *, progress: Callable[[int, int], None] | None
                     = None, frames=None, force: bool = False, n_subsets: int = 4,
                     seed: int = 0, overwrite: bool = False,
                     arguments: dict | None = None, branch: str = "forward",
                     realization_root=None) -> tuple[EnsembleAnalysis, Path]:
    """Analyse every completed realization, pool them and write the ensemble's report.

    Parameters
    ----------
    ensemble_dir : path-like
        An ensemble directory (``ensemble.json``, :mod:`dem_cases.ensemble`).
    out : path-like, optional
        Output directory (default ``ENSEMBLE/analysis``).
    progress : callable, optional
        ``(done, total)`` over the realizations analysed.
    frames : callable, optional
        Frame-iterator wrapper passed to :func:`analyze_run`.
    force : bool
        Re-analyse realizations that already have ``analysis/widths.csv``.
    n_subsets, seed : int
        Random subsets per size of the error-against-N table, and their seed.
    overwrite : bool
        Replace another command's results in ``out`` (``ENSEMBLE/analysis`` is the
        ensemble's own and always replaced).
    arguments : dict, optional
        The command's arguments, recorded in ``out/manifest.json``.
    branch : {"forward", "reverse"}
        ``reverse``: the branch after the reversal of the drive, γ counted from the reversal
        (each realization's ``RUN/analysis-reverse``, :func:`analyze_run`), pooled into
        ``ENSEMBLE/analysis-reverse`` by default; its stationary zone is the pooled one of the
        last third of the reversed pairs (the forward rule).
    realization_root : path-like, optional
        Leave the realizations' directories untouched: a realization whose own analysis is
        not current is analysed into ``realization_root/<run dir name>`` (reused there while
        current).

    Returns
    -------
    (EnsembleAnalysis, pathlib.Path)
        The analysis and the output directory.

    Raises
    ------
    ValueError
        No completed realization, disagreeing realizations, or no pooled stationary zone.
    """
    ed = EnsembleDir(ensemble_dir)
    recs = ed.records()
    done = [r for r in recs if r["status"] == "completed"]
    excluded = [{"index": r["index"], "status": r["status"], "reason": r.get("reason")}
                for r in recs if r["status"] != "completed"]
    if not done:
        raise ValueError(f"{ed.path}: no completed realization to analyse (run `splitbottom "
                         f"dem run {ed.path}`)")
    tables = []
    for i, r in enumerate(done):
        run = ed.path / r["run_dir"]
        an = _realization_analysis(run, branch, realization_root, frames, force)
        tables.append(read_realization(an))
        if progress is not None:
            progress(i + 1, len(done))
    result = EnsembleAnalysis.compute(EnsembleProfiles.from_tables(tables), excluded,
                                      n_subsets=n_subsets, seed=seed)
    result.base = ed.path
    own = out is None
    out = Path(out) if out is not None else branch_analysis_dir(ed.path, branch)
    manifest = open_output(out, "analyze", arguments or {"target": str(ed.path)},
                           [describe_input(ed.path, "target")], overwrite=overwrite or own,
                           extra={"realizations": ensemble_state(ed.path)})
    with manifest:
        write_ensemble_results(result, out)
    return result, out


def _realization_analysis(run: Path, branch: str, root, frames, force: bool) -> Path:
    """The analysis of one realization's branch: its own (``analyze_run``), or, with
    ``root``, its own when current and else one under ``root``."""
    if root is None:
        return analyze_run(run, progress=frames, force=force, branch=branch)
    _, _, opts = _branch_options(run, branch)
    own = branch_analysis_dir(run, branch)
    if not force and analysis_is_current(run, opts, own):
        return own
    return analyze_run(run, progress=frames, force=force, branch=branch,
                       out=Path(root) / run.name)


def analyze_realizations(targets, out=None, *, cell: Mapping | None = None,
                         n_subsets: int = 4, seed: int = 0, overwrite: bool = False,
                         arguments: Mapping | None = None, progress: Callable | None = None,
                         realizations: Callable[[int, int], None] | None = None,
                         **dumps) -> tuple[EnsembleAnalysis, Path]:
    """Pool dumps from anywhere as realizations of one case (``splitbottom analyze DUMP1
    DUMP2 ... --ensemble``).

    Each target is one realization — a dump file, a glob pattern of its frames or a run
    directory — analysed exactly as ``analyze TARGET`` with the same run parameters and
    analysis options (``cell``, ``dumps``) into ``OUT/realizations/rNN/``; the analyses are
    then pooled as an ensemble's (:class:`~analysis.ensemble.results.EnsembleAnalysis`).

    Parameters
    ----------
    targets : sequence of str or path-like
        Two or more realizations.
    out : path-like, optional
        Output directory (default ``./analysis-ensemble`` under the working directory).
    cell, dumps
        As in :func:`analyze_dumps`, applied to every realization.
    n_subsets, seed : int
        The error-against-N table's random subsets per size, and their seed.
    overwrite, arguments
        As in :func:`analyze_dumps`.
    progress : callable, optional
        Frame-iterator wrapper ``(frames, total=None) -> iterable``.
    realizations : callable, optional
        ``(done, total)`` over the realizations.

    Returns
    -------
    (EnsembleAnalysis, pathlib.Path)

    Raises
    ------
    ValueError
        Fewer than two targets, an ensemble directory among them, or realizations that do
        not pool (other bins, drives or dump schedules).
    """
    targets = [str(t) for t in targets]
    if len(targets) < 2:
        raise ValueError(f"--ensemble pools two or more realizations (dumps, dump patterns or "
                         f"run directories), got {len(targets)}")
    ensembles = [t for t in targets if is_ensemble_dir(t)]
    if ensembles:
        raise ValueError(f"{ensembles[0]} is an ensemble directory: analyse it on its own "
                         f"(`splitbottom analyze {ensembles[0]}`), not as one realization")
    given = {k: v for k, v in (cell or {}).items() if v is not None}
    for i, t in enumerate(targets):  # inputs, parameters and frames, before anything is written
        dumps_of, meta, _ = find_inputs(t)
        try:
            CellParams.from_mapping(meta, **given)
        except ValueError as exc:
            raise ValueError(f"realization {i} ({t}): {exc}") from exc
        n = len(read(dumps_of, format=dumps.get("format"), periodic=dumps.get("periodic")))
        if n < 2:
            raise ValueError(f"realization {i} ({t}): {n} frame; a realization needs frame "
                             f"pairs (each argument of --ensemble is one realization: quote a "
                             f"glob pattern of one run's frame files)")
    inputs = [rec for i, t in enumerate(targets) for rec in target_inputs(t, f"realization {i}")]
    out = Path(out) if out is not None else Path.cwd() / "analysis-ensemble"
    manifest = open_output(out, "analyze --ensemble", arguments or {"targets": targets},
                           inputs, overwrite=overwrite, extra={"options": dict(cell or {})})
    with manifest:
        tables = []
        for i, t in enumerate(targets):
            sub = out / "realizations" / f"r{i:02d}"
            res = analyze_dumps(t, sub, cell=cell, overwrite=True, progress=progress,
                                arguments={"target": t, "realization": i}, **dumps)
            tables.append(read_realization(res.out))
            if realizations is not None:
                realizations(i + 1, len(targets))
        result = EnsembleAnalysis.compute(EnsembleProfiles.from_tables(tables), [],
                                          n_subsets=n_subsets, seed=seed)
        result.base = out
        write_ensemble_results(result, out)
    return result, out


def analyze(target, out=None, *, cell: Mapping | None = None, force: bool = False,
            overwrite: bool = False, arguments: Mapping | None = None,
            progress: Callable | None = None, realizations: Callable | None = None,
            branch: str = "forward", **dumps):
    """``splitbottom analyze``: an ensemble directory through :func:`analyze_ensemble`,
    anything else through :func:`analyze_dumps`.

    Parameters
    ----------
    target : str or path-like
        A dump, a dump pattern, a run directory or an ensemble directory.
    out : path-like, optional
        Output directory (default ``<target>/analysis``).
    cell : mapping, optional
        Run-parameter overrides (not allowed for an ensemble: each realization is analysed
        with its run's own).
    force : bool
        Ensemble: re-analyse realizations whose analysis is current.
    overwrite, arguments
        As in :func:`analyze_dumps`.
    progress : callable, optional
        Frame-iterator wrapper ``(frames, total=None) -> iterable``.
    realizations : callable, optional
        Ensemble: ``(done, total)`` over the realizations.
    branch : {"forward", "reverse"}
        Ensemble: the branch pooled (:func:`analyze_ensemble`); ``reverse`` only for an
        ensemble directory.
    **dumps
        Further keywords of :func:`analyze_dumps` (not allowed for an ensemble).

    Returns
    -------
    RunAnalysis or (EnsembleAnalysis, pathlib.Path)

    A run or an ensemble directory analysed into its own ``analysis/`` (``out`` None) is
    recorded in the run index after
    (:func:`analysis.runs.record_quietly`; root: the nearest ancestor holding an index, else
    the runs root the directory is in, :func:`analysis.runs.runs_root_of`).
    """
    result = _analyze(target, out, cell=cell, force=force, overwrite=overwrite,
                      arguments=arguments, progress=progress, realizations=realizations,
                      branch=branch, **dumps)
    own = Path(target) / "analysis"  # the run's own analysis: its w_s, γ_final in the index
    if kind_of(Path(target)) in ("run", "ensemble") and (
            out is None or Path(out).resolve() == own.resolve()):
        record_quietly(target, runs_root_of(target))
    return result


def _analyze(target, out, *, cell, force, overwrite, arguments, progress, realizations,
             branch, **dumps):
    """:func:`analyze` but the run index."""
    if is_ensemble_dir(target):
        # an option given is one that cannot be applied: refused, never recorded as applied
        given = sorted([k for k, v in (cell or {}).items() if v is not None or k == "types"]
                       + [k for k, v in dumps.items() if v not in (None, False)])
        if given:
            raise ValueError(f"{target} is an ensemble directory: {', '.join(given)} cannot be "
                             f"applied (each realization is analysed with its run's defaults)")
        return analyze_ensemble(target, out, progress=realizations, frames=progress,
                                force=force, overwrite=overwrite, arguments=arguments,
                                branch=branch)
    if branch != "forward":
        raise ValueError(f"branch = {branch!r}: only for an ensemble directory, and {target} "
                         f"is none (a run's reversed branch: analyze_run(..., branch=...))")
    return analyze_dumps(target, out, cell=cell, overwrite=overwrite, arguments=arguments,
                         progress=progress, **dumps)


def ensure_analysis(target: str | Path, progress=None) -> bool:
    """Analyse a run or an ensemble directory whose analysis is missing or stale
    (:func:`~analysis.pipelines.status.needs_analysis`: :func:`analyze_run`,
    :func:`analyze_ensemble`); True when it did.  ``progress`` wraps the frame iterator."""
    if not needs_analysis(target):
        return False
    if is_ensemble_dir(target):
        analyze_ensemble(target, frames=progress)
    else:
        analyze_run(target, progress=progress)
    return True


def load_target(target: str | Path, progress=None):
    """(curve, meta) of a CSV, an analyze directory, a run directory or an ensemble directory
    (analysed first when needed: :func:`ensure_analysis`).

    ``progress`` wraps the frame iterator when a run is analysed first.
    """
    ensure_analysis(target, progress)
    return load_curve(Path(target))


def calibration_target(curve, meta: dict):
    """What the calibration fits: for an ensemble a
    :class:`~analysis.calibration.target.CalibrationTarget` whose bootstrap re-pools
    resamples of the realizations (:func:`analysis.ensemble.target.ensemble_target`), else
    the curve itself."""
    if meta.get("realization_analysis_dirs") and len(meta["realization_analysis_dirs"]) > 1:
        return ensemble_target(curve, meta)
    return curve
