"""Sweeps of tiny DEM points on the real 2-worker LocalCluster with real LIGGGHTS.

One session-scoped sweep (``swept`` in conftest.py: two valid points and an invalid one)
serves the table, status and re-run tests; the killed-worker test runs a point of its own.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from analysis.sweep.runner import run_sweep
from analysis.sweep.spec import load_sweep
from analysis.sweep.table import sweep_status
from dem_cases.rundir import RunDir

pytestmark = [pytest.mark.dem, pytest.mark.slow]

def test_sweep_completes_and_its_table_is_right(swept):
    sw, res, seen = swept
    t = res.table.set_index("point")
    assert list(t["material.friction"]) == [0.4, 0.5, -0.2]
    assert list(t["status"]) == ["completed", "completed", "failed"]
    assert res.ran == 2 and res.failed == 1
    for i in (0, 1):
        row = t.loc[i]
        assert 0.5 < row["w_s [d]"] < 6 and row["w_s_err [d]"] > 0
        assert 0 < row["gamma_min"] < row["gamma_max"]
        assert 0.4 < row["phi_zone"] < 0.7
        assert np.isnan(row["S"])  # spheres
        assert row["wall_s"] > 0 and row["core_s"] == row["wall_s"]
        assert (res.out / row["run_dir"] / "analysis" / "widths.csv").is_file()
    # the invalid point: the case's message, naming the sweep file and the point
    msg = t.loc[2, "message"]
    assert "point 2 (material.friction=-0.2)" in msg and "material.friction" in msg
    assert seen[-1] == (3, 3)
    csv = (res.out / "results.csv").read_text()
    assert csv.splitlines()[0].startswith("point,material.friction,status,message")


def test_status_of_a_finished_sweep(swept):
    _, res, _ = swept
    st = sweep_status(res.out)
    assert st["counts"] == {"done": 2, "running": 0, "failed": 1, "pending": 0}


def test_running_it_again_does_nothing_and_returns_at_once(swept, engine):
    sw, res, _ = swept
    before = {p: p.stat().st_mtime_ns for p in (res.out / "runs").rglob("run.json")}
    t0 = time.perf_counter()
    again = run_sweep(sw, res.out, engine, keep_going=True)
    dt = time.perf_counter() - t0
    assert again.ran == 0 and again.skipped == 2
    assert dt < 5.0  # reads two run.json files and the tables; measured ~0.1 s idle
    assert {p: p.stat().st_mtime_ns for p in (res.out / "runs").rglob("run.json")} == before
    assert list(again.table["status"]) == list(res.table["status"])


def _frames_ok(run_dir: Path) -> None:
    for kind, steps in RunDir(run_dir).frames().items():
        assert steps == sorted(set(steps)), kind  # no duplicates
        gaps = np.diff(steps)
        assert len(set(gaps.tolist())) <= 1, (kind, steps)  # contiguous, evenly spaced


def test_a_killed_worker_retries_the_point_which_resumes(engine, tmp_path, liggghts_bin):
    path = tmp_path / "kill.toml"
    path.write_text('[sweep]\ncase = "tiny_spheres_straight"\n[[points]]\nseed = 4242\n')
    sw = load_sweep(path)
    rd = sw.points[0].run_dir(tmp_path / "out")
    box = {}
    th = threading.Thread(target=lambda: box.update(
        res=run_sweep(sw, tmp_path / "out", engine)))
    th.start()
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:  # a periodic restart of the shear stage is written
        if RunDir(rd).periodic_restarts() and (rd / ".lock").is_file():
            break
        time.sleep(0.2)
    else:
        pytest.fail("the shear stage never wrote a periodic restart")
    pid = int((rd / ".lock").read_text())
    assert pid != os.getpid()  # the worker process
    os.kill(pid, signal.SIGKILL)
    th.join(timeout=600)
    res = box["res"]
    assert list(res.table["status"]) == ["completed"], res.table["message"].tolist()
    import json

    state = json.loads((rd / "run.json").read_text())
    assert state["status"] == "completed" and state["resumes"] >= 1
    assert state["stages"]["shear"]["resumed_from"] > 0
    _frames_ok(rd)


def test_status_command_prints_the_counts(swept, capsys):
    from analysis.cli import main

    _, res, _ = swept
    assert main(["sweep", "status", str(res.out)]) == 0
    out = capsys.readouterr().out
    assert "3 points: 2 done, 0 running, 1 failed, 0 pending" in out
    assert "material.friction=-0.2" in out
