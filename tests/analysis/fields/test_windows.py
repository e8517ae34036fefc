"""Fields resolved in γ (analysis.fields.windows) on real LIGGGHTS output: the analysed copy
of tests/data/contacts_run (481 grains, 5 frames with contact dumps, 4 w(γ) frame pairs).

The windows partition the samples, so their sample-weighted mean is the time average over the
same frames (φ and σ exactly, the velocity weighted by φ); a window's φ and velocity agree
with a grain-by-grain loop (tests/support/naive.py); bad windows are refused before any work
with the γ range available; ``splitbottom fields --gamma-windows`` writes the series."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

import analysis
from analysis.cli import main
from analysis.export import fields_grid
from analysis.fields import (
    FieldOptions,
    RunFields,
    contact_dumps,
    contact_stress,
    contacts_of_frame,
    run_fields,
)
from analysis.fields.compute import pooled_fields
from analysis.fields.windows import check_field_series, field_series, frame_strains
from analysis.io.rundir import find_inputs
from analysis.observables.cell import CellParams
from analysis.pipelines.analyze import analyze_ensemble, analyze_run
from tests.support.datafiles import CONTACTS_RUN
from tests.support.naive import window_packing_velocity

OPTS = FieldOptions(width=1.0, spacing=0.5)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """An analysed copy of the contacts run (the analysis gives the frames' γ)."""
    path = tmp_path_factory.mktemp("win") / "run"
    shutil.copytree(CONTACTS_RUN, path, symlinks=False)
    analyze_run(path)
    return path


def _close(a, b, name):
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.nanmax(np.abs(b)),
                               equal_nan=True, err_msg=name)


def _check_mean_of_windows(series, reference):
    n = series.n_samples.sum(0).astype(float)
    phi = np.stack([w.fields.packing for w in series.windows])
    vel = np.stack([w.fields.velocity for w in series.windows])
    _close(np.tensordot(n, phi, 1) / n.sum(), reference.fields.packing, "packing")
    weight = n[:, None, None] * phi
    _close(np.nansum(weight * vel, 0) / np.sum(np.where(np.isfinite(vel), weight, 0), 0),
           reference.fields.velocity, "velocity")
    m = series.n_contacts.sum(0).astype(float)
    sig = np.stack([w.stress.sigma for w in series.windows])
    _close(np.tensordot(m, sig, 1) / m.sum(), reference.stress.sigma, "sigma")


@pytest.mark.parametrize("windows", ["pairs", 2, 3])
def test_the_mean_of_the_windows_is_the_time_average(run, windows):
    series = field_series(run, OPTS, windows)
    whole = run_fields(run, OPTS)
    _check_mean_of_windows(series, whole)
    for name in whole.fields.NAMES:  # the total, from the same sums, is run_fields's
        _close(getattr(series.total.fields, name), getattr(whole.fields, name), name)
    _close(series.total.stress.sigma, whole.stress.sigma, "total sigma")
    assert series.total.source["contact_frames"] == whole.source["contact_frames"]
    assert int(series.n_samples.sum()) == whole.fields.n_samples == 4
    assert int(series.n_contacts.sum()) == 5


def test_windows_over_part_of_the_run_average_to_those_frames(run):
    _, gamma = frame_strains(run)
    series = field_series(run, OPTS, [gamma[1], gamma[2], gamma[3]])
    assert series.n_samples.tolist() == [[1, 1]]  # pairs (1, 2) and (2, 3)
    assert series.n_contacts.tolist() == [[1, 2]]  # frames 1 | 2, 3 (the last edge closed)
    # the time average of frames 1..3 on the series' grid (run_fields would span frame 1)
    pattern, meta, _ = find_inputs(run)
    cell, grid = CellParams.from_mapping(meta), series.total.fields.grid
    fields = pooled_fields([analysis.read(pattern)], [cell],
                           OPTS.model_copy(update={"frames": [1, 2, 3]}), grid=grid)
    local = analysis.read(contact_dumps(run), format="local")
    first = analysis.read(pattern)[0]
    ids = first["id"][np.isin(first["type"], cell.types)]
    box = np.asarray(first.box, float)
    stress = contact_stress([contacts_of_frame(local[i], ids=ids) for i in (1, 2, 3)], grid,
                            fields.kernel, length=float(box[0, 1] - box[0, 0]))
    _check_mean_of_windows(series, RunFields(fields, stress, cell, {}))


def test_a_window_matches_the_grain_by_grain_reference(run):
    series = field_series(run, OPTS, 2)
    pattern, meta, _ = find_inputs(run)
    cell = CellParams.from_mapping(meta)
    frames = list(analysis.read(pattern))
    steps, gamma = frame_strains(run)
    for k, win in enumerate(series.windows):
        f = win.fields
        phi, vel, n = window_packing_velocity(
            frames, set(cell.types), cell.timestep, list(steps), list(gamma),
            series.edges[k], series.edges[k + 1], k == 1, list(f.a), list(f.z),
            OPTS.width * cell.d)
        assert n == f.n_samples == 2
        _close(f.packing, phi, f"window {k} packing")
        _close(f.velocity, vel, f"window {k} velocity")


def test_bad_windows_are_refused_with_the_range_available(run, tmp_path):
    _, gamma = frame_strains(run)
    top = gamma[-1]
    with pytest.raises(ValueError, match=r"outside the run's γ range: its analysed frames span "
                                         r"0 ≤ γ ≤ 0\.258053"):
        check_field_series(run, OPTS, [0.0, 2 * top])
    with pytest.raises(ValueError, match=r"γ window 0 \[0, 1e-06\] holds no sample .* the "
                                         r"samples' strains span 0\.029258 ≤ γ ≤ 0\.225662"):
        check_field_series(run, OPTS, [0.0, 1e-6, top])
    with pytest.raises(ValueError, match=r"must increase strictly"):
        check_field_series(run, OPTS, [0.1, 0.05])
    with pytest.raises(ValueError, match=r"count must be >= 1"):
        check_field_series(run, OPTS, 0)
    with pytest.raises(ValueError, match=r"holds no sample"):  # 9 windows for 4 samples
        check_field_series(run, OPTS, 9)
    bare = tmp_path / "bare"
    shutil.copytree(CONTACTS_RUN, bare, symlinks=False)
    with pytest.raises(FileNotFoundError, match=r"density\.csv.*splitbottom analyze"):
        check_field_series(bare, OPTS)


def test_zone_table_one_run_has_no_errors(run):
    series = field_series(run, OPTS)
    t = series.zone
    assert list(t["window"]) == [0, 1, 2, 3]
    np.testing.assert_allclose(t["gamma [1]"], series.gamma)
    assert t["phi [1]"].between(0.3, 0.7).all() and t["mu [1]"].between(0, 1).all()
    assert t["phi_err [1]"].isna().all()  # one realization: no error across realizations
    assert series.zone_info["points"] > 0


@pytest.mark.slow
def test_an_ensemble_pools_its_realizations_per_window(run, tmp_path):
    ens = tmp_path / "ens"
    recs = []
    for i in range(2):
        shutil.copytree(CONTACTS_RUN, ens / "realizations" / f"r{i}", symlinks=False)
        recs.append({"index": i, "run_dir": f"realizations/r{i}", "status": "completed"})
    (ens / "ensemble.json").write_text(json.dumps({"realizations": recs}))
    analyze_ensemble(ens)
    pooled, single = field_series(ens, OPTS), field_series(run, OPTS)
    assert pooled.n_samples.tolist() == [[1] * 4] * 2
    for wp, ws in zip(pooled.windows, single.windows, strict=True):
        _close(wp.fields.packing, ws.fields.packing, "packing")
        _close(wp.stress.sigma, ws.stress.sigma, "sigma")
    # two copies: every leave-one-out pool is the same, the jackknife error 0
    np.testing.assert_allclose(pooled.zone["phi_err [1]"], 0.0, atol=1e-12)
    _close(pooled.zone["mu [1]"].to_numpy(), single.zone["mu [1]"].to_numpy(), "mu")


@pytest.mark.slow
def test_cli_writes_the_series_and_a_rerun_replaces_only_its_files(run, tmp_path, capsys):
    pv = pytest.importorskip("pyvista")
    out = tmp_path / "out"
    args = ["fields", str(run), "-o", str(out), "--spacing", "0.5", "--no-progress"]
    assert main([*args, "--gamma-windows", "pairs"]) == 0
    assert (out / "fields_series" / "window_003.vtr").is_file()
    (out / "notes.txt").write_text("mine")  # not splitbottom's: kept
    assert main([*args, "--gamma-windows", "0,0.1,0.25"]) == 0
    assert not (out / "fields_series" / "window_003.vtr").exists()
    assert (out / "notes.txt").read_text() == "mine"
    z = np.load(out / "fields_series.npz")
    na, nz = z["y"].size, z["z"].size
    assert z["packing"].shape == (2, na, nz) and z["sigma"].shape == (2, 3, 3, na, nz)
    assert z["n_samples"].tolist() == [2, 2]  # sample γ 0.029, 0.095 | 0.16, 0.23
    np.testing.assert_allclose(z["gamma_lo"], [0, 0.1])
    long = pd.read_csv(out / "fields_series.csv")
    assert len(long) == 2 * na * nz and {"window", "gamma [1]", "packing [1]",
                                                  "mu [1]"} <= set(long)
    zone = pd.read_csv(out / "zone_series.csv")
    assert list(zone["n_samples"]) == [2, 2]
    reader = pv.get_reader(str(out / "fields_series.pvd"))
    assert np.allclose(reader.time_values, [0.05, 0.175])
    reader.set_active_time_point(1)
    grid = reader.read()[0]
    ref = pv.read(out / "fields_series" / "window_001.vtr")
    # the arrays of fields.vtr (analysis.export.fields_grid), whatever it names them
    whole = run_fields(run, FieldOptions(width=1.0, spacing=0.5))
    names = set(fields_grid(whole.fields, whole.stress).point_data)
    assert set(grid.point_data) == set(ref.point_data) == names
    assert {"packing", "shear_rate", "mu", "sigma"} <= names
    assert float(ref.field_data["gamma_lo"][0]) == pytest.approx(0.1)
    units = [str(u) for u in ref.field_data["units"]]  # the export's FieldData
    assert {"packing [1]", "gamma_lo [1]", "sigma [Pa]"} <= set(units)
    assert str(ref.field_data["case_hash"][0]) == json.loads(
        (run / "run.json").read_text())["case"]["hash"]
    np.testing.assert_allclose(ref.point_data["packing"],
                               z["packing"][1].ravel(order="F"), rtol=1e-12)
    capsys.readouterr()
    assert main([*args, "--gamma-windows", "9"]) != 0  # an empty window: refused, kept
    assert "γ window 0 [0, 0.0286726] holds no sample" in capsys.readouterr().err
    assert (out / "fields_series" / "window_001.vtr").is_file()
