"""The run index on real directories: a real run analysed (the shipped ``contacts_run``) and two
real band-model sweeps (sequential, a second each once the kernels are cached)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from analysis import exampledata, runs
from analysis.pipelines.analyze import analyze
from dem_cases.case import Case
from dem_cases.ensemble import EnsembleDir, realization_cases
from dem_cases.rundir import RunDir
from tests.support.band_sweep import run_band_sweep


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """ROOT (its index made first, so that the sweeps and the analysis record into it) with
    a copy of the shipped run analysed (``runs/contacts``) and two band sweeps ``s1``
    (σ_r 0.1, 0.3) and ``s2`` (σ_r 0.2, 0.4)."""
    root = tmp_path_factory.mktemp("index")
    runs.rebuild(root)
    shutil.copytree(exampledata.path("contacts_run"), root / "runs" / "contacts")
    analyze(root / "runs" / "contacts")
    s1 = run_band_sweep(root, "s1", 3, [0.1, 0.3])
    s2 = run_band_sweep(root, "s2", 4, [0.2, 0.4])
    return root, s1, s2


@pytest.fixture
def tree(built, tmp_path):
    """A copy of :func:`built` a test may change."""
    root = tmp_path / "root"
    shutil.copytree(built[0], root)
    return root


def test_the_hooks_recorded_every_directory_into_the_nearest_index(built):
    root, s1, s2 = built
    assert not runs.index_path(root / "s1").exists()  # the root's index, not one per sweep
    df = runs.find(root, refresh_first=False)
    assert sorted(df["path"]) == sorted(
        ["runs/contacts"] + [f"s1/{d}" for d in s1.table["band_dir"]]
        + [f"s2/{d}" for d in s2.table["band_dir"]])
    # the results are the sweeps' own
    for name, res in (("s1", s1), ("s2", s2)):
        for _, row in res.table.iterrows():
            got = df.set_index("path").loc[f"{name}/{row['band_dir']}"]
            assert got["w_s_lattice"] == pytest.approx(row["w_s [lattice]"], rel=1e-12)
            assert got["model.sigma_r"] == row["model.sigma_r"]


def test_a_run_is_recorded_with_its_case_provenance_and_results(built):
    root = built[0]
    run = runs.find(root, kind="run", refresh_first=False).iloc[0]
    st = json.loads((root / "runs/contacts/run.json").read_text())
    summary = json.loads((root / "runs/contacts/analysis/summary.json").read_text())
    assert run["preset"] == "tiny_spheres_straight" and run["material"] == "spheres"
    assert run["shape"] == "sphere" and run["friction"] == 0.5
    assert run["I"] == st["inertial_number"] and run["N"] == st["n_grains"]
    assert run["seed"] == 1001 and run["case_hash"] == st["case"]["hash"]
    assert run["liggghts_version"] == "LIGGGHTS-PUBLIC 3.8.0" and run["ranks"] == 1
    assert run["splitbottom_commit"] == st["provenance"]["git_commit"]
    assert run["w_s"] == pytest.approx(summary["stationary_zone"]["w [m]"] / 0.002, rel=1e-12)
    assert run["gamma_final"] == pytest.approx(summary["gamma_final"], rel=1e-12)


OPS = {"=": lambda s, v: s == v, "!=": lambda s, v: s != v, "<=": lambda s, v: s <= v,
       ">=": lambda s, v: s >= v, "<": lambda s, v: s < v, ">": lambda s, v: s > v}


@pytest.mark.parametrize("op", list(OPS))
@pytest.mark.parametrize("value", [0.1, 0.25, 0.3, 1])
def test_every_comparison_operator_equals_pandas_on_the_full_table(built, op, value):
    """The SQL filter against the obvious one: pandas on every row (rows without the key
    match no filter on it)."""
    root = built[0]
    full = runs.find(root, refresh_first=False)
    col = full["model.sigma_r"]
    want = sorted(full.loc[col.notna() & OPS[op](col, value), "path"])
    got = runs.find(root, f"model.sigma_r{op}{value}", refresh_first=False)
    assert sorted(got["path"]) == want


def test_text_filters_keywords_and_wildcards(built):
    root = built[0]
    assert len(runs.find(root, kind="band", refresh_first=False)) == 4
    assert list(runs.find(root, "kind!=band", refresh_first=False)["path"]) == ["runs/contacts"]
    assert list(runs.find(root, "preset=tiny_*", refresh_first=False)["path"]) == [
        "runs/contacts"]
    assert len(runs.find(root, "path=s2/*", refresh_first=False)) == 2
    both = runs.find(root, "I<=0.02", material="spheres", friction=0.5, refresh_first=False)
    assert list(both["path"]) == ["runs/contacts"]
    assert runs.find(root, "I<=0.01", refresh_first=False).empty
    assert len(runs.find(root, "run.seed=4", "model.sigma_r>0.2", refresh_first=False)) == 1


def test_the_dataframe_has_numbers_as_numbers(built):
    df = runs.find(built[0], refresh_first=False)
    assert isinstance(df, pd.DataFrame) and list(df.columns[:2]) == ["path", "kind"]
    assert df["I"].dtype == float and str(df["N"].dtype) == "Int64"
    assert df["seed"].dtype == "Int64" and set(df["seed"].dropna()) == {1001, 3, 4}
    assert df["material.soft_particles"].dropna().tolist() == [False]
    cols = runs.find(built[0], columns=["w_s", "gamma_final"], refresh_first=False)
    assert list(cols.columns) == ["path", "w_s", "gamma_final"]


def test_an_unknown_key_names_it_and_lists_the_known_ones(built):
    with pytest.raises(runs.UnknownKeyError) as err:
        runs.find(built[0], "matrial=corundum", refresh_first=False)
    msg = str(err.value)
    assert msg.startswith("unknown key matrial: ") and "material, material.density" in msg
    assert isinstance(err.value, ValueError)  # an input error: exit 2 on the command line
    with pytest.raises(runs.UnknownKeyError, match="unknown key nope"):
        runs.find(built[0], columns=["nope"], refresh_first=False)
    with pytest.raises(ValueError, match=r"filter 'I<<': expected KEY=VALUE"):
        runs.find(built[0], "I<<")


def test_rebuild_after_the_index_is_deleted_gives_the_same_rows(tree):
    before = runs.find(tree, refresh_first=False)
    files = sorted(p for p in tree.rglob("*") if p.name != runs.INDEX_NAME)
    runs.index_path(tree).unlink()
    counts = runs.rebuild(tree)
    assert counts["recorded"] == len(before) == 5
    pd.testing.assert_frame_equal(runs.find(tree, refresh_first=False), before)
    # the index is the only file it wrote, and it removed none
    assert sorted(p for p in tree.rglob("*") if p.name != runs.INDEX_NAME) == files
    # find() alone rebuilds a deleted index too
    runs.index_path(tree).unlink()
    pd.testing.assert_frame_equal(runs.find(tree), before)


def test_stale_rows_are_dropped_and_changed_runs_recorded_again(tree):
    old = runs.find(tree, refresh_first=False)
    gone = old.loc[old["model.sigma_r"] == 0.3, "path"].item()
    shutil.rmtree(tree / gone)
    rd = RunDir(tree / "runs/contacts")
    rd.save(dict(rd.load(), status="failed", reason="test: run.json changed"))
    assert runs.find(tree, status="failed", refresh_first=False).empty  # stale until refreshed
    assert runs.refresh(tree) == {"recorded": 1, "dropped": 1, "unchanged": 3}
    new = runs.find(tree, refresh_first=False)
    assert gone not in set(new["path"]) and len(new) == 4
    assert new.set_index("path").loc["runs/contacts", "reason"] == "test: run.json changed"


def test_the_root_is_the_nearest_ancestor_holding_an_index(tmp_path):
    (tmp_path / "a" / "b" / "c").mkdir(parents=True)
    assert runs.index_root(tmp_path / "a/b/c") is None
    assert runs.index_root(tmp_path / "a/b/c", tmp_path / "a/b") == tmp_path / "a/b"
    runs.rebuild(tmp_path / "a")
    assert runs.index_root(tmp_path / "a/b/c", tmp_path / "a/b") == (tmp_path / "a").resolve()
    assert runs.default_root(tmp_path / "a/b") == (tmp_path / "a").resolve()
    (tmp_path / "x" / "runs").mkdir(parents=True)
    assert runs.default_root(tmp_path / "x") == tmp_path / "x" / "runs"
    with pytest.raises(ValueError, match="not under the index root"):
        runs.record(tmp_path / "x", tmp_path / "a")


def test_the_runs_root_of_a_realization_is_its_ensembles_parent(tmp_path):
    """A realization analysed alone records into the index beside its ensemble, never into
    one in ``realizations/``."""
    case = Case.from_preset("tiny_spheres_straight")
    ens = EnsembleDir(tmp_path / "runs" / "ens")
    ens.prepare(case, realization_cases(case, 2))
    first = ens.run_dirs()[0]
    assert runs.runs_root_of(first) == (tmp_path / "runs").resolve()
    assert runs.runs_root_of(ens.path) == (tmp_path / "runs").resolve()
    assert runs.runs_root_of(tmp_path / "runs" / "plain") == (tmp_path / "runs").resolve()
    df = runs.find(tmp_path / "runs")  # an ensemble prepared, nothing run yet
    assert list(df["kind"]) == ["ensemble"] and df["status"].item() == "pending"
    assert df["realizations"].item() == 2 and df["completed"].item() == 0


WRITER = textwrap.dedent("""
    import sys, time
    from analysis import runs
    root, top, t_end = sys.argv[1], sys.argv[2], time.time() + float(sys.argv[3])
    n = 0
    while time.time() < t_end or n < 5:
        runs.record(f"{root}/{top}", root, force=True)  # every row deleted and written again
        n += 1
    print(n)
""")


@pytest.mark.slow
def test_two_processes_writing_at_once_lose_nothing(tree):
    """Two processes rewriting every row of their sweep (and one the whole tree) for 3 s
    each, at once: both finish without a lock error and the index holds every row once."""
    before = runs.find(tree, refresh_first=False)
    env_path = str(Path(__file__).resolve().parents[3])
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tree), top, "3"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=dict(os.environ, PYTHONPATH=env_path))
             for top in ("s1", ".")]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    assert all(int(o[0]) >= 5 for o in outs)  # each wrote many times while the other did
    pd.testing.assert_frame_equal(runs.find(tree, refresh_first=False), before)


def test_an_output_directory_holding_only_the_index_counts_as_empty(tmp_path):
    """``runs rebuild --root OUT`` then a command writing into OUT: not refused as a
    directory of foreign files (the index is splitbottom's bookkeeping)."""
    from analysis.outputs import check_output, open_output

    runs.rebuild(tmp_path)
    check_output(tmp_path, "analyze")
    with open_output(tmp_path, "analyze"):
        (tmp_path / "x.csv").write_text("a\n1\n")
    assert runs.index_path(tmp_path).is_file()


@pytest.mark.slow
def test_an_analysis_written_elsewhere_records_nothing_beside_the_run(tmp_path):
    """``analyze RUN -o OUT`` leaves the run's own results (and its directory's parent, which
    may be read-only shipped data) alone; into its own ``analysis/`` it records the run."""
    run = tmp_path / "data" / "run"
    shutil.copytree(exampledata.path("contacts_run"), run)
    analyze(run, tmp_path / "out")
    assert not runs.index_path(tmp_path / "data").exists()
    analyze(run)
    assert list(runs.find(tmp_path / "data", refresh_first=False)["path"]) == ["run"]


def test_a_root_that_is_no_directory_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope: no such directory"):
        runs.find(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="no run index"):
        runs.find(tmp_path, refresh_first=False)
    assert not runs.index_path(tmp_path).exists()
