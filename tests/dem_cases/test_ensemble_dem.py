"""Two real realizations of one case (LIGGGHTS): independent packings, a complete manifest,
and a second call that skips the finished realizations."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dem_cases.case import Case
from dem_cases.ensemble import EnsembleDir, realization_seed, run_ensemble
from dem_cases.rundir import RunDir, read_run_json


def _first_frame(run_dir):
    """(ids, positions) of the first shear frame of all grains, sorted by id."""
    rd = RunDir(run_dir)
    kind = next(k for k in rd.frames() if k.startswith("shear_") and k != "shear_surface")
    lines = rd.frame_path(kind, rd.frames()[kind][0]).read_text().splitlines()
    cols = lines[8].split()[2:]
    data = np.array([ln.split() for ln in lines[9:]], float)
    ids = data[:, cols.index("id")].astype(int)
    pos = data[:, [cols.index(c) for c in ("x", "y", "z")]]
    order = np.argsort(ids)
    return ids[order], pos[order]


@pytest.mark.dem
@pytest.mark.slow
def test_two_realizations_have_different_packings(tiny_ensemble):
    res = tiny_ensemble
    m = json.loads((res.ensemble_dir / "ensemble.json").read_text())
    assert m["status"] == "completed" and m["n_realizations"] == 2
    seeds = [r["seed"] for r in m["realizations"]]
    assert seeds == [1001, realization_seed(1001, 1)]
    runs = [read_run_json(d) for d in res.run_dirs]
    assert [r["seeds"]["seed"] for r in runs] == seeds
    assert runs[0]["seeds"]["insert"] != runs[1]["seeds"]["insert"]
    assert runs[0]["case"]["hash"] == Case.from_preset("tiny_spheres_straight").hash()
    (ids0, p0), (ids1, p1) = (_first_frame(d) for d in res.run_dirs)
    common = np.intersect1d(ids0, ids1)
    assert common.size > 100
    a, b = p0[np.searchsorted(ids0, common)], p1[np.searchsorted(ids1, common)]
    # different packings: grains of the same id are elsewhere (by more than a diameter for most)
    d = Case.from_preset("tiny_spheres_straight").d
    assert np.median(np.linalg.norm(a - b, axis=1)) > d


@pytest.mark.dem
@pytest.mark.slow
def test_a_second_call_skips_the_finished_realizations(tiny_ensemble, liggghts_bin):
    res = run_ensemble(Case.from_preset("tiny_spheres_straight"), tiny_ensemble.ensemble_dir,
                       n=2, binary=liggghts_bin)
    assert res.status == "completed" and res.ran == [] and res.wall_s < 5
    assert [r["status"] for r in EnsembleDir(res.ensemble_dir).records()] == ["completed"] * 2


@pytest.mark.dem
@pytest.mark.slow
def test_run_json_records_each_runs_own_liggghts_cpu_time(tiny_ensemble):
    """The two realizations ran at the same time on a thread pool: each run.json has the CPU
    time of its own LIGGGHTS processes (wait4), per stage and in total, never more than the
    stage's wall time on one rank (a RUSAGE_CHILDREN delta would count the other run's too);
    the sweep table's cpu_s is run.json's."""
    from analysis.sweep.table import dem_observables

    for d in tiny_ensemble.run_dirs:
        st = read_run_json(d)
        stages = st["stages"]
        assert stages["shear"]["cpu_s"] > 0
        assert st["cpu_s"] == pytest.approx(sum(s["cpu_s"] for s in stages.values()))
        for s in stages.values():
            assert s["cpu_s"] <= s["wall_s"] + 0.5
            assert s["cpu_s"] == pytest.approx(sum(a["cpu_s"] for a in s["attempts"]))
        assert dem_observables(d)["cpu_s"] == st["cpu_s"]
