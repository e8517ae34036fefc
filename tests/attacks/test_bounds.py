"""Attack table of issue 24, "bounded, stoppable work" and validation: every long call stops on
the first Ctrl-C and says so in its manifest, resource pre-checks cover time as well as memory,
tasks that ask for more cores than there are are refused, and every case field is checked
against what LIGGGHTS accepts before any run.

Each row of a table is one attack of the issue (its text in the row's id); the expected answer
is a clear error naming the file or field (``match``), given before any long work.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import analysis.pipelines.band  # noqa: F401  (imported at collection, not in the first test)
from analysis.cli.main import main

ROOT = Path(__file__).resolve().parents[2]

BAND = """[model]
H = {H}
m_p = 1.5
sigma_p = 0.85
m_r = 0.8
sigma_r = 0.2
R = {R}
T = {T}
"""


def _cli(args, capsys):
    rc = main([str(a) for a in args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _band(tmp_path, name="c.toml", **kw) -> Path:
    p = tmp_path / name
    p.write_text(BAND.format(**{"H": 20, "R": 4, "T": 50, **kw}))
    return p


# --- band model: memory and time pre-checks name the parameters --------------------------------

BAND_REFUSALS = [
    pytest.param(dict(H=3000, R=2, T=1000), r"H = 3000.*about .* h \(estimated\).*--force",
                 id="H=3000 passes the memory check, would run for days: refused by time"),
    pytest.param(dict(H=20, R=10**9, T=1000), r"R = 1000000000.*GiB.*fewer realizations R",
                 id="R=1e9 blames the lattice, never names R"),
]


@pytest.mark.parametrize(("kw", "match"), BAND_REFUSALS)
def test_band_run_refuses_before_any_work(tmp_path, capsys, kw, match):
    rc, _, err = _cli(["band", "run", _band(tmp_path, **kw), "-o", tmp_path / "out"], capsys)
    assert rc == 1 and re.search(match, err), err
    assert "c.toml" in err
    assert not (tmp_path / "out").exists()  # refused before the output is claimed


def test_time_budget_is_stated_and_force_and_the_environment_lift_it(tmp_path, monkeypatch):
    from analysis.band.config import ConfigError, check_time, estimate_seconds, load_config

    cfg = load_config(_band(tmp_path, H=40, R=8, T=400))
    est = estimate_seconds(cfg.params)
    monkeypatch.setenv("SPLITBOTTOM_TIME_BUDGET_H", str(est / 3600 / 2))
    with pytest.raises(ConfigError, match=r"H = 40, W = 160, R = 8, T = 400"):
        check_time(cfg.params, "c.toml")
    assert check_time(cfg.params, "c.toml", force=True) == est
    monkeypatch.setenv("SPLITBOTTOM_TIME_BUDGET_H", str(est / 3600 * 2))
    assert check_time(cfg.params, "c.toml") == est
    monkeypatch.setenv("SPLITBOTTOM_TIME_BUDGET_H", "soon")
    with pytest.raises(ConfigError, match="SPLITBOTTOM_TIME_BUDGET_H"):
        check_time(cfg.params)


def test_kernel_calls_are_sized_by_their_time_not_by_a_fixed_event_count():
    """A large lattice gets kernel calls of few events (each returns within about
    CHUNK_SECONDS), a small one many; the call sizes adapt to the measured time."""
    from bandmodel import model

    assert model._first_step(1, 600, 2400, 40_000) == 1
    assert model._first_step(64, 20, 80, 625) > 20
    # the next call: CHUNK_SECONDS at the last call's rate, growing at most 16x
    assert model._next_step(10, 10, 5.0 * model.CHUNK_SECONDS, 1000) == 2
    assert model._next_step(10, 10, 1e-6, 1000) == 160
    assert model._next_step(10, 10, 1e-9, 25) == 25


# --- Ctrl-C: a real SIGINT to a real band run ------------------------------------------------


def _progress_seen(buf: list[str]) -> bool:
    """True once the tqdm bar on stderr shows events done (``N/TOTAL`` with N > 0)."""
    counts = re.findall(r"\| *([0-9.]+)k?/", "".join(buf))
    return any(float(c) > 0 for c in counts)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_first_ctrl_c_stops_a_band_run_marks_it_interrupted_and_a_rerun_finishes(tmp_path, sig):
    """The issue's Bad 4: Ctrl-C ignored twice, SIGTERM left the manifest at "running".  Here
    a real SIGINT (SIGTERM) goes to a real ``band run`` whose kernel calls take about a
    second; it must stop within a few seconds, exit 130 and leave the manifest at
    "interrupted"; the same command then runs to completion without --overwrite."""
    # 40,000 events: 8-10 s of kernel at 4,500 events/s (2,500 per realization ran out
    # before the signal once the kernel got faster)
    cfg = _band(tmp_path, H=120, R=2, T=20000)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "analysis.cli", "band", "run", str(cfg), "-o", str(out)]
    # the bar into the pipe: stderr is no terminal (the test reads it to time the signal)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SPLITBOTTOM_PROGRESS": "always"}
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env=env, cwd=tmp_path)
    buf: list[str] = []
    reader = threading.Thread(target=lambda: buf.extend(iter(lambda: proc.stderr.read(1), "")))
    reader.start()
    try:
        deadline = time.monotonic() + 240  # a cold numba cache compiles first
        while not _progress_seen(buf) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert proc.poll() is None and _progress_seen(buf), "".join(buf)
        t0 = time.monotonic()
        proc.send_signal(sig)
        rc = proc.wait(timeout=30)
        stopped_after = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
        reader.join(timeout=10)
    assert rc == 130, "".join(buf)
    # the run stops when the kernel call in flight returns: a call is sized to CHUNK_SECONDS
    # (2 s) of the kernel's measured speed, which a loaded 2-core machine can stretch to twice
    # that (5.7 s measured once with the other test worker busy); 3 calls is the bound
    from bandmodel.model import CHUNK_SECONDS

    assert stopped_after < 3 * CHUNK_SECONDS, stopped_after
    assert "interrupted" in "".join(buf)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    assert "KeyboardInterrupt" in json.dumps(manifest)
    if sig != signal.SIGINT:
        return
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "manifest.json").read_text())["status"] == "completed"
    assert (out / "wgamma.csv").is_file() or any(out.glob("*.csv"))


# --- cores: a task asking for more cores than any worker has ----------------------------------

SWEEP = """[sweep]
case = "tiny_spheres_straight"
np = {np}

[grid]
material.friction = [0.3, 0.5]
"""


def test_sweep_point_asking_for_more_cores_than_the_machine_is_refused_at_once(tmp_path, capsys):
    """The issue's Bad 5: np = 64 on a 2-core machine ran ``mpirun --oversubscribe -np 64``."""
    from splitbase.environment import available_cores

    f = tmp_path / "s.toml"
    f.write_text(SWEEP.format(np=available_cores() + 62))
    for extra in ([], ["--sequential"]):
        t0 = time.perf_counter()
        rc, _, err = _cli(["sweep", f, "-o", tmp_path / "out", *extra], capsys)
        assert rc == 2, err
        assert re.search(rf"s\.toml: \[sweep\]\.np = {available_cores() + 62} .*points 0, 1.*"
                         rf"{available_cores()} cores", err), err
        assert time.perf_counter() - t0 < 5
        assert not (tmp_path / "out").exists()


def test_dem_run_and_the_embedded_engine_refuse_more_ranks_than_cores(tmp_path, capsys):
    from analysis.sweep.engine import Engine
    from dem_cases.liggghts.process import liggghts_command
    from splitbase.environment import available_cores

    n = available_cores() + 1
    rc, _, err = _cli(["dem", "run", "--preset", "tiny_spheres_straight", "-o", tmp_path / "r",
                       "--np", n], capsys)
    assert rc == 2 and f"np = {n} MPI ranks" in err and f"{n - 1} cores" in err, err
    assert not (tmp_path / "r" / "run.json").exists()
    with pytest.raises(ValueError, match=f"np = {n} MPI ranks"):
        liggghts_command("in.a", "log.a", "screen.a", np=n)
    with pytest.raises(ValueError, match=f"cannot have {n} threads"):
        Engine(threads_per_worker=n).start()


# --- case fields against what LIGGGHTS accepts ------------------------------------------------

CASE_REFUSALS = [
    pytest.param("protocol", "shear_displacement", "1e9 d",
                 r"protocol\.shear_displacement: .*9\.\d+e\+12 steps.*at most 2147483647 steps",
                 id="shear_displacement 1e9 d failed in LIGGGHTS after settling"),
    pytest.param("output", "profile_every", "1e-7 d",
                 r"output\.profile_every: 1e-07 d is below one timestep.*expected profile_every",
                 id="profile_every 1e-7 d clamped silently to a frame every step"),
    pytest.param("output", "profile_every", "1e-4 d",
                 r"output\.profile_every: .*frames in the shear stage.*limit of 20000",
                 id="profile_every of a few steps: tens of thousands of dump files"),
    pytest.param("protocol", "shear_strain", 100, r"protocol\.shear_strain: .*steps",
                 id="shear_strain (at a creeping speed) whose stage exceeds LIGGGHTS' run N"),
    pytest.param("protocol", "reverse_displacement", "1e9 d",
                 r"protocol\.reverse_displacement: the reverse stage.*at most 2147483647",
                 id="reverse_displacement beyond LIGGGHTS' run N"),
]


@pytest.mark.parametrize(("section", "key", "value", "match"), CASE_REFUSALS)
def test_case_fields_liggghts_would_refuse_are_refused_before_any_run(tmp_path, capsys,
                                                                      section, key, value, match):
    from dem_cases.case import Case

    d = Case.from_preset("tiny_spheres_straight").to_dict()
    if key == "shear_strain":
        d["protocol"].pop("shear_displacement", None)
        d["protocol"]["speed"] = 1e-9  # m/s
    if key == "reverse_displacement":
        d["protocol"]["reverse"] = True
    d[section][key] = value
    f = tmp_path / "case.toml"
    import tomli_w

    f.write_text(tomli_w.dumps(d))
    rc, _, err = _cli(["dem", "run", f, "-o", tmp_path / "r"], capsys)
    assert rc == 2 and re.search(match, err), err
    assert "case.toml" in err
    assert not (tmp_path / "r").exists()


@pytest.mark.dem
@pytest.mark.parametrize(("steps", "accepted"), [(2**31 - 1, True), (2**31, False)])
def test_max_run_steps_is_liggghts_own_limit(tmp_path, liggghts_bin, steps, accepted):
    """MAX_RUN_STEPS is what the binary accepts: ``run 2**31`` is "Invalid run command N
    value", ``run 2**31 - 1`` passes the parse (and stops at the empty box's next error)."""
    from dem_cases.case.core import MAX_RUN_STEPS

    assert MAX_RUN_STEPS == 2**31 - 1
    (tmp_path / "in.t").write_text("units si\natom_style sphere\nregion box block 0 1 0 1 0 1\n"
                                   f"create_box 1 box\nrun {steps}\n")
    out = subprocess.run([liggghts_bin, "-in", "in.t", "-log", "none"], capture_output=True,
                         text=True, errors="replace", cwd=tmp_path, timeout=60)
    assert out.returncode != 0  # the empty box never runs
    assert ("Invalid run command N value" in out.stdout) is not accepted, out.stdout[-500:]


# --- field grids: memory and time before the output is claimed --------------------------------


@pytest.mark.parametrize("command", ["fields", "export", "report"])
def test_a_grid_too_fine_is_refused_naming_spacing_before_the_output(tmp_path, capsys, command):
    """The issue: ``--spacing 1e-6`` ended in numpy's "Unable to allocate 1.17 PiB"."""
    from tests.support.datafiles import CONTACTS_RUN

    out = tmp_path / "out"
    rc, _, err = _cli([command, CONTACTS_RUN, "-o", out, "--spacing", "1e-6"], capsys)
    assert rc == 1 and re.search(r"spacing = 1e-06 d gives a grid of .* GiB.*"
                                 r"\$SPLITBOTTOM_MEMORY_LIMIT_GB.*--spacing >= ", err), err
    assert not out.exists()


def test_a_grid_within_memory_but_beyond_the_time_budget_is_refused(tmp_path, capsys,
                                                                     monkeypatch):
    from tests.support.datafiles import CONTACTS_RUN

    monkeypatch.setenv("SPLITBOTTOM_TIME_BUDGET_H", "0.001")  # 3.6 s
    rc, _, err = _cli(["fields", CONTACTS_RUN, "-o", tmp_path / "out", "--spacing", "0.02"],
                      capsys)
    assert rc == 1 and re.search(r"spacing = 0.02 d .* kernel points per grain.*would take "
                                 r"about .*above the budget of 3.6 s.*--spacing >= ", err), err
    assert not (tmp_path / "out").exists()


# --- run state: a killed runner, a run still settling -----------------------------------------


def _copy_run(tmp_path, status: str, settle: str, shear: str = "pending") -> Path:
    import shutil

    from tests.support.datafiles import CONTACTS_RUN

    run = tmp_path / "run"
    shutil.copytree(CONTACTS_RUN, run)
    meta = json.loads((run / "run.json").read_text())
    meta["status"] = status
    meta["stages"]["settle"]["status"] = settle
    meta["stages"]["shear"]["status"] = shear
    meta.pop("frames", None)
    (run / "run.json").write_text(json.dumps(meta))
    shutil.rmtree(run / "dumps")
    return run


def test_status_of_a_run_whose_runner_was_sigkilled_says_so(tmp_path, capsys):
    """The issue: ``dem status`` said "running" after the runner was SIGKILLed.  A real
    process takes the run directory's lock as the runner does and is SIGKILLed."""
    run = _copy_run(tmp_path, "running", "running")
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from dem_cases.runner import _locked\n"
         "with _locked(Path(sys.argv[1])):\n    print('locked', flush=True); time.sleep(60)",
         str(run)], stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "locked"
        rc, out, _ = _cli(["dem", "status", run], capsys)
        assert "running" in out and "no runner holds" not in out, out
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=10)
    finally:
        if holder.poll() is None:
            holder.kill()
    rc, out, _ = _cli(["dem", "status", run], capsys)
    assert rc == 1 and "no runner holds its lock" in out and f"dem run {run}" in out, out


@pytest.mark.parametrize("command", ["analyze", "fields", "export", "report"])
@pytest.mark.parametrize(("status", "todo"), [("interrupted", "resume it with"),
                                              ("running", "wait for it")])
def test_a_run_still_settling_says_so_not_give_run_json_dumps(tmp_path, capsys, command,
                                                               status, todo):
    run = _copy_run(tmp_path, status, status)
    rc, _, err = _cli([command, run, "-o", tmp_path / "out"], capsys)
    assert rc == 2, err
    assert f"the run is {status} at stage 'settle'" in err and todo in err, err
    assert "give run.json" not in err and "matches no file" not in err


# --- partial ensembles: fields warn, export checks first and writes only whole files -----------


def _partial_ensemble(tmp_path) -> Path:
    """Two completed realizations (copies of the contacts run) and one interrupted while
    settling: its run directory exists, with no frames."""
    import shutil

    from tests.support.datafiles import CONTACTS_RUN

    ens = tmp_path / "ens"
    for i in range(2):
        shutil.copytree(CONTACTS_RUN, ens / "realizations" / f"r{i}")
    bad = _copy_run(tmp_path, "interrupted", "interrupted")
    shutil.move(bad, ens / "realizations" / "r2")
    recs = [{"index": i, "run_dir": f"realizations/r{i}", "status": s}
            for i, s in enumerate(["completed", "completed", "interrupted"])]
    (ens / "ensemble.json").write_text(json.dumps({"realizations": recs}))
    return ens


@pytest.mark.slow
@pytest.mark.parametrize("command", ["fields", "export"])
def test_fields_and_export_of_a_partial_ensemble_warn_and_use_the_completed(tmp_path, capsys,
                                                                            command):
    """The issue: ``fields`` on a partial ensemble gave no partial warning; ``export`` failed
    halfway and left half its output."""
    ens = _partial_ensemble(tmp_path)
    out = tmp_path / "out"
    rc, stdout, err = _cli([command, ens, "-o", out, "--no-progress", "--spacing", "0.5"],
                           capsys)
    assert rc == 0, err
    assert stdout.count("PARTIAL ensemble: 1 of 3 realizations not completed") == 2, stdout
    if command == "export":
        assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["r0", "r1"]
        assert not list(out.rglob("*.tmp*"))  # every file renamed into place


# --- the rest of the poor items -----------------------------------------------------------


def test_boot_on_a_single_curve_is_refused_not_ignored(tmp_path, capsys):
    curve = tmp_path / "curve.csv"
    curve.write_text("gamma,w\n" + "".join(f"{g},{1 + g / 10:.3f}\n" for g in range(1, 30)))
    rc, _, err = _cli(["calibrate", curve, "-o", tmp_path / "out", "--height-d", "20",
                       "--boot", "5", "--quick", "--no-progress"], capsys)
    assert rc == 2 and "n_boot (--boot) = 5" in err and "single curve" in err, err
    assert "--boot 0" in err


def test_a_binary_realizations_csv_names_the_file(tmp_path):
    from analysis.io.tables import read_table

    f = tmp_path / "realizations.csv"
    import gzip

    f.write_bytes(gzip.compress(b"gamma,w\n" * 1000))  # e.g. a compressed copy saved as .csv
    with pytest.raises(ValueError, match=r"realizations\.csv: cannot read it as a CSV table"):
        read_table(f)


@pytest.mark.parametrize("where", ["parent is a file", "a directory"])
def test_an_unwritable_junit_path_is_refused_before_the_check(tmp_path, capsys, where):
    from analysis.regress import RegressError, check_junit_path

    (tmp_path / "file").write_text("x")
    path = tmp_path / "file" / "j.xml" if where == "parent is a file" else tmp_path
    with pytest.raises(RegressError, match=r"^junit: "):  # the library names its parameter
        check_junit_path(path)
    t0 = time.perf_counter()
    rc, out, err = _cli(["regress", "check", ROOT / "tests" / "data" / "baselines", "--junit",
                         path, "--sequential"], capsys)
    assert rc == 2 and "--junit: " in err and "PASSED" not in out, err  # an input error: 2
    assert time.perf_counter() - t0 < 10  # refused before any realization runs
    check_junit_path(tmp_path / "new" / "dir" / "j.xml")  # a path to be created is fine


def _flaky(marker: str) -> int:
    """Fails on its first call (a LIGGGHTS crash the retry recovers), then returns 42."""
    m = Path(marker)
    if not m.exists():
        m.write_text("crashed once")
        raise RuntimeError("simulated LIGGGHTS crash, first attempt")
    return 42


def _always_fails(_: int) -> int:
    raise RuntimeError("simulated LIGGGHTS crash, every attempt")


@pytest.mark.slow
def test_a_recovered_retry_prints_no_dask_error_and_a_real_failure_still_raises(tmp_path,
                                                                               capfd):
    """The issue: a LIGGGHTS crash that was retried and recovered still printed dask's ERROR
    and a full traceback.  A real LocalCluster; the worker's stderr is captured by capfd."""
    from analysis.sweep.engine import Engine

    with Engine(n_workers=1, threads_per_worker=1) as eng:
        assert eng.submit(_flaky, str(tmp_path / "marker"), retries=2).result() == 42
        time.sleep(1.0)  # the worker's log lines reach its stderr
        err = capfd.readouterr().err
        assert (tmp_path / "marker").exists()  # it did fail once
        assert "Compute Failed" not in err and "Traceback" not in err, err
        with pytest.raises(RuntimeError, match="every attempt"):
            eng.submit(_always_fails, 0, retries=1).result()


def test_a_sweep_band_point_beyond_the_time_budget_is_an_invalid_point(tmp_path):
    from analysis.sweep.spec import load_sweep

    f = tmp_path / "s.toml"
    f.write_text("[sweep]\nshards = 2\n\n[band.model]\nH = 20\nm_p = 1.5\nsigma_p = 0.85\n"
                 "m_r = 0.8\nsigma_r = 0.2\nR = 4\nT = 50\n\n[[points]]\nmodel.H = 20\n\n"
                 "[[points]]\nmodel.H = 3000\nmodel.T = 1000\n")
    sweep = load_sweep(f)
    assert sweep.points[0].error is None
    err = sweep.points[1].error
    assert err and "H = 3000" in err and "R = 2" in err and "(estimated)" in err, err
    assert "--force" not in err and "SPLITBOTTOM_TIME_BUDGET_H" in err
