"""Reader tests: one base class of checks (ReaderChecks) run on every format: plain text,
gzip, one file per frame, insertion, rods, dump local, legacy VTK and VTU."""

from __future__ import annotations

import gzip
import shutil
import warnings
import zlib

import datafiles as D
import numpy as np
import pytest

import analysis
import analysis.io.local
from analysis.io import DumpFormatError, TruncatedFrameWarning, UnknownFormatError
from analysis.io.vtk import MissingBoxWarning


def independent_read(path):
    """Plain-Python reader of a dump custom/local text file: list of (timestep, box, cols, rows)
    with rows as a float array in file order."""
    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "rt") as fh:
        lines = fh.read().splitlines()
    frames = []
    i = 0
    while i < len(lines):
        assert lines[i] == "ITEM: TIMESTEP"
        ts = int(lines[i + 1])
        n = int(lines[i + 3])
        box = np.array([[float(v) for v in lines[i + 5 + k].split()] for k in range(3)])
        cols = lines[i + 8].split()[2:]
        rows = np.array([[float(v) for v in ln.split()] for ln in lines[i + 9:i + 9 + n]])
        frames.append((ts, box, cols, rows.reshape(n, len(cols))))
        i += 9 + n
    return frames


def _half_digit(v):
    """Half a unit in the 6th significant digit of v (the rounding of LIGGGHTS' %g)."""
    mag = np.floor(np.log10(np.maximum(np.abs(v), 1e-300)))
    return 0.5 * 10.0 ** (mag - 5)


def _sorted_columns(cols, rows):
    order = np.argsort(rows[:, cols.index("id")])
    return {c: rows[order, k] for k, c in enumerate(cols)}


class ReaderChecks:
    """Checks every reader must pass; subclasses set the class attributes."""

    path: str
    fmt: str | None = None
    timesteps: tuple
    n: int
    #: exact reference for frame 0 (dict of column -> array sorted by id), or None
    reference_path: str | None = None
    position_rtol = 0.0

    @pytest.fixture(scope="class")
    @classmethod
    def traj(cls):
        return analysis.read(cls.path, format=cls.fmt)

    def test_frame_count_and_timesteps(self, traj):
        assert len(traj) == len(self.timesteps)
        assert tuple(traj.timesteps) == self.timesteps
        assert [f.timestep for f in traj] == list(self.timesteps)
        assert np.all(np.diff(traj.timesteps) > 0)

    def test_indexing(self, traj):
        assert traj[-1].timestep == self.timesteps[-1]
        assert traj[len(traj) - 1].timestep == self.timesteps[-1]
        sub = traj[1::2]
        assert len(sub) == len(self.timesteps[1::2])
        assert [f.timestep for f in sub] == list(self.timesteps[1::2])
        assert sub[-1].timestep == self.timesteps[1::2][-1]
        with pytest.raises(IndexError):
            traj[len(traj)]

    def test_ids_sorted_and_counts(self, traj):
        for f in traj:
            assert f.n == self.n
            ids = f["id"]
            assert ids.dtype == np.int64
            assert np.all(np.diff(ids) > 0)
            assert ids.shape == (f.n,)

    def test_box_periodic_and_positions_inside(self, traj):
        for f in traj:
            assert f.box.shape == (3, 2) and f.box.dtype == np.float64
            assert np.all(f.box[:, 1] > f.box[:, 0])
            x = f.positions()
            assert x.shape == (f.n, 3) and x.dtype == np.float64
            # LIGGGHTS wraps only on reneighbouring steps: allow a grain radius outside
            slack = 0.0011
            assert np.all(x >= f.box[:, 0] - slack) and np.all(x <= f.box[:, 1] + slack)

    def test_positions_agree_with_independent_reader(self, traj):
        if self.reference_path is None:
            pytest.skip("no text reference for this format")
        ref = independent_read(self.reference_path)
        by_ts = {ts: (box, cols, rows) for ts, box, cols, rows in ref}
        for f in traj:
            box, cols, rows = by_ts[f.timestep]
            cols_sorted = _sorted_columns(cols, rows)
            if "x" in cols:
                expect = np.column_stack([cols_sorted[c] for c in "xyz"])
            else:
                lo, hi = box[:, 0], box[:, 1]
                expect = lo + np.column_stack([cols_sorted[c + "s"] for c in "xyz"]) * (hi - lo)
            if self.position_rtol == 0.0:
                np.testing.assert_array_equal(f.positions(), expect)
            else:
                np.testing.assert_allclose(f.positions(), expect, rtol=self.position_rtol,
                                           atol=1e-9)
            np.testing.assert_array_equal(f["id"], cols_sorted["id"])


class TextReaderChecks(ReaderChecks):
    """Extra checks of the text readers (exact agreement of every column)."""

    def test_every_column_agrees_to_the_last_digit(self, traj):
        ref = independent_read(self.reference_path)
        for f, (ts, box, cols, rows) in zip(traj, ref, strict=True):
            assert f.timestep == ts
            np.testing.assert_array_equal(f.box, box)
            assert f.columns == tuple(cols)
            expect = _sorted_columns(cols, rows)
            for c in cols:
                np.testing.assert_array_equal(f[c], expect[c], err_msg=c)

    def test_column_selection(self):
        traj = analysis.read(self.path, format=self.fmt, columns=["x", "y", "z", "type"])
        full = analysis.read(self.path, format=self.fmt)
        for f, g in zip(traj, full, strict=True):
            assert f.columns == ("id", "x", "y", "z", "type")
            np.testing.assert_array_equal(f.positions(), g.positions())
            np.testing.assert_array_equal(f["type"], g["type"])
            assert f["type"].dtype == np.int64

    def test_unknown_column_lists_available(self):
        with pytest.raises(ValueError, match="available:.*radius"):
            analysis.read(self.path, format=self.fmt, columns=["x", "nope"])


class TestPlain(TextReaderChecks):
    path = D.SPHERES
    reference_path = D.SPHERES
    timesteps = D.SPHERES_TIMESTEPS
    n = D.SPHERES_N

    def test_periodic_from_flags(self, traj):
        f = traj[0]
        assert f.periodic == (True, True, False)
        assert f.boundary == ("pp", "pp", "fm")

    def test_int_and_float_columns(self, traj):
        f = traj[0]
        for c in ("id", "type", "ix", "iy", "iz"):
            assert f[c].dtype == np.int64
        for c in ("x", "vx", "radius", "c_cn", "f_avg[1]"):
            assert f[c].dtype == np.float64
        assert set(np.unique(f["radius"])) == {0.0009, 0.0011}

    def test_file_ids_are_unsorted(self):
        (ts, box, cols, rows), *_ = independent_read(D.SPHERES)
        assert np.any(np.diff(rows[:, cols.index("id")]) < 0)

    def test_unwrapped_positions_from_image_flags(self, traj):
        f = traj[-1]
        expect = f.positions() + np.column_stack([f[c] for c in ("ix", "iy", "iz")]) * f.lengths
        np.testing.assert_array_equal(f.positions(unwrapped=True), expect)
        assert np.any(f["ix"] != 0)


class TestGzip(TextReaderChecks):
    path = D.SPHERES_GZ
    reference_path = D.SPHERES
    timesteps = D.SPHERES_TIMESTEPS
    n = D.SPHERES_N


class TestPattern(TextReaderChecks):
    path = D.SPHERES_PATTERN
    timesteps = D.SPHERES_FRAME_TIMESTEPS
    n = D.SPHERES_N

    def test_every_column_agrees_to_the_last_digit(self, traj):
        for f, p in zip(traj, D.SPHERES_FRAMES, strict=True):
            (ts, box, cols, rows), = independent_read(p)
            assert f.timestep == ts
            expect = _sorted_columns(cols, rows)
            for c in cols:
                np.testing.assert_array_equal(f[c], expect[c], err_msg=c)

    def test_positions_agree_with_independent_reader(self, traj):
        # scaled xs ys zs against x y z of the single-file dump, both with 6 significant
        # digits (%g): x ~ 1e-2 m is rounded to 5e-8 m, xs ~ 0.1..1 to 5e-7 (times L)
        plain = analysis.read(D.SPHERES)
        by_ts = {f.timestep: f for f in plain}
        for f in traj:
            g = by_ts[f.timestep]
            np.testing.assert_array_equal(f["id"], g["id"])
            x = g.positions()
            xs = (x - g.box[:, 0]) / g.lengths
            bound = _half_digit(x) + g.lengths * _half_digit(xs) + 1e-15
            assert np.all(np.abs(f.positions() - g.positions()) <= bound)

    def test_list_of_files_equals_pattern(self, traj):
        other = analysis.read(list(reversed(D.SPHERES_FRAMES)))
        assert tuple(other.timesteps) == tuple(traj.timesteps)

    def test_no_image_flags(self, traj):
        with pytest.raises(ValueError, match="no unwrapped positions"):
            traj[0].positions(unwrapped=True)


class TestInsertion(ReaderChecks):
    path = D.INSERT
    reference_path = D.INSERT
    timesteps = tuple(range(0, 3001, 500))
    n = None

    def test_ids_sorted_and_counts(self, traj):
        assert tuple(f.n for f in traj) == D.INSERT_COUNTS
        for f in traj:
            assert np.all(np.diff(f["id"]) > 0)

    def test_empty_frame(self, traj):
        f = traj[0]
        assert f.n == 0 and f.positions().shape == (0, 3)


class TestRods(TextReaderChecks):
    path = D.RODS
    reference_path = D.RODS
    timesteps = tuple(range(20000, 28001, 2000))
    n = D.RODS_N_SPHERES

    def test_body_columns(self, traj):
        f = traj[0]
        assert f["mol"].dtype == np.int64
        np.testing.assert_array_equal(f["mol"], f["id_multisphere"])
        bodies, counts = np.unique(f["mol"], return_counts=True)
        assert bodies.size == D.RODS_N_BODIES and np.all(counts == 4)

    def test_unwrapped_columns(self, traj):
        for f in traj:
            xu = f.positions(unwrapped=True)
            np.testing.assert_array_equal(xu, np.column_stack([f["xu"], f["yu"], f["zu"]]))
            images = np.column_stack([f[c] for c in ("ix", "iy", "iz")])
            # xu and x + ix * L agree to the 6 digits of %g
            x = f.positions()
            assert np.all(np.abs(xu - (x + images * f.lengths))
                          <= _half_digit(xu) + _half_digit(x) + 1e-15)
        assert np.any(traj[-1]["ix"] != 0)


class TestLocal:
    def test_local_entries(self):
        traj = analysis.read(D.RODS_LOCAL)
        assert traj.format == "local" and len(traj) == 5
        ref = independent_read(D.RODS_LOCAL)
        for f, (ts, _box, cols, rows) in zip(traj, ref, strict=True):
            assert f.n == D.RODS_N_BODIES and f.timestep == ts
            for k, c in enumerate(cols):
                np.testing.assert_array_equal(f[c], rows[:, k])  # file order, no id column
            ex = np.column_stack([f[f"c_msex[{k}]"] for k in (1, 2, 3)])
            np.testing.assert_array_equal(analysis.io.local.vector(f, "c_msex"), ex)
            np.testing.assert_allclose(np.linalg.norm(ex, axis=1), 1.0, atol=1e-5)
        with pytest.raises(KeyError, match="c_nope"):
            analysis.io.local.vector(traj[0], "c_nope")

    def test_local_sorted_by_id_column(self):
        traj = analysis.read(D.RODS_LOCAL, id_column="c_msid", columns=["c_msx[1]"])
        f = traj[0]
        assert f.columns == ("c_msid", "c_msx[1]")
        np.testing.assert_array_equal(f["c_msid"], np.arange(1, D.RODS_N_BODIES + 1))

    def test_local_needs_format_local_for_custom_reader(self):
        with pytest.raises(DumpFormatError, match="ITEM: NUMBER OF ATOMS"):
            analysis.read(D.RODS_LOCAL, format="custom")


# ------------------------------------------------------------------------- errors, warnings
def test_truncated_last_frame_is_skipped_with_a_warning():
    with pytest.warns(TruncatedFrameWarning, match="frame 3 .*timestep 23000") as record:
        traj = analysis.read(D.SPHERES_TRUNCATED)
    assert record[0].filename == __file__  # points at the caller of analysis.read
    assert tuple(traj.timesteps) == D.SPHERES_TIMESTEPS[:3]
    full = analysis.read(D.SPHERES)
    for f, g in zip(traj, full, strict=False):
        np.testing.assert_array_equal(f.positions(), g.positions())


@pytest.mark.parametrize("cut", ["header", "line", "gzip"])
def test_truncated_variants(tmp_path, cut):
    text = open(D.SPHERES, "rb").read()
    starts = [i for i in range(len(text)) if text.startswith(b"ITEM: TIMESTEP", i)]
    if cut == "header":
        data = text[:starts[5] + 40]
    elif cut == "line":
        data = text[:starts[5] + 2000]
    else:
        data = gzip.compress(text)[:-3000]
    p = tmp_path / ("dump.cut.gz" if cut == "gzip" else "dump.cut")
    p.write_bytes(data)
    if cut == "gzip":  # what survives of the text: the frames that end before the cut
        prefix = zlib.decompressobj(wbits=31).decompress(data)
        expected = sum(1 for k in range(len(starts) - 1) if starts[k + 1] <= len(prefix))
        assert 0 < expected < len(starts)
    else:
        expected = 5
    with pytest.warns(TruncatedFrameWarning):
        traj = analysis.read(p)
    assert len(traj) == expected
    full = analysis.read(D.SPHERES)
    for f, g in zip(traj, full, strict=False):
        assert f.n == D.SPHERES_N
        np.testing.assert_array_equal(f.positions(), g.positions())


def test_truncated_files_inside_a_pattern(tmp_path):
    for p in D.SPHERES_FRAMES:
        shutil.copy(p, tmp_path)
    last = tmp_path / "dump.spheres_28000.txt"
    last.write_bytes(last.read_bytes()[:5000])
    with pytest.warns(TruncatedFrameWarning, match="dump.spheres_28000.txt"):
        traj = analysis.read(str(tmp_path / "dump.spheres_*.txt"))
    assert tuple(traj.timesteps) == D.SPHERES_FRAME_TIMESTEPS[:-1]
    # a run killed and restarted: a truncated file before others is skipped too, with a warning
    first = tmp_path / "dump.spheres_20000.txt"
    first.write_bytes(first.read_bytes()[:5000])
    with pytest.warns(TruncatedFrameWarning) as record:
        traj = analysis.read(str(tmp_path / "dump.spheres_*.txt"))
    assert tuple(traj.timesteps) == D.SPHERES_FRAME_TIMESTEPS[1:-1]
    named = sorted(str(w.message).split(":")[0].rsplit("/", 1)[-1] for w in record)
    assert named == ["dump.spheres_20000.txt", "dump.spheres_28000.txt"]


def _broken_copy(tmp_path, frame, row, new_line, gz=False):
    lines = open(D.SPHERES, "rb").read().split(b"\n")
    starts = [i for i, ln in enumerate(lines) if ln == b"ITEM: TIMESTEP"]
    lineno = starts[frame] + 9 + row  # 0-based
    lines[lineno] = new_line
    data = b"\n".join(lines)
    p = tmp_path / ("dump.broken.gz" if gz else "dump.broken")
    p.write_bytes(gzip.compress(data) if gz else data)
    return p, lineno + 1


@pytest.mark.parametrize("gz", [False, True])
@pytest.mark.parametrize(
    "bad", [b"1 2 3", b"122 1 0.000644778 0.00097238 abc 1 0 0 1 1 1 1 1 1 1 1 1 1",
            b"122 1 0.0006 0.0009 0.0008 1 0 0 1 1 1 1 1 1 1 1 1 1 7 7"],
    ids=["too-few", "not-a-number", "too-many"])
def test_malformed_line_names_file_frame_timestep_and_line(tmp_path, bad, gz):
    path, line = _broken_copy(tmp_path, frame=4, row=17, new_line=bad, gz=gz)
    traj = analysis.read(path)
    traj[3]  # other frames stay readable
    with pytest.raises(DumpFormatError) as err:
        traj[4]
    e = err.value
    assert isinstance(e, ValueError)
    assert (e.path, e.frame, e.timestep, e.line) == (str(path), 4, 24000, line)
    msg = str(e)
    assert str(path) in msg and "frame 4" in msg and "timestep 24000" in msg
    assert f"line {line}" in msg


def test_nan_and_long_numbers_take_the_general_path(tmp_path):
    lines = open(D.SPHERES, "rb").read().split(b"\n")
    cols = lines[8].split()[2:]
    row = lines[9].split()
    row[cols.index(b"vx")] = b"nan"
    row[cols.index(b"x")] = b"0.00064477812345678912"
    row[cols.index(b"y")] = b"9.7238e-400"
    lines[9] = b" ".join(row)
    p = tmp_path / "dump.nan"
    p.write_bytes(b"\n".join(lines))
    f = analysis.read(p)[0]
    i = np.searchsorted(f["id"], int(row[0]))
    assert np.isnan(f["vx"][i])
    assert f["x"][i] == float("0.00064477812345678912")
    assert f["y"][i] == 0.0


def test_wrong_count_in_header(tmp_path):
    text = open(D.SPHERES, "rb").read().replace(b"NUMBER OF ATOMS\n244", b"NUMBER OF ATOMS\n245", 2)
    p = tmp_path / "dump.count"
    p.write_bytes(text)
    traj = analysis.read(p)
    with pytest.raises(DumpFormatError, match="frame 0.*timestep 20000.*line 254: 244 data "
                       "lines, the header announces 245"):
        traj[0]


def _write(tmp_path, name, data, gz):
    p = tmp_path / (name + (".gz" if gz else ""))
    p.write_bytes(gzip.compress(data) if gz else data)
    return p


@pytest.mark.parametrize("gz", [False, True])
def test_bad_header_fails_at_open(tmp_path, gz):
    text = open(D.SPHERES, "rb").read()
    k = text.index(b"ITEM: TIMESTEP\n22000")
    p = _write(tmp_path, "dump.header", text[:k] + text[k:].replace(b"22000", b"22x00", 1), gz)
    with pytest.raises(DumpFormatError, match="frame 2.*line 508.*not an integer"):
        analysis.read(p)


@pytest.mark.parametrize("gz", [False, True])
def test_bad_box_line(tmp_path, gz):
    text = open(D.SPHERES, "rb").read()
    k = text.index(b"ITEM: TIMESTEP\n21000")
    p = _write(tmp_path, "dump.box", text[:k] + text[k:].replace(b"0 0.024", b"0 zz", 1), gz)
    with pytest.raises(DumpFormatError, match="frame 1, timestep 21000, line 261: box bounds"):
        analysis.read(p)


@pytest.mark.parametrize("gz", [False, True])
def test_triclinic_box_is_rejected_clearly(tmp_path, gz):
    text = open(D.SPHERES, "rb").read()
    text = text.replace(b"ITEM: BOX BOUNDS pp pp fm\n0 0.012\n",
                        b"ITEM: BOX BOUNDS xy xz yz pp pp fm\n0 0.012 0.001\n", 1)
    p = _write(tmp_path, "dump.tri", text, gz)
    with pytest.raises(DumpFormatError, match="triclinic.*not supported") as err:
        analysis.read(p)
    assert err.value.line == 5 and err.value.frame == 0


def test_unknown_format_lists_the_known_ones(tmp_path):
    with pytest.raises(UnknownFormatError, match="known formats: custom, local, vtk"):
        analysis.read(D.SPHERES, format="xyz")
    p = tmp_path / "notes.txt"
    p.write_text("hello\n")
    with pytest.raises(ValueError, match="custom, local, vtk"):
        analysis.read(p)


def test_missing_files():
    with pytest.raises(FileNotFoundError):
        analysis.read("/nonexistent/dump.x")
    with pytest.raises(FileNotFoundError, match="no file matches"):
        analysis.read("/nonexistent/dump.*")
    with pytest.raises(IsADirectoryError, match="glob pattern"):
        analysis.read(D.DATA_DIR)


def test_no_warning_on_complete_files():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(analysis.read(D.SPHERES)) == len(D.SPHERES_TIMESTEPS)


# ------------------------------------------------------------------------------ VTK
class VTKChecks(ReaderChecks):
    timesteps = D.SPHERES_VTK_TIMESTEPS
    n = D.SPHERES_N

    def test_positions_agree_with_independent_reader(self, traj):
        # VTK points are float32 of the double positions (the legacy ASCII file then rounds
        # them to 6 digits, %g); the text dump has 6 digits (%g) of the double
        text = {f.timestep: f for f in analysis.read(D.SPHERES)}
        for f in traj:
            g = text[f.timestep]
            np.testing.assert_array_equal(f["id"], g["id"])
            x = g.positions()
            bound = 2 * _half_digit(x) + np.abs(x) * np.finfo(np.float32).eps
            assert np.all(np.abs(f.positions() - x) <= bound)
            v = np.column_stack([g[c] for c in ("vx", "vy", "vz")])
            vv = np.column_stack([f[c] for c in ("vx", "vy", "vz")])
            assert np.all(np.abs(vv - v) <= _half_digit(v) * 1.0001)
            np.testing.assert_array_equal(f["radius"], g["radius"])
            np.testing.assert_array_equal(f["type"], g["type"])
            np.testing.assert_array_equal(f.box, g.box)

    def test_columns(self, traj):
        assert traj[0].columns == ("x", "y", "z", "id", "type", "vx", "vy", "vz", "radius")
        assert traj[0].periodic == (False, False, False)

    def test_column_selection_and_periodic_override(self):
        traj = analysis.read(self.path, columns=["vx", "radius"], periodic=(True, True, False))
        f = traj[0]
        assert f.columns == ("id", "vx", "radius")
        assert f.periodic == (True, True, False)
        with pytest.raises(ValueError, match="available"):
            analysis.read(self.path, columns=["c_nope"])


class TestLegacyVTK(VTKChecks):
    path = D.SPHERES_VTK_PATTERN


class TestVTU(VTKChecks):
    path = D.SPHERES_VTU_PATTERN


def test_vtp_polydata():
    (f,) = analysis.read(D.SPHERES_VTP)
    g = analysis.read(D.SPHERES_VTU_PATTERN)[1]
    assert f.timestep == g.timestep == 24000
    np.testing.assert_array_equal(f.box, g.box)
    for c in g.columns:
        np.testing.assert_array_equal(f[c], g[c], err_msg=c)


def test_single_vtk_file_and_format_detection():
    traj = analysis.read(D.SPHERES_VTU)
    assert traj.format == "vtk" and len(traj) == 1 and traj[0].timestep == 20000


def test_missing_bounding_box_warns(tmp_path):
    shutil.copy(D.SPHERES_VTU, tmp_path)
    with pytest.warns(MissingBoxWarning):
        f = analysis.read(tmp_path / "spheres_20000.vtu")[0]
    x = f.positions()
    np.testing.assert_array_equal(f.box, np.column_stack([x.min(0), x.max(0)]))


def test_broken_vtk_names_the_file(tmp_path):
    p = tmp_path / "spheres_100.vtu"
    p.write_text("<?xml version='1.0'?><VTKFile type='UnstructuredGrid'><oops")
    with pytest.raises(DumpFormatError, match="spheres_100.vtu"):
        analysis.read(p)


@pytest.mark.parametrize("kwargs, field", [
    ({"columns": "x"}, "columns"), ({"columns": [1, 2]}, "columns"),
    ({"periodic": (True, False)}, "periodic"), ({"id_column": 3}, "id_column")])
def test_bad_arguments_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        analysis.read(D.SPHERES, **kwargs)


def test_bounding_box_found_under_another_naming(tmp_path):
    box = D.DATA_DIR / "spheres_vtk" / "spheres_boundingBox_20000.vtr"
    for frame_name, box_name in [("dump20000.vtu", "dump_boundingBox20000.vtr"),
                                 ("dump.20000.vtu", "dump.boundingBox.20000.vtr")]:
        d = tmp_path / frame_name
        d.mkdir()
        shutil.copy(D.SPHERES_VTU, d / frame_name)
        shutil.copy(box, d / box_name)
        (f,) = analysis.read(d / frame_name)
        assert f.timestep == 20000
        np.testing.assert_array_equal(f.box, [[0, 0.012], [0, 0.012], [0, 0.024]])


def _vtk_copy(tmp_path, suffix):
    src = D.DATA_DIR / "spheres_vtk"
    d = tmp_path / suffix
    d.mkdir()
    for p in src.iterdir():
        shutil.copy(p, d)
    return d, d / f"spheres_24000.{suffix}", sorted(d.glob(f"spheres_[0-9]*.{suffix}"))


@pytest.mark.parametrize("suffix", ["vtk", "vtu"])
@pytest.mark.parametrize("frac", [0.01, 0.3, 0.7, 0.999])
def test_cut_last_vtk_frame_is_skipped_with_a_warning(tmp_path, suffix, frac):
    """A frame file cut short (still written, or the run was killed) is the last frame: it is
    skipped like a truncated text frame, and the complete ones read as before.  VTK's legacy
    reader alone would zero-fill the missing values."""
    d, last, files = _vtk_copy(tmp_path, suffix)
    whole = analysis.read(files)[0]
    data = last.read_bytes()
    last.write_bytes(data[: int(len(data) * frac)])
    with pytest.warns(TruncatedFrameWarning, match="timestep 24000"):
        traj = analysis.read(files)
    assert len(traj) == 1
    f = traj[0]
    assert f.timestep == 20000
    for c in whole.columns:
        np.testing.assert_array_equal(f[c], whole[c])


def test_legacy_vtk_cut_after_any_line_is_skipped(tmp_path):
    """Cut after any of its lines (a cut inside a line shows as a missing final newline), the
    last legacy frame is skipped: by the value counts of ``legacy_incomplete`` or, for a cut
    between sections, by the arrays missing against the first frame.  Complete files pass."""
    from analysis.io.vtk import legacy_incomplete

    d, last, files = _vtk_copy(tmp_path, "vtk")
    assert legacy_incomplete(last) is None and legacy_incomplete(files[0]) is None
    lines = last.read_bytes().splitlines(keepends=True)
    for k in range(0, len(lines)):
        last.write_bytes(b"".join(lines[:k]))
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            traj = analysis.read(files)
        assert len(traj) == 1, k
        assert any(issubclass(x.category, TruncatedFrameWarning) for x in w), k
    last.write_bytes(b"".join(lines)[:-3])
    assert "cut short" in legacy_incomplete(last)
    last.write_bytes(b"".join(lines) + b"0 0 0\n")
    assert "unexpected line" in legacy_incomplete(last)
    last.write_bytes(b"".join(lines))
    assert len(analysis.read(files)) == 2


def test_cut_vtk_frame_before_the_last_or_alone_is_an_error(tmp_path):
    d, _, files = _vtk_copy(tmp_path, "vtk")
    first = files[0]
    data = first.read_bytes()
    first.write_bytes(data[: len(data) // 2])
    with pytest.raises(DumpFormatError, match="spheres_20000.vtk.*incomplete legacy VTK"):
        analysis.read(files)
    first.write_bytes(data)
    files[1].write_bytes(b"".join(files[1].read_bytes().splitlines(keepends=True)[:150]))
    with pytest.warns(TruncatedFrameWarning):
        assert len(analysis.read(files)) == 1
    with pytest.raises(DumpFormatError, match="spheres_24000.vtk.*incomplete legacy VTK"):
        analysis.read(files[1])  # a single cut frame: nothing to fall back to
