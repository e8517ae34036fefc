"""`bench dem --sections 4,5,6` (benchmarks/_dem_inputs.py): the log parsers, the overlap check
against a double loop, the failure criteria, and one real smoke run on the tiny preset."""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.cli import main
from tests.support import naive

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"

# the tail of a real LIGGGHTS 3.8.0 shear log (a demo realization), shortened
LOG = """\
Step Atoms ngrain kegrain vmax disp fdrive
       0     3510           3198  2.4e-08     0.13        0.0   -0.030
    1000     3510           3198  2.5e-08     0.12      0.001   -0.020
    2000     3510           3197  3.5e-08     0.14      0.002   -0.040
Loop time of 77.766 on 1 procs for 2000 steps with 3510 atoms, finish time Thu Dec 24 2026


Pair  time (%) = 67.2258 (86.4463)
Neigh time (%) = 0.62287 (0.800955)
Comm  time (%) = 1.57842 (2.0297)
Outpt time (%) = 1.8068 (2.32338)
Other time (%) = 6.53212 (8.39971)

Total # of neighbors = 25860
Neighbor list builds = 146
Dangerous builds = 2
dump            final flow custom 1 final.txt id x y z radius
Loop time of 0.01 on 1 procs for 0 steps with 3510 atoms, finish time Thu Dec 24 2026
"""


@pytest.fixture(scope="module")
def di():
    sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location("_dem_inputs", BENCH / "_dem_inputs.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["_dem_inputs"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_timing_block_of_the_last_run_with_steps(di, tmp_path):
    log = tmp_path / "log"
    log.write_text(LOG)
    t = di.parse_timing(log)
    assert (t["loop_s"], t["steps"], t["atoms"]) == (77.766, 2000, 3510)
    assert (t["pair_s"], t["neigh_s"], t["comm_s"], t["outpt_s"], t["other_s"]) == (
        67.2258, 0.62287, 1.57842, 1.8068, 6.53212)
    assert (t["neigh_builds"], t["dangerous_builds"]) == (146, 2)
    log.write_text("Loop time of 0.01 on 1 procs for 0 steps with 3 atoms\n")
    with pytest.raises(RuntimeError, match="no 'Loop time'"):
        di.parse_timing(log)


def test_thermo_lost_grains_and_mean_force(di, tmp_path):
    log = tmp_path / "log"
    log.write_text(LOG)
    th = di.parse_thermo(log)
    assert th["grains_lost"] == 1
    assert th["ke_max_J"] == 3.5e-08 and th["vmax_max"] == 0.14
    assert th["fdrive_mean_N"] == pytest.approx(-0.03)  # the rows after the first


def test_overlaps_match_a_double_loop_across_the_periodic_boundary(di, tmp_path):
    rng = np.random.default_rng(7)
    length, n = 0.01, 300
    xyz = np.column_stack([rng.uniform(-0.005, 0.005, n), rng.uniform(-0.01, 0.01, n),
                           rng.uniform(0.0, 0.006, n)])
    r = rng.uniform(0.0009, 0.0011, n)
    # two spheres overlapping only through the periodic boundary along x
    xyz[0], xyz[1], r[0], r[1] = (-0.0049, 0.0, 0.003), (0.0049, 0.0, 0.003), 0.001, 0.001
    frame = tmp_path / "final.txt"
    rows = "\n".join(f"{i + 1} {x:.9g} {y:.9g} {z:.9g} {ri:.9g}" for i, ((x, y, z), ri)
                     in enumerate(zip(xyz, r, strict=True)))
    frame.write_text(f"ITEM: TIMESTEP\n0\nITEM: ATOMS id x y z radius\n{rows}\n")
    ref = np.array(naive.grain_overlaps(xyz.tolist(), r.tolist(), length)) / 0.002
    got = di.overlaps(frame, length, 0.002)
    assert got["contacts"] == ref.size > 0
    assert got["overlap_max_d"] == pytest.approx(ref.max(), rel=1e-6)
    assert got["overlap_p999_d"] == pytest.approx(np.quantile(ref, 0.999), rel=1e-6)
    assert ref.max() >= (0.002 - 0.0002) / 0.002 - 1e-6  # the pair across the boundary


def test_each_failure_criterion(di):
    ref = {"grains_lost": 0, "ke_max_J": 1e-8, "overlap_max_d": 0.01, "fdrive_mean_N": -0.03}
    assert di.failures(dict(ref), ref) == []
    cases = {"grains lost": {"grains_lost": 3}, "KE per grain": {"ke_max_J": 2e-7},
             "largest overlap": {"overlap_max_d": 0.016}, "drive force": {"fdrive_mean_N": -0.04}}
    for word, change in cases.items():
        out = di.failures({**ref, **change}, ref)
        assert len(out) == 1 and word in out[0], (word, out)
    assert di.failures({**ref, "overlap_max_d": 0.014, "fdrive_mean_N": -0.037}, ref) == []
    assert "LIGGGHTS stopped" in di.failures({"error": "ERROR: x"}, ref)[0]


def test_a_variant_edit_that_matches_nothing_is_an_error(di):
    assert di._edit("neighbor 0.001 bin\n", [(r"^neighbor\s+\S+ bin$", "neighbor 2 bin")]) == \
        "neighbor 2 bin\n"
    with pytest.raises(RuntimeError, match="matches no line"):
        di._edit("neighbor 0.001 bin\n", [(r"^thermo\s+\d+$", "thermo 5")])


def test_the_timestep_refusal_is_lifted_only_inside_the_study(di):
    from dem_cases.case import Case, CaseError

    d = Case.from_preset("tiny_spheres_straight").to_dict()
    d["protocol"]["dt"] = 3 * Case.from_dict(d).timestep_limit
    with di.timestep_limit_lifted():
        assert Case.from_dict(d).timestep == d["protocol"]["dt"]
    with pytest.raises(CaseError, match="stable limit"):
        Case.from_dict(d)


@pytest.mark.slow
@pytest.mark.dem
@pytest.mark.usefixtures("bench_results")
def test_sections_4_and_5_run_on_the_tiny_preset(capsys, liggghts_bin, bench_results):
    assert main(["bench", "dem", "--sections", "4,5", "--inputs-preset",
                 "tiny_spheres_straight", "--state-d", "0.2", "--segment-d", "0.2",
                 "--factors", "1,2"]) == 0
    out = capsys.readouterr().out
    from dem_cases.render import NEIGHBOR_SKIN_D

    assert f"as rendered (skin {NEIGHBOR_SKIN_D:g} d" in out and "previous: skin 0.5 d" in out
    assert "skin 0.25 d" in out  # the measured, not adopted, skin is still measured
    assert re.search(r"communicate vel no\s+refused by LIGGGHTS: .*ghost atoms store velocity",
                     out)
    assert "as rendered against the previous inputs:" in out
    (path,) = bench_results.glob("dem_inputs-*.json")
    fig = json.loads(path.read_text())["figures"]
    rows = fig["inputs"]["variants"]
    assert rows[0]["steps"] > 0 and rows[0]["pair_per_1000_steps_s"] > 0
    assert [r["factor"] for r in fig["timestep_margin"]["rows"]] == [1.0, 2.0]
    assert fig["timestep_margin"]["rows"][0]["failures"] == []
