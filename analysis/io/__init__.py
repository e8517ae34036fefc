"""Readers for LIGGGHTS output: one :func:`read` for every dump flavour.

>>> import analysis
>>> traj = analysis.read("dump.shear")                 # doctest: +SKIP
>>> f = traj[-1]; f.timestep, f.n, f.box, f.periodic   # doctest: +SKIP
>>> f["x"], f.positions()                              # doctest: +SKIP

Formats (``format=`` names; ``None`` detects from the extension and the first line):

``custom``
    ``dump custom`` text (``ITEM: ATOMS ...``): one file with many frames, one file per frame
    (a ``dump.*`` glob pattern or a list of files, ordered by timestep), plain or gzip.
``local``
    ``dump local`` text (``ITEM: ENTRIES ...``), e.g. ``compute multisphere`` properties with
    one row per body; plain or gzip, one file or a pattern.
``vtk``
    ``dump custom/vtk`` files (legacy ``.vtk`` POLYDATA, XML ``.vtu``/``.vtp``), one file per
    frame, with the ``*_boundingBox*`` files LIGGGHTS writes beside them for the box.

Readers are registered by name and file extension (MDAnalysis ``get_reader_for``, meshio
``register_format``); :func:`register_format` adds one.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Callable, Sequence
from pathlib import Path

from analysis.io.frame import (
    DumpFormatError,
    Frame,
    Trajectory,
    TruncatedFrameWarning,
    UnknownFormatError,
)
from analysis.io.local import LocalDumpReader
from analysis.io.text import TextDumpReader, sniff_text
from analysis.io.unwrap import unwrap
from analysis.io.vtk import VTKDumpReader

__all__ = [
    "DumpFormatError",
    "Frame",
    "Trajectory",
    "TruncatedFrameWarning",
    "UnknownFormatError",
    "known_formats",
    "read",
    "register_format",
    "unwrap",
]

#: name -> factory(paths, **options) returning a reader (n_frames, timestep(i), read_frame(i)).
_READERS: dict[str, Callable] = {}
#: file extension (lower case, with the dot) -> format name
_EXTENSIONS: dict[str, str] = {}


def register_format(name: str, factory: Callable, extensions: Sequence[str] = ()) -> None:
    """Register a reader factory under ``name`` and for the given file extensions."""
    _READERS[name] = factory
    for ext in extensions:
        _EXTENSIONS[ext.lower()] = name


def known_formats() -> list[str]:
    """Names accepted by ``read(..., format=...)``."""
    return sorted(_READERS)


def _text_factory(kind):
    def factory(paths, columns=None, id_column=None, periodic=None):
        return TextDumpReader(paths, kind=kind, columns=columns, id_column=id_column,
                              periodic=periodic)

    return factory


def _vtk_factory(paths, columns=None, id_column=None, periodic=None):
    return VTKDumpReader(paths, columns=columns, id_column=id_column, periodic=periodic)


def _local_factory(paths, columns=None, id_column=None, periodic=None):
    return LocalDumpReader(paths, columns=columns, id_column=id_column, periodic=periodic)


register_format("custom", _text_factory("custom"))
register_format("local", _local_factory)
register_format("vtk", _vtk_factory, extensions=(".vtk", ".vtu", ".vtp"))


def _expand(path_or_pattern) -> list[Path]:
    if isinstance(path_or_pattern, (list, tuple)):
        paths = [Path(p) for p in path_or_pattern]
        if not paths:
            raise ValueError("read() was given an empty list of files")
    else:
        text = os.fspath(path_or_pattern)
        if any(ch in text for ch in "*?[") and not os.path.exists(text):
            paths = [Path(p) for p in sorted(glob.glob(text))]
            if not paths:
                raise FileNotFoundError(f"no file matches the pattern {text!r}")
        else:
            paths = [Path(text)]
    for p in paths:
        if p.is_dir():
            raise IsADirectoryError(
                f"{p} is a directory; pass a dump file, a glob pattern (e.g. '{p}/dump.*') or "
                f"a list of files")
        if not p.is_file():
            raise FileNotFoundError(f"no such dump file: {p}")
    return paths


def _detect(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    for s in reversed(suffixes):
        if s in _EXTENSIONS:
            return _EXTENSIONS[s]
        if s != ".gz":
            break
    kind = sniff_text(path)
    if kind is not None:
        return kind
    raise UnknownFormatError(
        f"cannot tell the format of {path} (not a LIGGGHTS text dump starting with "
        f"'ITEM: TIMESTEP', extension not one of {', '.join(sorted(_EXTENSIONS))}); "
        f"pass format= one of: {', '.join(known_formats())}"
    )


def read(path_or_pattern, format: str | None = None, columns=None, id_column=None,
         periodic=None) -> Trajectory:
    """Open a LIGGGHTS dump (or a set of one-frame files) as a lazy :class:`Trajectory`.

    The files are scanned once for the frame boundaries (byte offsets) and headers; frames
    are parsed only when accessed.  A truncated last frame is skipped with a
    :class:`TruncatedFrameWarning`.

    Parameters
    ----------
    path_or_pattern : str, path or list of paths
        A dump file (plain or ``.gz``), a glob pattern such as ``"post/dump.*.txt"`` (one file
        per frame; frames ordered by timestep), or a list of files.
    format : str, optional
        One of :func:`known_formats` (``"custom"``, ``"local"``, ``"vtk"``); by default
        detected from the extension and the first line.
    columns : sequence of str, optional
        Read only these columns (faster: the others are skipped unparsed).  ``id`` is added
        when the dump has it, because rows are sorted by id.  ``x``/``y``/``z`` may be asked
        for in a dump that has scaled ``xs``/``ys``/``zs``; they are converted.
    id_column : str, optional
        Column the rows of each frame are sorted by; default ``"id"`` when present (for
        ``dump local`` pass e.g. the column of ``compute multisphere property id_multisphere``).
    periodic : tuple of 3 bool, optional
        Override the periodicity (from the boundary flags of text dumps; VTK files carry none,
        so they default to non-periodic).

    Returns
    -------
    Trajectory
        Lazy sequence of :class:`Frame`.

    Raises
    ------
    UnknownFormatError
        (a ValueError) for an unknown ``format`` or an undetectable file; lists the formats.
    DumpFormatError
        (a ValueError) for a malformed file, naming the file, frame, timestep and line.
    FileNotFoundError
        When the file does not exist or the pattern matches nothing.
    """
    if format is not None and format not in _READERS:
        raise UnknownFormatError(
            f"unknown format {format!r}; known formats: {', '.join(known_formats())}"
        )
    if columns is not None:
        if isinstance(columns, (str, bytes)) or not all(isinstance(c, str) for c in columns):
            raise ValueError(
                f"columns must be a sequence of column names (str), got {columns!r}")
        columns = list(columns)
    if periodic is not None:
        periodic = tuple(periodic)
        if len(periodic) != 3:
            raise ValueError(f"periodic must have 3 entries (x, y, z), got {len(periodic)}")
    if id_column is not None and not isinstance(id_column, str):
        raise ValueError(f"id_column must be a column name (str), got {id_column!r}")
    paths = _expand(path_or_pattern)
    fmt = format or _detect(paths[0])
    reader = _READERS[fmt](paths, columns=columns, id_column=id_column, periodic=periodic)
    return Trajectory(reader)
