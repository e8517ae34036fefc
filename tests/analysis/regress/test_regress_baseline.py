"""Baseline files (write, read back, refuse malformed ones naming file and field), case keys
and diffs, the check's table and JUnit XML, and the CLI's refusals before any run."""

from __future__ import annotations

import math
from xml.etree import ElementTree as ET

import pytest

from analysis.cli import main
from analysis.regress.baseline import (
    CaseBaseline,
    RegressError,
    case_diff,
    case_key,
    load_baseline,
    write_case_baseline,
    write_index,
)
from analysis.regress.stats import Summary, compare
from analysis.regress.workflow import CaseCheck, CheckResult, check_seed
from dem_cases.case import Case

pytest_plugins = ["pytester"]

OBS = {"n_grains": Summary(481.0, 0.0, 4), "w_s": Summary(2.3, 0.3, 4),
       "w(gamma=0.10)": Summary(2.5, 0.1, 4), "drive_force": Summary(math.nan, math.nan, 0),
       "phi(z=0.25d)": Summary(0.58, 0.01, 4)}


def _case(**material) -> Case:
    case = Case.from_preset("tiny_spheres_straight")
    d = case.to_dict()
    d["material"] = dict(d["material"]) | material
    return Case.from_dict(d)


def write_baseline(out, case=None):
    case = case or _case()
    cb = CaseBaseline(name=case.name, source="preset:tiny_spheres_straight", case=case,
                      case_hash=case.hash(), key=case_key(case), seeds=[1, 2, 3, 4],
                      gamma_points=[0.1], observables=OBS,
                      units={"n_grains": "1", "w_s": "d", "w(gamma=0.10)": "d",
                             "drive_force": "N", "phi(z=0.25d)": "1"},
                      provenance={"liggghts": "LIGGGHTS-PUBLIC 3.8.0"})
    rows = [{"index": i, "seed": s, "w_s": 2.3} for i, s in enumerate(cb.seeds)]
    write_case_baseline(out, cb, rows)
    write_index(out, [case.name], {"version": "test"})
    return out


def test_round_trip(tmp_path):
    base = load_baseline(write_baseline(tmp_path / "b"))
    cb = base.cases["tiny_spheres_straight"]
    assert cb.observables["w_s"] == OBS["w_s"]
    assert cb.observables["drive_force"].n == 0  # not measured: no mean/std in the file
    assert cb.units["w(gamma=0.10)"] == "d"
    assert cb.seeds == [1, 2, 3, 4] and cb.gamma_points == [0.1]
    assert cb.case.hash() == _case().hash()
    prof = (tmp_path / "b" / "tiny_spheres_straight" / "phi_z.csv").read_text().splitlines()
    assert prof[0] == "z [d],phi mean [1],phi std [1],n" and prof[1].startswith("0.25,0.58,")


def test_missing_index(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(RegressError, match=r"regress\.toml: missing"):
        load_baseline(tmp_path / "b")
    with pytest.raises(RegressError, match="no such baseline directory"):
        load_baseline(tmp_path / "nothing")


def test_malformed_toml_names_the_file(tmp_path):
    b = write_baseline(tmp_path / "b")
    f = b / "tiny_spheres_straight" / "baseline.toml"
    f.write_text(f.read_text() + "\n[broken\n")
    with pytest.raises(RegressError, match=r"tiny_spheres_straight/baseline\.toml: not valid "
                       r"TOML"):
        load_baseline(b)


@pytest.mark.parametrize(("old", "new", "field"), [
    ("seeds = [", "seedz = [", "ensemble.seeds"),
    ('name = "tiny_spheres_straight"', "name = 3", "case.name"),
    ("mean = 2.3\n", 'mean = "x"\n', 'observables."w_s".mean'),
    ("schema = 1", "schema = 7", "schema"),
])
def test_bad_field_names_file_and_field(tmp_path, old, new, field):
    _assert_edit_names_file_and_field(write_baseline(tmp_path / "b"), "baseline.toml", old, new,
                                      field)


def test_case_key_and_diff():
    a, b = _case(), _case(friction=0.3)
    reseeded = Case.from_dict(a.to_dict() | {"seed": 77})
    assert case_key(a) == case_key(reseeded) and a.hash() != reseeded.hash()
    assert case_key(a) != case_key(b)
    assert case_diff(a, b) == ["material.friction: 0.5 -> 0.3"]
    assert case_diff(a, reseeded) == []
    stiff = _case(youngs_modulus=2e7)
    assert any(line.startswith("timestep (derived)") for line in case_diff(a, stiff))


def test_check_seeds_are_fresh():
    from dem_cases.ensemble import realization_seed

    base = {realization_seed(1001, i) for i in range(8)}
    checks = {check_seed(1001, 8, k) for k in range(20)}
    assert not base & checks and len(checks) == 20


def _result(tmp_path, now):
    base = load_baseline(write_baseline(tmp_path / "b"))
    rows = compare({n: cb.observables for n, cb in base.cases.items()},
                   {"tiny_spheres_straight": now}, 0.01, base.cases["tiny_spheres_straight"].units)
    changed = _case(friction=0.3)
    cc = CaseCheck("tiny_spheres_straight", changed, "given", [9, 10], [],
                   changed=case_diff(base.cases["tiny_spheres_straight"].case, changed),
                   liggghts="LIGGGHTS-PUBLIC 3.9.0")
    return CheckResult(base, 0.01, rows, {"tiny_spheres_straight": cc})


def test_table_notes_and_junit(tmp_path):
    now = {"n_grains": Summary(481.0, 0.0, 3), "w_s": Summary(4.0, 0.3, 3),
           "w(gamma=0.10)": Summary(2.45, 0.1, 3), "drive_force": Summary(-0.005, 1e-4, 3)}
    res = _result(tmp_path, now)
    assert not res.passed
    assert [r.observable for r in res.regressions] == ["w_s"]
    table = res.table_lines()
    assert table[0].split() == ["case", "observable", "unit", "baseline", "now", "diff/err", "p",
                                "p_holm", "detects@80%", "power@key", "verdict"]
    assert len(res.table_lines(only_moved=True)) == 2
    notes = "\n".join(res.notes())
    assert "material.friction: 0.5 -> 0.3" in notes
    assert "LIGGGHTS LIGGGHTS-PUBLIC 3.8.0 (baseline) -> LIGGGHTS-PUBLIC 3.9.0 (now)" in notes
    assert "drive_force (not measured in the baseline)" in notes
    assert "phi(z=0.25d) (not measured in the check)" in notes
    assert res.summary_line().startswith("FAILED: 1 observable(s) moved (3 observables tested "
                                         "statistically")
    suite = ET.parse(res.write_junit(tmp_path / "junit.xml")).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("skipped")) == ("5", "1", "2")
    failed = [tc.get("name") for tc in suite.iter("testcase") if tc.find("failure") is not None]
    assert failed == ["w_s"]


def test_cli_refuses_before_running(tmp_path, capsys):
    """Usage and input errors exit 2 (a failed check exits 1), naming the command's flags."""
    assert main(["regress", "check", str(tmp_path / "none")]) == 2
    assert "no such baseline directory" in capsys.readouterr().err
    assert main(["regress", "record", "no_such_preset", "-o", str(tmp_path / "o"),
                 "--sequential"]) == 2
    assert "neither a case file nor a preset" in capsys.readouterr().err
    assert main(["regress", "record", "tiny_spheres_straight", "-o", str(tmp_path / "o"),
                 "--realizations", "1", "--sequential"]) == 2
    err = capsys.readouterr().err
    assert "--realizations: a baseline needs at least 2" in err and "n_realizations" not in err
    b = write_baseline(tmp_path / "b")
    assert main(["regress", "check", str(b), "--alpha", "2", "--sequential"]) == 2
    assert "--alpha" in capsys.readouterr().err
    assert main(["regress", "check", str(b), "--runs", str(tmp_path), "--sequential"]) == 2
    assert "neither a run directory" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_cli_check_refuses_bad_options_with_2(tmp_path, capsys):
    b = write_baseline(tmp_path / "b")
    assert main(["regress", "check", str(b), "--alpha", "2", "--sequential"]) == 2
    assert "--alpha: expected a family-wise" in capsys.readouterr().err
    assert main(["regress", "check", str(b), "--realizations", "0", "--sequential"]) == 2
    assert "--realizations: expected an integer >= 1" in capsys.readouterr().err
    assert main(["regress", "check", str(b), "--require-power", "1.5", "--sequential"]) == 2
    assert "--require-power: expected a power in (0, 1)" in capsys.readouterr().err
    assert main(["regress", "check", str(b), "--runs", str(tmp_path), "--sequential"]) == 2
    assert "--runs: " in (err := capsys.readouterr().err) and "neither a run directory" in err
    assert main(["regress", "check", str(b), "--json", str(tmp_path), "--sequential"]) == 2
    assert "--json: " in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # argparse's own usage errors: 2 as well
        main(["regress", "check", str(b), "--no-such-option"])
    assert exc.value.code == 2


def test_library_errors_name_parameters(tmp_path):
    from analysis.regress import check, check_junit_path, record

    b = write_baseline(tmp_path / "b")
    for kwargs, param in (({"alpha": 2.0}, "alpha"), ({"n_realizations": 0}, "n_realizations"),
                          ({"require_power": 0.0}, "require_power")):
        with pytest.raises(RegressError) as exc:
            check(b, **kwargs)
        assert exc.value.param == param and str(exc.value).startswith(f"{param}: ")
        assert "--" not in str(exc.value)
    with pytest.raises(RegressError, match=r"^n_realizations: a baseline needs at least 2"):
        record(["tiny_spheres_straight"], tmp_path / "o", 1)
    with pytest.raises(RegressError, match=r"^junit: .*is a directory"):
        check_junit_path(tmp_path)


def test_record_and_check_default_to_the_same_count():
    import inspect

    from analysis.cli.commands import regress as cmd
    from analysis.regress import DEFAULT_REALIZATIONS, check, record
    from analysis.regress.pytest_plugin import pytest_addoption  # noqa: F401

    assert cmd.DEFAULT_REALIZATIONS == DEFAULT_REALIZATIONS
    for f in (check, record):
        assert inspect.signature(f).parameters["n_realizations"].default == DEFAULT_REALIZATIONS
    src = inspect.getsource(pytest_addoption)  # the plugin takes the one constant
    assert '"--splitbottom-realizations", type=int, default=DEFAULT_REALIZATIONS' in src
    from analysis.regress import pytest_plugin

    assert pytest_plugin.DEFAULT_REALIZATIONS == DEFAULT_REALIZATIONS


def test_plugin_reports_a_broken_baseline_at_collection(pytester, tmp_path):
    b = write_baseline(tmp_path / "b")
    f = b / "tiny_spheres_straight" / "baseline.toml"
    f.write_text(f.read_text().replace("seeds = [", "seedz = [", 1))
    res = pytester.runpytest_inprocess("--splitbottom-baselines", str(b), "-p",
                                       "no:cacheprovider")
    assert res.ret != 0
    out = res.stdout.str()
    assert "baseline.toml: field 'ensemble.seeds' is missing" in out


def test_plugin_collects_one_item_per_case(pytester, tmp_path):
    b = write_baseline(tmp_path / "b")
    res = pytester.runpytest_inprocess("--splitbottom-baselines", str(b), "--collect-only",
                                       "-q", "-p", "no:cacheprovider")
    assert "regress.toml::tiny_spheres_straight" in res.stdout.str()


def test_underpowered_key_observables_warn_or_fail(tmp_path):
    """A key observable below the power level is a warning; with ``require_power`` the
    check fails (refused result), in the table's warnings, the JSON and the JUnit XML."""
    import json

    from analysis.regress.stats import POWER_LEVEL, state_power

    base = load_baseline(write_baseline(tmp_path / "b"))
    cb = base.cases["tiny_spheres_straight"]
    now = {"tiny_spheres_straight": {k: Summary(s.mean, s.std, 1) for k, s in
                                     cb.observables.items() if s.n}}
    rows = state_power(compare({cb.name: cb.observables}, now, 0.01, cb.units), 0.01)
    cc = CaseCheck(cb.name, cb.case, "given", [9], [], why="runs were given")
    warn = CheckResult(base, 0.01, rows, {cb.name: cc})
    w_s = next(r for r in rows if r.observable == "w_s")
    assert w_s.key_power < POWER_LEVEL
    assert warn.passed and any(line.startswith("warning: tiny_spheres_straight:w_s: power")
                               for line in warn.power_warnings())
    strict = CheckResult(base, 0.01, rows, {cb.name: cc}, require_power=0.5)
    assert not strict.passed and strict.refused
    assert "below the required power 0.5" in strict.summary_line()
    doc = strict.to_json()
    assert doc["passed"] is False and doc["power_warnings"][0].startswith("error: ")
    row = next(r for r in doc["rows"] if r["observable"] == "w_s")
    assert row["detectable"] == pytest.approx(w_s.detectable) and row["key_power"] < 0.5
    json.loads(json.dumps(doc, allow_nan=False))  # strict JSON: no NaN
    suite = ET.parse(strict.write_junit(tmp_path / "j.xml")).getroot().find("testsuite")
    tc = next(t for t in suite.iter("testcase") if t.get("name") == "w_s")
    props = {p.get("name"): p.get("value") for p in tc.find("properties")}
    assert float(props["detectable_change"]) == pytest.approx(w_s.detectable, rel=1e-3)
    assert float(props["key_power"]) == pytest.approx(w_s.key_power, rel=1e-3)


PROV = {"liggghts_binary": "/usr/bin/liggghts", "liggghts_sha256": "a" * 64, "np": 1,
        "platform": "Linux-x", "machine": "x86_64", "liggghts_version": "LIGGGHTS-PUBLIC 3.8.0"}


def _exact_baseline(tmp_path, **prov):
    from analysis.regress.exact import EXACT_FILE, ExactCase, write_exact

    b = write_baseline(tmp_path / "b")
    recs = [{"index": i, "seed": s, "input_sha256": "b" * 64, "resumes": 0,
             "values": {"w_s": 2.3 + i, "drive_force": math.nan}, "dumps": {"f.txt": "c" * 64}}
            for i, s in enumerate([1, 2, 3, 4])]
    write_exact(b / "tiny_spheres_straight" / EXACT_FILE, ExactCase(PROV | prov, recs))
    return b


def test_exact_file_round_trips_every_bit(tmp_path):
    b = _exact_baseline(tmp_path)
    ex = load_baseline(b).cases["tiny_spheres_straight"].exact
    assert ex.realizations[1]["values"]["w_s"] == 2.3 + 1  # repr in TOML: the same float
    assert math.isnan(ex.realizations[0]["values"]["drive_force"])
    assert load_baseline(write_baseline(tmp_path / "old")).cases[
        "tiny_spheres_straight"].exact is None  # recorded before exact mode


def _assert_edit_names_file_and_field(b, name: str, old: str, new: str, field: str) -> None:
    """Edit ``old`` -> ``new`` in the case's ``name`` file of baseline ``b``: loading it raises
    an error naming the file and the field."""
    f = b / "tiny_spheres_straight" / name
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(RegressError) as exc:
        load_baseline(b)
    assert name in str(exc.value) and field in str(exc.value)


@pytest.mark.parametrize(("old", "new", "field"), [
    ("schema = 1", "schema = 9", "schema"), ("seed = 1\n", 'seed = "x"\n', "realizations[0].seed"),
    ('np = 1', 'nq = 1', "provenance")])
def test_a_malformed_exact_file_names_file_and_field(tmp_path, old, new, field):
    _assert_edit_names_file_and_field(_exact_baseline(tmp_path), "exact.toml", old, new, field)


def test_the_mode_and_why(tmp_path):
    from analysis.regress.workflow import choose_mode

    cb = load_baseline(_exact_baseline(tmp_path)).cases["tiny_spheres_straight"]
    assert choose_mode(cb, False, False, PROV) == ("exact", "")
    mode, why = choose_mode(cb, False, False, PROV | {"np": 2, "liggghts_sha256": "d" * 64})
    assert mode == "statistical" and "provenance differs" in why
    assert f"liggghts_sha256: {'a' * 64!r} -> {'d' * 64!r}" in why and "np: 1 -> 2" in why
    assert choose_mode(cb, False, True, PROV)[1] == "asked for: statistical mode forced"
    assert "runs were given" in choose_mode(cb, True, False, PROV)[1]
    old = load_baseline(write_baseline(tmp_path / "old")).cases["tiny_spheres_straight"]
    assert "recorded before exact mode" in choose_mode(old, False, False, PROV)[1]


def test_compare_exact_is_bitwise():
    from analysis.regress.exact import compare_exact

    rec = [{"values": {"a": 1.0, "b": math.nan, "c": 0.1 + 0.2}, "dumps": {"x": "1", "y": "2"}}]
    same = compare_exact("k", rec, rec, {"a": "d"})
    assert [r.verdict for r in same] == ["identical"] * 4 and same[0].note == "2 files identical"
    now = [{"values": {"a": 1.0, "b": math.nan, "c": 0.3}, "dumps": {"x": "1", "y": "3"}}]
    rows = {r.observable: r for r in compare_exact("k", rec, now, {})}
    assert rows["c"].verdict == "DIFFERS"  # 0.1 + 0.2 != 0.3: one bit is a difference
    assert rows["b"].verdict == "identical"  # not measured on either side: the same
    assert rows["dumps (SHA-256)"].verdict == "DIFFERS"
    assert rows["dumps (SHA-256)"].note == "1 of 2 files differ: r0:y"
    gone = [{"values": {"a": 1.0, "c": 0.1 + 0.2}, "dumps": {"x": "1"}}]
    rows = {r.observable: r for r in compare_exact("k", rec, gone, {})}
    assert rows["dumps (SHA-256)"].verdict == "DIFFERS"
    assert rows["b"].verdict == "identical" and rows["a"].verdict == "identical"


def test_plugin_names_its_own_options_in_errors(pytester, tmp_path):
    b = write_baseline(tmp_path / "b")
    res = pytester.runpytest_inprocess("--splitbottom-baselines", str(b), "--splitbottom-alpha",
                                       "2", "-p", "no:cacheprovider")
    res.assert_outcomes(failed=1)
    out = res.stdout.str()
    assert "--splitbottom-alpha: expected a family-wise" in out and " --alpha:" not in out
    res = pytester.runpytest_inprocess("--splitbottom-baselines", str(b),
                                       "--splitbottom-workers", "0", "-p", "no:cacheprovider")
    res.assert_outcomes(failed=1)
    assert "--splitbottom-workers: expected an integer >= 1, got 0" in res.stdout.str()


def test_a_baseline_spread_too_small_for_the_check_is_noted(tmp_path):
    """w(gamma=0.10): baseline 0.1 (4 realizations) against the check's 1.5 (3): F = 225,
    one-sided p ~ 5e-4 < SPREAD_P: noted in notes() and in the JSON rows; w_s (0.3 against
    0.3) is not."""
    import json

    now = {"n_grains": Summary(481.0, 0.0, 3), "w_s": Summary(2.3, 0.3, 3),
           "w(gamma=0.10)": Summary(2.5, 1.5, 3)}
    res = _result(tmp_path, now)
    notes = [line for line in res.notes() if "implausibly small" in line]
    assert len(notes) == 1 and notes[0].startswith("tiny_spheres_straight:w(gamma=0.10): note:")
    rows = {r["observable"]: r for r in json.loads(json.dumps(res.to_json()))["rows"]}
    assert rows["w(gamma=0.10)"]["spread_p"] < 1e-3 < rows["w_s"]["spread_p"]
