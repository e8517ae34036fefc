"""File helpers shared by the whole suite: atomic writes, canonical digests, JSON cleaning.

``dem_cases`` is the lowest layer that writes files (``analysis`` imports it, never the reverse),
so the one copy of each helper lives here and ``analysis`` imports it from ``splitbase.files``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_text", "canonical_digest", "json_clean",
           "read_toml", "write_json", "write_json_in_place"]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, fsync'd, renamed.

    A reader sees either the old file or the whole new one, never a partial write; an error
    (disk full, interrupt) leaves the old file in place and removes the temporary one.  An
    :class:`OSError` names ``path`` (a full disk's bare ``[Errno 28]`` names no file).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        if exc.filename is not None or exc.errno is None:
            raise
        raise OSError(exc.errno, f"{exc.strerror} (writing)", str(path)) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_save(path: str | os.PathLike, save) -> None:
    """Write ``path`` through ``save(tmp)`` (a library's own writer, e.g. pyvista's
    ``mesh.save``) into a temporary name in the same folder, renamed into place: a reader, or
    an interrupted write, never leaves half a file under the final name.  The temporary name
    keeps ``path``'s suffix, which such writers read the format from."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        save(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """:func:`atomic_write_bytes` of ``text`` encoded as UTF-8."""
    atomic_write_bytes(path, text.encode("utf-8"))


def canonical_digest(obj: Any, length: int = 12) -> str:
    """The first ``length`` hex digits of the SHA-256 of ``obj`` as canonical JSON.

    Canonical: keys sorted, no whitespace, objects JSON does not know written with ``repr``.
    Equal parameter sets give equal digests on every machine; this is the run directories' key.
    """
    blob = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(blob.encode()).hexdigest()[:length]


def json_clean(value: Any) -> Any:
    """``value`` made strict-JSON ready: NaN/inf → ``None``, numpy scalars and arrays → Python.

    Dicts, lists and tuples are cleaned recursively (tuples become lists); paths become strings.
    """
    if isinstance(value, dict):
        return {str(k): json_clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_clean(value.tolist())
    if isinstance(value, np.generic):
        return json_clean(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def write_json(path: str | os.PathLike, obj: Any, *, indent: int = 2) -> None:
    """Write ``json_clean(obj)`` atomically as UTF-8 JSON (non-ASCII kept), ending in a newline."""
    text = json.dumps(json_clean(obj), indent=indent, ensure_ascii=False, allow_nan=False)
    atomic_write_text(path, text + "\n")


def read_toml(path: str | os.PathLike, error: type[Exception] = ValueError) -> dict:
    """The mapping of a TOML file (cases, band configurations, sweep files).

    Raises
    ------
    error
        Naming the file, when it is not valid TOML or not UTF-8 text.
    OSError
        When it cannot be read (the callers say what the file was for).
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (TOML files are UTF-8): {exc}") from exc


def write_json_in_place(path: str | os.PathLike, obj: Any) -> bool:
    """Write ``json_clean(obj)`` over ``path`` in place, as compact JSON, when it fits in the
    blocks the file holds now: no block is allocated, so it works on a full disk where
    :func:`write_json` cannot.  For a last record (a failure) only: a crash while writing
    could leave half a file.  True when written."""
    data = json.dumps(json_clean(obj), separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False).encode("utf-8") + b"\n"
    try:
        with open(path, "r+b") as fh:
            st = os.fstat(fh.fileno())
            if len(data) > max(st.st_size, st.st_blocks * 512):
                return False
            fh.write(data)
            fh.truncate()
            fh.flush()
            os.fsync(fh.fileno())
    except OSError:
        return False
    return True
