"""The text reader's fast paths against slow references: the one-pass streaming scan of a
gzip dump (``analysis.io.scan.stream_headers`` against ``naive.frame_headers``), frames
parsed ahead by threads (the same frames as one at a time, errors at the same frame), and a
gzip dump read at random (the plain file)."""

from __future__ import annotations

import gzip

import datafiles as D
import naive
import numpy as np
import pytest

import analysis
from analysis.io import DumpFormatError, TruncatedFrameWarning
from analysis.io import gzip_source as G
from analysis.io import scan as S


def _pieces(data: bytes, size: int):
    for k in range(0, len(data), size):
        yield data[k:k + size]


def _odd_dump() -> bytes:
    """The spheres dump with CRLF lines in frame 2, trailing blanks, negative exponents and a
    frame of 0 atoms."""
    text = open(D.SPHERES, "rb").read()
    starts = [i for i in range(len(text)) if text.startswith(b"ITEM: TIMESTEP", i)]
    f2 = text[starts[2]:starts[3]].replace(b"\n", b"\r\n")
    empty = (b"ITEM: TIMESTEP\n20500\nITEM: NUMBER OF ATOMS\n0\nITEM: BOX BOUNDS pp pp fm\n"
             b"0 1\n0 1\n0 1\nITEM: ATOMS id x y z\n")
    return text[:starts[1]] + empty + text[starts[1]:starts[2]] + f2 + text[starts[3]:]


@pytest.mark.parametrize("size", [1, 13, 14, 15, 64, 1000, 1 << 22])
def test_streaming_scan_finds_the_headers_of_the_line_by_line_reference(size):
    """Chunks of any size (markers and headers split across chunks, a chunk of one byte)
    give the headers that walking the lines of the whole text gives."""
    data = _odd_dump()
    headers, total, incomplete = S.stream_headers(_pieces(data, size), "dump", 0)
    assert total == len(data) and incomplete is None
    assert headers == naive.frame_headers(data)


@pytest.mark.parametrize("size", [1, 7, 4096])
def test_streaming_scan_reports_a_header_cut_short(size):
    data = open(D.SPHERES, "rb").read()
    starts = [i for i in range(len(data)) if data.startswith(b"ITEM: TIMESTEP", i)]
    cut = data[:starts[4] + 40]
    headers, total, incomplete = S.stream_headers(_pieces(cut, size), "dump", 0)
    assert incomplete == starts[4] and len(headers) == 4
    assert headers == naive.frame_headers(cut)


@pytest.mark.parametrize("gz", [False, True])
def test_odd_frames_read_like_the_reference(tmp_path, gz):
    """CRLF lines, an empty frame: plain and gzip (through the random-access index) agree
    with the plain-Python reader of test_readers."""
    data = _odd_dump()
    p = tmp_path / ("dump.odd.gz" if gz else "dump.odd")
    p.write_bytes(gzip.compress(data) if gz else data)
    traj = analysis.read(str(p))
    assert len(traj) == len(D.SPHERES_TIMESTEPS) + 1
    assert traj[1].n == 0 and traj[1].columns == ("id", "x", "y", "z")
    plain = analysis.read(D.SPHERES)
    for k, f in zip([0] + list(range(2, len(traj))), [traj[0]] + list(traj[2:]), strict=True):
        g = plain[k if k == 0 else k - 1]
        assert f.timestep == g.timestep
        for c in g.columns:
            np.testing.assert_array_equal(f[c], g[c])
            assert f[c].dtype == g[c].dtype


@pytest.mark.parametrize("path", [D.SPHERES, D.SPHERES_GZ])
def test_frames_parsed_ahead_are_the_frames_read_one_at_a_time(path):
    traj = analysis.read(path, columns=["x", "vz", "type"])
    one = [traj.reader.read_frame(i) for i in range(len(traj))]
    for workers in (2, 3):
        ahead = list(traj.reader.iter_frames(range(len(traj)), workers=workers))
        assert [f.timestep for f in ahead] == [f.timestep for f in one]
        for f, g in zip(ahead, one, strict=True):
            assert f.columns == g.columns == ("id", "x", "vz", "type")
            for c in f.columns:
                np.testing.assert_array_equal(f[c], g[c])
    sub = list(traj[::-2])  # any order of indices
    assert [f.timestep for f in sub] == [one[i].timestep for i in range(len(one))[::-2]]


def test_an_error_in_a_frame_parsed_ahead_comes_at_that_frame(tmp_path):
    data = open(D.SPHERES, "rb").read()
    starts = [i for i in range(len(data)) if data.startswith(b"ITEM: TIMESTEP", i)]
    k = data.index(b"\n", data.index(b"ITEM: ATOMS", starts[5])) + 1
    p = tmp_path / "dump.bad"
    p.write_bytes(data[:k] + data[k:].replace(b" ", b" x", 1))
    seen = []
    with pytest.raises(DumpFormatError, match=r"frame 5, timestep 25000, line \d+: field"):
        for f in analysis.read(str(p)):
            seen.append(f.timestep)
    assert seen == list(D.SPHERES_TIMESTEPS[:5])


def test_a_gzip_cut_short_keeps_its_complete_frames_through_a_temporary_copy(tmp_path):
    data = gzip.compress(open(D.SPHERES, "rb").read())
    p = tmp_path / "dump.cut.gz"
    p.write_bytes(data[:len(data) // 2])
    with pytest.warns(TruncatedFrameWarning):
        traj = analysis.read(str(p))
    assert traj.reader._sources[0] is None and traj.reader._tmp  # the fallback
    plain = analysis.read(D.SPHERES)
    assert 0 < len(traj) < len(plain)
    np.testing.assert_array_equal(traj[-1].positions(), plain[len(traj) - 1].positions())


def test_a_gzip_of_several_members_is_read_whole(tmp_path):
    data = open(D.SPHERES, "rb").read()
    half = data.index(b"ITEM: TIMESTEP", len(data) // 2)
    p = tmp_path / "dump.two.gz"
    p.write_bytes(gzip.compress(data[:half]) + gzip.compress(data[half:]))
    traj = analysis.read(str(p))
    plain = analysis.read(D.SPHERES)
    assert list(traj.timesteps) == list(plain.timesteps)
    for f, g in zip(traj, plain, strict=True):
        np.testing.assert_array_equal(f.positions(), g.positions())


def test_without_the_faster_inflaters_gzip_falls_back_to_zlib_with_one_notice(monkeypatch):
    """``isal`` and ``rapidgzip`` missing (their import fails): zlib and a temporary copy, the
    same frames, and one line saying so per package."""
    import sys
    import warnings

    monkeypatch.setitem(sys.modules, "isal", None)
    monkeypatch.setitem(sys.modules, "rapidgzip", None)
    monkeypatch.setattr(G, "_NOTICED", set())
    with pytest.warns(G.SlowGzipWarning) as record:
        traj = analysis.read(D.SPHERES_GZ)
        frames = list(traj)
    names = sorted(str(w.message).split()[0] for w in record)
    assert names == ["isal", "rapidgzip"]
    assert all("\n" not in str(w.message) for w in record)
    assert traj.reader._tmp and traj.reader._sources[0] is None
    with warnings.catch_warnings():
        warnings.simplefilter("error", G.SlowGzipWarning)  # said once only
        analysis.read(D.SPHERES_GZ)
    plain = analysis.read(D.SPHERES)
    for f, g in zip(frames, plain, strict=True):
        np.testing.assert_array_equal(f.positions(), g.positions())


def test_breaking_out_of_an_iteration_stops_its_threads():
    import threading

    traj = analysis.read(D.SPHERES)
    before = threading.active_count()
    for k, _ in enumerate(traj):
        if k == 1:
            break
    assert threading.active_count() == before  # the pool was shut down with the generator
    assert [f.timestep for f in traj[:3]] == list(D.SPHERES_TIMESTEPS[:3])
