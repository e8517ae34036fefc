"""``splitbottom claims --run`` through the dask engine (a real one-worker LocalCluster, real
LIGGGHTS): an ensemble interrupted by its wall-clock budget is resumed by the claims run on
the worker, and a second claims run reuses the content-addressed ensemble without starting
LIGGGHTS (no task reaches the worker, no file of the runs changes).

Cost: two realizations of ``tiny_spheres_straight_reversal`` (about 16 s of LIGGGHTS CPU each,
one at a time on the one worker; the interrupted part is resumed from its restarts, not
repeated)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

pytest.importorskip("distributed")

from distributed import get_task_stream  # noqa: E402

from analysis.pipelines.claims import run_claims  # noqa: E402
from analysis.sweep.engine import Engine  # noqa: E402
from dem_cases.case import Case  # noqa: E402
from dem_cases.ensemble import EnsembleDir, default_ensemble_dir, run_ensemble  # noqa: E402

TINY = {"beads": "tiny_spheres_straight_reversal"}


def _run_files(ens):
    """(path, mtime) of every file of the realizations' runs."""
    return sorted((str(p.relative_to(ens)), p.stat().st_mtime_ns)
                  for p in (ens / "realizations").rglob("*") if p.is_file())


def _realization_tasks(stream) -> int:
    return sum("run_realization" in str(t["key"]) for t in stream.data)


@pytest.mark.dem
@pytest.mark.slow
def test_claims_run_on_the_engine_resumes_and_then_reuses_its_ensemble(tmp_path, liggghts_bin):
    runs = tmp_path / "runs"
    case = Case.from_preset(TINY["beads"])
    ens = default_ensemble_dir(case, runs, 2)
    with Engine(n_workers=1, threads_per_worker=1) as eng:
        ex = eng.executor(cores=1)
        # interrupted: each realization stopped by its wall-clock budget, mid-run
        cut = run_ensemble(case, ens, n=2, executor=ex, wall_limit=8.0)
        assert sorted(cut.failed.values()) == ["wall-limit", "wall-limit"]
        assert {r["status"] for r in EnsembleDir(ens).records()} == {"interrupted"}
        created = [json.loads((rd / "run.json").read_text())["created"]
                   for rd in EnsembleDir(ens).run_dirs()]
        with get_task_stream(eng.client) as first:
            res = run_claims(tmp_path / "out1", run=["beads"], presets=TINY, runs_root=runs,
                             n=2, executor=ex)
        assert res.ensembles["beads"] == ens
        assert [r["status"] for r in EnsembleDir(ens).records()] == ["completed"] * 2
        assert _realization_tasks(first) == 2  # resumed on the worker
        for rd, c in zip(EnsembleDir(ens).run_dirs(), created, strict=True):
            meta = json.loads((rd / "run.json").read_text())
            assert meta["stages"]["reverse"]["status"] == "completed"
            assert meta["created"] == c  # resumed, not started afresh
        before = _run_files(ens)
        with get_task_stream(eng.client) as second:
            again = run_claims(tmp_path / "out2", run=["beads"], presets=TINY,
                               runs_root=runs, n=2, executor=ex)
        assert _realization_tasks(second) == 0
    assert again.ensembles["beads"] == ens
    assert _run_files(ens) == before  # no LIGGGHTS: not a dump, log or restart touched
    t1 = pd.read_csv(tmp_path / "out1" / "claims.csv")
    t2 = pd.read_csv(tmp_path / "out2" / "claims.csv")
    pd.testing.assert_series_equal(t1["value"], t2["value"])
    assert t1.set_index("id").loc["9a", "n"] == 2
