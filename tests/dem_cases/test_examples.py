"""The case files in ``examples/`` stay valid, and stay the cases their documented numbers
were measured with (their hashes are the run directories' of those measurements)."""

from pathlib import Path

import pytest

from dem_cases.case import Case

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

#: case file -> (hash of realization 0, realizations): docs/science/calibration.rst quotes
#: the 8-realization ensemble of this case (measured 2026-12-22)
MEASURED = {"case_glass_beads_deep24.toml": ("fc9f852fc030", 8)}


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_an_example_case_is_the_one_its_numbers_were_measured_with(name):
    case = Case.from_toml(EXAMPLES / name)
    assert (case.hash(), case.realizations) == MEASURED[name]


def test_every_example_case_is_listed():
    assert sorted(p.name for p in EXAMPLES.glob("case_*.toml")) == sorted(MEASURED)


def test_the_deep_example_differs_from_the_calibration_preset_only_in_depth_shear_and_n():
    ex = Case.from_toml(EXAMPLES / "case_glass_beads_deep24.toml").to_dict()
    pre = Case.from_preset("calib_glass_beads_straight").to_dict()
    for d in (ex, pre):
        for k in ("name", "description", "preset"):
            d.pop(k, None)
    diff = {k for k in ex if ex[k] != pre[k]}
    assert diff == {"geometry", "protocol", "realizations"}, diff
    assert {k for k in ex["geometry"] if ex["geometry"][k] != pre["geometry"][k]} == {
        "fill_height"}
    assert {k for k in ex["protocol"] if ex["protocol"][k] != pre["protocol"][k]} == {
        "shear_displacement"}
