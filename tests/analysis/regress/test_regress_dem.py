"""The project's preset against its recorded baseline, with the real LIGGGHTS: the shared
two-realization ensemble of ``tiny_spheres_straight`` passes at the default family-wise rate
0.01, one fresh realization with the grain friction 0.5 -> 0.1 is flagged at 0.05 — through
the library and through the pytest plugin, in the statistical mode (the runs are given, so
their seeds are not the baseline's).  The baseline has an ``exact.toml``: an unchanged check
of one realization reruns the baseline's first seed and is bit-for-bit equal where the
provenance (binary, ranks, platform) is the recording machine's, and falls back to the
statistical mode naming the field that differs elsewhere.

One realization of friction 0.3 is not enough (measured: the largest shift, of the sheared
bulk packing fraction, is 3 errors, Holm p = 0.74; see ``splitbottom bench regress`` for the
realizations it takes); friction 0.1 moves the sheared bulk packing fraction by about 11
errors and w at the largest strain by about 12 (Holm p = 0.003 and 0.002 for the seed used
here), so the test keeps a margin of a factor 2 in the shift at alpha 0.05.

Costs two extra tiny runs (~12 s of CPU each); the two passing realizations are the session's
``tiny_ensemble``.  The baseline is ``tests/data/baselines`` (its README says how to record
it again).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.regress import check, load_baseline

pytestmark = pytest.mark.dem
pytest_plugins = ["pytester"]

BASELINES = Path(__file__).resolve().parents[2] / "data" / "baselines"
CASE = "tiny_spheres_straight"


@pytest.fixture(scope="module")
def friction_run(liggghts_bin, tmp_path_factory):
    """One realization of the preset with friction 0.5 -> 0.1, with the first fresh seed of
    a check of the baseline (what ``regress check --case`` would run)."""
    from analysis.regress.workflow import check_seed
    from dem_cases.case import Case
    from dem_cases.runner import run_case

    cb = load_baseline(BASELINES).cases[CASE]
    d = Case.from_preset(CASE).to_dict()
    d["material"] = dict(d["material"]) | {"friction": 0.1}
    case = Case.from_dict(d | {"seed": check_seed(cb.case.seed, cb.n)})
    root = tmp_path_factory.mktemp("regress_friction")
    run_case(case, root / "run", binary=liggghts_bin, cache_dir=root / ".cache")
    return root / "run"


def test_the_baseline_is_readable_and_of_this_preset():
    from dem_cases.case import Case

    cb = load_baseline(BASELINES).cases[CASE]
    assert cb.n >= 5 and 1001 not in cb.seeds
    assert cb.provenance["liggghts"].startswith("LIGGGHTS-PUBLIC")
    from analysis.regress import case_diff

    assert case_diff(cb.case, Case.from_preset(CASE)) == [], \
        "the preset changed since the baseline was recorded: record it again " \
        "(tests/data/baselines/README.md)"


@pytest.mark.slow
def test_tiny_preset_passes_against_its_baseline(tiny_ensemble):
    res = check(BASELINES, runs=[str(tiny_ensemble.ensemble_dir)])
    assert res.passed, "\n".join(res.notes() + res.table_lines())
    tested = {r.observable for r in res.rows if r.verdict != "untested"}
    assert {"n_grains", "lost_grains", "ke_settled", "ke_sheared", "drive_force",
            "phi_bulk_settled", "phi_bulk_sheared", "w_s", "y0_s", "gamma_final"} <= tested
    assert sum(o.startswith(("w(gamma=", "y0(gamma=")) for o in tested) == 6
    assert sum(o.startswith("phi(z=") for o in tested) >= 8
    assert res.cases[CASE].changed == [] and res.cases[CASE].seeds[0] == 1001
    assert all(r.now.n == 2 for r in res.rows if r.verdict != "untested")
    assert res.cases[CASE].mode == "statistical" and "runs were given" in res.cases[CASE].why


@pytest.mark.slow
def test_an_unchanged_check_of_the_baseline_is_exact_here(liggghts_bin, tmp_path):
    """Exact mode where the provenance matches (one seed rerun: every dump and observable
    equal), else the statistical fallback with one fresh realization, saying why."""
    from analysis.regress.exact import provenance_diff, provenance_now

    cb = load_baseline(BASELINES).cases[CASE]
    assert cb.exact is not None and len(cb.exact.realizations) == cb.n
    diff = provenance_diff(cb.exact.provenance, provenance_now(liggghts_bin))
    res = check(BASELINES, 1, runs_root=tmp_path / "runs", binary=liggghts_bin,
                cache_dir=tmp_path / ".cache")
    cc = res.cases[CASE]
    if diff:  # another machine or binary: the statistical mode, and the check says why
        assert cc.mode == "statistical" and diff[0] in cc.why, (diff, cc.why)
        assert res.exact_rows == [] and res.rows
        return
    assert cc.mode == "exact" and cc.seeds == cb.seeds[:1]
    assert res.passed, "\n".join(res.notes() + res.table_lines())
    assert cc.input_differs == [] and cc.changed == []
    assert all(r.verdict == "identical" for r in res.exact_rows)
    assert res.exact_rows[0].note == "18 files identical"


@pytest.mark.slow
def test_a_friction_change_is_flagged(friction_run, tmp_path):
    res = check(BASELINES, runs=[str(friction_run)], alpha=0.05)
    assert not res.passed, "\n".join(res.table_lines())
    assert "phi_bulk_sheared" in {r.observable for r in res.regressions}
    assert res.cases[CASE].changed == ["material.friction: 0.5 -> 0.1"]
    assert "material.friction: 0.5 -> 0.1" in "\n".join(res.notes())
    junit = (res.write_junit(tmp_path / "j.xml")).read_text()
    assert "<failure" in junit


@pytest.mark.slow
def test_pytest_plugin_items(pytester, tiny_ensemble, friction_run):
    ok = pytester.runpytest_inprocess("--splitbottom-baselines", str(BASELINES),
                                      "--splitbottom-runs", str(tiny_ensemble.ensemble_dir),
                                      "-p", "no:cacheprovider")
    ok.assert_outcomes(passed=1)
    bad = pytester.runpytest_inprocess("--splitbottom-baselines", str(BASELINES),
                                       "--splitbottom-runs", str(friction_run),
                                       "--splitbottom-alpha", "0.05",
                                       "-p", "no:cacheprovider", "-m", "splitbottom_regress")
    bad.assert_outcomes(failed=1)
    out = bad.stdout.str()
    assert f"regress.toml::{CASE}" in out
    assert "FAILED: " in out and "REGRESSION" in out and "material.friction: 0.5 -> 0.1" in out
