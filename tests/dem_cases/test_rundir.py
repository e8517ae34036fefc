"""Run directory bookkeeping: frames, restarts, run.json, packing cache (no LIGGGHTS)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dem_cases.rundir import PackingCache, RunDir, frame_steps, present_names, read_run_json


def touch(p, text="x"):
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)


def test_frames_are_found_by_kind_and_sorted_numerically(tmp_path):
    for s in (0, 4673, 9346, 14019):
        touch(tmp_path / "dumps" / f"shear_surface.{s}.txt")
    touch(tmp_path / "dumps" / "settle_insert.1.txt")
    touch(tmp_path / "dumps" / "notes.txt")
    touch(tmp_path / "dumps" / "shear_surface.12.txt.tmp")
    assert frame_steps(tmp_path / "dumps") == {"settle_insert": [1],
                                                "shear_surface": [0, 4673, 9346, 14019]}
    assert frame_steps(tmp_path / "missing") == {}


def test_remove_frames_after_a_restart_step_only_for_the_stage(tmp_path):
    rd = RunDir(tmp_path).create()
    for s in (0, 100, 200, 300):
        touch(rd.frame_path("shear_grains", s))
        touch(rd.frame_path("reverse_grains", s + 300))
    removed = rd.remove_frames(after=150, prefix="shear_")
    assert sorted(p.name for p in removed) == ["shear_grains.200.txt", "shear_grains.300.txt"]
    assert rd.frames() == {"reverse_grains": [300, 400, 500, 600], "shear_grains": [0, 100]}


def test_periodic_restarts_and_their_removal(tmp_path):
    rd = RunDir(tmp_path).create()
    for s in (5000, 10000, 15000):
        touch(rd.restart / f"restart.{s}.bin")
    touch(rd.restart / "settled.restart")
    assert [s for s, _ in rd.periodic_restarts()] == [5000, 10000, 15000]
    rd.remove_restarts(after=5000, before=12000)
    assert [s for s, _ in rd.periodic_restarts()] == [5000, 15000]
    assert rd.settled_restart.is_file()


def test_run_json_is_written_whole_and_read_back(tmp_path):
    rd = RunDir(tmp_path)
    rd.save({"status": "running", "stages": {}})
    st = read_run_json(tmp_path)
    assert st["status"] == "running" and st["schema"] == 1 and "updated" in st
    assert not list(tmp_path.glob(".run.json.*"))  # no temporary left behind
    (tmp_path / "run.json").write_text("{broken")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_run_json(tmp_path)


def test_clean_outputs_keeps_the_case_and_nothing_else(tmp_path):
    rd = RunDir(tmp_path).create()
    for name in ("log.shear", "screen.shear", "stdout.shear", "in.shear.liggghts", "run.json",
                 "case.toml"):
        touch(tmp_path / name)
    touch(rd.frame_path("shear_grains", 0))
    touch(rd.restart / "restart.10.bin")
    rd.clean_outputs()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml", "dumps", "restart"]
    assert rd.frames() == {} and rd.periodic_restarts() == []


def test_packing_cache_round_trip(tmp_path):
    cache = PackingCache(tmp_path / "cache")
    assert cache.get("abc123") is None
    src = tmp_path / "settled.restart"
    src.write_bytes(b"\x00\x01restart")
    log = tmp_path / "log.settle"
    log.write_text("SETTLED")
    cache.put("abc123", src, {"atoms": 641}, extra_files=[log])
    hit = cache.get("abc123")
    assert hit is not None and hit.read_bytes() == src.read_bytes()
    assert cache.meta("abc123")["atoms"] == 641
    assert json.loads((tmp_path / "cache" / "abc123" / "meta.json").read_text())["stored"]
    assert (tmp_path / "cache" / "abc123" / "log.settle").read_text() == "SETTLED"
    dest = cache.copy_to("abc123", tmp_path / "run" / "restart" / "settled.restart")
    assert dest.read_bytes() == src.read_bytes() and not dest.is_symlink()
    with pytest.raises(ValueError, match="packing_hash"):
        cache.entry("../evil")


def test_mark_failed_in_place_keeps_the_size_and_the_rest_of_run_json(tmp_path):
    """The disk-full fallback of the runner: run.json must not keep saying "running"."""
    import json

    from dem_cases.rundir import RunDir

    rd = RunDir(tmp_path).create()
    rd.save({"status": "running", "stages": {"shear": {"status": "running"}}, "wall_s": 1.5})
    size = rd.run_json.stat().st_size
    assert rd.mark_failed_in_place()
    st = json.loads(rd.run_json.read_text())
    assert st["status"] == "failed" and st["stages"]["shear"]["status"] == "running"
    assert st["wall_s"] == 1.5 and rd.run_json.stat().st_size == size
    assert not rd.mark_failed_in_place()  # nothing left to mark


def test_the_restart_liggghts_writes_when_stopped_is_an_output_and_goes_with_fresh(tmp_path):
    """A wall limit stops LIGGGHTS with SIGTERM, and it leaves restart_forced_liggghts_<pid>
    .data in the run directory: `dem run --fresh` kept those of the old run."""
    rd = RunDir(tmp_path).create()
    touch(tmp_path / "dumps" / "shear_surface.0.txt")
    forced = tmp_path / "restart_forced_liggghts_4547.data"
    touch(forced)
    touch(tmp_path / "case.toml")
    assert forced in rd.outputs()
    rd.clean_outputs()
    assert not forced.exists() and rd.outputs() == [] and (tmp_path / "case.toml").exists()


def test_a_damaged_run_json_is_started_afresh_only_by_its_own_case(tmp_path):
    """`dem run --fresh` is what the message about a damaged run.json advises: it must work
    for the case of the directory's case.toml, and for no other case."""
    from dem_cases.case import Case
    from dem_cases.errors import RunDirError

    case, other = Case.from_preset("tiny_spheres_straight"), Case.from_preset("tiny_rods_straight")
    rd = RunDir(tmp_path).create()
    case.to_toml(rd.case_toml)
    rd.run_json.write_text('{"status": "running", "case":')
    with pytest.raises(RunDirError, match=r"run\.json: not valid JSON.*--fresh.*this case's"):
        rd.check_owner(case)
    rd.check_owner(case, fresh=True)
    with pytest.raises(RunDirError, match=r"not valid JSON and case\.toml is missing or of "
                                          r"another case.*nothing was changed"):
        rd.check_owner(other, fresh=True)
    rd.case_toml.unlink()
    with pytest.raises(RunDirError, match="nothing was changed"):
        rd.check_owner(case, fresh=True)


def test_an_older_run_json_is_read_with_the_present_names():
    """The unit-suffixed names of run directories written before (``timestep_s``,
    ``geometry.d_m``, ``speed_m_s`` ...; tests/data/contacts_run is one, unchanged) are read
    under the case file's names; a present name wins over an old one."""
    from datafiles import CONTACTS_RUN

    raw = json.loads((Path(CONTACTS_RUN) / "run.json").read_text())
    assert "timestep_s" in raw and "d_m" in raw["geometry"]  # the file is of the old layout
    st = read_run_json(CONTACTS_RUN)
    geo = st["geometry"]
    assert st["timestep"] == raw["timestep_s"] and "timestep_s" not in st
    assert geo["d"] == raw["geometry"]["d_m"] and geo["speed"] == raw["geometry"]["speed_m_s"]
    assert geo["z_bottom"] == raw["geometry"]["z_bottom_m"]
    assert not [k for k in geo if k.endswith(("_m", "_m_s", "_rad_s"))]
    both = present_names({"timestep": 1.0, "timestep_s": 2.0,
                          "geometry": {"d": 3.0, "d_m": 4.0, "axis_m": [1, 2]}})
    assert both == {"timestep": 1.0, "geometry": {"d": 3.0, "axis": [1, 2]}}
