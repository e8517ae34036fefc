"""The frame index of a LIGGGHTS text dump: one pass that records each frame's byte offsets
and header (timestep, count, box, boundary flags, columns) without parsing the data lines --
over a memory-mapped plain file (:func:`scan`) or over the inflated stream of a gzip file
(:func:`scan_stream`, which holds only the current chunk).
"""

from __future__ import annotations

import mmap
from dataclasses import dataclass

import numpy as np

from analysis.io.frame import DumpFormatError
from analysis.io.gzip_source import chunks, is_gzip

__all__ = ["HEADER_LINES", "MARKER", "FrameIndex", "count_lines", "scan", "scan_plain",
           "scan_stream", "stream_headers"]

MARKER = b"ITEM: TIMESTEP"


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


def _header_int(lines: list[bytes], i: int, what: str, path, frame: int, timestep, line0: int):
    """Header line ``i`` as an integer, or the error naming ``what`` and the line."""
    try:
        return int(lines[i])
    except ValueError:
        raise _header_error(
            f"{what} {lines[i].decode(errors='replace').strip()!r} is not an integer",
            path, frame, timestep, line0 + i) from None


def _parse_header(lines: list[bytes], path, frame: int, line0: int, kind: str):
    """Parse the 9 header lines of a frame; returns (timestep, n, box, boundary, columns)."""
    count_item = b"ITEM: NUMBER OF ATOMS" if kind == "custom" else b"ITEM: NUMBER OF ENTRIES"
    body_item = b"ITEM: ATOMS" if kind == "custom" else b"ITEM: ENTRIES"
    timestep = _header_int(lines, 1, "timestep", path, frame, None, line0)
    if not lines[2].startswith(count_item):
        raise _header_error(
            f"expected {count_item.decode()!r}, found {lines[2].decode(errors='replace')!r}",
            path, frame, timestep, line0 + 2)
    n = _header_int(lines, 3, "count", path, frame, timestep, line0)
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
    return scan_plain(path, file_index, kind, frame_base)


def count_lines(path, offset: int) -> int:
    """Newlines in the first ``offset`` (uncompressed) bytes of a file."""
    total = 0
    done = 0
    for chunk in chunks(path):
        take = chunk[: offset - done]
        total += take.count(b"\n")
        done += len(take)
        if done >= offset:
            break
    return total


def scan_plain(path, file_index, kind, frame_base):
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


def stream_headers(chunks, path, frame_base):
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


def scan_stream(source, path, file_index, kind, frame_base):
    """Index the frames of a gzip dump in one pass over its inflated stream (no temporary
    copy): like :func:`scan_plain`, with the offsets in the uncompressed stream, which
    ``source`` then reads at random (:class:`_GzipSource`)."""
    frames: list[FrameIndex] = []
    truncated = None
    headers, size, incomplete = stream_headers(source.chunks(), path, frame_base)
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

