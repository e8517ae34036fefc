"""Numba tokenizer for the data block of a LIGGGHTS text dump (hand-written: the hot kernel).

numpy and pandas parse the whole block (every column) and go through a general float parser;
this kernel skips the columns that were not asked for and converts the others with Clinger's
fast path, which is exact (correctly rounded, identical to ``float()``) whenever the decimal
significand has at most 15 digits and the decimal exponent is at most 22 in magnitude -- every
number LIGGGHTS writes with its default ``%g`` format.  Any other token (``nan``, ``inf``,
17-digit output, a syntax error) makes the kernel return a status that sends the frame to the
slow, general path in :mod:`analysis.io.text`, which either parses it with ``float()`` or raises
an error naming the line.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bandmodel._config import NJIT

__all__ = ["OK", "FALLBACK", "parse_block"]

OK = 0
#: The block has a token the fast path cannot convert exactly, or a syntax error.
FALLBACK = 1
#: A row has fewer or more fields than the header announces.
BAD_FIELD_COUNT = 2
#: The block holds fewer rows than announced.
TOO_FEW_ROWS = 3
#: Non-blank text follows the announced rows.
EXTRA_DATA = 4

#: 10**k for k = 0..22, all exactly representable in binary64.
_POW10 = np.array([float(10**k) for k in range(23)], dtype=np.float64)
_MAX_DIGITS = 15


@njit(**NJIT)
def _is_blank(c):
    return c == 32 or c == 9 or c == 13  # space, tab, carriage return


@njit(**NJIT)
def parse_block(buf, nrows, ncols, colmap, out, pow10):
    """Parse ``nrows`` rows of ``ncols`` whitespace-separated numbers.

    Parameters
    ----------
    buf : numpy.ndarray of uint8, shape (nbytes,)
        The data lines of one frame (``\\n``-terminated; the last terminator may be missing).
    nrows, ncols : int
        Rows and fields per row announced by the header.
    colmap : numpy.ndarray of int64, shape (ncols,)
        For each field, the output column it goes to, or -1 to skip it unparsed.
    out : numpy.ndarray of float64, shape (nrows, nout)
        Filled in place.
    pow10 : numpy.ndarray of float64, shape (23,)
        Exact powers of ten.

    Returns
    -------
    status : int
        ``OK`` or one of the error codes of this module.
    row : int
        0-based row where the problem is.
    """
    n = buf.shape[0]
    pos = 0
    for r in range(nrows):
        for c in range(ncols):
            while pos < n and _is_blank(buf[pos]):
                pos += 1
            if pos >= n:
                if c == 0:
                    return TOO_FEW_ROWS, r
                return BAD_FIELD_COUNT, r
            if buf[pos] == 10:
                return BAD_FIELD_COUNT, r
            k = colmap[c]
            if k < 0:
                while pos < n and buf[pos] != 10 and not _is_blank(buf[pos]):
                    pos += 1
                continue
            neg = False
            ch = buf[pos]
            if ch == 45:  # '-'
                neg = True
                pos += 1
            elif ch == 43:  # '+'
                pos += 1
            mant = 0
            ndig = 0  # significant digits kept in mant
            nread = 0  # digits read at all
            exp10 = 0
            while pos < n and 48 <= buf[pos] <= 57:
                d = buf[pos] - 48
                nread += 1
                if mant != 0 or d != 0:
                    ndig += 1
                    mant = mant * 10 + d
                pos += 1
            if pos < n and buf[pos] == 46:  # '.'
                pos += 1
                while pos < n and 48 <= buf[pos] <= 57:
                    d = buf[pos] - 48
                    nread += 1
                    if mant != 0 or d != 0:
                        ndig += 1
                        mant = mant * 10 + d
                    exp10 -= 1
                    pos += 1
            if nread == 0 or ndig > _MAX_DIGITS:
                return FALLBACK, r
            if pos < n and (buf[pos] == 101 or buf[pos] == 69):  # 'e' 'E'
                pos += 1
                eneg = False
                if pos < n and buf[pos] == 45:
                    eneg = True
                    pos += 1
                elif pos < n and buf[pos] == 43:
                    pos += 1
                e = 0
                ne = 0
                while pos < n and 48 <= buf[pos] <= 57:
                    if e < 10000:
                        e = e * 10 + (buf[pos] - 48)
                    ne += 1
                    pos += 1
                if ne == 0:
                    return FALLBACK, r
                exp10 += -e if eneg else e
            if pos < n and buf[pos] != 10 and not _is_blank(buf[pos]):
                return FALLBACK, r
            if mant == 0:
                v = 0.0
            elif exp10 == 0:
                v = float(mant)
            elif 0 < exp10 <= 22:
                v = float(mant) * pow10[exp10]
            elif -22 <= exp10 < 0:
                v = float(mant) / pow10[-exp10]
            else:
                return FALLBACK, r
            out[r, k] = -v if neg else v
        while pos < n and _is_blank(buf[pos]):
            pos += 1
        if pos < n and buf[pos] != 10:
            return BAD_FIELD_COUNT, r
        pos += 1
    while pos < n:
        if buf[pos] != 10 and not _is_blank(buf[pos]):
            return EXTRA_DATA, nrows
        pos += 1
    return OK, 0


def parse(buf, nrows: int, ncols: int, colmap: np.ndarray, nout: int):
    """Run :func:`parse_block` on bytes; returns ``(status, row, out)``."""
    arr = np.frombuffer(buf, dtype=np.uint8)
    out = np.empty((nrows, nout), dtype=np.float64)
    status, row = parse_block(arr, nrows, ncols, colmap, out, _POW10)
    return int(status), int(row), out
