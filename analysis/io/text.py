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

import collections
import gzip
import io
import itertools
import mmap
import os
import re
import tempfile
import threading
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


class SlowGzipWarning(UserWarning):
    """A faster inflater (``isal``, ``rapidgzip``) is not installed: gzip dumps are read with
    the standard library's zlib, about 2.5x slower."""


_NOTICED: set[str] = set()


def _notice(name: str, what: str) -> None:
    """Say once per process that an optional package is missing (one line)."""
    if name not in _NOTICED:
        _NOTICED.add(name)
        warnings.warn(f"{name} is not installed: {what} (pip install {name})", SlowGzipWarning,
                      stacklevel=user_stacklevel())


def _decompressobj():
    """A gzip stream decompressor: ISA-L's (``isal``, ~2.5x zlib) or zlib's."""
    try:
        from isal import isal_zlib
    except ImportError:
        _notice("isal", "gzip dumps are inflated with zlib, ~2.5x slower")
        return zlib.decompressobj(wbits=31)
    return isal_zlib.decompressobj(31)


def _inflate_errors():
    try:
        from isal import isal_zlib
    except ImportError:
        return (zlib.error,)
    return (zlib.error, isal_zlib.error)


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
        dec = _decompressobj()
        errors = _inflate_errors()
        done = 0
        while raw := fh.read(size // 4):
            while raw:
                try:
                    out = dec.decompress(raw)
                except errors as exc:
                    where = f" after {done} uncompressed bytes" if done else ""
                    raise DumpFormatError(f"corrupt gzip data ({exc}){where}; the file is "
                                          f"damaged", path) from None
                done += len(out)
                if out:
                    yield out
                if dec.eof:  # another gzip member may follow
                    raw = dec.unused_data
                    dec = _decompressobj()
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


def _check_last_frame(block: bytes, n: int, columns) -> int:
    """Data lines in the last frame's bytes (a complete last line may lack its newline)."""
    data_lines = block.count(b"\n")
    last = block[block.rfind(b"\n") + 1:] if data_lines else block
    if last.strip() and len(last.split()) == len(columns):
        data_lines += 1
    return data_lines


def _stream_headers(chunks, path, frame_base):
    """Find the frame markers and their 9 header lines in a stream of uncompressed chunks.

    Returns ``(headers, size, incomplete)``: ``headers`` lists ``(start, data_start, lines)``,
    ``size`` is the stream's length and ``incomplete`` the offset of a last marker whose
    header the stream cut short (or None).  Only the current chunk and a few header bytes are
    held: the headers of a multi-GB stream are found in one pass.
    """
    headers = []
    pending = b""
    base = 0  # stream offset of pending[0]
    search = 0
    size = 0
    incomplete = None
    for chunk in chunks:
        size += len(chunk)
        data = pending + chunk if pending else chunk
        keep = None  # offset in data of a marker whose header continues in the next chunk
        k = data.find(MARKER, search)
        while k >= 0:
            if base + k == 0 or data[k - 1] == 0x0A:
                p = k
                ends = []
                for _ in range(HEADER_LINES):
                    q = data.find(b"\n", p)
                    if q < 0:
                        break
                    ends.append(q)
                    p = q + 1
                if len(ends) < HEADER_LINES:
                    keep = k
                    break
                lines = [data[a:b] for a, b in zip([k] + [e + 1 for e in ends[:-1]], ends,
                                                   strict=True)]
                headers.append((base + k, base + p, lines))
            k = data.find(MARKER, k + len(MARKER))
        if keep is not None:
            cut = keep - 1 if base + keep > 0 else keep
        else:
            cut = max(len(data) - len(MARKER), 0)
        pending = data[cut:]
        search = keep - cut if keep is not None else (1 if cut > 0 else 0)
        base += cut
        incomplete = base + search if keep is not None else None
    return headers, size, incomplete


def _scan_stream(source, path, file_index, kind, frame_base):
    """Index the frames of a gzip dump in one pass over its inflated stream (no temporary
    copy): like :func:`_scan_plain`, with the offsets in the uncompressed stream, which
    ``source`` then reads at random (:class:`_GzipSource`)."""
    frames: list[FrameIndex] = []
    truncated = None
    headers, size, incomplete = _stream_headers(source.chunks(), path, frame_base)
    if size == 0:
        return frames, "the file is empty"
    if not headers and incomplete is None:
        raise DumpFormatError("no 'ITEM: TIMESTEP' line: not a LIGGGHTS text dump", path)
    starts = [h[0] for h in headers] + ([incomplete] if incomplete is not None else [])
    for j, (k, p, lines) in enumerate(headers):
        end = starts[j + 1] if j + 1 < len(starts) else size
        if p > end or any(ln.startswith(MARKER) for ln in lines[1:]):
            raise DumpFormatError(
                "incomplete header (fewer than 9 lines before the next frame)", path,
                frame=frame_base + j, line=1 + count_lines(path, k))
        try:
            timestep, n, box, boundary, columns = _parse_header(
                lines, path, frame_base + j, 1, kind)
        except DumpFormatError as exc:  # put the real line number in
            raise DumpFormatError(exc.reason, path, frame=exc.frame, timestep=exc.timestep,
                                  line=count_lines(path, k) + exc.line) from None
        data_lines = None
        if j + 1 == len(starts):  # the last frame: is it complete?
            data_lines = _check_last_frame(source.read(p, end - p), n, columns)
            if data_lines < n:
                truncated = (f"frame {frame_base + len(frames)} (timestep {timestep}) has "
                             f"{data_lines} of {n} data lines")
                break
        frames.append(FrameIndex(
            file=file_index, start=k, data_start=p, end=end, line=None,
            data_lines=data_lines, timestep=timestep, n=n, box=box, boundary=boundary,
            columns=columns))
    if incomplete is not None and truncated is None:
        truncated = (f"header of frame {frame_base + len(frames)} (line "
                     f"{1 + count_lines(path, incomplete)}) is incomplete")
    return frames, truncated


def _complete_single_member(path, size: int) -> bool:
    """The gzip file's footer announces ``size`` uncompressed bytes (mod 2**32): one complete
    member.  A file cut short (or of several members) fails this, but for a chance of
    2**-32."""
    with open(path, "rb") as fh:
        if fh.seek(0, 2) < 18:
            return False
        fh.seek(-4, 2)
        return int.from_bytes(fh.read(4), "little") == size % (1 << 32)


def _rapidgzip():
    try:
        import rapidgzip
    except ImportError:
        _notice("rapidgzip", "a gzip dump is decompressed into a temporary file to be read "
                             "at random")
        return None
    return rapidgzip


class _GzipSource:
    """Random access into a gzip file by offset of the uncompressed stream (``rapidgzip``).

    The first pass (:meth:`chunks`) inflates the file once and leaves rapidgzip's seek index
    (a window per ~4 MiB chunk); :meth:`read` then inflates from the nearest seek point only.
    :meth:`close` closes the file and keeps the index in memory, so a later read reopens it
    without a new pass.  Reads are serialized by a lock: one thread inflates while the others
    parse.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.size = 0  # of the uncompressed stream, known after the first pass
        self._fh = None
        self._index: bytes | None = None
        self._lock = threading.Lock()

    def _file(self):
        if self._fh is None:
            self._fh = _rapidgzip().open(str(self.path), parallelization=1)
            if self._index is not None:
                self._fh.import_index(io.BytesIO(self._index))
        return self._fh

    def _error(self, exc):
        return DumpFormatError(f"corrupt gzip data ({exc}); the file is damaged", self.path)

    def chunks(self, size=CHUNK):
        """The uncompressed stream from its start, in pieces of ``size`` bytes."""
        offset = 0
        while True:
            with self._lock:
                fh = self._file()
                try:
                    fh.seek(offset)
                    chunk = fh.read(size)
                except (RuntimeError, ValueError, OSError) as exc:
                    raise self._error(exc) from None
            if not chunk:
                self.size = offset
                return
            offset += len(chunk)
            yield chunk

    def readinto(self, offset: int, view) -> int:
        """Fill ``view`` from ``offset`` of the uncompressed stream; bytes read."""
        got = 0
        with self._lock:
            fh = self._file()
            try:
                fh.seek(offset)
                while got < len(view):
                    k = fh.readinto(view[got:])
                    if not k:
                        break
                    got += k
            except (RuntimeError, ValueError, OSError) as exc:
                raise self._error(exc) from None
        return got

    def read(self, offset: int, size: int) -> bytes:
        buf = bytearray(size)
        got = self.readinto(offset, memoryview(buf))
        return bytes(buf[:got])

    def close(self):
        with self._lock:
            if self._fh is not None:
                try:
                    out = io.BytesIO()
                    self._fh.export_index(out)
                    self._index = out.getvalue()
                except (RuntimeError, ValueError, OSError):
                    self._index = None
                self._fh.close()
                self._fh = None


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
        # gzip files are inflated once to index them (rapidgzip keeps its seek index, and
        # frames are inflated again from the nearest seek point); without rapidgzip, they are
        # decompressed into a temporary file read like a plain dump, removed on close
        self._data = list(self.paths)
        self._sources: list[_GzipSource | None] = [None] * len(self.paths)
        self._tmp: list[Path] = []
        self._finalizer = weakref.finalize(self, _remove_files, self._tmp)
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
        if _rapidgzip() is not None:
            source = _GzipSource(p)
            weakref.finalize(self, source.close)
            try:
                fr, tr = _scan_stream(source, p, i, kind, base)
                ok = _complete_single_member(p, source.size)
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
        self._data[i] = _decompress_to_temp(p)
        self._tmp.append(self._data[i])
        try:
            return _scan_plain(self._data[i], i, kind, base)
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
            path = self._data[i] = _decompress_to_temp(self.paths[i])
            if not self._finalizer.alive:
                self._tmp = []
                self._finalizer = weakref.finalize(self, _remove_files, self._tmp)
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
