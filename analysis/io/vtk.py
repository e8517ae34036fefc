"""Reader for ``dump custom/vtk`` output of LIGGGHTS (one file per frame).

What LIGGGHTS 3.8.0 (Debian, linked against VTK 9.1) writes, checked on the test data:

- ``dump ID all custom/vtk N post/name_*.vtk ...``: legacy VTK ``# vtk DataFile Version 5.1``,
  ASCII, ``DATASET POLYDATA`` with ``POINTS n float`` (single precision), ``VERTICES`` and
  ``POINT_DATA`` as a ``FIELD`` of arrays.  ``*.vtu`` gives an XML UnstructuredGrid with
  vertex cells (points Float32, float data Float64); ``*.vtp`` XML PolyData.
- Vector attributes are merged: ``vx vy vz`` -> one 3-component array ``v`` (likewise
  ``f``, ``omega``, ``tq``, ``angmom``, ``mu``); positions are the points, so ``x y z`` are
  not arrays of their own.
- The timestep is only in the file name (the ``*``).  The box is in a separate file,
  ``name_boundingBox_<timestep>.vtk`` (legacy RECTILINEAR_GRID) or ``.vtr`` (XML), next to
  each frame.  Boundary flags are not written anywhere: frames are non-periodic unless
  ``periodic=`` is given to :func:`analysis.read`.

The XML UnstructuredGrid (``.vtu``) is read with meshio; meshio 5.3 reads neither legacy
POLYDATA nor ``.vtp``/``.vtr``, so those go through pyvista (VTK's own readers).
"""

from __future__ import annotations

import glob
import re
import warnings
from pathlib import Path

import meshio.vtu
import numpy as np

from analysis.io.frame import (
    INT_COLUMNS,
    DumpFormatError,
    Frame,
    TruncatedFrameWarning,
    user_stacklevel,
)
from splitbase.extras import optional

__all__ = ["MissingBoxWarning", "VTKDumpReader", "timestep_from_name"]

#: 3-component arrays of dump custom/vtk and the per-component names of dump custom.
VECTORS = {
    "v": ("vx", "vy", "vz"),
    "f": ("fx", "fy", "fz"),
    "omega": ("omegax", "omegay", "omegaz"),
    "tq": ("tqx", "tqy", "tqz"),
    "angmom": ("angmomx", "angmomy", "angmomz"),
    "mu": ("mux", "muy", "muz"),
    "image": ("ix", "iy", "iz"),
}

_TS_RE = re.compile(r"(\d+)(?!.*\d)")


class MissingBoxWarning(UserWarning):
    """No ``*_boundingBox*`` file beside a VTK frame: the box is the points' bounding box."""


def timestep_from_name(path) -> int:
    """The timestep LIGGGHTS put in place of ``*``: the last integer in the file name."""
    m = _TS_RE.search(Path(path).stem)
    if m is None:
        raise DumpFormatError("no timestep (integer) in the file name of a VTK dump", path)
    return int(m.group(1))


def _box_file(path: Path, timestep: int) -> Path | None:
    name = path.name
    ts = str(timestep)
    k = name.rfind(ts)
    prefix = name[:k]
    candidates = [prefix + "boundingBox_" + ts, prefix.rstrip("_") + "_boundingBox_" + ts,
                  prefix + "_boundingBox" + ts]
    for stem in candidates:
        for ext in (".vtk", ".vtr", ".vtu"):
            p = path.with_name(stem + ext)
            if p.is_file():
                return p
    # any other placement of "boundingBox" around the same prefix and timestep
    base = prefix.rstrip("_")
    for p in sorted(path.parent.glob(f"{glob.escape(base)}*boundingBox*{ts}.*")):
        m = _TS_RE.search(p.stem)
        if p.suffix.lower() in (".vtk", ".vtr", ".vtu") and m and int(m.group(1)) == timestep:
            return p
    return None


def legacy_incomplete(path) -> str | None:
    """Why a legacy ASCII ``.vtk`` frame is incomplete, or None when it is whole.

    VTK's legacy reader does not notice a file cut short (a run killed while writing, or still
    writing): it zero-fills the missing values or drops the missing arrays without an error.
    This walks the sections LIGGGHTS writes (``POINTS n``: 3n values, ``VERTICES a b`` with
    ``OFFSETS`` (a values) and ``CONNECTIVITY`` (b values), ``FIELD name k`` with k arrays
    ``name ncomp ntuples type``) and counts the values; the file must also end with a newline.
    Binary legacy files are not checked.
    """
    data = Path(path).read_bytes()
    if not data:
        return "the file is empty"
    head = data[:400].upper()
    if b"BINARY" in head.split(b"DATASET")[0]:
        return None
    if not data.endswith(b"\n"):
        return "the last line is cut short"
    need = 0  # values still expected in the current section
    what = ""
    arrays = 0  # FIELD arrays still to come
    cells = None  # (offsets, connectivity) of a VERTICES/... header
    seen = set()
    for raw in data.decode("ascii", "replace").splitlines()[4:]:
        tok = raw.split()
        if not tok:
            continue
        if need > 0:
            need -= len(tok)
            if need < 0:
                return f"section {what} holds more values than declared"
            continue
        key = tok[0].upper()
        try:
            if cells is not None and key not in ("OFFSETS", "CONNECTIVITY"):
                # legacy format < 5: the cell list follows its header directly
                need, what, cells = cells[1] - len(tok), "cells", None
                if need < 0:
                    return "section cells holds more values than declared"
                continue
            seen.add(key)
            if key == "POINTS":
                need, what = 3 * int(tok[1]), "POINTS"
            elif key in ("VERTICES", "LINES", "POLYGONS", "CELLS"):
                cells = (int(tok[1]), int(tok[2]))
            elif key == "OFFSETS":
                need, what = cells[0], key
            elif key == "CONNECTIVITY":
                need, what, cells = cells[1], key, None
            elif key in ("POINT_DATA", "CELL_DATA", "METADATA", "INFORMATION", "NAME", "DATA"):
                continue
            elif key == "FIELD":
                arrays = int(tok[2])
            elif arrays > 0 and len(tok) == 4:
                need, what = int(tok[1]) * int(tok[2]), f"array {tok[0]}"
                arrays -= 1
            else:
                return f"unexpected line {raw[:60]!r}"
        except (IndexError, ValueError, TypeError):
            return f"malformed section header {raw[:60]!r}"
    if need > 0:
        return f"{need} values of {what} are missing"
    if "POINTS" not in seen:
        return "no POINTS section"
    if cells is not None or ("OFFSETS" in seen) != ("CONNECTIVITY" in seen):
        return "the cell list is missing"
    if "POINT_DATA" in seen and "FIELD" not in seen:
        return "the point data are missing"
    if arrays > 0:
        return f"{arrays} point-data arrays are missing"
    return None


def _read_mesh(path: Path):
    """Points (n, 3) float64 and point-data dict of a VTK dump frame."""
    suffix = path.suffix.lower()
    if suffix == ".vtk":
        why = legacy_incomplete(path)
        if why is not None:
            raise DumpFormatError(f"incomplete legacy VTK file: {why}", path)
    if suffix == ".vtu":
        try:
            # the format's own reader: meshio.read() prints and calls sys.exit on failure
            mesh = meshio.vtu.read(path)
        except Exception as exc:  # meshio raises ReadError and assorted parser errors
            raise DumpFormatError(f"meshio cannot read it: {exc}", path) from exc
        return np.asarray(mesh.points, dtype=np.float64), dict(mesh.point_data)
    with optional("viz", "reading legacy VTK and .vtp dumps"):
        import pyvista

    try:
        # VTK reports most read errors through its log only: turn them into exceptions
        with pyvista.VtkErrorCatcher(raise_errors=True):
            mesh = pyvista.read(path)
    except Exception as exc:  # VTK reader errors
        raise DumpFormatError(f"VTK cannot read it: {exc}", path) from exc
    if mesh.n_points == 0 and path.stat().st_size > 200:
        raise DumpFormatError("VTK read no points from it", path)
    data = {k: np.asarray(mesh.point_data[k]) for k in mesh.point_data.keys()}
    return np.asarray(mesh.points, dtype=np.float64), data


def _read_box(path: Path) -> np.ndarray:
    with optional("viz", "reading legacy VTK and .vtp dumps"):
        import pyvista

    try:
        b = pyvista.read(path).bounds
    except Exception as exc:
        raise DumpFormatError(f"cannot read the bounding box: {exc}", path) from exc
    return np.array([[b[0], b[1]], [b[2], b[3]], [b[4], b[5]]], dtype=np.float64)


class VTKDumpReader:
    """Index (by file name) and read ``dump custom/vtk`` frames.

    Parameters
    ----------
    paths : list of path
        One file per frame; ordered by the timestep in the names.
    columns, id_column, periodic
        As in :func:`analysis.read`.
    """

    format = "vtk"

    def __init__(self, paths, columns=None, id_column=None, periodic=None):
        paths = [Path(p) for p in paths]
        paths = [p for p in paths if "boundingBox" not in p.name]
        if not paths:
            raise ValueError("no VTK frame files (only *_boundingBox* files were given)")
        self._files = sorted(((timestep_from_name(p), p) for p in paths), key=lambda t: t[0])
        steps = [t for t, _ in self._files]
        if len(set(steps)) != len(steps):
            raise DumpFormatError("two VTK files carry the same timestep", paths[0].parent)
        # the newest frame may still be written (or was cut by a kill): skip it, as the text
        # reader skips a truncated last frame; an incomplete earlier frame is an error on read
        if len(self._files) > 1:
            ts, last = self._files[-1]
            _, pdata0 = _read_mesh(self._files[0][1])  # an error here is the first file's
            try:
                _, pdata = _read_mesh(last)
                lost = sorted(set(pdata0) - set(pdata))
                if lost:
                    raise DumpFormatError(f"arrays {lost} of the first frame are missing", last)
            except DumpFormatError as exc:
                warnings.warn(f"{last}: last frame (timestep {ts}) skipped: {exc.reason}",
                              TruncatedFrameWarning, stacklevel=user_stacklevel())
                self._files.pop()
        self.paths = [p for _, p in self._files]
        self.path = self.paths[0] if len(self.paths) == 1 else self.paths[0].parent
        self._periodic = (False, False, False) if periodic is None else tuple(
            bool(p) for p in periodic)
        self.requested = None if columns is None else tuple(columns)
        self.id_column = id_column
        first = self._columns_of(0)
        self.id_column = id_column if id_column is not None else ("id" if "id" in first else None)
        if self.requested is not None:
            missing = [c for c in self.requested if c not in first]
            if missing:
                raise ValueError(
                    f"columns {missing} are not in {self.paths[0]}; available: "
                    f"{', '.join(first)}")
            self.columns = self._select(first)
        else:
            self.columns = first

    @property
    def n_frames(self) -> int:
        return len(self._files)

    def timestep(self, i: int) -> int:
        return self._files[i][0]

    def _columns_of(self, i):
        return tuple(self._load(i)[0])

    def _select(self, names):
        out = list(self.requested)
        if self.id_column and self.id_column in names and self.id_column not in out:
            out.insert(0, self.id_column)
        return tuple(out)

    def _load(self, i):
        ts, path = self._files[i]
        points, pdata = _read_mesh(path)
        data = {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]}
        for name, arr in pdata.items():
            arr = np.asarray(arr)
            if arr.ndim == 2 and arr.shape[1] == 1:
                arr = arr[:, 0]
            if arr.ndim == 1:
                data[name] = arr
            elif arr.ndim == 2:
                names = VECTORS.get(name) or tuple(f"{name}[{k + 1}]" for k in range(arr.shape[1]))
                if len(names) != arr.shape[1]:
                    names = tuple(f"{name}[{k + 1}]" for k in range(arr.shape[1]))
                for k, c in enumerate(names):
                    data[c] = arr[:, k]
            else:
                raise DumpFormatError(f"array {name!r} has shape {arr.shape}", path, frame=i,
                                      timestep=ts)
        for name in list(data):
            data[name] = (data[name].astype(np.int64) if name in INT_COLUMNS
                          else data[name].astype(np.float64))
        return data, ts, path, points

    def read_frame(self, i: int) -> Frame:
        data, ts, path, points = self._load(i)
        if self.requested is not None:
            names = self._select(tuple(data))
            missing = [c for c in names if c not in data]
            if missing:
                raise DumpFormatError(f"columns {missing} are missing", path, frame=i,
                                      timestep=ts)
            data = {c: data[c] for c in names}
        if self.id_column and self.id_column in data:
            order = np.argsort(data[self.id_column], kind="stable")
            data = {k: v[order] for k, v in data.items()}
        box_path = _box_file(path, ts)
        if box_path is not None:
            box = _read_box(box_path)
        else:
            warnings.warn(f"{path}: no boundingBox file beside it; using the bounds of the "
                          f"points as the box", MissingBoxWarning, stacklevel=user_stacklevel())
            box = (np.column_stack([points.min(axis=0), points.max(axis=0)]) if len(points)
                   else np.zeros((3, 2)) + [0.0, 1.0])
        return Frame(ts, box, self._periodic, data, source=str(path))
