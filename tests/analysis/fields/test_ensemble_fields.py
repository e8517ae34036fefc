"""Fields of an ensemble: the samples (and contact frames) of its realizations pooled on one
grid.  Checked against the realizations' own fields: pooling two copies of one run gives that
run's fields and stress, and the pooled fields of two different real LIGGGHTS realizations
are the sample-weighted combination of theirs (packing: weighted mean; velocity: ratio of the
pooled momentum and volume densities)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import analysis
from analysis.cli import main
from analysis.fields import FieldOptions, run_fields
from analysis.fields.compute import pooled_fields
from analysis.io.rundir import find_inputs
from analysis.observables.cell import CellParams
from dem_cases.ensemble import EnsembleDir
from tests.support.datafiles import CONTACTS_RUN

OPTS = FieldOptions(width=1.0, spacing=0.5)


def _copies_ensemble(tmp_path, n: int = 2):
    ens = tmp_path / "ens"
    recs = []
    for i in range(n):
        shutil.copytree(CONTACTS_RUN, ens / "realizations" / f"r{i}")
        recs.append({"index": i, "run_dir": f"realizations/r{i}", "status": "completed"})
    recs.append({"index": n, "run_dir": f"realizations/r{n}", "status": "pending"})
    (ens / "ensemble.json").write_text(json.dumps({"realizations": recs}))
    return ens


def test_two_copies_of_a_run_pool_to_its_fields_and_stress(tmp_path):
    single = run_fields(CONTACTS_RUN, OPTS)
    pooled = run_fields(_copies_ensemble(tmp_path), OPTS)  # the pending one is left out
    assert len(pooled.source["realizations"]) == 2
    assert pooled.fields.n_samples == 2 * single.fields.n_samples
    assert pooled.source["contact_frames"] == 2 * single.source["contact_frames"]
    for name in pooled.fields.NAMES:
        np.testing.assert_allclose(getattr(pooled.fields, name), getattr(single.fields, name),
                                   rtol=1e-10, atol=1e-14, equal_nan=True, err_msg=name)
    np.testing.assert_allclose(pooled.stress.sigma, single.stress.sigma, rtol=1e-10,
                               atol=1e-9 * np.nanmax(np.abs(single.stress.sigma)))
    assert pooled.summary()["mu_median"] == pytest.approx(single.summary()["mu_median"])


def test_realizations_of_different_cells_are_refused():
    pattern, meta, _ = find_inputs(CONTACTS_RUN)
    traj, cell = analysis.read(pattern), CellParams.from_mapping(meta)
    other = cell.model_copy(update={"d": 2 * cell.d})
    with pytest.raises(ValueError, match=r"realization 1 has another cell"):
        pooled_fields([traj, traj], [cell, other], OPTS)
    with pytest.raises(ValueError, match=r"one cell per trajectory"):
        pooled_fields([traj, traj], [cell], OPTS)


@pytest.mark.slow
@pytest.mark.dem
def test_pooled_fields_are_the_weighted_combination_of_the_realizations(tiny_ensemble,
                                                                        tmp_path, capsys):
    ens = tiny_ensemble.ensemble_dir
    pooled = run_fields(ens, OPTS).fields
    runs = EnsembleDir(ens).run_dirs()
    singles = []
    for run in runs:
        pattern, meta, _ = find_inputs(run)
        singles.append(pooled_fields([analysis.read(pattern)], [CellParams.from_mapping(meta)],
                                     OPTS, grid=pooled.grid))
        own = run_fields(run, OPTS).fields  # its own grid lies inside the pooled one
        assert pooled.grid.z0 <= own.grid.z0 + 1e-12
        assert own.grid.z0 + own.grid.nz * own.grid.dz <= (pooled.grid.z0 + pooled.grid.nz
                                                           * pooled.grid.dz + 1e-12)
    n = np.array([s.n_samples for s in singles], float)
    assert pooled.n_samples == n.sum() and (n > 0).all()
    phi = np.stack([s.packing for s in singles])
    u = np.stack([s.velocity for s in singles])
    assert not np.allclose(phi[0], phi[1])  # two different packings
    w = n[:, None, None]
    np.testing.assert_allclose(pooled.packing, (w * phi).sum(0) / n.sum(), rtol=1e-9,
                               atol=1e-12)
    reached = np.isfinite(u).all(0) & (phi.min(0) > 1e-3)
    mom = (w * phi * np.nan_to_num(u)).sum(0)
    np.testing.assert_allclose(pooled.velocity[reached], (mom / (w * phi).sum(0))[reached],
                               rtol=1e-7, atol=1e-12)
    assert main(["fields", str(ens), "-o", str(tmp_path / "f"), "--no-progress"]) == 0
    assert "pooled over 2 realizations" in capsys.readouterr().out
    info = json.loads((tmp_path / "f" / "fields.json").read_text())
    assert len(info["realizations"]) == 2 and len(info["frames"]) == 2
