"""Per-frame ensemble averages (packing fraction, rod order) and the ensemble's relaxation
fits, against a naive loop over realizations and frames (``naive.frame_stats``; no
LIGGGHTS)."""

from __future__ import annotations

import dataclasses

import naive
import numpy as np
import pandas as pd
import pytest
import synthetic_ensemble as syn

from analysis.ensemble import EnsembleAnalysis, EnsembleProfiles, write_ensemble_results
from analysis.ensemble.frames import err_column, frame_means


def _write(tmp_path, n: int, n_frames: int, seed: int = 1) -> tuple[list, list]:
    rng = np.random.default_rng(seed)
    dirs, tables = [], []
    for i in range(n):
        d = tmp_path / f"r{i}"
        d.mkdir()
        t = pd.DataFrame({"timestep": np.arange(n_frames) * 500,
                          "gamma [1]": np.linspace(0, 2, n_frames) + rng.normal(0, .01,
                                                                               n_frames),
                          "phi_zone [1]": 0.6 + rng.normal(0, 0.01, n_frames)})
        t.to_csv(d / "density.csv", index=False)
        dirs.append(d)
        tables.append(t)
    return dirs, tables


def test_frame_means_equal_the_naive_loop(tmp_path):
    dirs, tables = _write(tmp_path, 4, 7)
    tables[2].loc[3, "phi_zone [1]"] = np.nan  # a frame one realization could not measure
    tables[2].to_csv(dirs[2] / "density.csv", index=False)
    g = np.linspace(0.0, 2.0, 7)
    m = frame_means(dirs, "density.csv", g)
    assert list(m["timestep"]) == list(tables[0]["timestep"])
    assert np.array_equal(m["gamma [1]"], g)  # the pooled γ, not a realization's own
    assert (m["n_realizations"] == 4).all()
    col = "phi_zone [1]"
    for k in range(7):
        mean, err, lo, hi = naive.frame_stats(tables, col, k)
        assert m[col].iloc[k] == pytest.approx(mean, rel=1e-12)
        assert m[err_column(col)].iloc[k] == pytest.approx(err, rel=1e-12)
        assert m[err_column(col, "min")].iloc[k] == lo and m[err_column(col, "max")].iloc[k] == hi
        assert "phi_zone_min [1]" in m and "phi_zone_max [1]" in m
    one = frame_means(dirs[:1], "density.csv", g)
    assert one[col].equals(tables[0][col]) and one[err_column(col)].isna().all()


def test_frame_means_refuse_frames_that_differ(tmp_path):
    dirs, tables = _write(tmp_path, 3, 5)
    g = np.linspace(0.0, 1.0, 5)
    assert frame_means(dirs, "order.csv", g) is None  # spheres have no order table
    with pytest.raises(ValueError, match=r"5 frames, expected 6"):
        frame_means(dirs, "density.csv", np.linspace(0, 1, 6))
    tables[1]["timestep"] += 1
    tables[1].to_csv(dirs[1] / "density.csv", index=False)
    with pytest.raises(ValueError, match=r"r1/density.csv: timesteps differ"):
        frame_means(dirs, "density.csv", g)


def test_ensemble_report_averages_density_and_fits_its_relaxation(tmp_path):
    tables, _ = syn.ensemble(3, 4, n_pairs=16, pair_sd=0.0)
    result = EnsembleAnalysis.compute(EnsembleProfiles.from_tables(tables), n_subsets=2)
    g = result.pooled.gamma_frames
    gamma_c, rng = 0.4 * g[-1], np.random.default_rng(5)
    dirs = []
    for i in range(len(tables)):
        d = tmp_path / f"real{i}"
        d.mkdir()
        phi = 0.60 - 0.03 * np.exp(-g / gamma_c) + rng.normal(0, 0.002, g.size)
        pd.DataFrame({"timestep": np.arange(g.size) * 100, "gamma [1]": g,
                      "phi_zone [1]": phi}).to_csv(d / "density.csv", index=False)
        dirs.append(str(d))
    result.profiles = dataclasses.replace(result.profiles, sources=tuple(dirs))
    out = tmp_path / "analysis"
    names = {f.name for f in write_ensemble_results(result, out)}
    assert {"density.csv", "density_vs_gamma.png", "relaxation.csv"} <= names
    assert "order.csv" not in names
    relax = pd.read_csv(out / "relaxation.csv").set_index("quantity")
    assert set(relax.index) == {"w [m]", "phi_zone [1]"}
    phi = relax.loc["phi_zone [1]"]
    assert phi["ok"]
    assert abs(phi["gamma_c"] - gamma_c) < 3 * phi["gamma_c_err"]
    assert abs(phi["x_inf"] - 0.60) < 3 * phi["x_inf_err"]
    # the synthetic widths grow from 1.5 d towards 3 d
    w = relax.loc["w [m]"]
    assert w["ok"] and w["x0"] < w["x_inf"] and 2.5 * syn.D < w["x_inf"] < 3.5 * syn.D
