"""Fields of a run directory with a contact dump (real LIGGGHTS output shipped in tests/data):
the stress on the fields' grid, μ in the bulk, ``splitbottom fields`` and its files."""

import json
import shutil

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

import analysis
from analysis.cli import main
from analysis.fields import (
    FieldOptions,
    Grid,
    Kernel,
    contact_dumps,
    contact_stress,
    contacts_of_frame,
    run_fields,
)
from tests.support.datafiles import CONTACTS_RUN, SPHERES

OPTS = FieldOptions(width=1.0, spacing=0.5)


@pytest.fixture(scope="module")
def rf():
    return run_fields(CONTACTS_RUN, OPTS)


def test_stress_is_on_the_fields_grid_from_every_contact_frame(rf):
    f, st = rf.fields, rf.stress
    assert rf.source["contact_frames"] == [0, 4673, 9346, 14019, 18692]
    np.testing.assert_array_equal(st.a, f.a)
    np.testing.assert_array_equal(st.z, f.z)
    # the same as coarse-graining the contact frames by hand with the flowing grains' ids
    local = analysis.read(contact_dumps(CONTACTS_RUN), format="local")
    first = analysis.read(rf.source["dumps"])[0]
    grid = Grid(f.a[0] - (f.a[1] - f.a[0]) / 2, f.a[1] - f.a[0], f.a.size,
                f.z[0] - (f.z[1] - f.z[0]) / 2, f.z[1] - f.z[0], f.z.size)
    by_hand = contact_stress([contacts_of_frame(fr, ids=first["id"]) for fr in local], grid,
                             Kernel("gaussian", 2e-3), length=first.box[0, 1] - first.box[0, 0])
    np.testing.assert_allclose(st.sigma, by_hand.sigma, rtol=1e-9, atol=1e-12)


def test_bulk_stress_is_lithostatic_and_mu_is_a_friction(rf):
    f, st = rf.fields, rf.stress
    bulk = rf.bulk()
    assert 20 < bulk.sum() < bulk.size  # walls, base and surface excluded, the core kept
    # σ_zz in the bulk against ρ_s g φ (h − z): the weight of the grains above
    top = f.z[np.nanargmax(np.where(np.nan_to_num(f.packing) > 0.3, f.z[None, :], -1), axis=1)]
    phi = np.nanmean(np.where(bulk, f.packing, np.nan))
    litho = 2500 * 9.81 * phi * (np.nanmax(top) - f.z)[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):  # litho = 0 above the top
        ratio = np.where(bulk, st.sigma[2, 2] / litho, np.nan)
    assert 0.3 < np.nanmedian(ratio) < 1.5
    mu = rf.mu_bulk()
    assert np.isfinite(mu).sum() == bulk.sum()
    assert 0.05 < np.nanmedian(mu) < 0.8
    assert np.isnan(mu[~bulk]).all()


def test_fields_command_writes_grids_and_maps(rf, tmp_path, capsys):
    out = tmp_path / "f"
    assert main(["fields", CONTACTS_RUN, "-o", str(out), "--spacing", "0.5",
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "contact stress from 5 contact frames" in text and "bulk μ = τ/p median" in text
    f = rf.fields
    npz = np.load(out / "fields.npz")
    for name in f.NAMES:
        np.testing.assert_array_equal(npz[f.file_name(name)], getattr(f, name))
    np.testing.assert_array_equal(npz["mu"], rf.stress.mu)
    np.testing.assert_array_equal(npz["y"], f.a)
    assert npz["sigma"].shape == (3, 3, f.a.size, f.z.size)
    df = pd.read_csv(out / "fields.csv")
    assert len(df) == f.a.size * f.z.size
    assert list(df.columns) == ["y [m]", "z [m]", "packing [1]", "velocity_x [m/s]",
                                "rate_y [1/s]", "rate_z [1/s]", "shear_rate [1/s]",
                                "pressure [Pa]", "shear_stress [Pa]", "mu [1]", "bulk [1]"]
    np.testing.assert_allclose(df["velocity_x [m/s]"], f.velocity.ravel())
    info = json.loads((out / "fields.json").read_text())
    assert info["units"]["velocity_x"] == "m/s" and info["units"]["y"] == "m"
    assert info["contact_frames"] == rf.source["contact_frames"] and info["n_samples"] == 4
    png = matplotlib.image.imread(out / "fields.png")
    assert png.shape[0] > 300 and np.ptp(png[..., :3]) > 0.5


def test_run_without_contacts_and_bad_targets(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(SPHERES, run / "dump.txt")
    (run / "run.json").write_text(json.dumps({"geometry": "straight", "d": 0.002,
                                              "timestep": 1e-5, "speed": 0.02,
                                              "types": None, "dumps": "dump.txt"}))
    got = run_fields(run, OPTS)
    assert got.stress is None and contact_dumps(run) is None
    assert np.isnan(got.mu_bulk()).all()
    assert main(["fields", str(run), "-o", str(tmp_path / "o"), "--no-progress"]) == 0
    assert "mu [1]" not in pd.read_csv(tmp_path / "o" / "fields.csv").columns
    with pytest.raises(ValueError, match="need a run directory with run.json"):
        run_fields(SPHERES, OPTS)
    assert main(["fields", str(tmp_path / "nowhere"), "-o", str(tmp_path / "x")]) == 2


def test_field_maps_are_drawn_in_grain_diameters(rf):
    """The maps' axes and the kernel width are in d, the length unit of every other figure."""
    from analysis.fields import field_maps

    fig = field_maps(rf)
    d = rf.cell.d
    maps = [ax for ax in fig.axes if ax.collections and ax.get_xlabel()]
    assert len(maps) == 4  # velocity, φ, shear rate and μ (the run has a contact dump)
    for ax in maps:
        assert ax.get_xlabel() == f"{rf.fields.a_name} [d]" and ax.get_ylabel() == "z [d]"
        lo, hi = ax.get_xlim()  # the grid's extent in d, not in mm
        assert lo <= rf.fields.a[0] / d and hi >= rf.fields.a[-1] / d
        assert hi - lo < 1.5 * (rf.fields.a[-1] - rf.fields.a[0]) / d + 1
    width = rf.fields.kernel.width / d
    assert f"c = {width:.2g} d" in maps[0].get_title()
    assert "mm" not in " ".join(ax.get_title() + ax.get_xlabel() for ax in fig.axes)
