"""Run directories, their ``run.json`` record, and the cache of settled packings.

A run directory (default ``runs/<case name>-<case hash>/``) holds::

    case.toml                the case, as validated (Case.to_toml)
    run.json                 status, timings, provenance (keys: see README "Running")
    in.<stage>.liggghts      rendered inputs (dem_cases.render.render_stage)
    log.<stage>[.r<step>]    LIGGGHTS log per stage attempt (.r<step>: resumed from <step>)
    screen.<stage>[...]      LIGGGHTS screen stream (never ``-screen none``)
    stdout.<stage>[...]      stdout/stderr of the process (mpirun and crash messages)
    dumps/<kind>.<step>.txt  one dump file per frame
    restart/                 settled.restart, restart.<step>.bin, <stage>.end.restart

Frames and restarts are found by file name only; nothing here runs LIGGGHTS.
"""

from __future__ import annotations

import glob
import json
import os
import re
import shutil
from collections.abc import Iterable
from pathlib import Path

from splitbase.files import atomic_write_bytes, write_json, write_json_in_place
from splitbase.provenance import provenance, remove_recorded, utc_now

from .case import Case
from .errors import RunDirError

__all__ = [
    "LOCK_FILE",
    "RUN_JSON",
    "RunDir",
    "PackingCache",
    "default_run_dir",
    "frame_steps",
    "present_names",
    "read_run_json",
]

RUN_JSON = "run.json"
#: the lock file of a run directory (dem_cases.runner) and of an ensemble directory
#: (dem_cases.ensemble): a filelock held while a process runs it
LOCK_FILE = ".lock"
SCHEMA_VERSION = 1
_FRAME_RE = re.compile(r"^(?P<kind>.+)\.(?P<step>\d+)\.txt$")
_RESTART_RE = re.compile(r"^(?P<prefix>restart|settle)\.(?P<step>\d+)\.bin$")


def default_run_dir(case, root: str | os.PathLike = "runs") -> Path:
    """``<root>/<case.name>-<case.hash()>``: one folder per parameter set."""
    return Path(root) / f"{case.name}-{case.hash()}"


#: run.json keys of older run directories -> their present name (the case file's, in SI units:
#: lengths in m, speeds in m/s, the timestep in s; the units are no longer in the names)
OLD_KEYS = {"timestep_s": "timestep"}
#: the same for the ``geometry`` record
OLD_GEOMETRY_KEYS = {"d_m": "d", "fill_height_m": "fill_height", "drive_speed_m_s": "drive_speed",
                     "z_bottom_m": "z_bottom", "length_m": "length", "width_m": "width",
                     "outer_radius_m": "outer_radius", "split_radius_m": "split_radius",
                     "axis_m": "axis", "cell_size_m": "cell_size", "speed_m_s": "speed",
                     "angular_velocity_rad_s": "angular_velocity"}


def present_names(run_json: dict) -> dict:
    """``run_json`` with the keys of older run directories (:data:`OLD_KEYS`,
    :data:`OLD_GEOMETRY_KEYS`) under their present names; a present name already there wins."""
    def renamed(d: dict, old: dict) -> dict:
        out = {old.get(k, k): v for k, v in d.items() if k not in old}
        for k, v in d.items():
            if k in old:
                out.setdefault(old[k], v)
        return out

    out = renamed(run_json, OLD_KEYS)
    if isinstance(out.get("geometry"), dict):
        out["geometry"] = renamed(out["geometry"], OLD_GEOMETRY_KEYS)
    return out


def read_run_json(run_dir: str | os.PathLike) -> dict:
    """The ``run.json`` of a run directory, as a dict, the keys of older run directories under
    their present names (:func:`present_names`).

    Raises
    ------
    FileNotFoundError
        When the directory has no run.json.
    ValueError
        When run.json is not valid JSON.
    """
    path = Path(run_dir) / RUN_JSON
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid JSON ({exc}); restore it or start the run "
                         f"afresh (splitbottom dem run --fresh)") from exc
    return present_names(raw) if isinstance(raw, dict) else raw


def frame_steps(directory: str | os.PathLike, prefix: str = "") -> dict[str, list[int]]:
    """Dump frames in ``directory`` by kind: ``{kind: sorted timesteps}``.

    Files are named ``<kind>.<timestep>.txt``; other files are ignored, and so are kinds not
    starting with ``prefix``.
    """
    out: dict[str, list[int]] = {}
    try:
        names = os.listdir(directory)
    except (FileNotFoundError, NotADirectoryError):
        return out
    for name in names:
        if not name.startswith(prefix):
            continue
        m = _FRAME_RE.match(name)
        if m:
            out.setdefault(m["kind"], []).append(int(m["step"]))
    return {k: sorted(v) for k, v in sorted(out.items())}


#: outputs of a run beside dumps/ and restart/: the logs, and the restart LIGGGHTS writes
#: into its working directory when it is stopped by a signal (a wall limit, Ctrl-C)
#: the files a run writes at the top of its directory: stage logs (``.r<step>``: a resumed
#: attempt), rendered inputs, forced restarts; only names of this shape are a run's own
_STAGES = r"(?:settle|shear|reverse)"
_OWN_TOP = re.compile(rf"^(?:(?:log|screen|stdout)\.{_STAGES}(?:\.r\d+)?"
                      rf"|in\.{_STAGES}\.liggghts|restart_forced_[\w.]+)$")
_OWN_FRAME = re.compile(rf"^{_STAGES}_[A-Za-z0-9]+\.\d+\.txt$")
_OWN_RESTART = re.compile(rf"^(?:(?:restart|settle)\.\d+\.bin|settled\.restart"
                          rf"|{_STAGES}\.end\.restart)$")


class RunDir:
    """One run directory: paths, ``run.json`` state, frames and restart files.

    Parameters
    ----------
    path : path-like
        The directory (created on :meth:`create`).
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    # -- paths ---------------------------------------------------------------------------
    @property
    def run_json(self) -> Path:
        return self.path / RUN_JSON

    @property
    def case_toml(self) -> Path:
        return self.path / "case.toml"

    @property
    def dumps(self) -> Path:
        return self.path / "dumps"

    @property
    def restart(self) -> Path:
        return self.path / "restart"

    @property
    def settled_restart(self) -> Path:
        return self.restart / "settled.restart"

    def end_restart(self, stage: str) -> Path:
        """``restart/<stage>.end.restart``, written at the end of a shear/reverse stage."""
        return self.restart / f"{stage}.end.restart"

    def create(self) -> RunDir:
        """Create the directory with ``dumps/`` and ``restart/``."""
        for d in (self.path, self.dumps, self.restart):
            d.mkdir(parents=True, exist_ok=True)
        return self

    # -- run.json --------------------------------------------------------------------------
    def exists(self) -> bool:
        return self.run_json.is_file()

    def load(self) -> dict:
        """``run.json`` as a dict ({} when absent)."""
        if not self.exists():
            return {}
        return read_run_json(self.path)

    def save(self, state) -> None:
        """Write ``run.json`` atomically (a crash never leaves half a file).

        ``state`` is a dict or a :class:`dem_cases.state.RunState` (anything with
        ``to_dict()``); ``schema``, ``updated`` and ``provenance`` are added.
        """
        state = dict(state.to_dict() if hasattr(state, "to_dict") else state)
        state["schema"] = SCHEMA_VERSION
        state["updated"] = utc_now()
        state["provenance"] = provenance()
        write_json(self.run_json, state)

    def save_failure_in_place(self, state) -> bool:
        """Write ``state`` (a failure: status, reason, error) over run.json in place, as compact
        JSON, when it is no longer than the file is now: no block is allocated, so it works on
        a full disk where :meth:`save` cannot.  Falls back to :meth:`mark_failed_in_place`.
        True when run.json now says failed."""
        state = dict(state.to_dict() if hasattr(state, "to_dict") else state)
        state.update(schema=SCHEMA_VERSION, updated=utc_now(), provenance=provenance())
        return write_json_in_place(self.run_json, state) or self.mark_failed_in_place()

    def mark_failed_in_place(self) -> bool:
        """Turn run.json's top-level ``"status": "running"`` into ``"failed"`` by rewriting
        those bytes in place (same length: no block is allocated, so it works on a full disk
        where :meth:`save` cannot).  True when the file now says failed."""
        old, new = b'\n  "status": "running"', b'\n  "status": "failed" '
        try:
            with open(self.run_json, "r+b") as fh:
                data = fh.read()
                at = data.find(old)
                if at < 0:
                    return False
                fh.seek(at)
                fh.write(new)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError:
            return False
        return True

    # -- frames ------------------------------------------------------------------------------
    def frames(self) -> dict[str, list[int]]:
        """Dump frames present: ``{kind: sorted timesteps}``."""
        return frame_steps(self.dumps)

    def frame_path(self, kind: str, step: int) -> Path:
        return self.dumps / f"{kind}.{step}.txt"

    def remove_frames(self, *, after: int, before: int | None = None,
                      prefix: str = "") -> list[Path]:
        """Delete frames with ``after < step`` (and ``step < before`` when given) of the kinds
        starting with ``prefix`` (a stage writes ``<stage>_<kind>`` frames).

        Used before resuming from the restart at step ``after``: the resumed run writes those
        frames again, so the dumps continue without gaps or duplicates.
        """
        removed = []
        for kind, steps in self.frames().items():
            if not kind.startswith(prefix):
                continue
            for s in steps:
                if s > after and (before is None or s < before):
                    p = self.frame_path(kind, s)
                    p.unlink(missing_ok=True)
                    removed.append(p)
        return removed

    # -- restarts ----------------------------------------------------------------------------
    def periodic_restarts(self, prefix: str = "restart") -> list[tuple[int, Path]]:
        """``restart/<prefix>.<step>.bin`` files as sorted ``(step, path)`` (prefix
        ``restart``: shear/reverse, global steps; ``settle``: the settle stage's own steps)."""
        out = []
        if self.restart.is_dir():
            for p in self.restart.iterdir():
                m = _RESTART_RE.match(p.name)
                if m and m["prefix"] == prefix:
                    out.append((int(m["step"]), p))
        return sorted(out)

    def remove_restarts(self, *, after: int, before: int | None = None,
                        prefix: str = "restart") -> list[Path]:
        """Delete periodic restart files with ``after < step`` (``< before`` when given)."""
        removed = []
        for s, p in self.periodic_restarts(prefix):
            if s > after and (before is None or s < before):
                p.unlink(missing_ok=True)
                removed.append(p)
        return removed

    def outputs(self) -> list[Path]:
        """What a run left here: dump frames, restart files and logs, by the names a run
        gives them (``dumps/<stage>_<kind>.<step>.txt``, ``restart/...``, ``log.<stage>``
        ...); the rendered inputs and case.toml are not outputs, and no other file is."""
        found = [p for d, own in ((self.dumps, _OWN_FRAME), (self.restart, _OWN_RESTART))
                 if d.is_dir() for p in d.iterdir() if p.is_file() and own.match(p.name)]
        found += [p for p in self.path.iterdir() if p.is_file() and _OWN_TOP.match(p.name)
                  and not p.name.startswith("in.")] if self.path.is_dir() else []
        return sorted(found)

    def frame_files(self) -> list[Path]:
        """The dump files of the frames: those matching run.json's ``dumps`` patterns
        (``{kind: "dumps/<kind>.*.txt"}``; compressed frames too), else ``dumps/*.txt``."""
        meta = self.load() if self.exists() else {}
        dumps = meta.get("dumps") if isinstance(meta.get("dumps"), dict) else {}
        patterns = [str(v) for v in dumps.values()] or ["dumps/*.txt"]
        found = {Path(p) for pat in patterns for p in glob.glob(str(self.path / pat))}
        return sorted(p for p in found if p.is_file())

    def missing_frames(self) -> str | None:
        """Why the frames present fall short of those run.json records (a frame deleted or
        moved since the run wrote it), or None when every recorded frame is there.

        Kinds whose ``dumps`` pattern run.json records (``{kind: pattern}``, one file per
        frame, as the runner writes them) are counted; others are not checked."""
        meta = self.load() if self.exists() else {}
        rec = meta.get("frames") if isinstance(meta.get("frames"), dict) else {}
        dumps = meta.get("dumps") if isinstance(meta.get("dumps"), dict) else {}
        short = []
        for kind, r in rec.items():
            # one file per frame: the layout the runner writes (a hand-written run.json's
            # "dumps" may name one multi-frame file, which is not counted)
            if not isinstance(r, dict) or not isinstance(r.get("count"), int) or (
                    kind not in dumps):
                continue
            pattern = str(dumps[kind])
            n = len(glob.glob(str(self.path / pattern)))
            if n < r["count"]:
                short.append(f"{kind}: {r['count'] - n} of {r['count']} frames "
                             f"({pattern}, steps {r.get('first_step')}..{r.get('last_step')}) "
                             f"missing")
        return "; ".join(short) or None

    def case_hash_on_disk(self) -> str | None:
        """The case hash this directory belongs to: run.json's, else (run.json missing or not
        JSON) that of its case.toml (``"unreadable"`` when case.toml is not a valid case
        either), None when neither exists."""
        if self.exists():
            try:
                return (self.load().get("case") or {}).get("hash")
            except ValueError:
                if not self.case_toml.is_file():
                    return "unreadable"
        if self.case_toml.is_file():
            try:
                return Case.from_toml(self.case_toml).hash()
            except (ValueError, OSError):
                return "unreadable"
        return None

    def check_owner(self, case, *, fresh: bool = False) -> None:
        """Refuse a directory another case's run (or unknown outputs) would be lost in.

        Raises :class:`dem_cases.errors.RunDirError` when run.json or case.toml belong to
        another case (whatever other files are missing), or when there is no run.json but
        there are outputs and ``fresh`` is False (they cannot be resumed, and are not
        overwritten without ``fresh``).
        """
        if (self.path / "ensemble.json").is_file():
            raise RunDirError(f"{self.path} is an ensemble directory (ensemble.json), not the "
                              f"run directory of a single run: nothing was changed; run "
                              f"{case.name!r} with --realizations N into it, or choose another "
                              f"-o directory")
        on_disk = self.case_hash_on_disk()
        try:
            recorded = self.load()
        except ValueError as exc:  # a damaged run.json: only --fresh of its own case goes on
            if on_disk == case.hash() and fresh:
                return
            if on_disk == case.hash():
                raise RunDirError(f"{exc} (its case.toml is this case's)") from None
            raise RunDirError(f"{self.run_json} is not valid JSON and {self.case_toml.name} "
                              f"is missing or of another case (hash {on_disk}), not "
                              f"{case.name!r}: nothing was changed; choose another -o "
                              f"directory") from None
        if on_disk is not None and on_disk != case.hash():
            src = self.run_json if recorded else self.case_toml
            name = (recorded.get("case") or {}).get("name")
            raise RunDirError(f"{self.path} belongs to another case ({src.name}: "
                              f"{name + ', ' if name else ''}hash {on_disk}), not "
                              f"{case.name!r} (hash {case.hash()}): nothing was changed; "
                              f"choose another -o directory")
        if not self.exists() and not fresh:
            outs = self.outputs()
            if outs:
                names = ", ".join(str(p.relative_to(self.path)) for p in outs[:3])
                raise RunDirError(
                    f"{self.path} holds run outputs ({len(outs)} files: {names}"
                    f"{', ...' if len(outs) > 3 else ''}) but no {RUN_JSON}: they cannot be "
                    f"resumed; start afresh with `splitbottom dem run --fresh` (deletes "
                    f"them) or choose another -o directory")

    def clean_outputs(self) -> list[Path]:
        """Remove what a run wrote (dumps, restarts, logs, inputs, run.json: by the names a
        run gives them, :meth:`outputs`) and the files its analysis recorded in
        ``analysis/manifest.json`` for a fresh start; every other file (a user's script in
        ``analysis/``, their data in ``dumps/``, their notes) is left alone.

        Returns
        -------
        list of pathlib.Path
            The files removed.
        """
        gone = self.outputs()
        if self.path.is_dir():
            gone += [p for p in self.path.iterdir() if p.is_file() and _OWN_TOP.match(p.name)
                     and p.name.startswith("in.")]
        if self.exists():
            gone.append(self.run_json)
        for p in gone:
            p.unlink(missing_ok=True)
        analysis = self.path / "analysis"
        if analysis.is_dir():
            mine = [analysis / r for r in remove_recorded(analysis, protect=[])]
            if mine and not any(analysis.iterdir()):
                analysis.rmdir()  # it held only the analysis's files: it goes with them
            gone += mine
        self.create()
        return gone


class PackingCache:
    """Settled packings keyed by ``case.packing_hash()``.

    Layout: ``<root>/<packing_hash>/settled.restart`` plus ``meta.json`` (the case that made
    it, the LIGGGHTS version, the grain count, the time).  Entries are written atomically
    (temporary name, then rename), so a half-written restart is never reused.

    Parameters
    ----------
    root : path-like
        Cache directory.  :func:`dem_cases.runner.run_case` uses, in order: its ``cache_dir``
        argument, ``$SPLITBOTTOM_CACHE``, or ``<parent of the run dir>/.cache``.
    """

    FILE = "settled.restart"

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    def entry(self, packing_hash: str) -> Path:
        if not re.fullmatch(r"[0-9a-zA-Z_-]+", packing_hash or ""):
            raise ValueError(f"packing_hash must be a non-empty hex string, got {packing_hash!r}")
        return self.root / packing_hash

    def get(self, packing_hash: str) -> Path | None:
        """Path of the cached settled restart, or None."""
        p = self.entry(packing_hash) / self.FILE
        meta = self.entry(packing_hash) / "meta.json"
        return p if p.is_file() and meta.is_file() else None

    def meta(self, packing_hash: str) -> dict:
        p = self.entry(packing_hash) / "meta.json"
        return json.loads(p.read_text()) if p.is_file() else {}

    def put(self, packing_hash: str, restart: str | os.PathLike, meta: dict,
            extra_files: Iterable[str | os.PathLike] = ()) -> Path:
        """Store ``restart`` (and ``extra_files``, e.g. the settle log) under the hash."""
        d = self.entry(packing_hash)
        d.mkdir(parents=True, exist_ok=True)
        for src in (restart, *extra_files):
            src = Path(src)
            name = self.FILE if src == Path(restart) else src.name
            atomic_write_bytes(d / name, src.read_bytes())  # mode 0644: the cache may be shared
        write_json(d / "meta.json", {**meta, "stored": utc_now()})
        return d / self.FILE

    def copy_to(self, packing_hash: str, dest: str | os.PathLike) -> Path:
        """Copy the cached restart to ``dest`` (a copy, not a link: run directories stay
        self-contained when the cache is cleared)."""
        src = self.get(packing_hash)
        if src is None:
            raise KeyError(packing_hash)
        dest = Path(dest)
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dest)
        return dest
