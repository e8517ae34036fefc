"""Readers for LIGGGHTS text dumps: ``dump custom`` (``ITEM: ATOMS``) and ``dump local``
(``ITEM: ENTRIES``), plain or gzip, one file with many frames or one file per frame.

The reader scans each file once for the ``ITEM: TIMESTEP`` lines and records each frame's byte
offset and header (timestep, count, box, boundary flags, columns) without parsing the data
lines: plain files are memory-mapped and searched with ``mmap.find`` (about 1.5 GB/s; line
numbers are counted only when an error message needs one, and the data lines only for the
last frame, to detect truncation); gzip files are decompressed once, in chunks, into a
temporary file that is then scanned and read the same way (removed by ``close``).  A frame is
parsed only when it is accessed, by the numba tokenizer of :mod:`analysis.io._tokenize`
(which skips unrequested columns), with a general slow path (``float()`` per field) for what
the tokenizer does not handle, which also locates errors to the line.
"""

from __future__ import annotations

import gzip
import mmap
import os
import re
import tempfile
import warnings
import weakref
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.io import _tokenize
from analysis.io.frame import (
    INT_COLUMNS,
    DumpFormatError,
    Frame,
    TruncatedFrameWarning,
    user_stacklevel,
)

__all__ = ["TextDumpReader", "is_gzip", "sniff_text"]

MARKER = b"ITEM: TIMESTEP"
CHUNK = 1 << 22  # 4 MiB of (uncompressed) text per read while scanning
GZIP_MAGIC = b"\x1f\x8b"

#: Scaled column -> the box-unit column it is converted to when the latter is requested.
SCALED = {"x": "xs", "y": "ys", "z": "zs", "xu": "xsu", "yu": "ysu", "zu": "zsu"}


def is_gzip(path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(2) == GZIP_MAGIC


def _open(path):
    return gzip.open(path, "rb") if is_gzip(path) else open(path, "rb")


def _chunks(path, size=CHUNK):
    """Yield the (uncompressed) content of a plain or gzip file in pieces of about ``size``.

    For gzip, the stream is decompressed with :mod:`zlib` (multi-member files included) so
    that a file cut short -- a run killed while writing -- yields everything up to the cut
    instead of raising like :class:`gzip.GzipFile`.
    """
    with open(path, "rb") as fh:
        if fh.read(2) != GZIP_MAGIC:
            fh.seek(0)
            while chunk := fh.read(size):
                yield chunk
            return
        fh.seek(0)
        dec = zlib.decompressobj(wbits=31)
        done = 0
        while raw := fh.read(size // 4):
            while raw:
                try:
                    out = dec.decompress(raw)
                except zlib.error as exc:
                    where = f" after {done} uncompressed bytes" if done else ""
                    raise DumpFormatError(f"corrupt gzip data ({exc}){where}; the file is "
                                          f"damaged", path) from None
                done += len(out)
                if out:
                    yield out
                if dec.eof:  # another gzip member may follow
                    raw = dec.unused_data
                    dec = zlib.decompressobj(wbits=31)
                else:
                    raw = b""
        tail = dec.flush()
        if tail:
            yield tail


def _check_names_against_headers(paths, frames) -> None:
    """Refuse files (one frame each) whose names number them in another order than their
    TIMESTEP headers (``dump.*.txt`` of LIGGGHTS names each file by its timestep): a renamed or
    mixed-up file would otherwise be silently reordered."""
    by_file: dict[int, list] = {}
    for f in frames:
        by_file.setdefault(f.file, []).append(f.timestep)
    nums = {}
    for i, p in enumerate(paths):
        found = re.findall(r"\d+", Path(p).name)
        if not found or len(by_file.get(i, [])) != 1:
            return
        nums[i] = int(found[-1])
    order = sorted(nums, key=lambda i: (nums[i], i))
    for a, b in zip(order, order[1:], strict=False):
        if by_file[a][0] > by_file[b][0]:
            raise DumpFormatError(
                f"the file names and TIMESTEP headers disagree: {Path(paths[a]).name} (named "
                f"{nums[a]}) holds timestep {by_file[a][0]}, {Path(paths[b]).name} (named "
                f"{nums[b]}) holds timestep {by_file[b][0]}; rename or remove the mixed-up "
                f"file", paths[b])


def sniff_text(path) -> str | None:
    """``"custom"`` or ``"local"`` for a LIGGGHTS text dump (plain or gzip), else None."""
    try:
        with _open(path) as fh:
            head = fh.read(4096)
    except zlib.error as exc:
        raise DumpFormatError(f"corrupt gzip data ({exc}); the file is damaged", path) from None
    except (OSError, EOFError):
        return None
    if not head.startswith(MARKER):
        return None
    if b"ITEM: NUMBER OF ENTRIES" in head or b"ITEM: ENTRIES" in head:
        return "local"
    return "custom"


@dataclass(frozen=True)
class FrameIndex:
    """Where a frame is and what its header says (made by the scan, no data parsed)."""

    file: int  # index into the reader's file list
    start: int  # byte offset of "ITEM: TIMESTEP" in the uncompressed stream
    data_start: int  # byte offset of the first data line
    end: int  # byte offset just past the frame
    line: int | None  # 1-based line number of "ITEM: TIMESTEP" (None: count on demand)
    data_lines: int | None  # newline-terminated lines in the data (None: not counted)
    timestep: int
    n: int
    box: tuple
    boundary: tuple
    columns: tuple


def _header_error(reason, path, frame, timestep, line):
    return DumpFormatError(reason, path, frame=frame, timestep=timestep, line=line)


def _parse_header(lines: list[bytes], path, frame: int, line0: int, kind: str):
    """Parse the 9 header lines of a frame; returns (timestep, n, box, boundary, columns)."""
    count_item = b"ITEM: NUMBER OF ATOMS" if kind == "custom" else b"ITEM: NUMBER OF ENTRIES"
    body_item = b"ITEM: ATOMS" if kind == "custom" else b"ITEM: ENTRIES"
    timestep = None
    try:
        timestep = int(lines[1])
    except ValueError:
        raise _header_error(
            f"timestep {lines[1].decode(errors='replace').strip()!r} is not an integer",
            path, frame, None, line0 + 1) from None
    if not lines[2].startswith(count_item):
        raise _header_error(
            f"expected {count_item.decode()!r}, found {lines[2].decode(errors='replace')!r}",
            path, frame, timestep, line0 + 2)
    try:
        n = int(lines[3])
    except ValueError:
        raise _header_error(
            f"count {lines[3].decode(errors='replace').strip()!r} is not an integer",
            path, frame, timestep, line0 + 3) from None
    if n < 0:
        raise _header_error(f"negative count {n}", path, frame, timestep, line0 + 3)
    if not lines[4].startswith(b"ITEM: BOX BOUNDS"):
        raise _header_error(
            f"expected 'ITEM: BOX BOUNDS', found {lines[4].decode(errors='replace')!r}",
            path, frame, timestep, line0 + 4)
    flags = lines[4][len(b"ITEM: BOX BOUNDS"):].decode(errors="replace").split()
    if flags[:3] == ["xy", "xz", "yz"]:
        raise _header_error(
            "triclinic box (tilt factors xy xz yz) is not supported; only orthogonal boxes "
            "are read", path, frame, timestep, line0 + 4)
    if len(flags) == 0:
        flags = ["pp", "pp", "pp"]
    if len(flags) != 3 or any(len(f) != 2 or set(f) - set("pfsm") for f in flags):
        raise _header_error(
            f"boundary flags {' '.join(flags)!r} are not three of pp/ff/fm/ss...",
            path, frame, timestep, line0 + 4)
    box = []
    for k in range(3):
        vals = lines[5 + k].split()
        if len(vals) != 2:
            raise _header_error(
                f"box bounds line has {len(vals)} values, expected 2 (lo hi)"
                + ("; 3 values mean a triclinic box, which is not supported"
                   if len(vals) == 3 else ""),
                path, frame, timestep, line0 + 5 + k)
        try:
            box.append((float(vals[0]), float(vals[1])))
        except ValueError:
            raise _header_error(
                f"box bounds {lines[5 + k].decode(errors='replace').strip()!r} are not numbers",
                path, frame, timestep, line0 + 5 + k) from None
    if not lines[8].startswith(body_item):
        raise _header_error(
            f"expected {body_item.decode()!r}, found {lines[8].decode(errors='replace')!r}",
            path, frame, timestep, line0 + 8)
    columns = tuple(lines[8][len(body_item):].decode(errors="replace").split())
    if not columns:
        raise _header_error("no column names", path, frame, timestep, line0 + 8)
    if len(set(columns)) != len(columns):
        raise _header_error(
            f"duplicate column names in {' '.join(columns)!r}", path, frame, timestep,
            line0 + 8)
    return timestep, n, tuple(box), tuple(flags), columns


HEADER_LINES = 9


def scan(path, file_index: int, kind: str, frame_base: int = 0):
    """Index the frames of one text dump in one pass: ``(frames, truncated)``.

    Plain files are memory-mapped and searched for the markers without copying or counting
    lines (line numbers are counted only when an error message needs them); a gzip file must be
    decompressed first (:class:`TextDumpReader` does).  ``truncated`` says why the last frame
    was dropped, or is None.
    """
    if is_gzip(path):
        raise ValueError(f"scan: {path} is gzip-compressed; decompress it first "
                         "(TextDumpReader does, into a temporary file)")
    return _scan_plain(path, file_index, kind, frame_base)


def count_lines(path, offset: int) -> int:
    """Newlines in the first ``offset`` (uncompressed) bytes of a file."""
    total = 0
    done = 0
    for chunk in _chunks(path):
        take = chunk[: offset - done]
        total += take.count(b"\n")
        done += len(take)
        if done >= offset:
            break
    return total


def _scan_plain(path, file_index, kind, frame_base):
    frames: list[FrameIndex] = []
    truncated = None
    with open(path, "rb") as fh:
        size = fh.seek(0, 2)
        if size == 0:
            return frames, "the file is empty"
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            # find the first byte with memchr (~15 GB/s; a 14-byte find runs at ~1.5 GB/s)
            # and check the marker there: "I" starts only ITEM lines in numeric data
            starts = []
            k = mm.find(b"I", 0)
            while k >= 0:
                if mm[k:k + len(MARKER)] == MARKER and (k == 0 or mm[k - 1] == 0x0A):
                    starts.append(k)
                    k = mm.find(b"I", k + len(MARKER))
                else:
                    k = mm.find(b"I", k + 1)
            for j, k in enumerate(starts):
                end = starts[j + 1] if j + 1 < len(starts) else size
                p = k
                ends = []
                for _ in range(HEADER_LINES):
                    q = mm.find(b"\n", p, end)
                    if q < 0:
                        break
                    ends.append(q)
                    p = q + 1
                if len(ends) < HEADER_LINES:
                    if j + 1 == len(starts):
                        line = 1 + count_lines(path, k)
                        truncated = (f"header of frame {frame_base + len(frames)} "
                                     f"(line {line}) is incomplete")
                        break
                    raise DumpFormatError(
                        "incomplete header (fewer than 9 lines before the next frame)", path,
                        frame=frame_base + j, line=1 + count_lines(path, k))
                lines = []
                s = k
                for q in ends:
                    lines.append(mm[s:q])
                    s = q + 1
                try:
                    timestep, n, box, boundary, columns = _parse_header(
                        lines, path, frame_base + j, 1, kind)
                except DumpFormatError as exc:  # put the real line number in
                    line = count_lines(path, k) + exc.line
                    raise DumpFormatError(exc.reason, path, frame=exc.frame,
                                          timestep=exc.timestep, line=line) from None
                data_lines = None
                if j + 1 == len(starts):  # the last frame: is it complete?
                    block = np.frombuffer(mm, dtype=np.uint8, count=end - p, offset=p)
                    data_lines = int(np.count_nonzero(block == 0x0A))
                    del block
                    last = mm[mm.rfind(b"\n", p, end) + 1:end] if data_lines else mm[p:end]
                    if last.strip() and len(last.split()) == len(columns):
                        data_lines += 1  # a complete last line without its newline
                    if data_lines < n:
                        truncated = (f"frame {frame_base + len(frames)} (timestep "
                                     f"{timestep}) has {data_lines} of {n} data lines")
                        break
                frames.append(FrameIndex(
                    file=file_index, start=k, data_start=p, end=end, line=None,
                    data_lines=data_lines, timestep=timestep, n=n, box=box,
                    boundary=boundary, columns=columns))
    if not frames and truncated is None and not starts:
        raise DumpFormatError("no 'ITEM: TIMESTEP' line: not a LIGGGHTS text dump", path)
    return frames, truncated


def _decompress_to_temp(path) -> Path:
    """Decompress a gzip file (cut-short files up to the cut) into a temporary file."""
    fd, name = tempfile.mkstemp(prefix=f"{Path(path).name}.", suffix=".dump")
    try:
        with os.fdopen(fd, "wb") as out:
            for chunk in _chunks(path):
                out.write(chunk)
    except BaseException:
        os.unlink(name)
        raise
    return Path(name)


def _remove_files(paths):
    for p in paths:
        try:
            os.unlink(p)
        except OSError:
            pass
    paths.clear()


class TextDumpReader:
    """Index and read LIGGGHTS ``dump custom`` / ``dump local`` text files.

    Parameters
    ----------
    paths : list of path
        One file (many frames) or several (one or more frames each; ordered by timestep).
    kind : {"custom", "local"}
        ``dump custom`` (``ITEM: ATOMS``) or ``dump local`` (``ITEM: ENTRIES``).
    columns : sequence of str, optional
        Read only these columns (``id`` is always added when the dump has it, to sort).
        ``x``/``y``/``z`` may be asked for in a dump with scaled ``xs``/``ys``/``zs``.
    id_column : str, optional
        Column the rows are sorted by (default ``"id"`` when present).
    periodic : tuple of 3 bool, optional
        Override the periodicity read from the boundary flags.
    """

    def __init__(self, paths, kind="custom", columns=None, id_column=None, periodic=None):
        if kind not in ("custom", "local"):
            raise ValueError(f"kind must be 'custom' or 'local', got {kind!r}")
        self.format = kind
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise ValueError("no files to read")
        self.path = self.paths[0] if len(self.paths) == 1 else self.paths[0].parent
        self._gz = [is_gzip(p) for p in self.paths]
        self._periodic = None if periodic is None else tuple(bool(p) for p in periodic)
        # gzip files are decompressed once, into a temporary file that is then indexed and
        # read like a plain dump (memory-mapped scan, direct reads); removed on close
        self._data = list(self.paths)
        self._tmp: list[Path] = []
        self._finalizer = weakref.finalize(self, _remove_files, self._tmp)
        frames: list[FrameIndex] = []
        truncated = []
        for i, p in enumerate(self.paths):
            base = len(frames) if len(self.paths) == 1 else 0
            if self._gz[i]:
                self._data[i] = _decompress_to_temp(p)
                self._tmp.append(self._data[i])
                try:
                    fr, tr = _scan_plain(self._data[i], i, kind, base)
                except DumpFormatError as exc:  # name the .gz file, not the temporary one
                    raise DumpFormatError(exc.reason, p, frame=exc.frame,
                                          timestep=exc.timestep, line=exc.line) from None
            else:
                fr, tr = scan(p, i, kind, frame_base=base)
            frames.extend(fr)
            if tr:
                truncated.append((i, p, tr))
        if len(self.paths) > 1:
            _check_names_against_headers(self.paths, frames)
            frames.sort(key=lambda f: f.timestep)
        for _, p, why in truncated:
            # the last frame of this file is incomplete: a run still writing, or killed (and
            # perhaps restarted into the next file of a pattern); its complete frames are kept
            warnings.warn(
                f"{p}: {why}; the truncated frame is skipped ({len(frames)} complete "
                f"frames are read)", TruncatedFrameWarning, stacklevel=user_stacklevel())
        if not frames:
            raise DumpFormatError("no complete frame", self.paths[0])
        self._frames = frames
        self.columns = frames[0].columns
        self.id_column = id_column if id_column is not None else (
            "id" if "id" in self.columns else None)
        if self.id_column is not None and self.id_column not in self.columns:
            raise ValueError(
                f"id_column {self.id_column!r} is not a column of {self.paths[0]}; "
                f"columns: {', '.join(self.columns)}")
        self.requested = None if columns is None else tuple(columns)
        if self.requested is not None:
            missing = [c for c in self.requested
                       if c not in self.columns and SCALED.get(c) not in self.columns]
            if missing:
                raise ValueError(
                    f"columns {missing} are not in {self.paths[0]}; available: "
                    f"{', '.join(self.columns)}")
            self.columns = tuple(self._output_names(self.columns))

    # -- index -----------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return len(self._frames)

    def timestep(self, i: int) -> int:
        return self._frames[i].timestep

    def index(self, i: int) -> FrameIndex:
        return self._frames[i]

    def _output_names(self, file_columns):
        names = list(self.requested)
        if self.id_column and self.id_column in file_columns and self.id_column not in names:
            names.insert(0, self.id_column)
        return names

    # -- frames ----------------------------------------------------------------------------
    def _data_path(self, i: int) -> Path:
        """The plain file holding file i's text (its temporary copy for gzip, decompressed
        again when :meth:`close` removed it)."""
        path = self._data[i]
        if self._gz[i] and not path.exists():
            path = self._data[i] = _decompress_to_temp(self.paths[i])
            if not self._finalizer.alive:
                self._tmp = []
                self._finalizer = weakref.finalize(self, _remove_files, self._tmp)
            self._tmp.append(path)
        return path

    def _raw(self, fi: FrameIndex) -> np.ndarray:
        """The data lines of a frame as uint8, plus one NUL sentinel byte."""
        path = self._data_path(fi.file)
        size = fi.end - fi.data_start
        buf = np.empty(size + 1, dtype=np.uint8)
        view = memoryview(buf)[:size]
        got = 0
        with open(path, "rb", buffering=0) as fh:
            fh.seek(fi.data_start)
            while got < size:
                k = fh.readinto(view[got:])
                if not k:
                    break
                got += k
        if got != size:
            raise DumpFormatError(f"file shrank while reading ({got} of {size} bytes)",
                                  self.paths[fi.file], timestep=fi.timestep)
        buf[size] = 0
        return buf

    def _line(self, i: int):
        """Line number of frame i's ``ITEM: TIMESTEP`` (a lazy callable for messages)."""
        fi = self._frames[i]
        if fi.line is not None:
            return fi.line
        return _LazyLine(self._data_path(fi.file), fi.start)

    def read_frame(self, i: int) -> Frame:
        fi = self._frames[i]
        path = self.paths[fi.file]
        frame_no = i

        def fail(reason, line):
            return DumpFormatError(reason, path, frame=frame_no, timestep=fi.timestep, line=line)

        line0 = self._line(i)
        data_line = line0 + HEADER_LINES
        if fi.data_lines is not None and fi.data_lines < fi.n:
            raise fail(f"{fi.data_lines} data lines, the header announces {fi.n}",
                       data_line + fi.data_lines)
        # which file columns to parse, and under which output name
        if self.requested is None:
            out_names = list(fi.columns)
            src = list(fi.columns)
        else:
            out_names = self._output_names(fi.columns)
            src = []
            for name in out_names:
                if name in fi.columns:
                    src.append(name)
                elif SCALED.get(name) in fi.columns:
                    src.append(SCALED[name])
                else:
                    raise fail(f"column {name!r} is missing; columns: {' '.join(fi.columns)}",
                               line0 + HEADER_LINES - 1)
        colmap = np.full(len(fi.columns), -1, dtype=np.int64)
        slot = {}
        for name in src:
            if name not in slot:
                slot[name] = len(slot)
                colmap[fi.columns.index(name)] = slot[name]
        raw = self._raw(fi)
        status, row, table = _tokenize.parse(raw, fi.n, len(fi.columns), colmap, len(slot))
        if status != _tokenize.OK:
            table = _slow_parse(raw[:-1].tobytes(), fi, colmap, len(slot), fail, data_line)
        lo = np.array([b[0] for b in fi.box])
        length = np.array([b[1] - b[0] for b in fi.box])
        data = {}
        for name, s in zip(out_names, src, strict=True):
            col = table[slot[s]]
            if s != name:  # scaled -> box units
                axis = "xyz".index(name[0])
                col = lo[axis] + col * length[axis]
            if name in INT_COLUMNS:
                col = col.astype(np.int64)
            data[name] = col
        if self.id_column is not None and self.id_column in data and fi.n > 1:
            order = id_order(data[self.id_column])
            if order is not None:
                data = {k: v[order] for k, v in data.items()}
            ids = data[self.id_column]
            dup = np.flatnonzero(ids[1:] == ids[:-1])
            if dup.size:
                raise fail(f"duplicate {self.id_column} {ids[dup[0]]}", None)
        periodic = self._periodic or tuple(b == "pp" for b in fi.boundary)
        return Frame(fi.timestep, fi.box, periodic, data, boundary=fi.boundary,
                     source=str(path))

    def close(self):
        """Remove the temporary decompressed copies of gzip files (a later frame read
        decompresses again)."""
        self._finalizer()


class _LazyLine:
    """A line number counted only when it is used (in an error message)."""

    def __init__(self, path, offset, delta=0):
        self.path, self.offset, self.delta = path, offset, delta

    def __add__(self, other):
        return _LazyLine(self.path, self.offset, self.delta + other)

    __radd__ = __add__

    def __int__(self):
        return 1 + count_lines(self.path, self.offset) + self.delta

    __index__ = __int__


def id_order(ids: np.ndarray) -> np.ndarray | None:
    """Permutation that sorts ``ids`` (None when already strictly increasing).

    LIGGGHTS ids are dense positive integers, so a scatter into ``ids - min`` (O(n)) replaces
    the O(n log n) argsort whenever the id range is at most 4 n; duplicates fall back to
    argsort so that the caller sees them side by side.
    """
    if ids.size < 2 or bool(np.all(ids[1:] > ids[:-1])):
        return None
    if ids.dtype.kind in "iu":
        lo = int(ids.min())
        span = int(ids.max()) - lo + 1
        if span <= 4 * ids.size:
            slots = np.full(span, -1, dtype=np.int64)
            slots[ids - lo] = np.arange(ids.size)
            order = slots[slots >= 0]
            if order.size == ids.size:
                return order
    return np.argsort(ids, kind="stable")


def _slow_parse(raw: bytes, fi: FrameIndex, colmap, nout, fail, data_line):
    """General parser (``float()`` per token) that also locates errors by line."""
    out = np.empty((nout, fi.n), dtype=np.float64)
    lines = raw.split(b"\n")
    ncols = len(fi.columns)
    want = [(j, int(k)) for j, k in enumerate(colmap) if k >= 0]
    n_lines = raw.count(b"\n") + (1 if raw and not raw.endswith(b"\n") else 0)
    while n_lines and not lines[n_lines - 1].strip():
        n_lines -= 1  # trailing blank lines
    if n_lines < fi.n:
        raise fail(f"{n_lines} data lines, the header announces {fi.n}", data_line + n_lines)
    for r in range(fi.n):
        if r >= len(lines):
            raise fail(f"{r} data lines, the header announces {fi.n}", data_line + r)
        toks = lines[r].split()
        if len(toks) != ncols:
            raise fail(f"{len(toks)} fields, the header names {ncols} columns "
                       f"({' '.join(fi.columns)})", data_line + r)
        for j, k in want:
            try:
                out[k, r] = float(toks[j])
            except ValueError:
                raise fail(
                    f"field {j + 1} ({fi.columns[j]}) = {toks[j].decode(errors='replace')!r} "
                    f"is not a number", data_line + r) from None
    rest = b"\n".join(lines[fi.n:])
    if rest.strip():
        extra = next(i for i, ln in enumerate(lines[fi.n:]) if ln.strip())
        raise fail(f"unexpected text after the {fi.n} announced data lines",
                   data_line + fi.n + extra)
    return out
