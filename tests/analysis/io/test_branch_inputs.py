"""The reversed branch of a run directory: its frames, its start and the drive's sign."""

from __future__ import annotations

import json

import pytest

from analysis.io.rundir import branch_inputs, flatten_run_json
from analysis.observables.cell import CellParams


def _run(tmp_path, reverse_status="completed", kinds=("shear_surface", "reverse_surface")):
    (tmp_path / "dumps").mkdir()
    for k in kinds:
        (tmp_path / "dumps" / f"{k}.100.txt").write_text("")
    meta = {"timestep": 1e-5, "geometry": {"kind": "straight", "d": 0.002, "speed": 0.1},
            "dumps": {k: f"dumps/{k}.*.txt" for k in sorted(kinds)},
            "shear_start_step": 0,
            "stages": {"shear": {"status": "completed", "first_step": 0, "last_step": 500},
                       "reverse": {"status": reverse_status, "first_step": 500,
                                   "last_step": 1000}}}
    (tmp_path / "run.json").write_text(json.dumps(meta))
    return tmp_path


def test_forward_and_reverse(tmp_path):
    run = _run(tmp_path)
    dumps, meta = branch_inputs(run, "forward")
    assert dumps.endswith("dumps/shear_surface.*.txt")
    p = CellParams.from_mapping(meta)
    assert p.speed == pytest.approx(0.1) and p.shear_start == 0
    dumps, meta = branch_inputs(run, "reverse")
    assert dumps.endswith("dumps/reverse_surface.*.txt")
    p = CellParams.from_mapping(meta)
    assert p.speed == pytest.approx(-0.1) and p.shear_start == 500


def test_the_forward_kind_is_never_a_reversed_one(tmp_path):
    # without a preferred kind the first forward kind is analysed, not reverse_* (sorted first)
    run = _run(tmp_path, kinds=("shear_xyz", "reverse_xyz"))
    assert flatten_run_json(json.loads((run / "run.json").read_text()))["dumps"] == \
        "dumps/shear_xyz.*.txt"
    assert branch_inputs(run, "reverse")[0].endswith("reverse_xyz.*.txt")


def test_errors_name_run_json_and_the_stage(tmp_path):
    run = _run(tmp_path, reverse_status="interrupted")
    with pytest.raises(ValueError, match=r"run.json: stages.reverse is 'interrupted'"):
        branch_inputs(run, "reverse")
    with pytest.raises(ValueError, match="branch: expected one of"):
        branch_inputs(run, "sideways")


def test_no_reverse_stage(tmp_path):
    run = _run(tmp_path)
    meta = json.loads((run / "run.json").read_text())
    del meta["stages"]["reverse"]
    (run / "run.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="stages has no 'reverse'"):
        branch_inputs(run, "reverse")
