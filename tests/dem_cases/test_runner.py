"""run_case on the tiny straight-cell spheres preset (real LIGGGHTS): run.json, packing cache,
kill-and-resume, wall limit, and the guards of the run directory.

The shear stage is shortened to 2 d of slider displacement (about 19k steps) and restarts are
written every 5000 steps, so that a run can be killed after its first restart.  One settled
packing is made per session and reused through the packing cache.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dem_cases import errors
from dem_cases.case import Case
from dem_cases.rundir import RunDir, read_run_json
from dem_cases.runner import run_case

PRESET = "tiny_spheres_straight"


def small_case(**protocol) -> Case:
    d = Case.from_preset(PRESET).to_dict()
    d["protocol"].update({"shear_displacement": 0.004, **protocol})
    d["output"].update(restart_every=5000)
    return Case.from_dict(d)


def assert_frames_contiguous(run_dir: Path, case: Case, stage="shear"):
    """Frames of every kind are exactly the steps 0, k, 2k, ..., end (k = dump_every) and each
    file is a complete LIGGGHTS dump frame."""
    rd = RunDir(run_dir)
    frames = rd.frames()
    kinds = [k for k in frames if k.startswith(stage + "_")]
    assert kinds, frames
    k = case.dump_every
    want = list(range(0, case.shear_steps + 1, k))
    for kind in kinds:
        assert frames[kind] == want, (kind, frames[kind], want)
        for s in want:
            lines = rd.frame_path(kind, s).read_text().splitlines()
            assert lines[0] == "ITEM: TIMESTEP" and int(lines[1]) == s
            n = int(lines[3])
            assert len(lines) == 9 + n and n > 0


def _spawn_cli_run(case: Case, run_dir: Path, cache: Path) -> subprocess.Popen:
    """``splitbottom dem run`` of ``case`` into ``run_dir`` as a subprocess in its own session
    (so that one SIGKILL of its process group ends python and LIGGGHTS together)."""
    run_dir.mkdir()
    toml = run_dir.parent / f"{run_dir.name}.case.toml"
    case.to_toml(toml)
    env = {**os.environ, "SPLITBOTTOM_CACHE": str(cache)}
    return subprocess.Popen(
        [sys.executable, "-m", "analysis.cli", "dem", "run", str(toml), "-o", str(run_dir),
         "--no-progress"], env=env, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("packing-cache")


@pytest.fixture(scope="module")
def first_run(tmp_path_factory, cache_dir, liggghts_bin):
    case = small_case()
    run_dir = tmp_path_factory.mktemp("runs") / "first"
    seen = []
    res = run_case(case, run_dir, cache_dir=cache_dir, progress=seen.append)
    return case, run_dir, res, seen


@pytest.mark.slow
@pytest.mark.dem
def test_run_case_completes_and_documents_the_run(first_run):
    case, run_dir, res, seen = first_run
    assert res.status == "completed" and not res.packing_cache_hit
    st = read_run_json(run_dir)
    assert st["status"] == "completed" and st["reason"] is None
    assert st["case"] == {"name": case.name, "hash": case.hash(),
                          "packing_hash": case.packing_hash(), "file": "case.toml"}
    assert Case.from_toml(run_dir / "case.toml").hash() == case.hash()
    assert st["liggghts"]["version"] == "LIGGGHTS-PUBLIC 3.8.0"
    assert st["timestep"] == case.timestep and st["inertial_number"] > 0
    assert st["geometry"]["d"] == case.d and st["geometry"]["speed"] == 0.02
    assert st["geometry"]["z_bottom"] == case.base_height  # read by splitbottom analyze
    raw = json.loads((run_dir / "run.json").read_text())  # the names as written
    assert raw["timestep"] == case.timestep and "timestep_s" not in raw
    assert not [k for k in raw["geometry"] if k.endswith(("_m", "_m_s", "_rad_s"))]
    assert st["seeds"]["seed"] == case.seed
    assert list(st["stages"]) == ["settle", "shear"]
    assert all(s["status"] == "completed" and s["wall_s"] > 0 for s in st["stages"].values())
    assert st["stages"]["shear"]["atoms"] == st["stages"]["settle"]["atoms"]
    assert set(st["dumps"]) == {"shear_surface", "shear_grains"}
    assert st["dumps"]["shear_surface"] == "dumps/shear_surface.*.txt"
    # the origin γ = 0 of the analysis: the drive starts at the shear stage's first step
    assert st["shear_start_step"] == st["stages"]["shear"]["first_step"]
    assert st["frames"]["shear_grains"]["first_step"] >= st["shear_start_step"]
    assert st["packing_cache"]["stored"] and not st["packing_cache"]["hit"]
    assert_frames_contiguous(run_dir, case)
    assert (run_dir / "restart" / "shear.end.restart").is_file()
    # progress reports: both stages, steps increasing within a stage, shear reaches its end
    shear = [p.step for p in seen if p.stage == "shear" and p.step is not None]
    assert shear == sorted(shear) and shear[-1] == case.shear_steps
    assert {p.stage for p in seen} == {"settle", "shear"}
    assert "completed" in "\n".join(res.summary_lines())


@pytest.mark.dem
def test_a_completed_run_is_not_run_again(first_run, cache_dir):
    case, run_dir, res, _ = first_run
    before = read_run_json(run_dir)
    t0 = time.monotonic()
    again = run_case(case, run_dir, cache_dir=cache_dir)
    assert again.status == "completed" and time.monotonic() - t0 < 2
    assert read_run_json(run_dir)["stages"] == before["stages"]


@pytest.mark.slow
@pytest.mark.dem
def test_same_packing_reuses_the_cached_settled_restart(first_run, cache_dir, tmp_path):
    case, _, _, _ = first_run
    faster = small_case(speed=0.03)
    assert faster.packing_hash() == case.packing_hash() and faster.hash() != case.hash()
    res = run_case(faster, tmp_path / "faster", cache_dir=cache_dir)
    st = res.state
    assert res.packing_cache_hit and st["packing_cache"]["hit"]
    assert st["stages"]["settle"]["status"] == "cached"
    assert st["stages"]["settle"]["attempts"] == []  # LIGGGHTS did not settle again
    assert st["stages"]["shear"]["status"] == "completed"
    assert_frames_contiguous(tmp_path / "faster", faster)


@pytest.mark.slow
@pytest.mark.dem
def test_killed_run_resumes_without_gaps_or_duplicate_frames(first_run, cache_dir, tmp_path):
    case = small_case()
    run_dir = tmp_path / "killed"
    proc = _spawn_cli_run(case, run_dir, cache_dir)
    rd = RunDir(run_dir)
    first_restart = None
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            restarts = [s for s, _ in rd.periodic_restarts()]
            if restarts and first_restart is None:
                first_restart = restarts[0]
            # a frame after the first restart exists: that restart file is closed
            frames = rd.frames().get("shear_surface", [])
            if first_restart is not None and frames and frames[-1] > first_restart:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert first_restart is not None, "no restart was written before the deadline"
    st = read_run_json(run_dir)
    assert st["status"] == "running"  # killed hard: nothing could record the end
    killed_frames = rd.frames()["shear_surface"]
    assert killed_frames[-1] < case.shear_steps

    res = run_case(case, run_dir, cache_dir=cache_dir)
    st = res.state
    assert res.resumed and st["status"] == "completed" and st["resumes"] == 1
    shear = st["stages"]["shear"]
    assert len(shear["attempts"]) == 2
    assert shear["resumed_from"] >= first_restart
    assert shear["attempts"][1]["read_restart"] == f"restart/restart.{shear['resumed_from']}.bin"
    assert shear["attempts"][1]["log"] == f"log.shear.r{shear['resumed_from']}"
    assert_frames_contiguous(run_dir, case)
    # the final state is reached: the end restart, the last frame at the stage end
    assert (run_dir / "restart" / "shear.end.restart").is_file()
    last = rd.frame_path("shear_grains", case.shear_steps).read_text().splitlines()
    assert int(last[3]) == case.n_grains
    # resumed frames continue the motion: the driven side keeps moving
    xs = []
    for s in (0, case.shear_steps):
        lines = rd.frame_path("shear_grains", s).read_text().splitlines()
        cols = lines[8].split()[2:]
        a = np.loadtxt(lines[9:], ndmin=2)
        x = a[:, cols.index("x")] + a[:, cols.index("ix")] * case.geometry["length"]
        moving = a[:, cols.index("y")] > 0.3 * case.geometry["width"]
        xs.append(x[moving].mean())
    assert xs[1] - xs[0] > 0.3 * case.shear_displacement


@pytest.mark.slow
@pytest.mark.dem
def test_wall_limit_interrupts_and_the_run_resumes(first_run, cache_dir, tmp_path):
    case = small_case()
    run_dir = tmp_path / "limited"
    t0 = time.monotonic()
    with pytest.raises(errors.WallLimitExceeded):
        run_case(case, run_dir, cache_dir=cache_dir, wall_limit=1.0)
    assert time.monotonic() - t0 < 6
    st = read_run_json(run_dir)
    assert st["status"] == "interrupted" and st["reason"] == "wall-limit"
    assert st["error"]["type"] == "WallLimitExceeded"
    assert st["stages"]["shear"]["status"] == "interrupted"
    # the frames written so far stay readable
    for kind, steps in RunDir(run_dir).frames().items():
        for s in steps:
            lines = RunDir(run_dir).frame_path(kind, s).read_text().splitlines()
            assert int(lines[1]) == s and len(lines) == 9 + int(lines[3])
    res = run_case(case, run_dir, cache_dir=cache_dir)
    assert res.state["status"] == "completed"
    assert_frames_contiguous(run_dir, case)


def test_run_dir_of_another_case_is_refused(tmp_path, liggghts_bin):
    case = small_case()
    other = small_case(speed=0.03)
    RunDir(tmp_path).save({"case": {"name": other.name, "hash": other.hash()}})
    with pytest.raises(errors.RunDirError, match="choose another -o"):
        run_case(case, tmp_path)


def test_bad_arguments_fail_before_anything_runs(tmp_path, liggghts_bin):
    case = small_case()
    with pytest.raises(ValueError, match="np"):
        run_case(case, tmp_path / "x", np=0)
    with pytest.raises(ValueError, match="wall_limit"):
        run_case(case, tmp_path / "x", wall_limit=-1)
    assert not (tmp_path / "x").exists()


def test_a_running_directory_is_locked(tmp_path, liggghts_bin):
    case = small_case()
    # a live process that is not us holds the lock (an OS file lock) and wrote its PID into it
    holder = subprocess.Popen(
        [sys.executable, "-c", "import os, sys, time, filelock; "
         "lock = filelock.FileLock(sys.argv[1], timeout=5); lock.acquire(); "
         "open(sys.argv[1], 'w').write(str(os.getpid())); print('locked', flush=True); "
         "time.sleep(60)", str(tmp_path / ".lock")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(errors.RunDirError, match="being run by process"):
            run_case(case, tmp_path)
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.dem
def test_a_liggghts_error_inside_a_case_is_recorded_in_run_json(first_run, cache_dir,
                                                                 tmp_path, monkeypatch):
    import dem_cases.render as render

    real = render.render_stage

    def broken(case, name, run_dir, **kw):
        path = real(case, name, run_dir, **kw)
        if name == "shear":  # a real LIGGGHTS error in the middle of the input
            text = path.read_text().replace("run ", "fix broken all no/such/style 1\nrun ", 1)
            path.write_text(text)
        return path

    monkeypatch.setattr(render, "render_stage", broken)
    case = small_case()
    with pytest.raises(errors.LiggghtsInputError):
        run_case(case, tmp_path / "broken", cache_dir=cache_dir)
    st = read_run_json(tmp_path / "broken")
    assert st["status"] == "failed" and st["reason"] == "liggghts-error"
    assert st["stages"]["shear"]["status"] == "failed"
    assert any("no/such/style" in ln for ln in st["error"]["log_lines"])


@pytest.mark.slow
@pytest.mark.dem
def test_two_mpi_ranks_split_the_cell_along_its_width(first_run, cache_dir, tmp_path):
    case = small_case(shear_displacement=0.002)
    res = run_case(case, tmp_path / "np2", np=2, cache_dir=cache_dir)
    lig = res.state["liggghts"]
    assert lig["np"] == 2 and lig["mpirun"] and lig["processors"] == "1 2 1"  # width > length
    assert "1 by 2 by 1 MPI processor grid" in (tmp_path / "np2" / "log.shear").read_text()
    assert "mpirun" in res.state["stages"]["shear"]["attempts"][0]["command"][0]
    for att in res.state["stages"]["settle"]["attempts"]:  # one rank (render.SETTLE_NP)
        assert "mpirun" not in att["command"][0]
    assert_frames_contiguous(tmp_path / "np2", case)


def _children(pid: int) -> list[int]:
    out = []
    for f in Path(f"/proc/{pid}/task").glob("*/children"):
        out += [int(x) for x in f.read_text().split()]
    return out


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return True
    return state in ("Z", "X")  # dead, waiting to be reaped by init


@pytest.mark.dem
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_liggghts_dies_with_a_killed_runner(first_run, cache_dir, tmp_path):
    run_dir = tmp_path / "orphan"
    script = ("import sys; from dem_cases.runner import run_case; from dem_cases.case import "
              f"Case; run_case(Case.from_toml(sys.argv[1]), {str(run_dir)!r}, "
              f"cache_dir={str(cache_dir)!r})")
    small_case(shear_displacement=0.02).to_toml(tmp_path / "case.toml")  # ~90k steps
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "case.toml")],
                            start_new_session=True)
    kids: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not kids:
            if (run_dir / "log.shear").is_file():
                kids = [k for k in _children(proc.pid) if not _gone(k)]
            time.sleep(0.05)
        assert kids, "LIGGGHTS did not start"
        os.kill(proc.pid, signal.SIGKILL)  # only the runner, not its process group
        proc.wait()
        deadline = time.monotonic() + 2  # far shorter than the remaining shear
        while time.monotonic() < deadline and not all(_gone(k) for k in kids):
            time.sleep(0.05)
        assert all(_gone(k) for k in kids), "LIGGGHTS outlived the runner"
    finally:
        for pid in [proc.pid, *kids]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass



@pytest.mark.slow
@pytest.mark.dem
@pytest.mark.parametrize("preset", [PRESET, "tiny_rods_straight"])
def test_killed_settle_resumes_from_its_own_restart(tmp_path, liggghts_bin, preset):
    """SIGKILL while settling: the resumed run reads the newest settle restart (no settling from
    scratch), finishes the packing and the shear, and leaves no settle restarts behind."""
    d = Case.from_preset(preset).to_dict()
    d["protocol"].update(shear_displacement=0.001)
    d["output"].update(restart_every=2000, dumps=["surface", "bulk"])
    case = Case.from_dict(d)
    run_dir = tmp_path / "killed-settle"
    cache = tmp_path / "empty-cache"
    proc = _spawn_cli_run(case, run_dir, cache)
    rd = RunDir(run_dir)
    seen = []
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            seen = [s for s, _ in rd.periodic_restarts("settle")]
            if len(seen) >= 2:  # the first one is closed
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert len(seen) >= 2, f"settle wrote {seen} before the deadline"
    assert not rd.settled_restart.is_file()
    assert read_run_json(run_dir)["stages"]["settle"]["status"] == "running"

    res = run_case(case, run_dir, cache_dir=cache)
    st = res.state
    assert res.resumed and st["status"] == "completed"
    settle = st["stages"]["settle"]
    assert settle["status"] == "completed" and len(settle["attempts"]) == 2
    start = settle["resumed_from"]
    assert start in seen and start > 0
    assert settle["attempts"][1]["read_restart"] == f"restart/settle.{start}.bin"
    assert settle["attempts"][1]["log"] == f"log.settle.r{start}"
    log = (run_dir / f"log.settle.r{start}").read_text()
    assert "SETTLED: step" in log and f"reset_timestep  {start}" in log
    assert int(log.rsplit("SETTLED: step", 1)[1].split()[0]) > start  # (last: the output)
    assert rd.settled_restart.is_file() and rd.periodic_restarts("settle") == []
    assert st["stages"]["shear"]["status"] == "completed"
    last = rd.frame_path("shear_grains", case.shear_steps).read_text().splitlines()
    per_grain = case.templates[0].n_spheres if case.is_multisphere else 1
    assert int(last[3]) == case.n_grains * per_grain  # no grain lost across the resume
