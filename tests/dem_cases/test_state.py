"""RunState / StageState serialise to the run.json layout the runner always wrote."""

from __future__ import annotations

from dem_cases.rundir import RunDir, read_run_json
from dem_cases.state import RunState, StageState

TOP_KEYS = ["status", "reason", "error", "created", "case", "liggghts", "seeds", "timestep",
            "inertial_number", "n_grains", "geometry", "dump_every", "restart_every", "dumps",
            "frames", "shear_start_step", "limits", "packing_cache", "stages", "resumes",
            "case_summary", "wall_s", "cpu_s"]
STAGE_KEYS = ["status", "steps", "first_step", "last_step", "wall_s", "cpu_s", "attempts", "input",
              "resumed_from"]


def _state() -> RunState:
    st = RunState(status="running", created="2026-01-01T00:00:00+00:00",
                  case={"name": "x", "hash": "h"}, liggghts={"np": 1}, seeds={"seed": 1},
                  timestep=1e-5, inertial_number=1e-4, n_grains=100, geometry={},
                  dump_every=10, restart_every=1000, limits={}, packing_cache={},
                  case_summary={})
    st.stages["settle"] = StageState("pending", None, 0, 500, input="in.settle.liggghts")
    st.stages["shear"] = StageState("pending", 100, 0, 100, input="in.shear.liggghts")
    return st


def test_layout_and_optional_stage_keys(tmp_path):
    st = _state()
    d = st.to_dict()
    assert list(d) == TOP_KEYS
    assert list(d["stages"]["settle"]) == STAGE_KEYS  # no atoms before they are known
    st.stages["settle"].record(atoms=None, last_step=321)
    st.stages["shear"].rejected_restarts = ["restart.50.bin: holds step 40"]
    d = st.to_dict()
    assert d["stages"]["settle"]["atoms"] is None and d["stages"]["settle"]["last_step"] == 321
    assert list(d["stages"]["shear"]) == STAGE_KEYS + ["rejected_restarts"]
    RunDir(tmp_path).create().save(st)
    back = read_run_json(tmp_path)
    assert list(back) == TOP_KEYS + ["schema", "updated", "provenance"]
    assert back["stages"] == d["stages"]


def test_from_dict_round_trips(tmp_path):
    st = _state()
    st.stages["settle"].record(atoms=641)
    RunDir(tmp_path).create().save(st)
    back = RunState.from_dict(read_run_json(tmp_path))
    assert back.to_dict() == st.to_dict()
    assert back.stages["settle"].atoms == 641 and "atoms" not in back.to_dict()["stages"]["shear"]
