"""``splitbottom sweep``: an invalid sweep stops before anything runs, with every message."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from analysis.cli import main
from tests.support.band_sweep import write_band_sweep


def test_invalid_points_stop_the_sweep_before_it_starts(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[sweep]\ncase = "tiny_spheres_straight"\n[grid]\n'
                    'material.friction = [-1.0, 0.4, 9.0]\n')
    assert main(["sweep", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "2 of 3 points are invalid" in err
    assert "point 0 (material.friction=-1.0)" in err and "point 2 (material.friction=9.0)" in err
    assert not (tmp_path / "out").exists()  # nothing ran, nothing was written


def test_status_of_a_directory_that_is_no_sweep(tmp_path, capsys):
    assert main(["sweep", "status", str(tmp_path)]) == 2
    assert "no sweep.json" in capsys.readouterr().err


@pytest.mark.slow
def test_a_sweep_prints_its_dashboard_link_at_start_and_progress_per_point(tmp_path, capsys,
                                                                          monkeypatch):
    """One line with the dashboard's address, before any point's result, also without -v;
    from a real embedded LocalCluster.  The bar on stderr counts points as each ends."""
    monkeypatch.setenv("SPLITBOTTOM_PROGRESS", "always")  # bars into the captured stderr
    path = write_band_sweep(tmp_path / "band.toml")
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "--workers", "1"]) == 0
    captured = capsys.readouterr()
    bar = captured.err.replace("\r", "\n")
    assert re.search(r"points: +0%.* 0/2 ", bar)  # tqdm may skip 1/2 (redrawn every 0.1 s)
    assert re.search(r"points: 100%.* 2/2 ", bar), bar
    lines = captured.out.splitlines()
    dash = [i for i, s in enumerate(lines) if s.startswith("dask dashboard:")]
    assert len(dash) == 1, lines
    assert re.fullmatch(r"dask dashboard: http://127\.0\.0\.1:\d+/status", lines[dash[0]])
    assert dash[0] == 1 and lines[0].startswith("sweep band: 2 points")
    assert (tmp_path / "out" / "results.parquet").is_file()


def _sweep_process(path, out):
    """``splitbottom sweep`` in a process group of its own, as a terminal's foreground job."""
    return subprocess.Popen(
        [sys.executable, "-m", "analysis.cli", "sweep", str(path), "-o", str(out),
         "--workers", "2", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env=dict(os.environ), start_new_session=True)


@pytest.mark.slow
def test_ctrl_c_stops_a_sweep_in_one_line_and_the_same_command_resumes_it(tmp_path):
    """Ctrl-C at a terminal: SIGINT to the whole process group (the sweep, its nannies and
    worker processes), sent while points run.  stderr is one line (no KeyboardInterrupt
    traceback of a worker, no nanny or scheduler warning) saying how many points are complete
    and the command that resumes; that command runs only the missing points."""
    path = write_band_sweep(tmp_path / "band.toml", [0.1, 0.2, 0.3, 0.4], T=300)
    out = tmp_path / "out"
    proc = _sweep_process(path, out)
    try:
        assert proc.stdout.readline().startswith("sweep band: 4 points")
        assert proc.stdout.readline().startswith("dask dashboard: http://")
        deadline = time.monotonic() + 300
        while not list((out / "points").glob("*.json")):  # the first point is complete
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, (stdout, stderr)
    lines = [s for s in stderr.splitlines() if s.strip()]
    assert len(lines) == 1, stderr
    m = re.fullmatch(r"sweep band: stopped \(Ctrl-C\) with (\d) of 4 points complete; the same "
                     r"command resumes it: splitbottom sweep (\S+) -o (\S+)", lines[0])
    assert m, lines[0]
    done = int(m.group(1))
    assert 1 <= done < 4 and (m.group(2), m.group(3)) == (str(path), str(out))
    assert len(list((out / "points").glob("*.json"))) == done
    again = _sweep_process(path, out)
    stdout, stderr = again.communicate(timeout=600)
    assert again.returncode == 0, stderr
    assert f"{4 - done} run, {done} already complete, 0 failed" in stdout
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["status"]) == ["completed"] * 4


def test_a_ctrl_c_lost_in_a_finalizer_is_raised_again(capsys):
    """SIGINT handled while a ``__del__`` runs: Python loses that KeyboardInterrupt ("Exception
    ignored in"); the sweep's handler raises it again within a second, silently."""
    from analysis.cli.commands.sweep import _CtrlC

    class Kills:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here, inside __del__

    before = signal.getsignal(signal.SIGINT)  # what the block must restore
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt), _CtrlC() as ctrl_c, ctrl_c.caught():
        Kills()  # deleted at once: the first KeyboardInterrupt is lost
        assert not ctrl_c.seen
        while time.monotonic() - t0 < 10:
            time.sleep(0.01)
    assert ctrl_c.seen and time.monotonic() - t0 < 5
    assert signal.getsignal(signal.SIGINT) is before
    assert capsys.readouterr().err == ""
