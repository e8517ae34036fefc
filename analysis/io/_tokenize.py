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

from splitbase.jit import NJIT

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


# length: a numba tokenizer kernel: one pass over the bytes with the number-parsing state
# machine written inline, as the hot loop of the dump reader.
@njit(**NJIT)
def parse_block(buf, nrows, ncols, colmap, out, pow10):
    """Parse ``nrows`` rows of ``ncols`` whitespace-separated numbers.

    Parameters
    ----------
    buf : numpy.ndarray of uint8, shape (nbytes + 1,)
        The data lines of one frame (``\\n``-terminated; the last terminator may be
        missing), followed by one NUL sentinel byte, so the loops need no bounds checks.
    nrows, ncols : int
        Rows and fields per row announced by the header.
    colmap : numpy.ndarray of int64, shape (ncols,)
        For each field, the output row it goes to, or -1 to skip it unparsed.
    out : numpy.ndarray of float64, shape (nout, nrows)
        Filled in place, one contiguous row per parsed column.
    pow10 : numpy.ndarray of float64, shape (23,)
        Exact powers of ten.

    Returns
    -------
    status : int
        ``OK`` or one of the codes of this module.
    row : int
        0-based row where the problem is.
    """
    pos = 0
    n = buf.shape[0] - 1
    for r in range(nrows):
        for c in range(ncols):
            ch = buf[pos]
            while ch == 32 or ch == 9 or ch == 13:
                pos += 1
                ch = buf[pos]
            if pos >= n:
                return (TOO_FEW_ROWS if c == 0 else BAD_FIELD_COUNT), r
            if ch == 10:
                return BAD_FIELD_COUNT, r
            k = colmap[c]
            if k < 0:
                while ch > 32:
                    pos += 1
                    ch = buf[pos]
                continue
            neg = ch == 45
            if neg or ch == 43:
                pos += 1
                ch = buf[pos]
            nread = 0
            while ch == 48:
                nread += 1
                pos += 1
                ch = buf[pos]
            mant = 0
            ndig = 0
            while 48 <= ch <= 57:
                mant = mant * 10 + (ch - 48)
                ndig += 1
                pos += 1
                ch = buf[pos]
            exp10 = 0
            if ch == 46:
                pos += 1
                ch = buf[pos]
                if ndig == 0:
                    while ch == 48:
                        nread += 1
                        exp10 -= 1
                        pos += 1
                        ch = buf[pos]
                start = pos
                while 48 <= ch <= 57:
                    mant = mant * 10 + (ch - 48)
                    pos += 1
                    ch = buf[pos]
                nf = pos - start
                ndig += nf
                exp10 -= nf
            if ndig + nread == 0 or ndig > 15:
                return FALLBACK, r
            if ch == 101 or ch == 69:
                pos += 1
                ch = buf[pos]
                eneg = ch == 45
                if eneg or ch == 43:
                    pos += 1
                    ch = buf[pos]
                e = 0
                ne = 0
                while 48 <= ch <= 57:
                    if e < 10000:
                        e = e * 10 + (ch - 48)
                    ne += 1
                    pos += 1
                    ch = buf[pos]
                if ne == 0:
                    return FALLBACK, r
                exp10 += -e if eneg else e
            if ch > 32:
                return FALLBACK, r
            if exp10 < -22 or exp10 > 22:  # trailing zeros (1.000000E-12) may bring it in
                while mant != 0 and mant % 10 == 0 and exp10 < -22:
                    mant //= 10
                    exp10 += 1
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
            out[k, r] = -v if neg else v
        ch = buf[pos]
        while ch == 32 or ch == 9 or ch == 13:
            pos += 1
            ch = buf[pos]
        if ch != 10 and pos < n:
            return BAD_FIELD_COUNT, r
        pos += 1
    while pos < n:
        ch = buf[pos]
        if ch != 10 and ch != 32 and ch != 9 and ch != 13:
            return EXTRA_DATA, nrows
        pos += 1
    return OK, 0


def parse(buf, nrows: int, ncols: int, colmap: np.ndarray, nout: int):
    """Run :func:`parse_block` on a sentinel-terminated uint8 array.

    Returns ``(status, row, out)`` with ``out`` of shape (nout, nrows).
    """
    out = np.empty((nout, nrows), dtype=np.float64)
    status, row = parse_block(buf, nrows, ncols, colmap, out, _POW10)
    return int(status), int(row), out
