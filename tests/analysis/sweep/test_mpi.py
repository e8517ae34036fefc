"""A tiny DEM case under ``mpirun -np 2`` against the serial run of the same case.

The two runs are not the same trajectory: with two ranks each subdomain inserts its grains
with its own random stream and sums forces in another order, so the packings differ and only
statistical agreement is expected.  Tolerances: the stationary width within three combined
standard errors plus 20 % of the serial value (one realization of a 500-grain cell: the
zone's position and width wander from packing to packing by about that much); the packing
fraction in the zone within 0.02 (random packings of the same grains differ by ~0.01).
"""

from __future__ import annotations

import math

import pytest

from analysis.pipeline import analyze_run
from analysis.sweep.table import dem_observables
from dem_cases.case import Case
from dem_cases.runner import run_case

pytestmark = [pytest.mark.dem, pytest.mark.slow]


def test_two_ranks_give_the_serial_width_and_packing_fraction(swept, tmp_path):
    _, res, _ = swept
    serial = res.out / res.table.set_index("point").loc[1, "run_dir"]  # the preset itself
    case = Case.from_preset("tiny_spheres_straight")
    assert serial.name.endswith(case.hash())
    run = run_case(case, tmp_path / "np2", np=2, cache_dir=tmp_path / "cache")  # own settle
    assert run.state["liggghts"]["np"] == 2 and run.state["liggghts"]["mpirun"]
    analyze_run(run.run_dir)
    a, b = dem_observables(serial), dem_observables(run.run_dir)
    sigma = math.hypot(a["w_s_err [d]"], b["w_s_err [d]"])
    assert abs(a["w_s [d]"] - b["w_s [d]"]) <= 3 * sigma + 0.2 * a["w_s [d]"], (a, b)
    assert abs(a["phi_zone"] - b["phi_zone"]) <= 0.02, (a, b)
    assert b["core_s"] == pytest.approx(2 * b["wall_s"])
