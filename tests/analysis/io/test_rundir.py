"""run.json keys: the present names, and the older names still read (``flatten_run_json``)."""

import json
from pathlib import Path

import pytest

from analysis.cli.main import build_parser
from analysis.io.rundir import find_inputs, flatten_run_json, read_run_json
from analysis.observables.cell import CellParams
from tests.support import datafiles as df


def test_a_real_run_directory_with_the_old_speed_key_is_read():
    # tests/data/contacts_run was written when run.json said geometry.speed_m_s
    raw = json.loads((Path(df.CONTACTS_RUN) / "run.json").read_text())
    assert "speed_m_s" in raw["geometry"] and "speed" not in raw["geometry"]
    assert flatten_run_json(raw)["speed"] == 0.02
    meta = read_run_json(df.CONTACTS_RUN)  # the present names (dem_cases.rundir.present_names)
    assert meta["geometry"]["speed"] == 0.02 and "speed_m_s" not in meta["geometry"]
    flat = flatten_run_json(meta)
    assert flat["speed"] == 0.02 and "slider_speed" not in flat
    params = CellParams.from_mapping(meta)
    assert params.speed == 0.02 and params.d == 0.002 and params.timestep == 1.07e-05
    _, meta_found, _ = find_inputs(df.CONTACTS_RUN)
    assert CellParams.from_mapping(meta_found) == params


def test_the_present_geometry_speed_key_is_read_and_wins_over_the_old_one():
    geo = {"kind": "straight", "d_m": 2e-3, "speed": 0.03}
    assert flatten_run_json({"geometry": geo})["speed"] == 0.03
    both = flatten_run_json({"geometry": {**geo, "speed_m_s": 0.5}})
    assert both["speed"] == 0.03


def test_the_old_flat_slider_speed_key_is_read():
    old = {"geometry": "straight", "d": 1e-3, "timestep": 1e-5, "slider_speed": 0.04}
    flat = flatten_run_json(old)
    assert flat["speed"] == 0.04 and "slider_speed" not in flat
    assert CellParams.from_mapping(old).speed == 0.04
    # a flat key wins over the nested one, the present name over the old one
    nested = {"geometry": {"kind": "straight", "speed": 0.5}, "slider_speed": 0.04}
    assert flatten_run_json(nested)["speed"] == 0.04
    assert flatten_run_json({**old, "speed": 0.06})["speed"] == 0.06
    # an explicit option wins over both
    assert CellParams.from_mapping(old, speed=0.07).speed == 0.07


def test_an_old_analysis_summary_with_slider_speed_gives_the_same_params(tmp_path):
    # the params of an analysis written before the rename (summary.json "params")
    new = CellParams("straight", 2e-3, 1e-5, speed=0.02).as_dict()
    old = {("slider_speed" if k == "speed" else k): v for k, v in new.items()}
    (tmp_path / "run.json").write_text(json.dumps(old))
    assert CellParams.from_mapping(read_run_json(tmp_path)).as_dict() == new


def test_the_angular_velocity_under_its_present_and_old_names():
    new = {"geometry": {"kind": "cylinder", "d_m": 1e-3, "angular_velocity": 2.0},
           "timestep_s": 1e-5}
    old = {"geometry": {"kind": "cylinder", "d_m": 1e-3, "angular_velocity_rad_s": 2.0},
           "timestep_s": 1e-5}
    for meta in (new, old):
        flat = flatten_run_json(meta)
        assert flat["angular_velocity"] == 2.0 and "omega" not in flat
        assert CellParams.from_mapping(meta).angular_velocity == 2.0
    both = {"geometry": {**new["geometry"], "angular_velocity_rad_s": 9.0}}
    assert flatten_run_json(both)["angular_velocity"] == 2.0
    flat_old = {"geometry": "cylinder", "d": 1e-3, "timestep": 1e-5, "omega": -1.5}
    assert CellParams.from_mapping(flat_old).angular_velocity == -1.5
    assert flatten_run_json({**flat_old, "angular_velocity": 3.0})["angular_velocity"] == 3.0
    with pytest.raises(ValueError, match="angular_velocity .* must be given"):
        CellParams("cylinder", 1e-3, 1e-5)


@pytest.mark.parametrize("flag", ["--speed", "--slider-speed"])
def test_the_analyze_speed_option_and_its_deprecated_spelling(flag):
    args = build_parser().parse_args(["analyze", "dump.x", flag, "0.02"])
    assert args.speed == 0.02 and not hasattr(args, "slider_speed")


@pytest.mark.parametrize("flag", ["--angular-velocity", "--omega"])
def test_the_analyze_angular_velocity_option_and_its_deprecated_spelling(flag):
    args = build_parser().parse_args(["analyze", "dump.x", flag, "0.5"])
    assert args.angular_velocity == 0.5 and not hasattr(args, "omega")
