"""The engine commands' one Ctrl-C behaviour (:mod:`analysis.cli._engine`): the first SIGINT
stops the work on a real dask LocalCluster, the command prints one line (what is complete,
where it is kept, the command that resumes it) and exits with 130, nothing complete is lost and
the same command resumes — for ``sweep``, ``dem run --realizations`` and ``regress record``.

The DEM tests run the real LIGGGHTS on ``tiny_spheres_straight`` (marker ``dem``): run them
under ``flock /tmp/liggghts.slot``; each keeps to one worker (one LIGGGHTS at a time).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from analysis.cli._engine import CtrlC, Tally, remember_command_line, stop_line
from tests.support.band_sweep import write_band_sweep

STOP = re.compile(r"(?P<what>.+): stopped \(Ctrl-C\) with (?P<done>\d+) of (?P<total>\d+) "
                  r"(?P<unit>\w+) complete, kept in (?P<kept>\S+); the same command resumes "
                  r"it: (?P<again>.+)")


def test_a_ctrl_c_lost_in_a_finalizer_is_raised_again(capsys):
    """SIGINT handled while a ``__del__`` runs: Python loses that KeyboardInterrupt ("Exception
    ignored in"); the engine's handler raises it again within a second, silently."""

    class Kills:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here, inside __del__

    before = signal.getsignal(signal.SIGINT)  # what the block must restore
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt), CtrlC() as ctrl_c, ctrl_c.caught():
        Kills()  # deleted at once: the first KeyboardInterrupt is lost
        assert not ctrl_c.seen
        while time.monotonic() - t0 < 10:
            time.sleep(0.01)
    assert ctrl_c.seen and time.monotonic() - t0 < 5
    assert signal.getsignal(signal.SIGINT) is before
    assert capsys.readouterr().err == ""


def test_no_timer_raises_after_the_block_is_left():
    """A Ctrl-C that leaves the block before :meth:`CtrlC.caught` (during the engine's start)
    ends the timer's raising too: nothing is raised a second later, outside the block."""
    with pytest.raises(KeyboardInterrupt), CtrlC():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)
    time.sleep(1.5)  # the timer fired in here: it must not raise


def test_the_stop_line_names_the_count_the_place_and_the_resuming_command():
    remember_command_line(["dem", "run", "--preset", "p q", "--fresh", "--realizations", "3"])
    line = stop_line("dem run p", 1, 3, "realizations", "runs/x", drop=("--fresh",))
    m = STOP.fullmatch(line)
    assert m and m["what"] == "dem run p" and (m["done"], m["total"]) == ("1", "3")
    assert m["again"] == "splitbottom dem run --preset 'p q' --realizations 3"
    assert "with 2 realizations" in stop_line("regress check", 2, None, "realizations", "r")


def test_the_tally_counts_over_the_cases():
    seen = []
    t = Tally(lambda d, n: seen.append((d, n)))
    for d in (1, 2, 3):
        t(d, 3)  # the first case: 3 of 3
    t(1, 2)  # the second case (a new total) counts from 0
    assert t.done == 4 and seen[-1] == (1, 2)
    t(1, 2)
    t(0, 2)  # a third case of the same size (the count falls)
    assert t.done == 4
    t(2, 2)
    assert t.done == 6


def _start(argv, cwd=None):
    """The command in a process group of its own, as a terminal's foreground job."""
    return subprocess.Popen([sys.executable, "-m", "analysis.cli", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ), start_new_session=True, cwd=cwd)


def _ctrl_c_when(proc, ready, timeout: float = 300) -> tuple[str, str]:
    """Ctrl-C at a terminal: SIGINT to the whole process group (the command, the nannies and
    worker processes, LIGGGHTS) once ``ready()``; returns the streams after it ended."""
    try:
        deadline = time.monotonic() + timeout
        while not ready():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        return proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


def _one_stop_line(proc, stdout: str, stderr: str) -> re.Match:
    """Exit 130 and stderr one line (no KeyboardInterrupt traceback of a worker, no nanny or
    scheduler warning): the stop line.  A cold numba cache's one warning at the start (the
    band model's compilation) is not part of the stop."""
    assert proc.returncode == 130, (stdout, stderr)
    lines = [s for s in stderr.splitlines()
             if s.strip() and not s.startswith("WARNING bandmodel._cache: compiling")]
    assert len(lines) == 1, stderr
    m = STOP.fullmatch(lines[0])
    assert m, lines[0]
    return m


# ---- sweep ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_ctrl_c_stops_a_sweep_in_one_line_and_the_same_command_resumes_it(tmp_path):
    """Sent while points run: the line says how many points are complete and gives the
    command; that command runs only the missing points."""
    # 8 points: the first point's file can appear late on a loaded machine, and with 4 the
    # other three had all finished before the Ctrl-C arrived (CI, 2026-12-25: done = 4)
    path = write_band_sweep(tmp_path / "band.toml", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
                            T=300)
    out = tmp_path / "out"
    argv = ["sweep", str(path), "-o", str(out), "--workers", "2", "--no-progress"]
    proc = _start(argv)
    assert proc.stdout.readline().startswith("sweep band: 8 points")
    assert proc.stdout.readline().startswith("dask dashboard: http://")
    m = _one_stop_line(proc, *_ctrl_c_when(proc, lambda: list((out / "points").glob("*.json"))))
    done = int(m["done"])
    assert m["what"] == "sweep band" and m["total"] == "8" and m["unit"] == "points"
    assert 1 <= done < 8 and m["kept"] == str(out)
    assert m["again"] == " ".join(["splitbottom", *argv])
    points = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
              for p in (out / "points").glob("*.json")}
    assert len(points) == done
    again = _start(argv)
    stdout, stderr = again.communicate(timeout=600)
    assert again.returncode == 0, stderr
    assert f"{8 - done} run, {done} already complete, 0 failed" in stdout
    assert all(hashlib.sha256((out / "points" / n).read_bytes()).hexdigest() == h
               for n, h in points.items())  # the complete points were kept as they were
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["status"]) == ["completed"] * 8


# ---- DEM ------------------------------------------------------------------------------------
CASE = "tiny_spheres_straight"


def _realizations(ens: Path) -> list[dict]:
    try:
        return json.loads((ens / "ensemble.json").read_text())["realizations"]
    except (OSError, ValueError, KeyError):  # not written yet, or being replaced
        return []


def _completed(ens: Path) -> list[dict]:
    return [r for r in _realizations(ens) if r["status"] == "completed"]


def _digest(run_dir: Path) -> dict[str, str]:
    """SHA-256 of every file of a finished run but its lock and run.json (a resume re-saves
    them)."""
    return {str(f.relative_to(run_dir)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(run_dir.rglob("*"))
            if f.is_file() and f.name not in ("run.json", ".lock")}


def _kept(before: dict[str, str], run_dir: Path) -> bool:
    """Whether every file of ``before`` is still there, unchanged (files may be added: the
    analysis)."""
    after = _digest(run_dir)
    return {k: after.get(k) for k in before} == before


def _the_ensemble(runs: Path) -> Path:
    found = [p.parent for p in runs.glob("*/ensemble.json")]
    return found[0] if len(found) == 1 else runs / "none-yet"


@pytest.mark.dem
@pytest.mark.slow
def test_ctrl_c_stops_a_dem_ensemble_in_one_line_and_the_same_command_resumes_it(
        tmp_path, liggghts_bin):
    """``dem run --realizations 2`` on one dask worker, stopped once the first realization is
    complete: the line counts it, its files are untouched by the resume, and the same command
    runs only the other."""
    runs = tmp_path / "runs"
    argv = ["dem", "run", "--preset", CASE, "--realizations", "2", "--workers", "1",
            "--runs-root", str(runs), "--cache-dir", str(tmp_path / "cache"), "--no-progress"]
    proc = _start(argv)
    m = _one_stop_line(proc, *_ctrl_c_when(proc, lambda: _completed(_the_ensemble(runs))))
    ens = _the_ensemble(runs)
    kept = _completed(ens)
    assert m["what"] == f"dem run {CASE}" and (m["total"], m["unit"]) == ("2", "realizations")
    assert m["done"] == "1" and len(kept) == 1 and m["kept"] == str(ens)
    assert m["again"] == " ".join(["splitbottom", *argv])
    assert {r["status"] for r in _realizations(ens)} <= {"completed", "interrupted", "pending"}
    before = {r["run_dir"]: _digest(ens / r["run_dir"]) for r in kept}
    again = _start(argv)
    stdout, stderr = again.communicate(timeout=300)
    assert again.returncode == 0, (stdout, stderr)
    assert "(2/2 realizations completed, 1 run by this call)" in stdout
    assert all(_kept(b, ens / d) for d, b in before.items())


@pytest.mark.dem
@pytest.mark.slow
def test_ctrl_c_stops_regress_record_in_one_line_and_the_same_command_resumes_it(
        tmp_path, liggghts_bin):
    """``regress record`` of 2 realizations stopped once the first is complete: the line
    counts it and names the runs root; the same command runs the other and writes the
    baseline."""
    runs = tmp_path / "runs"
    argv = ["regress", "record", CASE, "-o", str(tmp_path / "base"), "--realizations", "2",
            "--workers", "1", "--runs-root", str(runs), "--cache-dir",
            str(tmp_path / "cache"), "--no-progress"]
    proc = _start(argv)
    m = _one_stop_line(proc, *_ctrl_c_when(proc, lambda: _completed(_the_ensemble(runs))))
    ens = _the_ensemble(runs)
    kept = _completed(ens)
    assert m["what"] == "regress record" and (m["total"], m["unit"]) == ("2", "realizations")
    assert m["done"] == "1" and len(kept) == 1 and m["kept"] == str(runs)
    before = _digest(ens / kept[0]["run_dir"])
    again = _start(argv)
    stdout, stderr = again.communicate(timeout=300)
    assert again.returncode == 0, (stdout, stderr)
    assert f"{CASE}: " in stdout and "2 realizations" in stdout
    assert _kept(before, ens / kept[0]["run_dir"])
    assert len(_completed(ens)) == 2
