"""The numba tokenizer against an obviously-correct reference (``float()`` per token:
``naive.parse_block``)."""

from __future__ import annotations

import naive
import numpy as np
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.io import _tokenize


def run_kernel(text: bytes, nrows, ncols, colmap):
    buf = np.empty(len(text) + 1, dtype=np.uint8)
    buf[:-1] = np.frombuffer(text, dtype=np.uint8)
    buf[-1] = 0
    cm = np.asarray(colmap, dtype=np.int64)
    nout = int(cm.max()) + 1 if cm.size and cm.max() >= 0 else 0
    return _tokenize.parse(buf, nrows, ncols, cm, nout)


FORMATS = ["%g", "%.6g", "%.10g", "%.15g", "%.3f", "%e", "%.2e", "%.12E", "%d"]

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e30, max_value=1e30)
numbers = st.one_of(
    finite,
    st.floats(min_value=-1e-3, max_value=1e-3),
    st.integers(min_value=-(10**12), max_value=10**12),
)


def fmt(v, f):
    if f == "%d":
        return b"%d" % int(v)
    return (f % v).encode()


@st.composite
def blocks(draw):
    nrows = draw(st.integers(0, 6))
    ncols = draw(st.integers(1, 6))
    colmap = draw(st.lists(st.booleans(), min_size=ncols, max_size=ncols))
    cm, k = [], 0
    for want in colmap:
        cm.append(k if want else -1)
        k += want
    lines = []
    for _ in range(nrows):
        toks = [fmt(draw(numbers), draw(st.sampled_from(FORMATS))) for _ in range(ncols)]
        sep = draw(st.sampled_from([b" ", b"  ", b"\t", b" \t "]))
        lead = draw(st.sampled_from([b"", b" "]))
        trail = draw(st.sampled_from([b"", b" ", b"\r"]))
        lines.append(lead + sep.join(toks) + trail)
    text = b"\n".join(lines) + draw(st.sampled_from([b"\n", b"", b"\n\n", b"\n  \n"]))
    return text, nrows, ncols, cm


@settings(max_examples=examples(400), deadline=None)
@given(blocks())
def test_kernel_equals_float_reference(block):
    text, nrows, ncols, cm = block
    status, row, out = run_kernel(text, nrows, ncols, cm)
    ref = naive.parse_block(text, nrows, ncols, cm)
    if status == _tokenize.OK:
        np.testing.assert_array_equal(out, ref)
        # bitwise: the sign of zero too
        assert np.array_equal(np.signbit(out), np.signbit(ref))
    else:
        assert status == _tokenize.FALLBACK, (status, row)
        assert naive.needs_fallback(text)


@settings(max_examples=examples(200), deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=20))
def test_liggghts_default_format_takes_the_fast_path(values):
    text = b"".join((b"%g \n" % v) for v in values)
    status, _, out = run_kernel(text, len(values), 1, [0])
    ref = [float(b"%g" % v) for v in values]
    if status == _tokenize.OK:
        np.testing.assert_array_equal(out[0], ref)
    else:  # only exponents beyond +-22 leave the fast path
        assert any(abs(v) > 0 and not 1e-16 <= abs(v) < 1e22 for v in values)


def test_error_codes():
    assert run_kernel(b"1 2\n3\n", 2, 2, [0, 1])[:2] == (_tokenize.BAD_FIELD_COUNT, 1)
    assert run_kernel(b"1 2\n3 4 5\n", 2, 2, [0, 1])[:2] == (_tokenize.BAD_FIELD_COUNT, 1)
    assert run_kernel(b"1 2\n", 2, 2, [0, 1])[:2] == (_tokenize.TOO_FEW_ROWS, 1)
    assert run_kernel(b"1 2\n3 4\n5 6\n", 2, 2, [0, 1])[:2] == (_tokenize.EXTRA_DATA, 2)
    assert run_kernel(b"1 x\n", 1, 2, [0, 1])[:2] == (_tokenize.FALLBACK, 0)
    assert run_kernel(b"1 nan\n", 1, 2, [0, 1])[:2] == (_tokenize.FALLBACK, 0)
    # a skipped column is not parsed at all
    status, _, out = run_kernel(b"1 x\n", 1, 2, [0, -1])
    assert status == _tokenize.OK and out[0, 0] == 1.0
    assert run_kernel(b"", 0, 3, [0, 1, 2])[0] == _tokenize.OK


def run_frame(text: bytes, nrows, ncols, colmap, id_slot, is_int):
    buf = np.empty(len(text) + 1, dtype=np.uint8)
    buf[:-1] = np.frombuffer(text, dtype=np.uint8)
    buf[-1] = 0
    cm = np.asarray(colmap, dtype=np.int64)
    nout = int(cm.max()) + 1 if cm.size and cm.max() >= 0 else 0
    flags = np.asarray(is_int, dtype=np.bool_)
    scratch = np.full((nout, nrows), np.nan)
    slots = np.empty(5 * nrows + 1, dtype=np.int64)
    out_f = np.full((int(nout - flags.sum()), nrows), np.nan)
    out_i = np.full((int(flags.sum()), nrows), -99, dtype=np.int64)
    status, row = _tokenize.parse_frame(buf, nrows, ncols, cm, id_slot, flags, scratch, slots,
                                        out_f, out_i, _tokenize._POW10)
    return int(status), int(row), out_f, out_i


@st.composite
def frames(draw):
    """A frame's data lines: a dense id column (shuffled, offset), an int column and floats in
    LIGGGHTS' formats, with the whitespace variants of :func:`blocks` (CRLF, tabs, trailing
    blanks), or an empty frame."""
    nrows = draw(st.integers(0, 12))
    nfloat = draw(st.integers(0, 4))
    first = draw(st.integers(1, 10**6))
    step = draw(st.sampled_from([1, 2]))  # ids with holes (span up to 2 n) keep the fast path
    ids = draw(st.permutations([first + step * j for j in range(nrows)]))
    lines = []
    for r in range(nrows):
        toks = [b"%d" % ids[r], b"%d" % draw(st.integers(-3, 3))]
        toks += [fmt(draw(finite), draw(st.sampled_from(["%g", "%.6g", "%e", "%.3f"])))
                 for _ in range(nfloat)]
        sep = draw(st.sampled_from([b" ", b"  ", b"\t"]))
        trail = draw(st.sampled_from([b"", b" ", b"\r", b" \r"]))
        lines.append(sep.join(toks) + trail)
    text = b"\n".join(lines) + draw(st.sampled_from([b"\n", b"", b"\n\n"]))
    ncols = 2 + nfloat
    keep = draw(st.lists(st.booleans(), min_size=nfloat, max_size=nfloat))
    cm, k = [0, 1], 2
    for want in keep:
        cm.append(k if want else -1)
        k += want
    return text, nrows, ncols, cm, [True, True] + [False] * (k - 2)


@settings(max_examples=examples(150), deadline=None)
@given(frames(), st.booleans())
def test_frame_kernel_equals_sorted_float_reference(frame, by_id):
    """Parse, order by id and split into float and int64 tables: the fused kernel against
    ``float()``, ``sorted`` and ``int()`` (``naive.parse_frame``)."""
    text, nrows, ncols, cm, is_int = frame
    id_slot = 0 if by_id else -1
    status, _, out_f, out_i = run_frame(text, nrows, ncols, cm, id_slot, is_int)
    if naive.needs_fallback(text):
        assert status in (_tokenize.OK, _tokenize.FALLBACK)
        if status == _tokenize.FALLBACK:
            return
    assert status == _tokenize.OK
    floats, ints = naive.parse_frame(text, nrows, ncols, cm, id_slot, is_int)
    np.testing.assert_array_equal(out_f, np.array(floats).reshape(out_f.shape))
    assert np.array_equal(np.signbit(out_f), np.signbit(np.array(floats).reshape(out_f.shape)))
    np.testing.assert_array_equal(out_i, np.array(ints, dtype=np.int64).reshape(out_i.shape))
    if by_id and nrows:
        assert np.all(np.diff(out_i[0]) > 0)


def test_frame_kernel_leaves_sparse_repeated_or_fractional_ids_to_the_caller():
    both = [True, False]
    # span of ids beyond 4 n
    assert run_frame(b"100 0.5\n1 0.25\n", 2, 2, [0, 1], 0, both)[0] == _tokenize.NOT_DENSE
    # a repeated id: the caller's general path reports it
    assert run_frame(b"2 0.5\n1 1\n2 0.25\n", 3, 2, [0, 1], 0, both)[0] == _tokenize.NOT_DENSE
    assert run_frame(b"2.5 0.5\n1 0.25\n", 2, 2, [0, 1], 0, [False, False])[0] == \
        _tokenize.NOT_DENSE
    # already in order: fine whatever the ids
    status, _, out_f, out_i = run_frame(b"1 -1.5e-3\n100 2E+2\n", 2, 2, [0, 1], 0, both)
    assert status == _tokenize.OK and out_i.tolist() == [[1, 100]]
    assert out_f.tolist() == [[-1.5e-3, 200.0]]
    # errors of the block come through
    assert run_frame(b"1 2\n3\n", 2, 2, [0, 1], 0, both)[:2] == (_tokenize.BAD_FIELD_COUNT, 1)
    assert run_frame(b"1 2\r\n", 2, 2, [0, 1], 0, both)[:2] == (_tokenize.TOO_FEW_ROWS, 1)
    status, _, out_f, out_i = run_frame(b"", 0, 2, [0, 1], 0, both)  # an empty frame
    assert status == _tokenize.OK and out_f.shape == (1, 0) and out_i.shape == (1, 0)
