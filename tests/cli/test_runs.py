"""``splitbottom runs find|list|rebuild`` and the commands that record into the run index:
two real sweeps on an embedded dask LocalCluster, and (``dem``) a real tiny ensemble run with
``dem run`` and analysed with ``analyze``."""

from __future__ import annotations

import io
import json

import pandas as pd
import pytest

from analysis import runs
from analysis.cli import main
from tests.support.band_sweep import run_band_sweep, write_band_sweep


def _sweep(root, name, seed, sigmas, workers="1"):
    path = write_band_sweep(root / f"{name}.toml", sigmas, seed=seed)
    assert main(["sweep", str(path), "-o", str(root / name), "--workers", workers,
                 "--no-progress"]) == 0
    return pd.read_csv(root / name / "results.csv")


@pytest.mark.slow
def test_runs_find_answers_across_two_sweeps(tmp_path, tmp_path_factory, capsys):
    """Two sweeps on a real LocalCluster under one root whose index was made first: each
    records its points into the root's index, and one ``runs find`` answers over both."""
    assert main(["runs", "rebuild", "--root", str(tmp_path)]) == 0
    assert "recorded 0 directories" in capsys.readouterr().out
    t1 = _sweep(tmp_path, "s1", 3, [0.1, 0.3])
    t2 = _sweep(tmp_path, "s2", 4, [0.2, 0.4])
    assert not (tmp_path / "s1" / runs.INDEX_NAME).exists()
    capsys.readouterr()
    assert main(["runs", "find", "model.sigma_r>=0.2", "--root", str(tmp_path), "--format",
                 "csv", "--columns", "model.sigma_r,run.seed,w_s_lattice"]) == 0
    got = pd.read_csv(io.StringIO(capsys.readouterr().out)).sort_values("model.sigma_r")
    assert list(got["model.sigma_r"]) == [0.2, 0.3, 0.4]
    assert list(got["run.seed"]) == [4, 3, 4]
    assert [p.split("/")[0] for p in got["path"]] == ["s2", "s1", "s2"]
    want = pd.concat([t1, t2]).set_index("model.sigma_r")["w_s [lattice]"]
    for _, row in got.iterrows():
        assert row["w_s_lattice"] == pytest.approx(want[row["model.sigma_r"]], rel=1e-12)
    # a sweep without an index above gets its own, in the sweep directory
    other = tmp_path_factory.mktemp("elsewhere")
    _sweep(other, "s3", 5, [0.5])
    assert (other / "s3" / runs.INDEX_NAME).is_file()
    assert list(runs.find(tmp_path, "model.sigma_r>0.45")["path"]) == []


@pytest.fixture
def indexed(tmp_path):
    """Two sequential band sweeps under ``tmp_path`` (no LocalCluster: the command line's
    formats are what is tested here)."""
    for name, seed, sigmas in (("s1", 3, [0.1, 0.3]), ("s2", 4, [0.2])):
        run_band_sweep(tmp_path, name, seed, sigmas)
    return tmp_path


def test_the_formats_of_find_and_list(indexed, capsys, monkeypatch):
    monkeypatch.chdir(indexed)  # no index above, no ./runs: the root is here
    assert main(["runs", "find", "model.sigma_r<0.3"]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert lines[0].split()[:3] == ["path", "kind", "status"] and "model.sigma_r" in lines[0]
    assert len(lines) == 3 and "2 matching" in out.err
    assert main(["runs", "find", "kind=band", "--format", "json", "--columns", "all"]) == 0
    recs = json.loads(capsys.readouterr().out)
    assert len(recs) == 3 and {r["model.sigma_r"] for r in recs} == {0.1, 0.2, 0.3}
    assert main(["runs", "list", "--format", "csv"]) == 0
    listed = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert list(listed.columns) == ["path", "kind", "status", "seed", "gamma_final"]
    assert len(listed) == 3
    assert main(["runs", "find", "model.sigma_r>9"]) == 0
    assert "no run matches" in capsys.readouterr().err


def test_an_unknown_key_is_an_input_error(indexed, capsys):
    assert main(["runs", "find", "sigma_r=0.1", "--root", str(indexed)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("splitbottom runs: error: unknown key sigma_r: ")
    assert "model.sigma_r" in err
    assert main(["runs", "find", "sigma_r", "--root", str(indexed)]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err


@pytest.mark.dem
@pytest.mark.slow
def test_dem_run_and_analyze_record_an_ensemble(tmp_path, capsys, liggghts_bin):
    """``dem run --realizations 2`` records the ensemble and its realizations in the index
    of its runs root; ``analyze`` of the ensemble adds the pooled w_s and each
    realization's."""
    root = tmp_path / "runs"
    assert main(["dem", "run", "--preset", "tiny_spheres_straight", "--realizations", "2",
                 "--sequential", "--runs-root", str(root), "--no-progress"]) == 0
    df = runs.find(root, refresh_first=False)
    assert sorted(df["kind"]) == ["ensemble", "run", "run"]
    assert set(df["status"]) == {"completed"} and "w_s" not in df
    ens = df.loc[df["kind"] == "ensemble", "path"].item()
    realizations = df[df["kind"] == "run"]
    assert set(realizations["ensemble"]) == {ens} and realizations["seed"].nunique() == 2
    assert (df["preset"] == "tiny_spheres_straight").all()
    assert main(["analyze", str(root / ens), "--no-progress"]) == 0
    df = runs.find(root, refresh_first=False)
    summary = json.loads((root / ens / "analysis" / "summary.json").read_text())
    pooled = df.set_index("path").loc[ens]
    assert pooled["w_s"] == pytest.approx(summary["stationary_zone"]["w [m]"] / 0.002)
    assert pooled["completed"] == 2 and pooled["I"] > 0
    assert df["w_s"].notna().all() and df["gamma_final"].notna().all()
    capsys.readouterr()
    assert main(["runs", "find", "kind=run", "I<=0.02", "--root", str(root)]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 3


@pytest.mark.slow
def test_a_calibration_under_an_indexed_root_is_recorded_with_its_values(tmp_path, capsys):
    """``calibrate -o ROOT/cal`` records into ROOT's index (made first): the calibration's
    values as ``cal.*``, its target and provenance."""
    from analysis import exampledata

    curve = exampledata.path("wgamma_glass_beads_dem.csv")
    assert main(["runs", "rebuild", "--root", str(tmp_path)]) == 0
    assert main(["calibrate", str(curve), "-o", str(tmp_path / "cal"), "--height-d", "8",
                 "--quick", "--no-progress"]) == 0
    row = runs.find(tmp_path, kind="calibration", refresh_first=False).iloc[0]
    cal = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    man = json.loads((tmp_path / "cal" / "manifest.json").read_text())
    assert row["path"] == "cal" and row["status"] == "completed"
    for key in ("ratio", "ratio_err", "a_d", "strain_scale", "chi2_red"):
        assert row[f"cal.{key}"] == pytest.approx(cal[key], rel=1e-12), key
    assert row["cal.reliable"] == cal["reliable"]
    assert row["target"] == str(curve.resolve())
    assert row["splitbottom_commit"] == man["git_commit"]


def test_a_dem_run_that_ran_nothing_writes_no_index(tmp_path, monkeypatch, capsys):
    """``dem run -o ROOT/run`` with no LIGGGHTS binary writes no run.json: the hook records
    nothing and leaves no index behind."""
    monkeypatch.setenv("LIGGGHTS", str(tmp_path / "no-liggghts"))
    assert main(["dem", "run", "--preset", "tiny_spheres_straight", "-o",
                 str(tmp_path / "root" / "run"), "--no-progress"]) == 1
    assert "run.json: none (nothing was run)" in capsys.readouterr().err
    assert not runs.index_path(tmp_path / "root").exists()
    assert not (tmp_path / "root" / "run" / "run.json").exists()


@pytest.mark.dem
@pytest.mark.slow
def test_an_interrupted_dem_run_is_recorded_as_interrupted(tmp_path, capsys, liggghts_bin):
    """A run stopped by its wall limit (resumable) is recorded however it ended: the row says
    interrupted, as its run.json does."""
    root = tmp_path / "runs"
    assert main(["dem", "run", "--preset", "tiny_spheres_straight", "--runs-root", str(root),
                 "--wall-limit", "2", "--no-progress"]) == 3
    df = runs.find(root, refresh_first=False)
    (rd,) = [p for p in root.iterdir() if (p / "run.json").is_file()]
    st = json.loads((rd / "run.json").read_text())
    assert list(df["path"]) == [rd.name] and df["status"].item() == st["status"] == "interrupted"
    assert df["reason"].item() == st["reason"]
