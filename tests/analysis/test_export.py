"""`splitbottom export`: the written ParaView files read back equal (pyvista, VTK's readers)."""

import json
import shutil
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
import pyvista as pv

import analysis
from analysis.cli import main
from analysis.export import export, field_name
from analysis.fields import FieldOptions, compute_fields
from analysis.io import unwrap
from analysis.observables.cell import CellParams
from tests.support.datafiles import RODS, SPHERES

META = {"geometry": "straight", "d": 0.002, "timestep": 1e-5, "speed": 0.02,
        "types": None}


def make_run(root, dump=SPHERES, **extra):
    root.mkdir(parents=True)
    shutil.copy(dump, root / "dump.txt")
    (root / "run.json").write_text(json.dumps({**META, "dumps": "dump.txt", **extra}))
    return root


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export")
    run = make_run(tmp / "run")
    (pvd,) = export(run, tmp / "out", "vtp", field_options=FieldOptions(spacing=0.5))
    return run, tmp / "out", pvd


def test_frames_read_back_equal(exported):
    run, out, pvd = exported
    traj = analysis.read(str(run / "dump.txt"))
    entries = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    assert len(entries) == len(traj)
    times = [float(e.get("timestep")) for e in entries]
    assert times[0] == 0 and np.all(np.diff(times) > 0)
    frames = list(unwrap(traj))
    first_pos = frames[0][1]
    for e, (frame, pos) in zip(entries, frames, strict=True):
        m = pv.read(out / e.get("file"))
        np.testing.assert_array_equal(m.points, frame.positions(unwrapped=False))
        np.testing.assert_array_equal(m.point_data["id"], frame["id"])
        np.testing.assert_array_equal(m.point_data["type"], frame["type"])
        np.testing.assert_array_equal(m.point_data["radius"], frame["radius"])
        v = np.column_stack([frame["vx"], frame["vy"], frame["vz"]])
        np.testing.assert_array_equal(m.point_data["velocity"], v)
        np.testing.assert_allclose(m.point_data["displacement"], pos - first_pos, atol=1e-15)
    assert np.abs(m.point_data["displacement"][:, 0]).max() > 0  # the bottom shears the bed


def test_fields_read_back_equal(exported):
    run, out, _ = exported
    f = compute_fields(analysis.read(str(run / "dump.txt")), CellParams.from_mapping(META),
                       FieldOptions(spacing=0.5))
    g = pv.read(out / "fields.vtr")
    assert g.dimensions == (1, f.a.size, f.z.size)
    np.testing.assert_array_equal(np.unique(g.points[:, 1]), f.a)
    assert "velocity" not in g.point_data.keys()  # the grains' 3-vector; here velocity_x
    for name in f.NAMES:
        back = np.asarray(g.point_data[field_name(name, f.geometry)]).reshape(
            f.a.size, f.z.size, order="F")
        np.testing.assert_array_equal(back, getattr(f, name))


def test_vtu_and_bodies_and_the_cli(tmp_path):
    run = make_run(tmp_path / "rods", RODS)
    assert main(["export", str(run), "-o", str(tmp_path / "o"), "--format", "vtu",
                 "--no-fields", "--no-progress"]) == 0
    files = sorted((tmp_path / "o" / "frames").glob("*.vtu"))
    traj = analysis.read(str(run / "dump.txt"))
    assert len(files) == len(traj) and not (tmp_path / "o" / "fields.vtr").exists()
    assert not (tmp_path / "o" / "forces").exists()  # no contact dump, no force chains
    walls = sorted((tmp_path / "o" / "walls").glob("*.vtu"))  # meshio reads them too
    assert [w.name[6:] for w in walls] == [f.name[6:] for f in files]
    surf = meshio.read(walls[-1])
    assert surf.cells_dict["quad"].shape[1] == 4 and surf.point_data["velocity"].shape[1] == 3
    last = traj[-1]
    m = meshio.read(files[-1])  # meshio's reader, not VTK's
    np.testing.assert_array_equal(m.point_data["body"], last["mol"])
    np.testing.assert_array_equal(m.point_data["id"], last["id"])
    # the units and provenance as UTF-8 bytes in a vtu (meshio refuses VTK string arrays)
    units = bytes(m.field_data["units"]).decode().splitlines()
    assert "velocity [m/s]" in units and "axis [-]" in units and "body [-]" in units
    assert bytes(m.field_data["source"]).decode() == last.source
    assert m.field_data["timestep"][0] == last.timestep
    # the rod axis of each sphere's body: unit, shared by the body's spheres, and along the
    # line through its sphere centres (the 4 spheres of a rod are collinear)
    axis = m.point_data["axis"]
    np.testing.assert_allclose(np.linalg.norm(axis, axis=1), 1.0, rtol=1e-12)
    pos = last.positions(unwrapped=True)  # the dump's xu yu zu: bodies whole
    for body in np.unique(last["mol"])[:10]:
        sel = last["mol"] == body
        assert np.ptp(axis[sel], axis=0).max() == 0
        rel = pos[sel] - pos[sel].mean(axis=0)
        off_axis = rel - np.outer(rel @ axis[sel][0], axis[sel][0])
        assert np.abs(off_axis).max() < 1e-7  # m; the dump has 6 digits (~1e-8 m); rods 3 mm
    assert np.abs(rel @ axis[sel][0]).max() > 1e-3  # the spheres do spread along the axis


def test_ensemble_exports_each_realization_and_bad_targets_fail(tmp_path):
    ens = tmp_path / "ens"
    for k in ("r0", "r1"):
        make_run(ens / "realizations" / k)
    (ens / "ensemble.json").write_text("{}")
    written = export(ens, tmp_path / "out", with_fields=False)
    assert [p.parent.name for p in written] == ["r0", "r1"] and all(p.exists() for p in written)
    with pytest.raises(FileNotFoundError, match="neither a run directory"):
        export(tmp_path, tmp_path / "x")
    with pytest.raises(ValueError, match="export format = 'vtk'"):
        export(ens / "realizations" / "r0", tmp_path / "y", "vtk")


def test_fields_of_a_run_with_contacts_carry_the_stress(tmp_path):
    from analysis.fields import run_fields
    from tests.support.datafiles import CONTACTS_RUN

    opts = FieldOptions(spacing=0.5)
    (pvd,) = export(CONTACTS_RUN, tmp_path / "out", field_options=opts)
    g = pv.read(tmp_path / "out" / "fields.vtr")
    rf = run_fields(CONTACTS_RUN, opts)
    shape = rf.fields.packing.shape

    def back(name):
        return np.asarray(g.point_data[name]).reshape(*shape, -1, order="F").squeeze()

    np.testing.assert_array_equal(back("mu"), rf.stress.mu)
    np.testing.assert_array_equal(back("pressure"), rf.stress.pressure)
    sigma = np.asarray(g.point_data["sigma"]).reshape(shape[0], shape[1], 9, order="F")
    np.testing.assert_array_equal(sigma[..., 5], rf.stress.sigma[1, 2])  # σ_yz
    assert np.nanmax(rf.stress.pressure) > 0
