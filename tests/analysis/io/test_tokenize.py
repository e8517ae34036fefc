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
