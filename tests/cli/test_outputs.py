"""Output directories of the commands: manifest.json, no stale file, reruns (issue 11)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from analysis.cli import main
from tests.support import datafiles as df
from tests.support.owned import check_foreign, plant_foreign, plant_recorded

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "wgamma_rape_seeds_dem.csv"
BAND_A = "[model]\nH = 8\nR = 8\nT = 50\nbulk_every = 5\nzone_stats = true\n[run]\nseed = 1\n"
BAND_B = "[model]\nH = 8\nR = 8\nT = 40\n[run]\nseed = 1\n"


def _manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


@pytest.mark.slow
def test_band_run_with_another_config_is_refused_and_overwrite_leaves_no_stale_file(
        tmp_path, capsys):
    a, b, out = tmp_path / "a.toml", tmp_path / "b.toml", tmp_path / "out"
    a.write_text(BAND_A)
    b.write_text(BAND_B)
    assert main(["band", "run", str(a), "-o", str(out)]) == 0
    assert (out / "bulk_widths.csv").exists() and (out / "zone_mu.csv").exists()
    m = _manifest(out)
    assert m["command"] == "band run" and m["status"] == "completed"
    assert m["inputs"][0]["path"] == str(a) and m["inputs"][0]["hash"]
    capsys.readouterr()
    assert main(["band", "run", str(b), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and str(a) in err and str(b) in err and "--overwrite" in err
    assert main(["band", "run", str(b), "-o", str(out), "--overwrite"]) == 0
    assert not (out / "bulk_widths.csv").exists() and not (out / "zone_mu.csv").exists()
    assert _manifest(out)["inputs"][0]["path"] == str(b)
    # the same command on the same config reruns in place: its recorded files are replaced,
    # a user's are left alone
    plant_recorded(out, "stale.txt")
    mine = plant_foreign(out)
    assert main(["band", "run", str(b), "-o", str(out)]) == 0
    assert not (out / "stale.txt").exists()
    check_foreign(mine)
    # another seed is other results (issue 24): refused, then replaced with --overwrite
    capsys.readouterr()
    assert main(["band", "run", str(b), "-o", str(out), "--seed", "2"]) == 2
    assert "seed" in capsys.readouterr().err
    assert main(["band", "run", str(b), "-o", str(out), "--seed", "2", "--overwrite"]) == 0
    assert _manifest(out)["arguments"]["seed"] == 2
    check_foreign(mine)


@pytest.mark.slow
def test_analyze_rods_then_spheres_into_one_directory(tmp_path, capsys):
    common = ["--geometry", "straight", "--d", "2e-3", "--timestep", "1e-5", "--no-progress",
              "--speed", "0.1", "--stationary-zone", "0.008", "0.004",
              "--zone-halfwidth", "8", "--density-z", "0", "15"]
    out = tmp_path / "o"
    assert main(["analyze", df.RODS, "-o", str(out), *common]) == 0
    assert (out / "order.csv").exists()
    m = _manifest(out)
    assert m["command"] == "analyze" and m["inputs"][0]["path"] == str(Path(df.RODS).resolve())
    assert m["options"]["d"] == 2e-3
    capsys.readouterr()
    assert main(["analyze", df.SPHERES, "-o", str(out), *common]) == 2
    err = capsys.readouterr().err
    assert "dump.rods" in err and "dump.spheres" in err and "--overwrite" in err
    assert main(["analyze", df.SPHERES, "-o", str(out), "--overwrite", *common]) == 0
    assert not (out / "order.csv").exists()  # the rods' order table did not survive
    assert (out / "widths.csv").exists()


def test_calibrate_twice_into_one_directory(tmp_path, capsys):
    """Without a filling height the calibration fails at once, inside its output directory:
    enough to see the directory claimed, refused and cleared."""
    other = tmp_path / "other.csv"
    shutil.copy(EXAMPLE, other)
    out = tmp_path / "cal"
    args = ["-o", str(out), "--quick", "--no-progress"]
    assert main(["calibrate", str(EXAMPLE), *args]) == 2
    m = _manifest(out)
    assert m["command"] == "calibrate" and m["status"] == "failed"
    assert "filling height is unknown" in m["error"]["message"]
    plant_recorded(out, "stale.csv")
    mine = plant_foreign(out)
    capsys.readouterr()
    assert main(["calibrate", str(other), *args]) == 2
    err = capsys.readouterr().err
    assert "other.csv" in err and EXAMPLE.name in err and "--overwrite" in err
    assert (out / "stale.csv").exists()
    main(["calibrate", str(other), *args, "--overwrite"])
    assert not (out / "stale.csv").exists()
    check_foreign(mine)
    assert _manifest(out)["inputs"][0]["path"] == str(other)


def test_dem_run_and_render_refuse_a_directory_they_would_damage(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "dumps").mkdir(parents=True)
    (run / "dumps" / "shear_surface.0.txt").write_text("ITEM: TIMESTEP\n0\n")
    assert main(["dem", "run", "--preset", "tiny_spheres_straight", "-o", str(run),
                 "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "no run.json" in err and "--fresh" in err and "another -o" in err
    assert "status failed" not in err and "none (nothing was run)" in err
    assert not (run / "run.json").exists() and not (run / "case.toml").exists()
    # a rendered directory of one case is not rendered over by another
    assert main(["dem", "render", "--preset", "tiny_spheres_straight", "-o",
                 str(tmp_path / "r")]) == 0
    before = (tmp_path / "r" / "case.toml").read_text()
    capsys.readouterr()
    assert main(["dem", "render", "--preset", "tiny_rods_straight", "-o",
                 str(tmp_path / "r")]) == 1
    assert "belongs to another case" in capsys.readouterr().err
    assert (tmp_path / "r" / "case.toml").read_text() == before


FSIZE_SCRIPT = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
from analysis.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_a_write_error_says_where_and_leaves_the_manifest_failed(tmp_path):
    """A real file-size limit (RLIMIT_FSIZE, errno EFBIG like a full disk's ENOSPC) in a
    child process: the message names the directory and the manifest is not left running."""
    import subprocess
    import sys

    cfg, out = tmp_path / "a.toml", tmp_path / "out"
    cfg.write_text(BAND_A)
    proc = subprocess.run([sys.executable, "-c", FSIZE_SCRIPT, "band", "run", str(cfg), "-o",
                           str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    assert f"while writing the results into {out}" in proc.stderr
    assert "manifest.json says failed" in proc.stderr
    m = _manifest(out)
    assert m["status"] == "failed" and m["finished"] and "File too large" in m["error"]["message"]


@pytest.mark.slow
def test_analyze_and_calibrate_of_a_partial_run_say_so_in_the_output_and_the_summaries(
        tmp_path, capsys):
    """compare/calibrate/analyze of an interrupted run: PARTIAL at the start and the end of
    the output, and in summary.json (``run``) and calibration.json (``target_run``)."""
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(df.RODS, run / "dump.rods")
    (run / "run.json").write_text(json.dumps({
        "status": "interrupted", "reason": "wall-limit", "dumps": "dump.rods",
        "frames": {"shear_grains": {"count": 5}}, "geometry": "straight", "d": 2e-3,
        "timestep": 1e-5, "speed": 0.1}))
    assert main(["analyze", str(run), "-o", str(tmp_path / "an"), "--no-progress",
                 "--stationary-zone", "0.008", "0.004"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert "PARTIAL run" in out[0] and "PARTIAL run" in out[-1] and "wall-limit" in out[-1]
    summary = json.loads((tmp_path / "an" / "summary.json").read_text())
    assert summary["run"]["partial"] and summary["run"]["status"] == "interrupted"
    assert summary["run"]["path"] == str(run)
    # the calibration of that analysis (its widths replaced by a measured curve, as the rods'
    # five frames give too few points): the curve covers the interrupted run only
    import pandas as pd

    curve = pd.read_csv(EXAMPLE, comment="#")
    pd.DataFrame({"gamma [1]": curve["gamma"], "surface: w": curve["w"] * 2e-3,
                  "surface: w_err": curve["w_err"] * 2e-3}).to_csv(
        tmp_path / "an" / "widths.csv", index=False)
    assert main(["calibrate", str(tmp_path / "an"), "-o", str(tmp_path / "cal"), "--quick",
                 "--no-progress", "--height-d", "8", "--w-stationary", "3.007", "--force",
                 "--R", "32"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert "PARTIAL run " + str(run) in out[0] and "PARTIAL run" in out[-1]
    assert f"splitbottom dem run {run}`" in out[-1]
    cal = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    assert cal["target_run"]["partial"] and cal["provenance"]["version"]


def _other_run(tmp_path: Path) -> Path:
    """A copy of tests/data/contacts_run that claims another case (another input key)."""
    other = tmp_path / "other_run"
    shutil.copytree(df.CONTACTS_RUN, other)
    run = json.loads((other / "run.json").read_text())
    run["case"]["hash"] = "0123456789ab"
    (other / "run.json").write_text(json.dumps(run))
    return other


@pytest.mark.parametrize("command", [["fields", "--no-progress"],
                                     ["export", "--every", "5", "--no-progress"], ["report"]])
def test_fields_export_report_refuse_another_runs_results_and_change_nothing(
        tmp_path, capsys, command):
    """Found in review: `fields`, `export` and `report` wrote into -o without a manifest, so a
    second run's files replaced or sat beside the first's without a word."""
    out, run = tmp_path / "out", tmp_path / "run"
    shutil.copytree(df.CONTACTS_RUN, run)  # report analyses its run in place
    assert main([command[0], str(run), "-o", str(out), *command[1:]]) == 0
    assert _manifest(out)["command"] == command[0]
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert main([command[0], str(_other_run(tmp_path)), "-o", str(out), *command[1:]]) == 2
    err = capsys.readouterr().err
    assert "refusing to mix results" in err and "--overwrite" in err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
