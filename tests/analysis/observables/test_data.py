"""Observables on the shipped real LIGGGHTS dumps (tests/data, see tests/datafiles.py)."""

import datafiles as df
import numpy as np
import pandas as pd
import pytest

import analysis
from analysis.observables import (
    Nematic,
    PackingProfile,
    StraightProfile,
    axes_from_local_frame,
    axes_from_spheres,
    chain_volume,
    cumulative_strain,
    match_displacements,
    sphere_weights,
)

PLATE_SPEED = 0.2  # m/s, `fix bottom ... shear x 0.2` in tests/data/inputs/spheres.in
DT = 1e-5  # s, `timestep` of both inputs


def test_sheared_bed_moves_rigidly_with_the_plate_and_has_no_strain():
    traj = analysis.read(df.SPHERES)
    edges = np.linspace(0, 0.012, 7)
    incs = []
    for f0, f1 in zip(traj[:-1], traj[1:], strict=True):
        slider = PLATE_SPEED * (f1.timestep - f0.timestep) * DT
        prof = StraightProfile(edges, layer="all").compute_frames(f0, f1, slider)
        # the shallow bed slides with the plate: D = 1 to 0.2 %
        np.testing.assert_allclose(prof.normalised, 1.0, atol=2e-3)
        assert prof.n_grains == df.SPHERES_N
        incs.append(prof.displacement)
    gamma = cumulative_strain(prof.centres, incs, 0.006, 0.002)
    assert gamma[-1] < 0.01 * (PLATE_SPEED * 8000 * DT) / 0.002


def test_image_flags_unwrap_beyond_half_a_period_where_the_minimum_image_cannot():
    traj = analysis.read(df.SPHERES)

    def disp(f0, f1, images):
        img = [np.column_stack([f[k] for k in ("ix", "iy", "iz")]) for f in (f0, f1)]
        extra = img if images else (None, None)
        return match_displacements(f0["id"], f0.positions(), f1["id"], f1.positions(), f0.box,
                                   f0.periodic, *extra)[2]

    # one frame apart the bed moves 2 mm of the 12 mm period: both methods agree
    np.testing.assert_allclose(disp(traj[0], traj[1], True), disp(traj[0], traj[1], False),
                               atol=1e-12)
    # four frames apart it moves 8 mm > L/2: only the image flags recover it
    dx_img = disp(traj[0], traj[4], True)[:, 0]
    dx_min = disp(traj[0], traj[4], False)[:, 0]
    np.testing.assert_allclose(dx_img, PLATE_SPEED * 4000 * DT, rtol=2e-2)
    np.testing.assert_allclose(dx_min, dx_img - 0.012, atol=1e-12)


def test_packing_of_the_real_bed_conserves_volume_and_is_dense():
    f = analysis.read(df.SPHERES)[-1]
    prof = PackingProfile(np.linspace(0, 0.024, 25), axis="z").compute(
        f.positions(), f["radius"], f.box, f.periodic)
    total = 4 / 3 * np.pi * np.sum(f["radius"] ** 3)
    # only the slight overlap of the bottom grains with the wall plane z = 0 is outside
    assert prof.solid_volume.sum() == pytest.approx(total, rel=1e-5)
    bulk = prof.phi[1:10]
    assert np.all((bulk > 0.5) & (bulk < 0.66))
    assert np.all(prof.phi[15:] == 0)


def test_rod_body_volume_matches_liggghts_mass():
    f = analysis.read(df.RODS)[-1]
    local = analysis.read(df.RODS_LOCAL)[-1]
    vol = chain_volume([0, 1e-3, 2e-3, 3e-3], 1e-3)  # the template of inputs/rods.in
    # LIGGGHTS integrates the body volume by Monte Carlo: mass / density agrees to 1e-4
    np.testing.assert_allclose(local["c_msm"] / 2500.0, vol, rtol=1e-4)
    w = sphere_weights(f["mol"], f.positions(), f["radius"], f.box, f.periodic)
    # the exact chain formula on positions printed with 6 digits
    np.testing.assert_allclose(w, vol / (4 * 4 / 3 * np.pi * 1e-9), rtol=1e-4)


def test_rod_axes_from_spheres_and_from_dump_local_agree():
    for f, loc in zip(analysis.read(df.RODS), analysis.read(df.RODS_LOCAL), strict=True):
        assert f.timestep == loc.timestep
        b1, c1, ax1 = axes_from_spheres(f["mol"], f.positions(), f.box, f.periodic)
        b2, c2, ax2 = axes_from_local_frame(loc)
        np.testing.assert_array_equal(b1, b2)
        assert b1.size == df.RODS_N_BODIES
        np.testing.assert_allclose(np.abs(np.sum(ax1 * ax2, axis=1)), 1.0, atol=1e-5)
        delta = c1 - c2
        delta -= f.lengths * np.round(delta / f.lengths) * np.asarray(f.periodic)
        np.testing.assert_allclose(delta, 0.0, atol=1e-5)
        s1 = Nematic().compute(ax1).S
        s2 = Nematic().compute(ax2).S
        assert s1 == pytest.approx(s2, abs=1e-4)
        assert 0 < s1 < 0.6  # 40 rods inserted with random orientation


def test_analyze_cli_on_the_shipped_dumps(tmp_path, capsys):
    from analysis.cli import main

    common = ["--geometry", "straight", "--d", "2e-3", "--timestep", str(DT), "--no-progress"]
    # the shallow bed slides rigidly: no zone, a clear error that says what to do
    assert main(["analyze", df.SPHERES, "-o", str(tmp_path / "s"), "--speed",
                 str(PLATE_SPEED), *common]) == 2
    assert "--stationary-zone" in capsys.readouterr().err
    out = tmp_path / "r"
    assert main(["analyze", df.RODS, "-o", str(out), "--speed", "0.1",
                 "--stationary-zone", "0.008", "0.004", "--zone-halfwidth", "8",
                 "--density-z", "0", "15", *common]) == 0
    order = pd.read_csv(out / "order.csv")
    assert list(order["timestep"]) == list(range(20000, 28001, 2000))
    assert order["n_rods [1]"].eq(df.RODS_N_BODIES).all()  # the region holds every rod
    f = analysis.read(df.RODS)[-1]
    axes = axes_from_spheres(f["mol"], f.positions(), f.box, f.periodic)[2]
    assert order["S [1]"].iloc[-1] == pytest.approx(Nematic().compute(axes).S, abs=1e-9)
    relax = pd.read_csv(out / "relaxation.csv")
    assert set(relax["quantity"]) == {"w [m]", "phi_zone [1]", "S [1]", "theta_av [deg]"}


@pytest.mark.slow
def test_analyze_rod_axes_from_the_dump_local_match_the_spheres(tmp_path):
    from analysis.cli import main

    common = ["--geometry", "straight", "--d", "2e-3", "--timestep", str(DT), "--no-progress",
              "--speed", "0.1", "--stationary-zone", "0.008", "0.004",
              "--zone-halfwidth", "8", "--density-z", "0", "15"]
    assert main(["analyze", df.RODS, "-o", str(tmp_path / "s"), *common]) == 0
    assert main(["analyze", df.RODS, "-o", str(tmp_path / "l"), "--local", df.RODS_LOCAL,
                 "--local-names", "ex=c_msex,ey=c_msey,ez=c_msez,inertia=c_msi", *common]) == 0
    spheres = pd.read_csv(tmp_path / "s" / "order.csv")
    local = pd.read_csv(tmp_path / "l" / "order.csv")
    np.testing.assert_allclose(local["S [1]"], spheres["S [1]"], atol=1e-4)
    np.testing.assert_allclose(local["theta_av [deg]"], spheres["theta_av [deg]"], atol=0.05)
    assert main(["analyze", df.RODS, "-o", str(tmp_path / "x"), "--local", df.RODS_LOCAL,
                 "--local-names", "axis=c_msex", *common]) == 2


def test_series_on_a_dump_with_insertion_skips_empty_frames(caplog):
    from analysis.observables.series import CellParams, ShearSeries

    params = CellParams("straight", d=2e-3, timestep=DT, speed=0.1,
                        stationary_zone=(0.006, 0.002), density_z=(0, 10))
    series = ShearSeries(params).compute(analysis.read(df.INSERT))
    assert "skipped 1 frame" in caplog.text
    n_frames = sum(1 for c in df.INSERT_COUNTS if c)
    assert len(series.density) == n_frames and len(series.widths) == n_frames - 1
    # grains are matched by id across the changing counts
    np.testing.assert_array_equal(series.widths["surface: n"] > 0, True)


def test_analyze_vtk_dumps_warns_when_frames_are_too_far_apart(tmp_path, caplog, capsys):
    from analysis.cli import main

    args = ["analyze", df.SPHERES_VTK_PATTERN, "-o", str(tmp_path), "--geometry", "straight",
            "--d", "2e-3", "--timestep", str(DT), "--speed", str(PLATE_SPEED),
            "--stationary-zone", "0.006", "0.002", "--no-progress"]
    assert main([*args, "--periodic", "ppf"]) == 0
    # 4000 steps apart the bed moves 8 mm of the 12 mm period, and VTK has no image flags
    assert "minimum image" in caplog.text
    prof = pd.read_csv(tmp_path / "profiles.csv")
    np.testing.assert_allclose(prof["u [m]"], PLATE_SPEED * 4000 * DT - 0.012, atol=1e-4)
    assert main([*args, "--periodic", "pxf"]) == 2
    assert "--periodic" in capsys.readouterr().err
