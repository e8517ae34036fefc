"""`splitbottom export` as ParaView users expect: every written file read back with pyvista
(VTK's readers) — its arrays, shapes, units and provenance; the frame files' order; the
grouping files (``run.pvd``, ``ensemble.pvd``) and what they reference; the cell surfaces
moving with the drive (against LIGGGHTS' own base grains in the contact dump); and the
force chains against a naive recomputation from the contact dump.

The data: ``tests/data/contacts_run``, a real LIGGGHTS ``tiny_spheres_straight`` run (481
spheres, 5 frames with grains and contacts), exported alone and as an ensemble of two copies.
"""

from __future__ import annotations

import glob
import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

import analysis
from analysis.cli import main
from analysis.export import PARTS, export
from analysis.export_parts import UNITS, CellGeometry, cell_surfaces
from analysis.fields import FieldOptions, run_fields
from splitbase.provenance import provenance
from tests.support import naive
from tests.support.datafiles import CONTACTS_RUN

OPTS = FieldOptions(width=1.0, spacing=0.5)
RUN_JSON = json.loads((Path(CONTACTS_RUN) / "run.json").read_text())
SPEED = RUN_JSON["geometry"]["speed_m_s"]  # m/s, the y > 0 half-bottom along +x
LENGTH = RUN_JSON["geometry"]["length_m"]  # the periodic length along x
DT = RUN_JSON["timestep_s"]
VTK_SUFFIXES = (".vtp", ".vtu", ".vtr")


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("paraview")
    ens = tmp / "ens"
    recs = []
    for i in range(2):
        shutil.copytree(CONTACTS_RUN, ens / "realizations" / f"r{i}")
        recs.append({"index": i, "run_dir": f"realizations/r{i}", "status": "completed"})
    (ens / "ensemble.json").write_text(json.dumps({"realizations": recs}))
    written = export(ens, tmp / "out", field_options=OPTS)
    return ens, tmp / "out", written


def _datasets(pvd: Path) -> list[dict]:
    return [dict(e.attrib) for e in ET.parse(pvd).getroot().iter("DataSet")]


def _vtk_files(out: Path) -> list[Path]:
    return sorted(p for p in out.rglob("*") if p.suffix in VTK_SUFFIXES)


def test_every_file_carries_units_and_provenance(ensemble):
    ens, out, _ = ensemble
    files = _vtk_files(out)
    # 2 realizations x (5 frames x (grains, forces, walls) + fields) + the pooled fields
    assert len(files) == 2 * (5 * 3 + 1) + 1
    prov = provenance()
    for path in files:
        m = pv.read(path)
        fd = m.field_data
        units = dict(u[:-1].rsplit(" [", 1) for u in fd["units"])
        numeric = [n for n in fd.keys() if np.asarray(fd[n]).dtype.kind in "if"]
        for name in [*m.point_data.keys(), *m.cell_data.keys(), *numeric]:
            assert units[name] == UNITS[name], (path, name)
        assert units["coordinates"] == "m"
        assert fd["splitbottom_version"][0] == str(prov["version"])
        assert fd["splitbottom_commit"][0] == str(prov["git_commit"])
        assert fd["case_hash"][0] == RUN_JSON["case"]["hash"]
        for src in str(fd["source"][0]).split(";"):  # a pattern, or one file
            assert glob.glob(src), (path, src)
        # one array name, one shape: "velocity" is a 3-vector wherever it appears
        for data, n in ((m.point_data, m.n_points), (m.cell_data, m.n_cells)):
            for name in ("velocity", "displacement", "force", "normal_force",
                         "tangential_force"):
                if name in data.keys():
                    assert np.asarray(data[name]).shape == (n, 3), (path, name)
        if path.suffix == ".vtr":
            assert "velocity" not in m.point_data.keys()
            assert "velocity_x" in m.point_data.keys() and "rate_y" in m.point_data.keys()


@pytest.mark.parametrize("kind, prefix", [("frames", "frame_"), ("forces", "forces_"),
                                          ("walls", "walls_")])
def test_frame_names_sort_as_their_times(ensemble, kind, prefix):
    _, out, _ = ensemble
    steps = [int(s) for s in (0, 4673, 9346, 14019, 18692)]
    for r in ("r0", "r1"):
        names = sorted(p.name for p in (out / r / kind).iterdir())
        assert names == [f"{prefix}{s:05d}.vtp" for s in steps]  # width of 18692
        numeric = [int(n[len(prefix):-4]) for n in names]
        assert numeric == sorted(numeric)  # lexical order = numeric order
        times = [pv.read(out / r / kind / n).field_data["TimeValue"][0] for n in names]
        np.testing.assert_allclose(times, np.array(steps) * DT, rtol=1e-12)
        pvd = _datasets(out / r / f"{'grains' if kind == 'frames' else kind}.pvd")
        assert [d["file"] for d in pvd] == [f"{kind}/{n}" for n in names]
        assert [float(d["timestep"]) for d in pvd] == pytest.approx(times, rel=1e-12)


def test_grouping_files_reference_existing_files_and_open_as_one_dataset(ensemble):
    ens, out, written = ensemble
    assert [p.parent.name for p in written] == ["r0", "r1"]
    rows = _datasets(out / "ensemble.pvd")
    for d in rows:
        assert (out / d["file"]).is_file(), d
    parts = {(d["group"], d["name"]): int(d["part"]) for d in rows}
    expected = {(f"r{k}", f"r{k}/{p}"): len(PARTS) * k + j for k in range(2)
                for j, p in enumerate(PARTS) if p != "fields"}
    expected[("pooled", "pooled/fields")] = 2 * len(PARTS)
    assert parts == expected
    reader = pv.get_reader(out / "ensemble.pvd")
    np.testing.assert_allclose(reader.time_values, np.arange(5) * 4673 * DT, rtol=1e-12)
    reader.set_active_time_value(reader.time_values[-1])
    blocks = reader.read()
    assert blocks.n_blocks == 7  # 2 x (grains, forces, walls) + the pooled fields
    kinds = [type(b).__name__ for b in blocks]
    assert kinds.count("PolyData") == 6 and kinds.count("RectilinearGrid") == 1
    assert blocks[0].n_points == 481 and blocks[0]["timestep"][0] == 18692
    for r in ("r0", "r1"):
        run_rows = _datasets(out / r / "run.pvd")
        assert {d["name"] for d in run_rows} == set(PARTS)
        assert all((out / r / d["file"]).is_file() for d in run_rows)
        run = pv.get_reader(out / r / "run.pvd").read()
        assert run.n_blocks == len(PARTS)


def test_pooled_fields_are_the_ensemble_fields(ensemble):
    ens, out, _ = ensemble
    pooled = run_fields(ens, OPTS)
    g = pv.read(out / "fields.vtr")
    shape = pooled.fields.packing.shape
    for name, exported in (("packing", "packing"), ("velocity", "velocity_x"),
                           ("rate_a", "rate_y"), ("shear_rate", "shear_rate")):
        back = np.asarray(g.point_data[exported]).reshape(shape, order="F")
        np.testing.assert_array_equal(back, getattr(pooled.fields, name))
    np.testing.assert_array_equal(
        np.asarray(g.point_data["mu"]).reshape(shape, order="F"), pooled.stress.mu)
    assert pooled.fields.n_samples == 2 * run_fields(CONTACTS_RUN, OPTS).fields.n_samples


def _base_grains(local_frame, flow_ids):
    """``{id: position}`` of the rough base's glued grains in one contact-dump frame."""
    out = {}
    for cols, idc in (((1, 2, 3), 7), ((4, 5, 6), 8)):
        ids = np.asarray(local_frame[f"c_pairs[{idc}]"]).astype(np.int64)
        pos = np.column_stack([np.asarray(local_frame[f"c_pairs[{c}]"], float) for c in cols])
        for i, p in zip(ids.tolist(), pos, strict=True):
            if i not in flow_ids:
                out[i] = p
    return out


def test_the_walls_move_with_the_drive(ensemble):
    _, out, _ = ensemble
    files = sorted((out / "r0" / "walls").iterdir())
    first = pv.read(files[0])
    parts = list(first.field_data["parts"])
    assert parts == ["base_moving", "base_fixed", "wall_moving", "wall_fixed", "floor"]
    local = analysis.read(str(Path(CONTACTS_RUN) / "dumps" / "shear_contacts.*.txt.gz"),
                          format="local")
    flow = set(np.asarray(analysis.read(str(Path(CONTACTS_RUN) / "dumps" /
                                            "shear_grains.*.txt.gz"))[0]["id"]).tolist())
    base0 = _base_grains(local[0], flow)
    for k, path in enumerate(files):
        m = pv.read(path)
        t = m.field_data["TimeValue"][0]
        part = np.asarray(m.cell_data["part"])
        moving = np.asarray(m.cell_data["moving"]).astype(bool)
        assert set(part[moving]) == {0, 2}  # the y > 0 half-bottom and the y = +W/2 wall
        on = np.zeros(m.n_points, bool)
        on[m.extract_cells(np.flatnonzero(moving)).point_data["vtkOriginalPointIds"]] = True
        shift = m.points - first.points
        np.testing.assert_allclose(shift[on, 0], SPEED * t, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(shift[~on], 0.0)
        np.testing.assert_array_equal(shift[:, 1:], 0.0)
        vel = np.asarray(m.point_data["velocity"])
        np.testing.assert_array_equal(vel[on], np.tile([SPEED, 0, 0], (on.sum(), 1)))
        np.testing.assert_array_equal(vel[~on], 0.0)
        np.testing.assert_allclose(m.point_data["displacement"], shift, atol=1e-15)
        # LIGGGHTS' fix move: the glued base grains (positions in the contact dump) of the
        # y > 0 half moved by the sheet's shift, the others not (6 digits: ~1e-7 m)
        base = _base_grains(local[k], flow)
        ids = sorted(set(base) & set(base0))
        d = np.array([base[i] - base0[i] for i in ids])
        d[:, 0] -= LENGTH * np.round(d[:, 0] / LENGTH)
        up = np.array([base0[i][1] > 0 for i in ids])
        assert up.sum() > 50 and (~up).sum() > 50
        np.testing.assert_allclose(d[up, 0], SPEED * t, atol=2e-7)
        np.testing.assert_allclose(d[~up], 0.0, atol=2e-7)
    assert SPEED * t > 1e-3  # the last frame: the drive moved 2 d


def test_force_chains_against_a_naive_recomputation(ensemble):
    _, out, _ = ensemble
    for path in sorted((out / "r1" / "forces").iterdir()):
        m = pv.read(path)
        src = Path(m.field_data["source"][0])
        assert src.name == f"shear_contacts.{int(path.stem.split('_')[1])}.txt.gz"
        ref = np.array(naive.contact_forces(src, LENGTH))
        assert m.n_cells == len(ref) > 1000  # one line per contact of the dump
        lines = m.lines.reshape(-1, 3)
        assert (lines[:, 0] == 2).all()
        np.testing.assert_array_equal(m.cell_data["id1"], ref[:, 0])
        np.testing.assert_array_equal(m.cell_data["id2"], ref[:, 1])
        ends = m.points[lines[:, 1]] - m.points[lines[:, 2]]  # grain 1 - grain 2
        np.testing.assert_allclose(np.linalg.norm(ends, axis=1), ref[:, 2], rtol=1e-9)
        np.testing.assert_allclose(m.cell_data["branch_length"], ref[:, 2], rtol=1e-9)
        np.testing.assert_allclose(m.cell_data["normal_force_magnitude"], ref[:, 3],
                                   rtol=1e-9, atol=1e-12 * ref[:, 3].max())
        np.testing.assert_allclose(m.cell_data["tangential_force_magnitude"], ref[:, 4],
                                   rtol=1e-7, atol=1e-9 * ref[:, 3].max())
        fn, ft = m.cell_data["normal_force"], m.cell_data["tangential_force"]
        np.testing.assert_allclose(fn + ft, m.cell_data["force"], atol=1e-12 * ref[:, 3].max())
        unit = ends / np.linalg.norm(ends, axis=1)[:, None]
        assert np.abs(np.einsum("ij,ij->i", ft, unit)).max() < 1e-9 * ref[:, 3].max()
        # the flowing grains' contacts (those of two glued base grains carry meaningless
        # forces up to 3.6 N): their tangential part is not nil
        flowing = np.asarray(m.cell_data["flowing"])
        ids = set(np.asarray(analysis.read(str(src).replace("contacts", "grains"))[0]["id"])
                  .tolist())
        np.testing.assert_array_equal(flowing, [(a in ids) + (b in ids) for a, b in
                                                ref[:, :2].astype(int).tolist()])
        grains = flowing >= 1
        assert grains.sum() > 1000 and ref[grains, 4].max() > 0.1 * ref[grains, 3].max()


def test_cylinder_disc_turns_and_the_rest_stays(tmp_path):
    box = np.array([[-0.02, 0.02], [-0.02, 0.02], [0.0, 0.03]])
    g = CellGeometry("cylinder", box, 0.002, 0.002, angular_velocity=2.0, axis=(0.001, -0.001),
                     split_radius=0.01, outer_radius=0.019)
    at0, t = cell_surfaces(g, 0.0), 0.3
    path = tmp_path / "walls.vtp"
    cell_surfaces(g, t).save(path)
    m = pv.read(path)
    assert list(m.field_data["parts"]) == ["base_moving", "base_fixed", "wall", "floor"]
    rel0, rel = at0.points[:, :2] - g.axis, m.points[:, :2] - g.axis
    moving = np.zeros(m.n_points, bool)
    moving[np.unique(m.extract_cells(np.flatnonzero(m.cell_data["moving"])).
                     point_data["vtkOriginalPointIds"])] = True
    r0 = np.hypot(*rel0.T)
    assert np.all(r0[moving] <= g.split_radius + 1e-15)
    np.testing.assert_allclose(np.hypot(*rel.T), r0, atol=1e-15)  # a rotation
    turned = np.arctan2(rel[:, 1], rel[:, 0]) - np.arctan2(rel0[:, 1], rel0[:, 0])
    turned = (turned + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(turned[moving & (r0 > 0)], g.angular_velocity * t, atol=1e-12)
    np.testing.assert_array_equal(m.points[~moving], at0.points[~moving])
    v = m.point_data["velocity"]
    np.testing.assert_allclose(v[moving, 0], -g.angular_velocity * rel[moving, 1], atol=1e-15)
    np.testing.assert_allclose(v[moving, 1], g.angular_velocity * rel[moving, 0], atol=1e-15)
    np.testing.assert_array_equal(v[~moving], 0.0)
    wall = np.isin(np.arange(m.n_points), m.extract_cells(np.flatnonzero(
        m.cell_data["part"] == 2)).point_data["vtkOriginalPointIds"])
    np.testing.assert_allclose(np.hypot(*rel[wall].T), g.outer_radius, rtol=1e-12)
    assert m.points[wall, 2].max() == box[2, 1]


def test_vtu_force_chains_read_with_meshio(tmp_path):
    import meshio

    export(CONTACTS_RUN, tmp_path / "o", "vtu", every=4, with_fields=False)
    (path,) = sorted((tmp_path / "o" / "forces").glob("forces_18692.vtu"))
    m = meshio.read(path)
    ref = np.array(naive.contact_forces(Path(CONTACTS_RUN) / "dumps" /
                                        "shear_contacts.18692.txt.gz", LENGTH))
    assert m.cells_dict["line"].shape == (len(ref), 2)
    np.testing.assert_allclose(m.cell_data["normal_force_magnitude"][0], ref[:, 3], rtol=1e-9)
    units = bytes(m.field_data["units"]).decode().splitlines()
    assert "normal_force_magnitude [N]" in units


def test_the_cli_prints_the_grouping_files(tmp_path, capsys):
    assert main(["export", CONTACTS_RUN, "-o", str(tmp_path / "o"), "--no-fields",
                 "--no-progress", "--every", "2"]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {tmp_path / 'o' / 'run.pvd'}" in printed
    names = sorted(p.name for p in (tmp_path / "o" / "frames").iterdir())
    assert names == ["frame_00000.vtp", "frame_09346.vtp", "frame_18692.vtp"]
    assert {d["name"] for d in _datasets(tmp_path / "o" / "run.pvd")} == {
        "grains", "forces", "walls"}


def test_the_cli_prints_the_ensemble_grouping_file(tmp_path, capsys):
    ens = tmp_path / "ens"
    for i in range(2):
        shutil.copytree(CONTACTS_RUN, ens / "realizations" / f"r{i}")
    (ens / "ensemble.json").write_text(json.dumps({"realizations": [
        {"index": i, "run_dir": f"realizations/r{i}", "status": "completed"}
        for i in range(2)]}))
    assert main(["export", str(ens), "-o", str(tmp_path / "e"), "--no-fields",
                 "--no-progress", "--every", "4"]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {tmp_path / 'e' / 'ensemble.pvd'} (every realization)" in printed
    assert f"wrote {tmp_path / 'e' / 'r1' / 'run.pvd'}" in printed
    assert not (tmp_path / "e" / "fields.vtr").exists()
    assert {d["group"] for d in _datasets(tmp_path / "e" / "ensemble.pvd")} == {"r0", "r1"}
