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

__all__ = ["OK", "FALLBACK", "NOT_DENSE", "parse_block", "parse_frame"]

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



#: :func:`parse_frame`: the ids are not dense enough (span > 4 n), not integers, or repeat;
#: the caller orders the rows itself (``text.id_order``), which also reports a duplicate.
NOT_DENSE = 5


# length: the fused frame kernel (parse, order by id, split into float and int tables) is one
# nogil call so that a reader's threads parse frames in parallel.
@njit(**NJIT)
def parse_frame(buf, nrows, ncols, colmap, id_slot, is_int, scratch, slots, out_f, out_i,
                pow10):
    """Parse a frame's data lines, put the rows in ``id`` order and split the columns into a
    float and an int64 table, in one call that holds no GIL.

    Parameters
    ----------
    buf, nrows, ncols, colmap, pow10
        As for :func:`parse_block`.
    id_slot : int
        Parsed column (output row of ``colmap``) holding the ids; -1 keeps the file order.
    is_int : numpy.ndarray of bool, shape (nout,)
        Whether parsed column k goes to ``out_i`` (else ``out_f``), in order of k.
    scratch : numpy.ndarray of float64, shape (nout, nrows)
        Work table (reused between frames: warm pages cost nothing to write).
    slots : numpy.ndarray of int64, shape (>= 4 * nrows + 1,)
        Work array for the ordering.
    out_f, out_i : numpy.ndarray, shapes (n_float, nrows) and (n_int, nrows)
        Filled in place, rows sorted by id when the status is ``OK``.

    Returns
    -------
    status : int
        ``OK``, a code of :func:`parse_block`, or ``NOT_DENSE`` (nothing written to the
        outputs; ``scratch`` holds the table in file order).
    row : int
        As for :func:`parse_block`.
    """
    nout = scratch.shape[0]
    status, row = parse_block(buf, nrows, ncols, colmap, scratch, pow10)
    if status != OK:
        return status, row
    order = slots[:nrows]
    ordered = True
    if id_slot >= 0 and nrows > 1:
        ids = scratch[id_slot]
        for r in range(1, nrows):
            if not ids[r] > ids[r - 1]:
                ordered = False
                break
        if not ordered:
            lo = ids[0]
            hi = ids[0]
            for r in range(nrows):
                v = ids[r]
                if v != np.floor(v):  # not an integer id: the caller sorts
                    return NOT_DENSE, 0
                lo = min(lo, v)
                hi = max(hi, v)
            span = hi - lo + 1.0
            if span > 4.0 * nrows:
                return NOT_DENSE, 0
            table = slots[nrows:nrows + int(span)]
            table[:] = -1
            for r in range(nrows):
                s = int(ids[r] - lo)
                if table[s] >= 0:
                    return NOT_DENSE, 0  # a duplicate id
                table[s] = r
            j = 0
            for s in range(table.shape[0]):
                if table[s] >= 0:
                    order[j] = table[s]
                    j += 1
    kf = 0
    ki = 0
    for k in range(nout):
        src = scratch[k]
        if is_int[k]:
            dst_i = out_i[ki]
            ki += 1
            if ordered:
                for i in range(nrows):
                    dst_i[i] = np.int64(src[i])
            else:
                for i in range(nrows):
                    dst_i[i] = np.int64(src[order[i]])
        else:
            dst_f = out_f[kf]
            kf += 1
            if ordered:
                dst_f[:] = src
            else:
                for i in range(nrows):
                    dst_f[i] = src[order[i]]
    return OK, 0
