"""The demo pipeline and ``splitbottom compare`` on a tiny real LIGGGHTS run (via the runner)."""

import json

import pandas as pd
import pytest

from analysis.calibration.config import MIN_H_TILDE
from analysis.cli import main


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory, liggghts_bin):
    out = tmp_path_factory.mktemp("demo")
    # a single tiny run does not calibrate (H̃ at the edge): --force flags the numbers
    rc = main(["demo", "-o", str(out), "--preset", "tiny_spheres_straight", "--quick",
               "--no-progress", "--force"])
    assert rc == 0
    return out


@pytest.mark.slow
@pytest.mark.dem
def test_demo_runs_the_whole_pipeline(demo_dir):
    summary = json.loads((demo_dir / "summary.json").read_text())
    run = demo_dir / "dem" / "tiny_spheres_straight"
    assert json.loads((run / "run.json").read_text())["status"] == "completed"
    assert (run / "analysis" / "widths.csv").exists()
    assert summary["n_points"] >= 5
    cal = summary["calibration"]
    assert cal["H_tilde"] >= MIN_H_TILDE and cal["a_d"] > 0 and cal["chi2"] >= 0
    # the demo ends with the one-page report of the run and its calibration
    page = (demo_dir / "report" / "index.html").read_text()
    assert 'id="calibration"' in page and "with the band model at the best lattice" in page
    for key in ("chi2_red", "height_mismatch", "height_d", "notes", "reliable", "failures",
                "strain_scale"):
        assert key in cal, key
    for name in ("calibration.png", "comparison.png", "comparison.csv"):
        assert (demo_dir / "calibration" / name).stat().st_size > 0
    assert (demo_dir / "band" / "band.png").exists()


@pytest.mark.slow
@pytest.mark.dem
def test_compare_on_the_run_dir(demo_dir, tmp_path, capsys):
    run = demo_dir / "dem" / "tiny_spheres_straight"
    rc = main(["compare", str(run), "-o", str(tmp_path / "cmp"), "--quick", "--no-progress",
               "--force"])
    assert rc == 0
    t = pd.read_csv(tmp_path / "cmp" / "comparison.csv")
    widths = pd.read_csv(run / "analysis" / "widths.csv")
    assert len(t) == int(widths["surface: ok"].sum())
    # the table is the measured curve: w_d = widths.csv's w / d
    assert t["w_d"].iloc[0] == pytest.approx(widths["surface: w"].iloc[0] / 2e-3, rel=1e-9)
    assert t["model_w_over_ws"].between(0.2, 5).all()
    assert (tmp_path / "cmp" / "comparison.png").stat().st_size > 0
    assert "RMS(data − model)" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.dem
def test_demo_of_an_ensemble_on_the_engine(tmp_path, liggghts_bin):
    """The demo's ensemble path: 2 realizations in parallel on a 2-worker LocalCluster, pooled,
    calibrated against the pooled curve with the bootstrap over realizations."""
    out = tmp_path / "demo"
    rc = main(["demo", "-o", str(out), "--preset", "tiny_spheres_straight", "--quick",
               "--realizations", "2", "--workers", "2", "--no-progress", "--force"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["realizations"] == 2 and summary["gamma_max"] > 0
    ens = out / "dem" / "tiny_spheres_straight"
    manifest = json.loads((ens / "ensemble.json").read_text())
    assert [r["status"] for r in manifest["realizations"]] == ["completed"] * 2
    widths = pd.read_csv(ens / "analysis" / "widths.csv")
    assert widths["n_realizations"].eq(2).all()
    cal = summary["calibration"]
    for key in ("chi2_red", "height_mismatch", "height_d", "H_tilde", "notes"):
        assert key in cal, key
