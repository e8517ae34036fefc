"""Bad calibration inputs raise ValueError naming the column or field, before any model run."""

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import CalibrationConfig, calibrate, load_curve, validate_curve

GOOD = pd.DataFrame({"gamma": [0.1, 0.5, 1.0, 2.0, 3.0], "w": [3.0, 2.0, 2.2, 2.4, 2.4]})


@pytest.mark.parametrize("df, match", [
    (GOOD.drop(columns="gamma"), "column 'gamma' is missing"),
    (GOOD.drop(columns="w"), "column 'w' is missing"),
    (GOOD.assign(w=[3.0, np.nan, 2.2, 2.4, 2.4]), "column 'w' has 1 non-finite"),
    (GOOD.assign(gamma=[0.1, np.inf, 1.0, 2.0, 3.0]), "column 'gamma' has 1 non-finite"),
    (GOOD.assign(w_err=[0.1, 0.1, "x", 0.1, 0.1]), "column 'w_err' has 1 non-finite"),
    (GOOD.assign(w=[3.0, 0.0, 2.2, 2.4, 2.4]), "column 'w' has values <= 0"),
    (GOOD.assign(gamma=[-0.1, 0.5, 1.0, 2.0, 3.0]), "negative"),
    (GOOD.iloc[:3], "3 point"),
    (GOOD.assign(gamma=1.0), "spans no range"),
])
def test_bad_curves(df, match):
    with pytest.raises(ValueError, match=match):
        validate_curve(df)


def test_good_curve_sorted_with_nan_errors():
    out = validate_curve(GOOD.iloc[::-1])
    assert list(out["gamma"]) == sorted(GOOD["gamma"])
    assert out["w_err"].isna().all()


@pytest.mark.parametrize("kw, match", [
    ({"height_d": -1.0}, "height_d"),
    ({"height_d": float("nan")}, "height_d"),
    ({"height_d": None}, "height_d"),
    ({"height_d": 5.0, "w_stationary_d": 0.0}, "w_stationary_d"),
    ({"height_d": 5.0, "H_tilde": 1}, "H_tilde"),
])
def test_bad_calibrate_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        calibrate(GOOD, **kw)


@pytest.mark.parametrize("kw, match", [
    ({"ratio_bounds": (0.5, 0.1)}, "ratio_bounds"),
    ({"gamma0_bounds": (0.0, 1.0)}, "gamma0_bounds"),
    ({"n_grid": 2}, "n_grid"),
    ({"R": 2}, "CalibrationConfig.R"),
    ({"H_tilde_range": (1, 5)}, "H_tilde_range"),
    ({"gamma0": -1.0}, "gamma0"),
])
def test_bad_config(kw, match):
    with pytest.raises(ValueError, match=match):
        CalibrationConfig(**kw)


def test_load_curve_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_curve(tmp_path / "missing.csv")
    with pytest.raises(FileNotFoundError, match="widths.csv"):
        load_curve(tmp_path)
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "run.json").write_text("{}")
    with pytest.raises(FileNotFoundError, match="splitbottom analyze"):
        load_curve(tmp_path / "run")
    bad = tmp_path / "bad.csv"
    bad.write_text("strain,width\n0.1,2\n0.2,3\n0.3,3\n0.4,3\n")
    with pytest.raises(ValueError, match="column 'gamma' is missing"):
        load_curve(bad)


def test_load_curve_from_an_analyze_directory(tmp_path):
    import json

    d = 2e-3
    widths = pd.DataFrame({
        "timestep0": range(6), "timestep1": range(1, 7),
        "gamma [1]": [0.05, 0.1, 0.2, 0.3, 0.4, 0.5],
        "surface: w": np.array([6.0, 3.0, 2.5, np.nan, 2.4, 2.5]) * d,
        "surface: w_err": np.array([0.2, 0.1, 0.1, np.nan, 0.1, 0.1]) * d,
        "surface: ok": [True, True, True, False, True, True],
    })
    widths.to_csv(tmp_path / "widths.csv", index=False)
    (tmp_path / "summary.json").write_text(json.dumps(
        {"params": {"d": d}, "stationary_zone": {"y0 [m]": 0.0, "w [m]": 2.45 * d}}))
    curve, meta = load_curve(tmp_path)
    assert list(curve["w"]) == pytest.approx([6.0, 3.0, 2.5, 2.4, 2.5])  # failed fit dropped
    assert list(curve["w_err"]) == pytest.approx([0.2, 0.1, 0.1, 0.1, 0.1])
    assert meta["w_stationary_d"] == pytest.approx(2.45) and meta["d_m"] == d
    (tmp_path / "summary.json").write_text(json.dumps({"params": {}}))
    with pytest.raises(ValueError, match="params.d"):
        load_curve(tmp_path)


def test_load_curve_from_a_dem_cases_run_directory(tmp_path):
    """run.json (dem_cases layout, parsed by analysis.io.rundir) gives H, geometry and R_s in d."""
    import json

    d = 2e-3
    run = tmp_path / "run"
    (run / "analysis").mkdir(parents=True)
    (run / "run.json").write_text(json.dumps({
        "timestep_s": 1e-5,
        "geometry": {"kind": "cylinder", "d_m": d, "fill_height_m": 8 * d,
                     "split_radius_m": 12 * d, "angular_velocity_rad_s": 1.0},
        "dumps": {"shear_grains": "dumps/g.*.txt"}}))
    pd.DataFrame({"gamma [1]": [0.1, 0.2, 0.3, 0.4], "surface: w": np.array([5, 4, 3, 3]) * d,
                  "surface: ok": True}).to_csv(run / "analysis" / "widths.csv", index=False)
    (run / "analysis" / "summary.json").write_text(json.dumps({"params": {"d": d}}))
    for target in (run, run / "analysis"):
        curve, meta = load_curve(target)
        assert list(curve["w"]) == pytest.approx([5, 4, 3, 3])
        assert meta["height_d"] == pytest.approx(8) and meta["split_radius_d"] == pytest.approx(12)
        assert meta["geometry"] == "cylinder" and meta["run_dir"] == str(run)
        assert "w_stationary_d" not in meta


def test_widths_in_metres_are_refused_before_any_evaluation(tmp_path, capsys):
    """w given in metres used to run 38 s and report a = 0.003 d with only a note."""
    from pathlib import Path

    from analysis.cli import main

    example = Path(__file__).resolve().parents[3] / "examples" / "wgamma_rape_seeds_dem.csv"
    curve = pd.read_csv(example, comment="#")
    metres = curve.assign(w=curve["w"] * 2e-3)
    with pytest.raises(ValueError, match=r"median 0\.00\d+.*look like metres.*divide w"):
        validate_curve(metres, "m.csv")
    validate_curve(curve.assign(w=curve["w"] * 0.1))  # small but plausible widths in d pass
    path = tmp_path / "m.csv"
    metres.to_csv(path, index=False)
    assert main(["calibrate", str(path), "-o", str(tmp_path / "c"), "--height-d", "8",
                 "--quick", "--no-progress"]) == 2
    assert "look like metres" in capsys.readouterr().err
