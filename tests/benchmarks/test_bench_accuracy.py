"""`splitbottom bench accuracy`: the pure parts (Pareto front, curve error) and a `--quick`
smoke run on the tiny preset with real LIGGGHTS, run twice (the second run recomputes
nothing)."""

from __future__ import annotations

import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.cli import main

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_accuracy.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_accuracy", BENCH)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_accuracy"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_pareto_front_against_brute_force(bench):
    rng = np.random.default_rng(3)
    cost, err = rng.uniform(1, 10, 40), rng.uniform(0.01, 1, 40)
    err[5] = np.nan
    front = bench.pareto_front(cost, err)
    for i in range(40):  # naive: i is on the front iff nobody is at least as good in both
        dominated = any(j != i and np.isfinite(err[j]) and cost[j] <= cost[i]
                        and err[j] <= err[i] for j in range(40))
        assert front[i] == (np.isfinite(err[i]) and not dominated), i
    assert front.any()


def test_curve_error_is_the_rms_difference_over_the_common_range(bench):
    g = np.linspace(0.0, 2.0, 41)
    ref = {"gamma": g, "w": 3.0 + 0 * g, "w_s": 3.0}
    cur = {"gamma": g[:30], "w": 3.3 + 0 * g[:30], "w_s": 3.3}
    assert bench.curve_error(cur, ref) == pytest.approx(0.1)
    assert bench.curve_error(ref, ref) == 0.0


@pytest.mark.slow
@pytest.mark.dem
@pytest.mark.usefixtures("bench_results")
def test_quick_study_runs_and_resumes(tmp_path, capsys, liggghts_bin, bench):
    out = tmp_path / "acc"
    assert main(["bench", "accuracy", "--quick", "-o", str(out), "--workers", "2"]) == 0
    df = pd.read_csv(out / "accuracy.csv")
    assert set(df["axis"]) == {"realizations", "speed", "youngs_modulus", "dt_fraction",
                               "length_d"}
    assert sorted(df.loc[df["axis"] == "realizations", "N"]) == [1, 2]
    refs = df[df["reference"].fillna(False).astype(bool)]
    assert len(refs) == 4 and np.allclose(refs["err_ws"], 0) and np.allclose(
        refs["err_curve"], 0)
    assert (df["cpu_s"] > 0).all() and df["pareto"].any()
    assert (out / "pareto.png").stat().st_size > 0
    runs = sorted((out / "points").glob("*/run.json"))
    stamps = [p.stat().st_mtime_ns for p in runs]
    t0 = time.perf_counter()
    assert main(["bench", "accuracy", "--quick", "-o", str(out), "--sequential"]) == 0
    assert [p.stat().st_mtime_ns for p in runs] == stamps  # nothing rerun
    assert time.perf_counter() - t0 < 60
    assert "accuracy study: 5 points, 6 realizations" in capsys.readouterr().out
    # a study stopped part way: the unfinished point is left out, the others tabulated
    speed2 = next(p for p in bench.study_points(bench.QUICK) if p.label == "speed=2")
    meta_path = bench._realization_dirs(speed2, out)[0] / "run.json"
    meta = json.loads(meta_path.read_text())
    meta_path.write_text(json.dumps(meta | {"status": "running"}))
    assert main(["bench", "accuracy", "--quick", "-o", str(out), "--analyse-only"]) == 0
    assert "not finished, left out of the table: speed=2" in capsys.readouterr().out
    part = pd.read_csv(out / "accuracy.csv")
    assert sorted(part.loc[part["axis"] == "speed", "value"]) == [1.0]
    assert len(part) == len(df) - 1


def test_a_study_directory_refuses_another_study(bench, tmp_path):
    bench._claim_study(tmp_path, bench.QUICK)
    bench._claim_study(tmp_path, bench.QUICK)  # the same study resumes
    other = "holds another benchmark.*preset 'tiny_spheres_straight' .asked: 'calib_glass_beads"
    with pytest.raises(SystemExit, match=other):
        bench._claim_study(tmp_path, bench.FULL)


def test_more_realizations_of_a_point_extend_its_own(bench, tmp_path):
    """``--more AXIS=VALUE:N``: the point's first realizations are the study's own run
    directories (nothing of the study is run again), and bad options are refused by name."""
    spec = bench.QUICK
    points = bench.study_points(spec)
    base_e = points[0].case.to_dict()["material"]["youngs_modulus"]
    value = next(v for v in spec["youngs_modulus"] if not np.isclose(v, base_e))
    (extra,) = bench.more_points(points, bench.parse_more([f"youngs_modulus={value:g}:3"],
                                                         spec))
    (study_point,) = [p for p in points if p.axis == "youngs_modulus" and p.value == value]
    more_dirs = bench._realization_dirs(extra, tmp_path)
    assert extra.n == 3 and len(more_dirs) == 3
    assert more_dirs[:study_point.n] == bench._realization_dirs(study_point, tmp_path)
    for bad, msg in (("youngs_modulus=1e8", "AXIS=VALUE:N"), ("friction=0.3:4", "axis must"),
                     ("youngs_modulus=3e9:4", "not a value"),
                     (f"youngs_modulus={value:g}:1", "must exceed")):
        with pytest.raises(SystemExit, match=msg):
            bench.parse_more([bad], spec)
    assert any(np.isclose(base_e, v) for v in spec["youngs_modulus"])
    with pytest.raises(SystemExit, match="base value"):
        bench.more_points(points, bench.parse_more([f"youngs_modulus={base_e:g}:4"], spec))
