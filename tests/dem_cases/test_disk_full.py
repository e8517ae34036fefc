"""A full disk during a DEM run: named, run.json true (failed, with the reason), resumable
(issue 11).  The base's pieces (a write error names its file, manifest.json on a full disk) are
tested in ``tests/splitbase/``.

A real full disk (a 1.5 MiB tmpfs, which needs root) showed what happens: LIGGGHTS does not
check its writes and ends "cleanly" with empty dump frames, and the next run.json save fails
with a bare ``[Errno 28]``.  These tests rebuild each piece of that without root.
"""

from __future__ import annotations

import errno
import json
import shutil
from pathlib import Path

import pytest

from analysis.cli import main
from dem_cases.errors import DumpWriteError
from dem_cases.liggghts.checks import FrameWatcher, check_dump_frame
from dem_cases.liggghts.log import Limits
from dem_cases.rundir import RunDir
from splitbase.files import write_json
from tests.support import datafiles as df

FRAME = Path(df.SPHERES).parent / "spheres_frames" / "dump.spheres_20000.txt"


def test_empty_and_short_dump_frames_are_write_errors_naming_the_file(tmp_path):
    dumps = tmp_path / "dumps"
    dumps.mkdir()
    good = dumps / "shear_grains.0.txt"
    shutil.copy(FRAME, good)
    n = check_dump_frame(good)
    assert n > 0
    short = dumps / "shear_grains.100.txt"
    lines = FRAME.read_text().splitlines(keepends=True)
    short.write_text("".join(lines[: 9 + n // 2]))
    with pytest.raises(DumpWriteError, match=rf"{short}.*holds {n // 2} of its {n} atom "
                                             r"lines.*disk full\? .* MiB free"):
        check_dump_frame(short)
    empty = dumps / "shear_grains.200.txt"
    empty.write_text("")
    with pytest.raises(DumpWriteError, match=rf"{empty} is empty"):
        check_dump_frame(empty)
    local = dumps / "shear_contacts.0.txt"  # a dump local (the contacts option) is complete
    local.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS pp pp ff\n"
                     "0 1\n0 1\n0 1\nITEM: ENTRIES c_pairs[1] c_pairs[2]\n1 2\n3 4\n")
    assert check_dump_frame(local) == 0
    local.write_text("\n".join(local.read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(DumpWriteError, match="holds 1 of its 2 entry lines"):
        check_dump_frame(local)
    local.unlink()
    (dumps / "shear_grains.300.txt").write_text("")  # a newer frame: 200 is complete
    short.unlink()
    watcher = FrameWatcher(dumps, Limits(), "shear", since=0, prefix="shear_")
    with pytest.raises(DumpWriteError, match="shear_grains.200.txt is empty") as err:
        watcher.poll()
    assert err.value.reason == "dump-write" and err.value.status == "failed"


def test_a_failure_on_a_full_disk_is_written_over_run_json_with_its_reason(tmp_path,
                                                                           monkeypatch):
    rd = RunDir(tmp_path).create()
    state = {"status": "running", "reason": None, "error": None,
             "stages": {"shear": {"status": "running", "attempts": [{"log": "log.shear"}]}},
             "frames": {"shear_grains": {"count": 7}}, "wall_s": 12.5}
    rd.save(state)

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("dem_cases.rundir.write_json", full)
    failed = {**state, "status": "failed", "reason": "dump-write",
              "error": {"type": "DumpWriteError", "message": "dump frame ... is empty"}}
    with pytest.raises(OSError):
        rd.save(failed)
    assert rd.save_failure_in_place(failed)
    st = json.loads(rd.run_json.read_text())
    assert st["status"] == "failed" and st["reason"] == "dump-write"
    assert st["error"]["type"] == "DumpWriteError" and st["frames"] == state["frames"]
    # a failure record longer than run.json's blocks: at least the status is made true
    write_json(rd.run_json, state)
    assert rd.save_failure_in_place({**failed, "error": {"message": "x" * 100_000}})
    st = json.loads(rd.run_json.read_text())
    assert st["status"] == "failed" and st["reason"] is None


def test_dem_run_on_a_full_disk_says_where_what_run_json_says_and_how_to_resume(
        tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"

    def run_case(case, run_dir, **_kw):
        rd = RunDir(run_dir).create()
        rd.save({"status": "running"})
        rd.save_failure_in_place({"status": "failed", "reason": "OSError"})
        raise OSError(errno.ENOSPC, "No space left on device (writing)",
                      str(rd.run_json))

    monkeypatch.setattr("dem_cases.runner.run_case", run_case)
    assert main(["dem", "run", "--preset", "tiny_spheres_straight", "-o", str(run),
                 "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert f"No space left on device (writing): '{run / 'run.json'}'" in err
    assert "(status failed, reason OSError)" in err
    assert f"resume with: splitbottom dem run {run}" in err
