"""``splitbottom calibrate --quick`` on the shipped DEM example curve writes its files."""

import json
import re
import shlex
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.calibration.config import MIN_H_TILDE
from analysis.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "wgamma_rape_seeds_dem.csv"


@pytest.mark.slow
def test_calibrate_fails_with_its_reason_on_the_single_run_example(tmp_path, capsys):
    """The shipped single-run curve (w_s/H = 0.38) lies outside what the model gives at any
    H̃ >= 3 with a fitting shape (w̃_s/H̃ <= 0.23 near the shape's σ_r/m_r): the profile meets
    the height only at σ_r/m_r = 1, where the shape fails (χ²/dof = 15); the calibration
    fails, naming the reason, and writes no numbers."""
    out = tmp_path / "cal"
    rc = main(["calibrate", str(EXAMPLE), "-o", str(out), "--height-d", "8",
               "--w-stationary", "3.007", "--quick", "--no-progress"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "calibration not meaningful" in err
    assert "height condition fails" in err or "does not describe the curve" in err
    assert "--force" in err
    assert not (out / "calibration.json").exists()


@pytest.mark.slow
def test_calibrate_quick_on_example(tmp_path, capsys):
    out = tmp_path / "cal"
    rc = main(["calibrate", str(EXAMPLE), "-o", str(out), "--height-d", "8",
               "--w-stationary", "3.007", "--quick", "--no-progress", "--force"])
    assert rc == 0
    for name in ("calibration.csv", "calibration.json", "landscape.csv", "model_curve.csv",
                 "calibration.png", "profile.csv", "profile.png", "corner.png"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "calibration.json").read_text())
    post = summary["posterior_intervals"]  # beside the profile's, in the same shape
    assert {"ratio", "strain_scale", "H_tilde", "a_d"} <= post.keys()
    for entry in post.values():
        assert entry["lo95"] <= entry["lo68"] <= entry["best"] <= entry["hi68"] <= entry["hi95"]
    assert 0.05 <= summary["ratio"] <= 1.0
    assert summary["H_tilde"] >= MIN_H_TILDE and summary["a_d"] > 0
    for key in ("a_interval", "H_tilde_interval", "ratio_interval", "strain_scale_interval",
                "a_interval95", "one_sided", "identifiable", "profile"):
        assert key in summary, key
    assert summary["one_sided"].keys() == summary["identifiable"].keys()
    table = pd.read_csv(out / "calibration.csv")
    assert len(table) == 20 and {"w_model", "w_model_over_ws", "used"} <= set(table.columns)
    assert summary["reliable"] is False and summary["failures"]
    text = capsys.readouterr().out
    assert "σ_r/m_r" in text and "χ²" in text and "UNRELIABLE (forced)" in text
    # a rerun is served from the cache
    rc = main(["calibrate", str(EXAMPLE), "-o", str(out), "--height-d", "8",
               "--w-stationary", "3.007", "--quick", "--no-progress", "--force"])
    assert rc == 0
    again = json.loads((out / "calibration.json").read_text())
    assert again["cache_hits"] == again["n_eval"] and again["ratio"] == summary["ratio"]


def readme_calibrate_command() -> list[str]:
    """The arguments of the README's one ``splitbottom calibrate`` command line ("Five
    commands"), as a shell splits them."""
    (line,) = re.findall(r"^splitbottom calibrate .*$", (ROOT / "README.md").read_text(), re.M)
    return shlex.split(line)[1:]


def test_the_usage_page_quotes_the_readme_calibration():
    line = "splitbottom " + shlex.join(readme_calibrate_command())
    assert line in (ROOT / "docs" / "usage.rst").read_text()


@pytest.mark.slow
def test_readme_example_succeeds(tmp_path, capsys):
    """The README's calibrate command, with its curve from the checkout and ``-o`` in a
    temporary directory, plus ``--quick`` (coarse grid and R: ~40 s; the full command takes
    about 8 minutes, too long for the suite): exit 0, reliable, intervals printed, and the
    profile's 95 % interval of H̃ holds every admissible lattice.

    The full command was run by hand (`splitbottom calibrate examples/wgamma_glass_beads_15d.csv
    -o out/cal --height-d 15.6`, 472 s on a loaded 2-core machine, model cache cold): exit 0,
    reliable, H̃ = 10 with 68 % [2.74, 10.7] and 95 % [2.16, 13.1], a = 1.56 d with 68 %
    [1.46, 5.7] d, σ_r/m_r = 0.600 with 68 % [0.277, 0.753] (one-sided upper), s = 2.28,
    χ² = 100.0 for 56 dof; none of H̃, a, σ_r/m_r, s identifiable."""
    args = readme_calibrate_command()
    assert args[0] == "calibrate" and args.count("-o") == 1
    args[1] = str(ROOT / args[1])  # the curve, relative to the checkout
    args[args.index("-o") + 1] = str(tmp_path / "cal")
    out = tmp_path / "cal"
    rc = main([*args, "--quick", "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0, text
    summary = json.loads((out / "calibration.json").read_text())
    assert summary["reliable"] is True
    assert "H̃ = " in text and "68 %" in text and "95 %" in text
    prof = pd.DataFrame(summary["profile"])
    thr = 3.84 + 1.96 * summary["model_allowance"]
    ok = prof["H_tilde"][prof["chi2_tot"] <= prof["chi2_tot"].min() + thr]
    lo, hi = summary["H_tilde_interval95"]
    assert lo <= ok.min() and ok.max() <= hi
    if summary["one_sided"]["H_tilde"] == "lower":  # said in plain words
        assert "one-sided" in text
    assert (out / "profile.png").stat().st_size > 0


def test_calibrate_needs_a_height(tmp_path, capsys):
    rc = main(["calibrate", str(EXAMPLE), "-o", str(tmp_path / "c"), "--quick",
               "--no-progress"])
    assert rc == 2
    assert "--height-d" in capsys.readouterr().err


def test_calibrate_bad_csv(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("gamma,w\n0.1,2\n0.2,nan\n0.3,3\n0.4,3\n")
    rc = main(["calibrate", str(bad), "-o", str(tmp_path / "c"), "--height-d", "5",
               "--no-progress"])
    assert rc == 2
    assert "column 'w'" in capsys.readouterr().err


@pytest.mark.slow
def test_calibrate_unweighted(tmp_path):
    out = tmp_path / "cal"
    assert main(["calibrate", str(EXAMPLE), "-o", str(out), "--height-d", "8", "--quick",
                 "--unweighted", "--no-progress", "--force"]) == 0
    summary = json.loads((out / "calibration.json").read_text())
    assert summary["weighted"] is False
    # without --w-stationary: the mean w of the last third of the γ range
    table = pd.read_csv(out / "calibration.csv")
    tail = table["gamma"] >= table["gamma"].min() + 2 / 3 * (table["gamma"].max()
                                                             - table["gamma"].min())
    assert summary["w_stationary_d"] == pytest.approx(table["w"][tail].mean())


@pytest.mark.slow
def test_a_shared_model_cache_serves_the_calibration_of_another_curve(tmp_path, capsys):
    """An evaluation depends on the model, not on the data: a second curve calibrated with
    the first one's cache reuses its evaluations and gives the numbers of an unshared
    calibration; a cache path that is a file is refused before any work."""
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    opts = ["--height-d", "8", "--w-stationary", "3.007", "--quick", "--no-progress", "--force"]
    assert main(["calibrate", str(EXAMPLE), "-o", str(a), *opts]) == 0
    other = tmp_path / "other.csv"
    df = pd.read_csv(EXAMPLE, comment="#")
    df["w"] *= np.linspace(1.1, 0.95, len(df))  # another transient
    df.to_csv(other, index=False)
    assert main(["calibrate", str(other), "-o", str(b), "--model-cache", str(a / "cache"),
                 *opts]) == 0
    assert main(["calibrate", str(other), "-o", str(c), *opts]) == 0
    jb, jc = (json.loads((d / "calibration.json").read_text()) for d in (b, c))
    assert not (b / "cache").exists() and jb["cache_hits"] > jc["cache_hits"]
    for key in ("ratio", "chi2", "a_d", "H_tilde", "strain_scale"):
        assert jb[key] == jc[key], key
    capsys.readouterr()
    assert main(["calibrate", str(other), "-o", str(tmp_path / "d"), "--model-cache",
                 str(other), *opts]) == 2
    assert "--model-cache" in capsys.readouterr().err and not (tmp_path / "d").exists()


@pytest.mark.slow
def test_calibrate_several_targets_is_the_joint_calibration(tmp_path, capsys):
    """`calibrate A.csv B.csv --height-d 8 --height-d 12`: one a and σ_r/m_r, its files and
    the goodness-of-fit line; a height count that does not match the targets is refused."""
    g = np.geomspace(0.3, 5.0, 12)
    for name, w0 in (("a.csv", 2.0), ("b.csv", 2.6)):
        pd.DataFrame({"gamma": g, "w": w0 * (1 + 0.3 * np.exp(-g)),
                      "w_err": 0.05 * w0}).to_csv(tmp_path / name, index=False)
    out = tmp_path / "joint"
    rc = main(["calibrate", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "-o", str(out),
               "--height-d", "8", "--height-d", "12", "--quick", "--R", "16",
               "--strain-scale", "1", "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0, text
    for name in ("joint.json", "joint_targets.csv", "joint_profile.csv", "joint_curves.csv",
                 "joint.png"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "joint.json").read_text())
    assert summary["a_interval95"][0] <= summary["a_d"] <= summary["a_interval95"][1]
    assert "a (shared)" in text and ("one a fits" in text or "does NOT fit" in text)
    rc = main(["calibrate", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "-o",
               str(tmp_path / "j2"), "--height-d", "8", "--quick", "--no-progress"])
    assert rc == 2 and "one --height-d per target" in capsys.readouterr().err


def test_the_help_names_the_configuration_defaults():
    """--R and --seed-boot say their defaults in words; they must be CalibrationConfig's."""
    from analysis.calibration import CalibrationConfig
    from analysis.cli.main import build_parser

    cal = build_parser()._subparsers._group_actions[0].choices["calibrate"]
    helps = {a.dest: a.help for a in cal._actions}
    cfg, quick = CalibrationConfig(), CalibrationConfig.quick()
    assert f"default {cfg.R}, quick {quick.R}" in helps["R"]
    assert f"default {cfg.n_seed_boot}, quick {quick.n_seed_boot}" in helps["seed_boot"]
