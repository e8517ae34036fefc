"""Output directories of the commands: manifests, stale-result guards, derived-result reuse.

Every command that writes a directory (``analyze``, ``band run``, ``calibrate``, ``compare``,
``demo``, ``sweep``, ensemble analysis) opens it with :func:`open_output`: the directory gets
a ``manifest.json`` (:class:`splitbase.provenance.Manifest`), a directory holding another
command's or other inputs' results is refused unless ``overwrite``, and old results are
removed before new ones are written.

A run's ``analysis/`` is a derived result: :func:`analysis_is_current` tells whether it was
computed from the run's present frames, case and analysis options (its manifest's
``run_state``), and :func:`analysis.pipelines.analyze.analyze_run` recomputes it when not.
"""

from __future__ import annotations

import glob
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from analysis.observables.cell import CellParams
from dem_cases.ensemble import EnsembleDir
from dem_cases.rundir import RunDir, read_run_json
from splitbase.files import canonical_digest, json_clean
from splitbase.provenance import (
    Manifest,
    OutputConflict,
    describe_input,
    file_digest,
    read_manifest,
)

__all__ = ["OutputConflict", "analysis_inputs", "analysis_is_current", "arguments_of",
           "check_output", "default_options", "ensemble_analysis_is_current", "ensemble_state",
           "open_output", "run_state", "target_inputs"]


def arguments_of(namespace) -> dict:
    """The arguments of a parsed command line as a JSON-ready dict (callables dropped)."""
    return {k: v for k, v in vars(namespace).items() if not callable(v)}


def target_inputs(target: str | os.PathLike, role: str = "target") -> list[dict]:
    """:func:`~splitbase.provenance.describe_input` records of a file, directory or glob."""
    p = Path(target)
    if p.exists():
        return [describe_input(p, role)]
    return [describe_input(f, role) for f in sorted(glob.glob(str(target)))]


def analysis_inputs(target: str | os.PathLike, options: Mapping,
                    local: str | os.PathLike | None = None) -> tuple[list[dict], dict]:
    """The inputs and the extra manifest fields of ``analyze TARGET`` with these options: a
    run directory's :func:`run_state` (so :func:`analysis_is_current` can tell whether the
    analysis is stale), the dump files otherwise."""
    inputs = target_inputs(target)
    if local is not None:
        inputs += target_inputs(local, "local")
    extra = {"options": dict(options)}
    if (Path(target) / "run.json").is_file():
        extra["run_state"] = run_state(target, options)
    return inputs, extra


def open_output(out: str | os.PathLike, command: str, arguments: Mapping | None = None,
                inputs: Sequence[dict] = (), *, overwrite: bool = False,
                keep: Iterable[str] = (), clear: bool = True, extra: Mapping | None = None,
                flag: str = "--overwrite", legacy: Iterable[str] = ()) -> Manifest:
    """Claim ``out`` for ``command`` on ``inputs``: check, clear, write the manifest.

    Parameters
    ----------
    out : path-like
        The output directory (created).
    command : str
        The command name recorded and compared (``"band run"``, ...).
    arguments : mapping, optional
        The command's arguments (recorded).
    inputs : sequence of dict
        :func:`~splitbase.provenance.describe_input` records.
    overwrite : bool
        Remove another command's or other inputs' results instead of refusing.
    keep : iterable of str
        Entries kept on a rerun of the same command on the same inputs (a cache, a DEM run).
    clear : bool
        False keeps every entry on such a rerun (resumable output).
    extra : mapping, optional
        More manifest fields.
    flag : str
        The option named in the refusal.
    legacy : iterable of str
        Names a directory this command wrote before manifests existed holds; a directory
        with only these (and no manifest) is taken as the command's own.

    Returns
    -------
    splitbase.provenance.Manifest
        Use it as a context manager: status ``completed`` on success, ``failed`` with the
        error otherwise.

    Raises
    ------
    splitbase.provenance.OutputConflict
        ``out`` holds other results and ``overwrite`` is False.
    """
    m = Manifest(out, command, arguments, inputs, extra)
    m.flag, m.legacy = flag, set(legacy)
    return m.claim(force=overwrite, keep=keep, clear=clear)


def check_output(out: str | os.PathLike, command: str, inputs: Sequence[dict] = (), *,
                 overwrite: bool = False, flag: str = "--overwrite") -> None:
    """Refuse ``out`` now, before long work, when :func:`open_output` would refuse it later
    (another command's or other inputs' results, foreign files without a manifest).

    Raises
    ------
    splitbase.provenance.OutputConflict
    """
    if overwrite:
        return
    m = Manifest(out, command, {}, inputs)
    reason = m.conflict()
    if reason is not None:
        raise OutputConflict(f"{reason}: refusing to mix results (nothing was computed); "
                             f"choose another output directory, or pass {flag} to remove "
                             f"the results splitbottom recorded there first (other files are "
                             f"left alone)")


def run_state(run_dir: str | os.PathLike, options: Mapping) -> dict:
    """What a run's analysis depends on: the case hash, run status and creation time, every
    frame (kind → timesteps, and a digest of the dump files' names, sizes and SHA-256 content
    digests: :func:`splitbase.provenance.file_digest`) and a digest of the analysis
    options."""
    rd = RunDir(run_dir)
    meta = read_run_json(rd.path)
    files = rd.frame_files()
    # by content (an edit that keeps size and mtime, a re-pointed symlink), never by mtime
    stats = [(p.name, p.stat().st_size, file_digest(p)) for p in files]
    return {"case_hash": (meta.get("case") or {}).get("hash"), "status": meta.get("status"),
            "created": meta.get("created"), "frames": rd.frames(),
            "frame_files": canonical_digest(stats, 16),
            "options": canonical_digest(dict(options), 16)}


def analysis_is_current(run_dir: str | os.PathLike, options: Mapping,
                        analysis_dir: str | os.PathLike | None = None) -> bool:
    """True when ``analysis_dir`` (default ``RUN/analysis``) was completed from the run's
    present frames, case and these analysis options."""
    out = Path(analysis_dir) if analysis_dir is not None else Path(run_dir) / "analysis"
    m = read_manifest(out)
    if not m or m.get("status") != "completed" or not (out / "widths.csv").is_file():
        return False
    return m.get("run_state") == _json_roundtrip(run_state(run_dir, options))


def default_options(run_dir: str | os.PathLike) -> dict:
    """The analysis options :func:`analysis.pipelines.analyze.analyze_run` uses for a run (its
    run.json's :class:`~analysis.observables.cell.CellParams`)."""
    return CellParams.from_mapping(read_run_json(Path(run_dir))).as_dict()


def ensemble_state(ensemble_dir: str | os.PathLike) -> dict:
    """What an ensemble's pooled analysis depends on: the :func:`run_state` (default options)
    of every realization, by run directory."""
    out = {}
    for d in EnsembleDir(ensemble_dir).run_dirs():
        if (d / "run.json").is_file():
            out[d.name] = run_state(d, default_options(d))
    return out


def ensemble_analysis_is_current(ensemble_dir: str | os.PathLike,
                                 analysis_dir: str | os.PathLike | None = None) -> bool:
    """True when the pooled analysis was completed from the realizations' present states."""
    out = Path(analysis_dir) if analysis_dir is not None else Path(ensemble_dir) / "analysis"
    m = read_manifest(out)
    if not m or m.get("status") != "completed" or not (out / "widths.csv").is_file():
        return False
    return m.get("realizations") == _json_roundtrip(ensemble_state(ensemble_dir))


def _json_roundtrip(obj):

    return json.loads(json.dumps(json_clean(obj)))
