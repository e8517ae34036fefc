"""A band-model sweep: points in shards on the 2 workers, the same files as one process."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.band.config import parse_config
from analysis.sweep.runner import run_sweep
from analysis.sweep.spec import load_sweep
from tests.support.band_sweep import band_sweep_text

#: two σ_r points, each in two shards, on a lattice a little larger than the helper's default
BAND = band_sweep_text(shards=2, R=6, T=40)


@pytest.mark.slow
def test_band_points_sharded_on_workers_equal_the_sequential_sweep(engine, tmp_path):
    path = tmp_path / "band.toml"
    path.write_text(BAND)
    dist = run_sweep(load_sweep(path), tmp_path / "dist", engine)
    seq = run_sweep(load_sweep(path), tmp_path / "seq", None)
    assert list(dist.table["status"]) == ["completed", "completed"]
    assert dist.table["w_s [lattice]"].notna().all()
    cols = ["model.sigma_r", "w_s [lattice]", "w_s_err [lattice]", "band_dir"]
    assert dist.table[cols].equals(seq.table[cols])
    for d in dist.table["band_dir"]:
        a = np.load(tmp_path / "dist" / d / "histograms.npz")
        b = np.load(tmp_path / "seq" / d / "histograms.npz")
        assert a["surface_hist"].tobytes() == b["surface_hist"].tobytes()
        assert a["path_cost"].tobytes() == b["path_cost"].tobytes()
    again = run_sweep(load_sweep(path), tmp_path / "dist", engine)
    assert again.ran == 0 and again.skipped == 2


def test_a_sweep_with_band_points_warms_the_kernels_before_its_workers(tmp_path):
    """The engine's warm-up (run here before the workers copy the base numba cache) compiles
    the band kernels for a sweep with band points; a DEM-only sweep gets none."""
    from analysis.sweep.runner import kernel_warmup
    from bandmodel.warm import warm_if_cold

    band = tmp_path / "band.toml"
    band.write_text(BAND)
    sweep = load_sweep(band)
    warmup = kernel_warmup(sweep)
    assert warmup.func is warm_if_cold  # only the points' kernels: their parameters
    assert warmup.args == ([parse_config(p.band, source="x").params for p in sweep.points],)
    dem = tmp_path / "dem.toml"
    dem.write_text('[sweep]\ncase = "tiny_spheres_straight"\n[grid]\n'
                   '"material.friction" = [0.3, 0.4]\n')
    assert kernel_warmup(load_sweep(dem)) is None
