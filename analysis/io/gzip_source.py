"""gzip dumps: the inflater (ISA-L's when ``isal`` is installed, else zlib), the stream of a
plain or gzip file in pieces, and random access inside a ``.gz`` by offset of the uncompressed
stream (:class:`GzipSource`, ``rapidgzip``'s seek index), with the temporary decompressed
copy as the fallback for a file cut short, damaged, of several members, or without
``rapidgzip``.
"""

from __future__ import annotations

import gzip
import io
import os
import tempfile
import threading
import warnings
import zlib
from pathlib import Path

from analysis.io.frame import DumpFormatError, user_stacklevel

__all__ = ["GzipSource", "SlowGzipWarning", "chunks", "complete_single_member",
           "decompress_to_temp", "is_gzip", "open_dump", "rapidgzip_module", "remove_files"]

CHUNK = 1 << 22  # 4 MiB of (uncompressed) text per read while scanning
GZIP_MAGIC = b"\x1f\x8b"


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
    """A gzip stream decompressor: ISA-L's (``isal``, ~2.5x zlib) or zlib's.

    ISA-L's through ``igzip_lib.IgzipDecompressor``, which releases the GIL while it inflates
    (``isal_zlib.decompressobj`` holds it), so that other threads run meanwhile.
    """
    try:
        from isal import igzip_lib
    except ImportError:
        _notice("isal", "gzip dumps are inflated with zlib, ~2.5x slower")
        return zlib.decompressobj(wbits=31)
    return igzip_lib.IgzipDecompressor(flag=igzip_lib.DECOMP_GZIP)


def _inflate_errors():
    try:
        from isal import igzip_lib, isal_zlib
    except ImportError:
        return (zlib.error,)
    return (zlib.error, isal_zlib.error, igzip_lib.IsalError)


def is_gzip(path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(2) == GZIP_MAGIC


def open_dump(path):
    return gzip.open(path, "rb") if is_gzip(path) else open(path, "rb")


def chunks(path, size=CHUNK):
    """Yield the (uncompressed) content of a plain or gzip file in pieces of about ``size``.

    For gzip, the stream is decompressed by :func:`_decompressobj` (multi-member files
    included; the GIL released with ``isal``) so that a file cut short -- a run killed while
    writing -- yields everything up to the cut instead of raising like
    :class:`gzip.GzipFile`.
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
        tail = dec.flush() if hasattr(dec, "flush") else b""  # igzip's keeps nothing back
        if tail:
            yield tail


def complete_single_member(path, size: int) -> bool:
    """The gzip file's footer announces ``size`` uncompressed bytes (mod 2**32): one complete
    member.  A file cut short (or of several members) fails this, but for a chance of
    2**-32."""
    with open(path, "rb") as fh:
        if fh.seek(0, 2) < 18:
            return False
        fh.seek(-4, 2)
        return int.from_bytes(fh.read(4), "little") == size % (1 << 32)


def rapidgzip_module():
    try:
        import rapidgzip
    except ImportError:
        _notice("rapidgzip", "a gzip dump is decompressed into a temporary file to be read "
                             "at random")
        return None
    return rapidgzip


class GzipSource:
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
            self._fh = rapidgzip_module().open(str(self.path), parallelization=1)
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


def decompress_to_temp(path) -> Path:
    """Decompress a gzip file (cut-short files up to the cut) into a temporary file."""
    fd, name = tempfile.mkstemp(prefix=f"{Path(path).name}.", suffix=".dump")
    try:
        with os.fdopen(fd, "wb") as out:
            for chunk in chunks(path):
                out.write(chunk)
    except BaseException:
        os.unlink(name)
        raise
    return Path(name)


def remove_files(paths):
    for p in paths:
        try:
            os.unlink(p)
        except OSError:
            pass
    paths.clear()
