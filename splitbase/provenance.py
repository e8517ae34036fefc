"""Provenance of every result: ``manifest.json`` in each output directory a command writes.

A manifest records what made the directory's files — the command, its arguments, the inputs
(paths with sizes and modification times, SHA-256 digests of small files, the content hashes
of run directories, ensembles and band configurations), the package version and git commit,
the versions of the numerical libraries and LIGGGHTS, start and end time and the status
(``running`` → ``completed`` or ``failed``).

It also guards the directory: :meth:`Manifest.claim` refuses a directory that holds another
command's results or results of other inputs (unless ``force``), and clears the old results
before the new ones are written, so no stale file survives a rerun.

It lives in the neutral base (:mod:`splitbase`): ``dem_cases`` and ``analysis`` both write
manifests.
"""

from __future__ import annotations

import datetime as _dt
import errno
import functools
import hashlib
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from .environment import liggghts_info
from .files import canonical_digest, write_json, write_json_in_place

__all__ = ["MANIFEST", "SMALL_FILE", "Manifest", "OutputConflict", "describe_input",
           "git_commit", "library_versions", "package_version", "provenance", "read_manifest",
           "utc_now"]

MANIFEST = "manifest.json"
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


@functools.lru_cache(maxsize=1)
def package_version() -> str:
    """The installed ``splitbottom`` version, or ``"unknown"``."""
    try:
        return metadata.version("splitbottom")
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The git commit of the source checkout this package runs from (``+dirty`` when it has
    uncommitted changes), or ``"unknown"`` outside a checkout or without git."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10, stdin=subprocess.DEVNULL)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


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
                "hash": canonical_digest(m.get("identity"))}
    return {"kind": "directory"}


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

    def conflict(self) -> str | None:
        """Why ``out`` may not be written without ``force`` (None when it may)."""
        old = read_manifest(self.out)
        if old is None:
            entries = [p.name for p in self.out.iterdir()] if self.out.is_dir() else []
            if not entries or (self.legacy and set(entries) <= self.legacy):
                return None
            return (f"{self.out} is not empty and has no {MANIFEST} (files not written by a "
                    f"splitbottom command: {', '.join(sorted(entries)[:5])}"
                    f"{' ...' if len(entries) > 5 else ''})")
        if old.get("identity") != self.data["identity"]:
            return (f"{self.out} holds the results of {_describe(old)}; this is "
                    f"{_describe(self.data)}")
        return None

    def claim(self, *, force: bool = False, keep: Iterable[str] = (),
              clear: bool = True) -> Manifest:
        """Check the directory, clear old results and write the manifest (status running).

        Parameters
        ----------
        force : bool
            Write into a directory holding other results: they are removed first.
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
                                 f"directory, or pass {self.flag} to remove the old results "
                                 f"first")
        if reason is not None:
            self._clear(keep=())
        elif clear:
            self._clear(keep=set(keep))
        self.out.mkdir(parents=True, exist_ok=True)
        self.save()
        return self

    def _clear(self, keep: Iterable[str]) -> None:
        if not self.out.is_dir():
            return
        keep = set(keep) | {MANIFEST}
        if (self.out / ".git").exists() or self.out.resolve() in (Path.home().resolve(),
                                                                 Path("/")):
            raise OutputConflict(f"{self.out}: refusing to clear a home, root or git "
                                 f"directory; choose an output directory of its own")
        for p in self.out.iterdir():
            if p.name in keep:
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()

    def save(self) -> None:
        """Write the manifest atomically."""
        write_json(self.path, self.data)

    def update(self, **fields) -> None:
        """Add fields and rewrite the manifest."""
        self.data.update(fields)
        self.save()

    def finish(self, status: str = "completed", error: BaseException | None = None) -> None:
        """Record the end time and the final status (with the error for ``failed``)."""
        self.data.update(status=status, finished=utc_now())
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
