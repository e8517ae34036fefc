"""`splitbottom bench regress`: its pure parts and its command line (the full benchmark runs
~45 tiny DEM runs: it is a benchmark, not a test; `--quick` is its smoke run)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from analysis.cli import main

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_regress.py"


def _load(name: str):
    """The benchmark script ``benchmarks/NAME.py`` as a module (registered under its name)."""
    spec = importlib.util.spec_from_file_location(name, BENCH.with_name(f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def bench():
    return _load("bench_regress")


def test_clopper_pearson(bench):
    assert bench.clopper_pearson(0, 10) == (0.0, pytest.approx(0.3085, abs=1e-4))
    lo, hi = bench.clopper_pearson(3, 10)
    # the interval's ends are where the binomial tail probabilities are 2.5 %
    assert stats.binom.sf(2, 10, lo) == pytest.approx(0.025, rel=1e-6)
    assert stats.binom.cdf(3, 10, hi) == pytest.approx(0.025, rel=1e-6)


def test_changes_are_valid_cases(bench):
    from analysis.regress import case_diff
    from dem_cases.case import Case

    base = Case.from_preset("tiny_spheres_straight")
    for label, change in bench.CHANGES.items():
        diff = case_diff(base, bench._changed(base, change))
        assert diff, label
        assert all(any(f"{sec}.{k}:" in d for d in diff)
                   for sec, fields in change.items() for k in fields), (label, diff)


def test_help(capsys):
    assert main(["bench", "regress", "--help"]) == 0
    assert "false" in capsys.readouterr().out.lower()


def test_a_directory_of_another_preset_is_refused_before_any_run(bench, tmp_path, capsys):
    # the first call records its baseline's identity; the refused one must not start a run
    (tmp_path / "bench.json").write_text('{"preset": "tiny_rods_straight", "n_baseline": 8}')
    with pytest.raises(SystemExit, match="tiny_rods_straight.*asked: 'tiny_spheres_straight'"):
        bench.main(["-o", str(tmp_path), "--preset", "tiny_spheres_straight"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.json"]
    assert "bench regress:" not in capsys.readouterr().out


@pytest.fixture(scope="module")
def power_bench():
    return _load("bench_regress_power")


def test_power_bench_changes_and_rows(power_bench):
    """``bench regress_power``'s changes are valid cases that change what they say, and a
    row states the key observables' detectable change, shift and power at that shift."""
    from analysis.regress import case_diff
    from analysis.regress.stats import Summary, compare, power, state_power
    from dem_cases.case import Case

    base = Case.from_preset("tiny_spheres_straight")
    for label, change in power_bench.CHANGES.items():
        diff = case_diff(base, power_bench._changed(base, change))
        assert bool(diff) == (label != "none"), (label, diff)
    b = {"c": {"w_s": Summary(2.0, 0.2, 4), "drive_force": Summary(-0.005, 5e-4, 4),
               "phi_bulk_sheared": Summary(0.6, 0.002, 4), "gamma_final": Summary(0.6, 0.04, 4)}}
    now = {"c": {"w_s": Summary(2.5, 0.2, 2), "drive_force": Summary(-0.005, 5e-4, 2),
                 "phi_bulk_sheared": Summary(0.6, 0.002, 2), "gamma_final": Summary(0.6, 0.04, 2)}}
    rows = state_power(compare(b, now, 0.01), 0.01)
    row = power_bench._row("x", 4, 2, rows, 0.01)
    assert row["tested"] == 4 and row["w_s shift"] == pytest.approx(0.25)
    assert row["w_s power@shift"] == pytest.approx(power(0.5, 0.2, 4, 2, 0.01, 4))
    w = next(r for r in rows if r.observable == "w_s")
    assert row["w_s detects"] == pytest.approx(w.detectable / 2.0)
    assert "gamma_final detects" not in row


def test_power_bench_help(capsys):
    assert main(["bench", "regress_power", "--help"]) == 0
    assert "power" in capsys.readouterr().out.lower()


def test_power_bench_false_alarms_keep_alpha_under_normal_scatter(power_bench):
    """The false-alarm rates of ``bench regress_power``: draws from a pool of unchanged
    realizations.  Normal scatter (pool of 300, so that the pool's own sample hardly matters):
    each observable's own p < alpha in a fraction alpha of 2000 draws, within 4 binomial
    errors (sqrt(0.05 * 0.95 / 2000) = 0.005); a bimodal observable (two equal modes 12 sigma
    apart, as w_s of tiny_spheres_straight) is far above alpha at M = N = 2: both baseline
    realizations in one mode and both check ones in the other, probability 1/8, gives
    t = 12 (p = 0.007)."""
    rng = np.random.default_rng(1)
    pool = [{"a": rng.normal(2.0, 0.2), "b": rng.normal(-0.005, 5e-4),
             "two": rng.normal(0.0, 0.1) + 1.2 * (i % 2)} for i in range(300)]
    per_obs, family = power_bench.false_alarms(pool, [2], [2], 0.05, 2000,
                                                  reference_pools=10)
    rate = {r["observable"]: r["p<alpha"] for r in per_obs}
    se = (0.05 * 0.95 / 2000) ** 0.5
    assert abs(rate["a"] - 0.05) < 4 * se and abs(rate["b"] - 0.05) < 4 * se, rate
    assert rate["two"] > 0.1, rate
    assert {k: v for k, v in family[0].items() if k in ("M", "N", "pool", "draws",
                                                         "independent_checks", "alpha")} == \
        {"M": 2, "N": 2, "pool": 300, "draws": 2000, "independent_checks": 75, "alpha": 0.05}
    assert family[0]["normal p<alpha median"] == pytest.approx(0.05, abs=4 * se)
    assert family[0]["normal p<alpha median"] <= family[0]["normal p<alpha p95"] < 0.07
    assert all(r["flagged (Holm)"] <= r["p<alpha"] for r in per_obs)
    assert power_bench.false_alarms(pool[:5], [4], [2], 0.05, 10) == ([], [])
    # the reference of a small pool: the draws share it, so the fraction scatters widely
    med, p95 = power_bench.normal_reference(12, 2, 2, 0.01, 400)
    assert med < 0.02 and p95 > 2 * med


@pytest.mark.dem
@pytest.mark.slow
def test_power_bench_pools_only_distinct_unchanged_realizations(power_bench, tiny_ensemble):
    """``--pool-runs``: the realizations of the unchanged preset under a runs root or an
    ensemble directory, each seed once, none of another case (real runs: the session's two
    tiny realizations, analysed here if they are not yet)."""
    from dem_cases.case import Case

    ens = tiny_ensemble.ensemble_dir
    base = Case.from_preset("tiny_spheres_straight")
    seen: set[str] = set()
    rows = power_bench.extra_unchanged([ens, ens.parent], base, seen, [0.1])
    assert len(rows) == 2 and len(seen) == 2  # the runs root finds the same two again
    assert all(np.isfinite(r["w_s"]) and "w(gamma=0.10)" in r for r in rows)
    first = Case.from_toml(tiny_ensemble.run_dirs[0] / "case.toml").hash()
    assert len(power_bench.extra_unchanged([ens], base, {first}, [])) == 1
    other = power_bench._changed(base, {"material": {"friction": 0.3}})
    assert power_bench.extra_unchanged([ens], other, set(), []) == []
