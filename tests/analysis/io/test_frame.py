"""Frame container checks and reader corner cases (CRLF, no id column, columns subsets)."""

from __future__ import annotations

import datafiles as D
import numpy as np
import pytest

import analysis
from analysis.io import Frame


def test_frame_checks_lengths_and_box():
    with pytest.raises(ValueError, match="'y' has 2 rows"):
        Frame(0, [[0, 1]] * 3, (True,) * 3, {"x": np.zeros(3), "y": np.zeros(2)})
    with pytest.raises(ValueError, match="box must have shape"):
        Frame(0, [0, 1], (True,) * 3, {"x": np.zeros(3)})
    with pytest.raises(ValueError, match="periodic must have 3"):
        Frame(0, [[0, 1]] * 3, (True,), {"x": np.zeros(3)})
    f = Frame(5, [[0, 2]] * 3, (True, True, False), {"id": np.arange(3)})
    with pytest.raises(KeyError, match="columns: id"):
        f["x"]
    with pytest.raises(ValueError, match="no position columns"):
        f.positions()
    assert f.n == 3 and f.columns == ("id",) and "id" in f and f.get("x") is None


def test_scaled_and_unwrapped_position_sources():
    box = [[1.0, 3.0], [0.0, 1.0], [0.0, 4.0]]
    f = Frame(0, box, (True,) * 3, {"xs": np.array([0.5]), "ys": np.array([0.25]),
                                    "zs": np.array([1.0])})
    np.testing.assert_array_equal(f.positions(), [[2.0, 0.25, 4.0]])
    g = Frame(0, box, (True,) * 3, {"xu": np.array([5.0]), "yu": np.array([0.5]),
                                    "zu": np.array([1.0]), "ix": np.array([1]),
                                    "iy": np.array([0]), "iz": np.array([0])})
    np.testing.assert_array_equal(g.positions(unwrapped=True), [[5.0, 0.5, 1.0]])
    np.testing.assert_array_equal(g.positions(), [[3.0, 0.5, 1.0]])


def test_crlf_line_endings(tmp_path):
    p = tmp_path / "dump.crlf"
    p.write_bytes(open(D.SPHERES, "rb").read().replace(b"\n", b"\r\n"))
    for f, g in zip(analysis.read(p), analysis.read(D.SPHERES), strict=True):
        assert f.timestep == g.timestep and f.columns == g.columns
        for c in g.columns:
            np.testing.assert_array_equal(f[c], g[c])


def test_dump_without_id_keeps_file_order(tmp_path):
    lines = open(D.INSERT, "rb").read().split(b"\n")
    out = []
    for ln in lines:
        if ln.startswith(b"ITEM: ATOMS"):
            out.append(b"ITEM: ATOMS x y z")
        elif ln and not ln.startswith(b"ITEM") and len(ln.split()) > 3:
            out.append(b" ".join(ln.split()[2:5]))
        else:
            out.append(ln)
    p = tmp_path / "dump.noid"
    p.write_bytes(b"\n".join(out))
    traj = analysis.read(p)
    f = traj[2]
    assert f.columns == ("x", "y", "z") and f.n == D.INSERT_COUNTS[2]
    first_row = [float(v) for v in out[9 + 9 + 30 + 9].split()]  # frame 2, first data line
    np.testing.assert_array_equal(f.positions()[0], first_row)
    with pytest.raises(ValueError, match="needs an 'id' column"):
        list(traj.unwrapped(method="minimum_image"))


def test_duplicate_ids_are_an_error(tmp_path):
    lines = open(D.SPHERES, "rb").read().split(b"\n")
    row = lines[10].split()
    row[0] = lines[9].split()[0]
    lines[10] = b" ".join(row)
    p = tmp_path / "dump.dup"
    p.write_bytes(b"\n".join(lines))
    with pytest.raises(analysis.io.DumpFormatError, match="duplicate id"):
        analysis.read(p)[0]


def test_same_columns_any_order_selection():
    a = analysis.read(D.SPHERES, columns=["radius", "vx", "id"])[0]
    assert a.columns == ("radius", "vx", "id")
    b = analysis.read(D.SPHERES)[0]
    for c in a.columns:
        np.testing.assert_array_equal(a[c], b[c])


def test_gzip_frames_are_read_at_random_without_a_temporary_copy():
    """With rapidgzip, a gzip dump is inflated once to index it and each frame is then
    inflated from the nearest seek point: no temporary copy; closing closes the file and keeps
    the seek index, and a later read reopens it."""
    pytest.importorskip("rapidgzip")
    full = analysis.read(D.SPHERES)
    with analysis.read(D.SPHERES_GZ) as traj:
        reader = traj.reader
        assert reader._tmp == [] and reader._sources[0] is not None
        a = traj[3]
    assert reader._sources[0]._fh is None and reader._sources[0]._index
    b = traj[3]  # reopens on demand, from the kept index
    assert b.timestep == a.timestep == D.SPHERES_TIMESTEPS[3]
    np.testing.assert_array_equal(a.positions(), full[3].positions())
    np.testing.assert_array_equal(b.positions(), full[3].positions())
    for k in (len(traj) - 1, 0, len(traj) // 2):  # backwards and forwards
        np.testing.assert_array_equal(traj[k].positions(), full[k].positions())
    traj.close()


def test_context_manager_removes_the_decompressed_copy(monkeypatch):
    """Without rapidgzip, a gzip dump is decompressed once into a temporary file (indexed and
    read like a plain dump); closing removes it, and a later read decompresses again."""
    from analysis.io import text

    monkeypatch.setattr(text, "rapidgzip_module", lambda: None)
    with analysis.read(D.SPHERES_GZ) as traj:
        plain = traj.reader._data[0]
        assert plain != D.SPHERES_GZ and plain.is_file()
        a = traj[3]
    assert not plain.exists()
    b = traj[3]  # reopens on demand
    assert b.timestep == a.timestep == D.SPHERES_TIMESTEPS[3]
    np.testing.assert_array_equal(a.positions(), b.positions())
    again = traj.reader._data[0]
    assert again.is_file()
    traj.close()
    assert not again.exists()
    reader = analysis.read(D.SPHERES_GZ).reader
    left = reader._data[0]
    del reader
    import gc

    gc.collect()
    assert not left.exists()  # also removed when the reader is garbage-collected
