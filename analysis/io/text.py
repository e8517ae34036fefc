"""Readers for LIGGGHTS text dumps: ``dump custom`` (``ITEM: ATOMS``) and ``dump local``
(``ITEM: ENTRIES``), plain or gzip, one file with many frames or one file per frame.

The reader indexes each file once (:mod:`analysis.io.scan`: each frame's byte offsets and
header, no data line parsed): plain files are memory-mapped and searched; gzip files are
inflated once in a stream (:mod:`analysis.io.gzip_source`), and their frames are then read
at random inside the ``.gz`` through rapidgzip's seek index (a file cut short, damaged, of
several members, or without rapidgzip: a temporary decompressed copy, removed by ``close``).
A frame is parsed only when it is accessed, by the numba kernel of
:mod:`analysis.io._tokenize` (which skips unrequested columns, orders the rows by id and holds
no GIL, so that iteration parses the next frames ahead on threads), with a general slow path
(``float()`` per field) for what the kernel does not handle, which also locates errors to the
line.
"""

from __future__ import annotations

import collections
import itertools
import os
import re
import threading
import warnings
import weakref
import zlib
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
from analysis.io.gzip_source import (
    GzipSource,
    complete_single_member,
    decompress_to_temp,
    is_gzip,
    open_dump,
    rapidgzip_module,
    remove_files,
)
from analysis.io.scan import (
    HEADER_LINES,
    MARKER,
    FrameIndex,
    count_lines,
    scan,
    scan_plain,
    scan_stream,
)

__all__ = ["TextDumpReader", "default_workers", "id_order", "is_gzip", "sniff_text"]

#: Scaled column -> the box-unit column it is converted to when the latter is requested.
SCALED = {"x": "xs", "y": "ys", "z": "zs", "xu": "xsu", "yu": "ysu", "zu": "zsu"}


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
        with open_dump(path) as fh:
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
        # gzip files are inflated once to index them (rapidgzip keeps its seek index, and
        # frames are inflated again from the nearest seek point); without rapidgzip, they are
        # decompressed into a temporary file read like a plain dump, removed on close
        self._data = list(self.paths)
        self._sources: list[GzipSource | None] = [None] * len(self.paths)
        self._tmp: list[Path] = []
        self._finalizer = weakref.finalize(self, remove_files, self._tmp)
        self._local = threading.local()
        frames: list[FrameIndex] = []
        truncated = []
        for i, p in enumerate(self.paths):
            fr, tr = self._index_file(i, p, kind, len(frames) if len(self.paths) == 1 else 0)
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
    def _index_file(self, i, p, kind, base):
        """Scan file i: ``(frames, truncated)``."""
        if not self._gz[i]:
            return scan(p, i, kind, frame_base=base)
        if rapidgzip_module() is not None:
            source = GzipSource(p)
            weakref.finalize(self, source.close)
            try:
                fr, tr = scan_stream(source, p, i, kind, base)
                ok = complete_single_member(p, source.size)
            except DumpFormatError as exc:
                # a gzip error: the stream reader below says what it is and where
                ok, fr = False, exc
            except BaseException:
                source.close()
                raise
            if ok:
                self._sources[i] = source
                return fr, tr
            source.close()
            if isinstance(fr, DumpFormatError) and not fr.reason.startswith("corrupt gzip"):
                raise fr
            # cut short (a run killed while writing), damaged or of several members:
            # rapidgzip's index does not hold up to the cut; decompress into a temporary copy
        self._data[i] = decompress_to_temp(p)
        self._tmp.append(self._data[i])
        try:
            return scan_plain(self._data[i], i, kind, base)
        except DumpFormatError as exc:  # name the .gz file, not the temporary one
            raise DumpFormatError(exc.reason, p, frame=exc.frame, timestep=exc.timestep,
                                  line=exc.line) from None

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
            path = self._data[i] = decompress_to_temp(self.paths[i])
            if not self._finalizer.alive:
                self._tmp = []
                self._finalizer = weakref.finalize(self, remove_files, self._tmp)
            self._tmp.append(path)
        return path

    def _buffers(self, size: int, cells: int, nrows: int):
        """This thread's work arrays, grown as needed and reused between frames (fresh
        pages cost a page fault each, as much as parsing them): the text buffer (``size``
        bytes and the sentinel), the float scratch table and the ordering slots."""
        loc = self._local
        raw = getattr(loc, "raw", None)
        if raw is None or raw.size < size + 1:
            loc.raw = raw = np.empty(max(size + 1, int(1.25 * size)), dtype=np.uint8)
        scratch = getattr(loc, "scratch", None)
        if scratch is None or scratch.size < cells:
            loc.scratch = scratch = np.empty(max(cells, int(1.25 * cells)), dtype=np.float64)
        slots = getattr(loc, "slots", None)
        if slots is None or slots.size < 5 * nrows + 1:
            loc.slots = slots = np.empty(5 * nrows + 1, dtype=np.int64)
        return raw[:size + 1], scratch, slots

    def _raw(self, fi: FrameIndex, buf: np.ndarray | None = None) -> np.ndarray:
        """The data lines of a frame as uint8, plus one NUL sentinel byte (in ``buf`` when
        given, of that size + 1)."""
        size = fi.end - fi.data_start
        if buf is None:
            buf = np.empty(size + 1, dtype=np.uint8)
        view = memoryview(buf)[:size]
        source = self._sources[fi.file]
        if source is not None:
            got = source.readinto(fi.data_start, view)
        else:
            got = 0
            with open(self._data_path(fi.file), "rb", buffering=0) as fh:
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
        data = self._parse_fast(fi, colmap, slot, out_names, src)
        if data is None:
            data = self._parse_general(fi, colmap, slot, out_names, src, fail, data_line)
        periodic = self._periodic or tuple(b == "pp" for b in fi.boundary)
        return Frame(fi.timestep, fi.box, periodic, data, boundary=fi.boundary,
                     source=str(path))

    def _parse_fast(self, fi, colmap, slot, out_names, src):
        """The columns of a frame by the fused kernel (:func:`_tokenize.parse_frame`: parse,
        order by id, int64 columns; no GIL held), or None when it leaves the frame to
        :meth:`_parse_general` (a token off its exact fast path, an error, sparse or repeated
        ids)."""
        nout = len(slot)
        names = list(slot)  # parsed columns in slot order
        is_int = np.array([name in INT_COLUMNS for name in names], dtype=np.bool_)
        raw, scratch, slots = self._buffers(fi.end - fi.data_start, nout * fi.n, fi.n)
        self._raw(fi, raw)
        table = scratch[:nout * fi.n].reshape(nout, fi.n)
        id_slot = slot.get(self.id_column, -1) if self.id_column else -1
        out_f = np.empty((int(nout - is_int.sum()), fi.n), dtype=np.float64)
        out_i = np.empty((int(is_int.sum()), fi.n), dtype=np.int64)
        status, _ = _tokenize.parse_frame(raw, fi.n, len(fi.columns), colmap, id_slot, is_int,
                                          table, slots, out_f, out_i, _tokenize._POW10)
        if status != _tokenize.OK:
            return None
        where = {}
        kf = ki = 0
        for name, flag in zip(names, is_int, strict=True):
            if flag:
                where[name] = out_i[ki]
                ki += 1
            else:
                where[name] = out_f[kf]
                kf += 1
        return {name: _scaled(fi, name, where[s]) if s != name else where[s]
                for name, s in zip(out_names, src, strict=True)}

    def _parse_general(self, fi, colmap, slot, out_names, src, fail, data_line):
        """The columns of a frame by the general path: the tokenizer (or ``float()`` per
        field, which locates errors by line), then ``id_order``; reports repeated ids."""
        raw = self._raw(fi)
        status, row, table = _tokenize.parse(raw, fi.n, len(fi.columns), colmap, len(slot))
        if status != _tokenize.OK:
            table = _slow_parse(raw[:-1].tobytes(), fi, colmap, len(slot), fail, data_line)
        data = {}
        for name, s in zip(out_names, src, strict=True):
            col = table[slot[s]]
            if s != name:  # scaled -> box units
                col = _scaled(fi, name, col)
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
        return data

    def iter_frames(self, indices, workers: int | None = None):
        """Yield the frames ``indices`` in order, parsed ahead by a pool of threads (the
        kernel and the reads release the GIL): up to ``workers`` frames are in flight, so
        memory stays that of a few frames however many are read.

        Parameters
        ----------
        indices : sequence of int
            Frames to read, in the order to yield them.
        workers : int, optional
            Threads (default: the CPUs this process may use, at most 4; 1 reads in the
            calling thread).
        """
        workers = default_workers() if workers is None else max(1, int(workers))
        indices = [int(i) for i in indices]
        if workers == 1 or len(indices) < 2:
            for i in indices:
                yield self.read_frame(i)
            return
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="dump-read") as pool:
            pending = collections.deque()
            it = iter(indices)
            try:
                for i in itertools.islice(it, workers):
                    pending.append(pool.submit(self.read_frame, i))
                while pending:
                    frame = pending.popleft().result()
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.append(pool.submit(self.read_frame, nxt))
                    yield frame
            finally:
                for fut in pending:
                    fut.cancel()

    def close(self):
        """Close the gzip files (their seek index is kept: a later read reopens them without
        a new pass) and remove the temporary decompressed copies (a later frame read
        decompresses again)."""
        for source in self._sources:
            if source is not None:
                source.close()
        self._finalizer()


def default_workers() -> int:
    """Threads that read frames in parallel: the CPUs this process may use, at most 4."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        n = os.cpu_count() or 1
    return max(1, min(4, n))


def _scaled(fi: FrameIndex, name: str, col: np.ndarray) -> np.ndarray:
    """A scaled column (``xs``...) in box units, as output column ``name`` (``x``...)."""
    axis = "xyz".index(name[0])
    lo, hi = fi.box[axis]
    return lo + col * (hi - lo)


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
