"""Provenance of every result: ``manifest.json`` in each output directory a command writes.

A manifest records what made the directory's files — the command, its arguments, the inputs
(paths with sizes and modification times, SHA-256 digests of small files, the content hashes
of run directories, ensembles and band configurations), the package version and git commit,
the versions of the numerical libraries and LIGGGHTS, start and end time and the status
(``running`` → ``completed`` or ``failed``).

It also guards the directory: :meth:`Manifest.claim` refuses a directory that holds another
command's results or results of other inputs (unless ``force``), and clears the old results
before the new ones are written, so no stale file survives a rerun.  The manifest lists every
file the command wrote (``files``: path relative to the directory → size and SHA-256 digest);
only those are ever removed or replaced.  Anything else in the directory (a user's notes, a
folder of their own, an input) is left alone, and a recorded file edited since it was written
is refused by name rather than replaced (unless ``force``).

It lives in the neutral base (:mod:`splitbase`): ``dem_cases`` and ``analysis`` both write
manifests.
"""

from __future__ import annotations

import datetime as _dt
import errno
import functools
import hashlib
import json
import logging
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from . import buildinfo
from .environment import liggghts_info
from .files import canonical_digest, write_json, write_json_in_place

__all__ = ["BOOKKEEPING_PREFIX", "MANIFEST", "SMALL_FILE", "Manifest", "OutputConflict",
           "describe_input", "file_digest", "git_commit", "library_versions", "package_version",
           "provenance", "read_manifest", "recorded_files", "remove_recorded", "utc_now"]

log = logging.getLogger(__name__)

MANIFEST = "manifest.json"
#: files whose name starts so are splitbottom's own bookkeeping beside results (the run index,
#: ``analysis.runs``): an output directory holding only such files counts as empty
BOOKKEEPING_PREFIX = ".splitbottom-"
#: files up to this size (bytes) get a SHA-256 digest in the manifest; larger ones size+mtime
SMALL_FILE = 1 << 20
_LIBRARIES = ("numpy", "numba", "scipy", "pandas", "dask", "pydantic", "matplotlib")


#: errnos of a full disk, a file-size limit and a full quota
_FULL = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT}


def utc_now() -> str:
    """Current UTC time, ISO 8601 with seconds."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


class OutputConflict(ValueError):
    """An output directory holds results of another command or other inputs."""


def package_version() -> str:
    """The installed ``splitbottom`` version, or ``"unknown"``
    (:func:`splitbase.buildinfo.version`)."""
    return buildinfo.version()


def git_commit() -> str:
    """The commit this code was checked out or built from (``+dirty`` when the tree had
    uncommitted changes), or ``"unknown"`` (:func:`splitbase.buildinfo.commit`: git in a
    checkout, the wheel's build file in an installed package)."""
    c = buildinfo.commit()
    return c["commit"] + ("+dirty" if c["dirty"] else "")


def provenance() -> dict[str, str]:
    """``{"version", "git_commit"}``: recorded in run.json, summary.json and manifests."""
    return {"version": package_version(), "git_commit": git_commit()}


@functools.lru_cache(maxsize=1)
def _liggghts_version() -> str | None:
    return liggghts_info()["version"]


def library_versions(liggghts: bool = True) -> dict[str, str | None]:
    """Versions of Python, the numerical libraries and (``liggghts``) the LIGGGHTS binary
    (None when a library or the binary is missing)."""
    out: dict[str, str | None] = {"python": sys.version.split()[0]}
    for name in _LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    if liggghts:
        out["liggghts"] = _liggghts_version()
    return out


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 hex digest of a file's content (``hashlib.file_digest``).

    The staleness of analyses and the ownership of output files are judged by it, never by
    modification time.  SHA-256 rather than BLAKE2b: with the CPU's SHA instructions it is the
    faster of the two here (``splitbottom bench digest`` measures both, see docs/outputs).
    """
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _tree(out: Path) -> tuple[dict[str, Path], set[str]]:
    """Files (``{relative posix path: path}``, symlinks as files, not followed) and
    directories (relative paths) under ``out``."""
    files: dict[str, Path] = {}
    dirs: set[str] = set()
    if not out.is_dir() or out.is_symlink():
        return files, dirs
    for root, dnames, fnames in os.walk(out):
        base = Path(root)
        for d in list(dnames):
            if (base / d).is_symlink():
                dnames.remove(d)
                fnames.append(d)
            else:
                dirs.add((base / d).relative_to(out).as_posix())
        for f in fnames:
            files[(base / f).relative_to(out).as_posix()] = base / f
    return files, dirs


def _signature(path: Path) -> tuple:
    st = path.lstat()
    return (st.st_size, st.st_mtime_ns, st.st_ino)


def recorded_files(out: str | os.PathLike) -> dict[str, dict]:
    """The ``files`` a directory's manifest records (``{}`` without a manifest or a record)."""
    m = read_manifest(out) or {}
    files = m.get("files")
    return dict(files) if isinstance(files, dict) else {}


def _record(path: Path) -> dict:
    if path.is_symlink():
        return {"size": None, "symlink": os.readlink(path)}
    return {"size": path.stat().st_size, "sha256": file_digest(path)}


def _edited(out: Path, recorded: Mapping[str, Mapping]) -> list[str]:
    """Recorded files whose content is no longer what the command wrote."""
    out_files = []
    for rel, rec in recorded.items():
        p = out / rel
        if not (p.exists() or p.is_symlink()) or not isinstance(rec, Mapping):
            continue
        if p.is_symlink() or "sha256" not in rec:
            continue
        if p.stat().st_size != rec.get("size") or file_digest(p) != rec["sha256"]:
            out_files.append(rel)
    return sorted(out_files)


def remove_recorded(out: str | os.PathLike, recorded: Mapping[str, Mapping] | None = None, *,
                    keep: Iterable[str] = (), protect: Iterable[str | os.PathLike] = (),
                    manifest: bool = True) -> list[str]:
    """Remove the files a manifest recorded in ``out`` (and the folders they leave empty);
    nothing else.

    Parameters
    ----------
    out : path-like
        The directory.
    recorded : mapping, optional
        ``{relative path: record}`` (default: its manifest's ``files``).
    keep : iterable of str
        Top-level names whose recorded files stay.
    protect : iterable of path-like
        A command's inputs, never removed (compared by resolved path): files, and the
        whole tree of an input directory inside ``out``.
    manifest : bool
        Remove the manifest too (when nothing recorded is left).

    Returns
    -------
    list of str
        The relative paths removed.
    """
    out = Path(out)
    recorded = recorded_files(out) if recorded is None else recorded
    keep, guarded = set(keep), {Path(p).resolve() for p in protect}
    # an input directory inside ``out`` (``analyze OUT/run -o OUT``) is guarded whole; one
    # that holds ``out`` (``RUN/analysis``) or is ``out`` is not: its recorded files are ours
    top = out.resolve()
    trees = [g for g in guarded if g.is_dir() and g != top and g.is_relative_to(top)]
    removed, left = [], False
    for rel in sorted(recorded):
        p = out / rel
        if not p.parent.resolve().is_relative_to(top):  # "../x" or "/x": not out's, ever
            continue
        rp = p.resolve()
        if (rel == MANIFEST or rel.split("/", 1)[0] in keep or rp in guarded
                or any(rp.is_relative_to(t) for t in trees)):
            left = left or p.exists()
            continue
        if p.is_symlink() or p.is_file():
            p.unlink()
            removed.append(rel)
    for rel in sorted({str(Path(r).parent) for r in removed}, key=len, reverse=True):
        for parent in [Path(rel), *Path(rel).parents]:
            d = out / parent
            if parent == Path(".") or not d.is_dir() or any(d.iterdir()):
                break
            d.rmdir()
    if manifest and not left and (out / MANIFEST).is_file():
        (out / MANIFEST).unlink()
    return removed


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()


def _dir_record(p: Path) -> dict:
    """Kind and content hash of a run or ensemble directory (else a plain directory)."""
    if (p / "run.json").is_file():
        try:
            st = json.loads((p / "run.json").read_text())
        except (OSError, ValueError):
            return {"kind": "run", "hash": None}
        frames = {k: v.get("count") for k, v in (st.get("frames") or {}).items()}
        return {"kind": "run", "hash": (st.get("case") or {}).get("hash"),
                "status": st.get("status"), "frames": frames}
    if (p / "ensemble.json").is_file():
        try:
            m = json.loads((p / "ensemble.json").read_text())
        except (OSError, ValueError):
            return {"kind": "ensemble", "hash": None}
        return {"kind": "ensemble", "hash": (m.get("case") or {}).get("ensemble_hash"),
                "n_realizations": m.get("n_realizations")}
    if (p / MANIFEST).is_file():
        m = read_manifest(p) or {}
        return {"kind": "output", "command": m.get("command"),
                "hash": canonical_digest({"identity": m.get("identity"),
                                          "results": _results_digests(m)})}
    return {"kind": "directory"}


#: Top-level folders of an output whose files are not its results (a model-evaluation cache
#: grows on every rerun while the results stay the same), left out of its key.
NOT_RESULTS = ("cache",)


def _results_digests(manifest: Mapping) -> dict:
    """The digests of the result files an output's manifest records, by relative path.

    They key an output directory as another command's input: two outputs of one command on
    one input made with other settings (``calibrate --no-survey`` and the default) hold other
    results, so a report of one must not silently replace a report of the other.
    """
    files = manifest.get("files")
    if not isinstance(files, Mapping):
        return {}
    return {rel: rec.get("sha256", rec.get("symlink")) for rel, rec in sorted(files.items())
            if isinstance(rec, Mapping) and rel.split("/")[0] not in NOT_RESULTS}


def describe_input(path: str | os.PathLike, role: str = "input",
                   content_hash: str | None = None) -> dict:
    """A manifest's record of one input: path, kind, size, mtime, digest or content hash.

    Parameters
    ----------
    path : path-like
        A file or directory (a run directory's record carries its case hash, status and
        frame counts; an ensemble directory's its ensemble hash).
    role : str
        What the input is to the command (``"target"``, ``"config"``, ...).
    content_hash : str, optional
        A content hash the caller knows (e.g. a band configuration's digest); it keys the
        input instead of its path.

    Returns
    -------
    dict
        ``role, path, kind, key`` plus ``size``, ``mtime`` and ``sha256`` (files up to
        :data:`SMALL_FILE` bytes) or the directory's ``hash``.  ``key`` is what the
        identity of the output directory compares.
    """
    p = Path(path)
    rec: dict[str, Any] = {"role": role, "path": str(p.resolve())}
    if p.is_dir():
        rec.update(_dir_record(p))
    elif p.is_file():
        st = p.stat()
        rec.update(kind="file", size=st.st_size, mtime=st.st_mtime)
        if st.st_size <= SMALL_FILE:
            rec["sha256"] = _sha256(p)
    else:
        rec["kind"] = "missing"
    if content_hash is not None:
        rec["hash"] = content_hash
    h = rec.get("hash")
    rec["key"] = f"{rec['kind']}:{h}" if h else f"path:{rec['path']}"
    return rec


def read_manifest(out: str | os.PathLike) -> dict | None:
    """The ``manifest.json`` of ``out`` (None when absent or unreadable)."""
    path = Path(out) / MANIFEST
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, UnicodeDecodeError):
        return {"command": f"unknown (unreadable {path})", "identity": None}


def _identity(command: str, inputs: Sequence[dict]) -> dict:
    return {"command": command, "inputs": sorted(r["key"] for r in inputs)}


def _describe(manifest: Mapping) -> str:
    """The command and input paths (keys) of a manifest, for messages."""
    ident = manifest.get("identity")
    if not ident:
        return f"`{manifest.get('command')}` of unknown inputs"
    recs = manifest.get("inputs") or []
    what = [f"{r.get('path', '?')} ({r['key']})" if r.get("path") else r["key"] for r in recs
            if "key" in r]
    return f"`{ident.get('command')}` on {', '.join(what) if what else 'no inputs'}"


class Manifest:
    """The manifest of one output directory, written as the command runs.

    Parameters
    ----------
    out : path-like
        The output directory.
    command : str
        The command (``"analyze"``, ``"band run"``, ...).
    arguments : mapping
        The command's arguments (JSON-cleaned).
    inputs : sequence of dict
        :func:`describe_input` records.
    extra : mapping, optional
        More fields (e.g. analysis options) stored in the manifest.
    """

    def __init__(self, out: str | os.PathLike, command: str, arguments: Mapping | None = None,
                 inputs: Sequence[dict] = (), extra: Mapping | None = None) -> None:
        self.out = Path(out)
        #: the command-line option that overrides a conflict (named in the refusal)
        self.flag = "--overwrite"
        #: names a directory this command wrote before manifests existed may hold: such a
        #: directory (no manifest, nothing else) counts as this command's own
        self.legacy: set[str] = set()
        self.data: dict[str, Any] = {
            "command": command, "arguments": dict(arguments or {}), "inputs": list(inputs),
            "identity": _identity(command, inputs), **provenance(),
            "versions": library_versions(), "started": utc_now(), "finished": None,
            "status": "running", **dict(extra or {}),
        }

    @property
    def path(self) -> Path:
        return self.out / MANIFEST

    def _recorded_now(self) -> dict[str, dict]:
        """The files of ``out`` this command owns before it runs: the old manifest's record,
        or (no manifest) every file of the :attr:`legacy` names when only those are there."""
        old = read_manifest(self.out)
        if old is not None:
            return recorded_files(self.out)
        entries = {p.name for p in self.out.iterdir()} if self.out.is_dir() else set()
        if entries and self.legacy and entries <= self.legacy:
            files, _ = _tree(self.out)
            return {rel: {} for rel in files}
        return {}

    def conflict(self) -> str | None:
        """Why ``out`` may not be written without ``force`` (None when it may)."""
        old = read_manifest(self.out)
        if old is None:
            entries = [p.name for p in self.out.iterdir()
                       if not p.name.startswith(BOOKKEEPING_PREFIX)] if self.out.is_dir() else []
            if not entries or (self.legacy and set(entries) <= self.legacy):
                return None
            return (f"{self.out} is not empty and has no {MANIFEST} (files not written by a "
                    f"splitbottom command: {', '.join(sorted(entries)[:5])}"
                    f"{' ...' if len(entries) > 5 else ''})")
        if old.get("identity") != self.data["identity"]:
            return (f"{self.out} holds the results of {_describe(old)}; this is "
                    f"{_describe(self.data)}")
        # a command killed while it ran (status still running) may have rewritten its files
        # after the record: only a record written at the end is compared
        edited = (_edited(self.out, recorded_files(self.out))
                  if old.get("status") != "running" else [])
        if edited:
            return (f"{self.out}: files splitbottom wrote were changed since "
                    f"({', '.join(edited[:5])}{' ...' if len(edited) > 5 else ''}; their "
                    f"digests in {MANIFEST} differ)")
        return None

    def claim(self, *, force: bool = False, keep: Iterable[str] = (),
              clear: bool = True) -> Manifest:
        """Check the directory, clear old results and write the manifest (status running).

        Only files the old manifest recorded (``files``) are removed; every other file and
        folder in ``out`` is left alone (and not recorded as this command's), and so is every
        input of this command.

        Parameters
        ----------
        force : bool
            Write into a directory holding other results: their recorded files are removed
            first (other files stay).
        keep : iterable of str
            Names in ``out`` kept when the directory holds this command's results of the
            same inputs (e.g. a model-evaluation cache, a resumable DEM run).
        clear : bool
            False keeps every file of a same-identity directory (resumable outputs, e.g. a
            sweep).

        Raises
        ------
        OutputConflict
            The directory holds other results and ``force`` is False.
        """
        reason = self.conflict()
        if reason is not None and not force:
            raise OutputConflict(f"{reason}: refusing to mix results; choose another output "
                                 f"directory, or pass {self.flag} to remove the results "
                                 f"splitbottom recorded there first (other files are left "
                                 f"alone)")
        self._guard()
        recorded = self._recorded_now()
        if reason is not None:
            remove_recorded(self.out, recorded, protect=self._inputs(), manifest=False)
        elif clear:
            remove_recorded(self.out, recorded, keep=keep, protect=self._inputs(),
                            manifest=False)
        files, _ = _tree(self.out)
        #: files in ``out`` this command did not write (left alone, never recorded)
        self.foreign = {rel: _signature(p) for rel, p in files.items()
                        if rel not in recorded and rel != MANIFEST}
        self.data["files"] = {rel: recorded[rel] for rel in files
                              if rel in recorded and recorded[rel]}
        self.out.mkdir(parents=True, exist_ok=True)
        self.save()
        return self

    def _inputs(self) -> list[str]:
        return [r["path"] for r in self.data.get("inputs", []) if r.get("path")]

    def _guard(self) -> None:
        if not self.out.is_dir():
            return
        if (self.out / ".git").exists() or self.out.resolve() in (Path.home().resolve(),
                                                                 Path("/")):
            raise OutputConflict(f"{self.out}: refusing to clear a home, root or git "
                                 f"directory; choose an output directory of its own")

    def record_files(self) -> None:
        """Record every file now in ``out`` that was not there as a foreign file at
        :meth:`claim` (``files``: size and SHA-256 digest); a foreign file a command wrote
        over is listed under ``replaced_foreign`` (and logged)."""
        files, _ = _tree(self.out)
        foreign = getattr(self, "foreign", {})
        rec, replaced = {}, []
        for rel, p in sorted(files.items()):
            if rel == MANIFEST or (p.name.startswith(f".{MANIFEST}.") and rel.count("/") == 0):
                continue
            if rel in foreign:
                if _signature(p) != foreign[rel]:
                    replaced.append(rel)
                continue
            rec[rel] = _record(p)
        self.data["files"] = rec
        if replaced:
            self.data["replaced_foreign"] = replaced
            log.warning("%s: files that were there before were written over: %s", self.out,
                        ", ".join(replaced))

    def save(self) -> None:
        """Write the manifest atomically."""
        write_json(self.path, self.data)

    def update(self, **fields) -> None:
        """Add fields and rewrite the manifest."""
        self.data.update(fields)
        self.save()

    def finish(self, status: str = "completed", error: BaseException | None = None) -> None:
        """Record the end time, the files written (:meth:`record_files`) and the final status
        (with the error for ``failed``)."""
        self.data.update(status=status, finished=utc_now())
        try:
            self.record_files()
        except OSError:  # a vanished or unreadable file: the status still has to be written
            pass
        if error is not None:
            self.data["error"] = {"type": type(error).__name__, "message": str(error)}
        self.save()

    def __enter__(self) -> Manifest:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            self.finish("completed")
        else:
            status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
            try:
                self.finish(status, exc)
                says = f"{MANIFEST} says {status}"
            except OSError:  # e.g. disk full: the original error is the one to report
                says = (f"{MANIFEST} says {status}" if write_json_in_place(self.path, self.data)
                        else f"{MANIFEST} could not be updated (it may still say running)")
            if isinstance(exc, OSError) and exc.errno in _FULL:
                where = f" ({exc.filename})" if exc.filename else ""
                raise OSError(exc.errno, f"{exc.strerror}{where} while writing the results "
                                         f"into {self.out}: free space (or raise the file-size "
                                         f"limit) and rerun; {says}") from exc
