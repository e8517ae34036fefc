"""A tiny DEM case under ``mpirun -np 2`` against the serial run of the same case.

The settle stage runs on one rank whatever ``np`` (``dem_cases.render.SETTLE_NP``), so both
runs shear the same packing (the first frame is the same file, byte for byte); on two ranks
the forces are summed in another order and the trajectories part, so only statistical
agreement is expected.  Tolerance: three combined standard errors, for the stationary width
(the error of each run: the scatter of the fitted surface widths over the stationary window)
and for the packing fraction in the zone centre (the scatter of its frames over the same
window).  Consecutive frames are correlated, so these errors are if anything too small and
the test too strict, not too lax.  Measured on this machine (skin 0.25 d): serial w_s = 1.71
± 0.34 d, φ = 0.620 ± 0.007; two ranks w_s = 1.78 ± 0.35 d, φ = 0.639 ± 0.022.  Before the
settle ran on one rank, each rank inserted its own grains and ``fix insert/pack`` leaves no
grain centre within a radius of the sub-domain face at y = 0, the zone centre: φ came out
0.547 on two ranks (docs/benchmarks.rst, "Two MPI ranks").
"""

from __future__ import annotations

import math

import pytest

from analysis.pipelines.analyze import analyze_run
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
    first = "dumps/shear_grains.0.txt"  # the settled packing: the serial one
    assert (run.run_dir / first).read_bytes() == (serial / first).read_bytes()
    analyze_run(run.run_dir)
    a, b = dem_observables(serial), dem_observables(run.run_dir)
    sigma_w = math.hypot(a["w_s_err [d]"], b["w_s_err [d]"])
    assert abs(a["w_s [d]"] - b["w_s [d]"]) <= 3 * sigma_w, (a, b)
    sigma_phi = math.hypot(a["phi_zone_err"], b["phi_zone_err"])
    assert abs(a["phi_zone"] - b["phi_zone"]) <= 3 * sigma_phi, (a, b)
    assert 0.5 < b["phi_zone"] < 0.7
    assert b["core_s"] == pytest.approx(2 * b["wall_s"])
