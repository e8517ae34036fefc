"""``splitbottom analyze ENSEMBLE_DIR`` and ``dem status`` on two real realizations: the pooled
profile is fitted and the files a calibration reads are there."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from analysis.calibration import load_curve
from analysis.cli import main
from analysis.ensemble import ensemble_curves


@pytest.mark.dem
@pytest.mark.slow
def test_analyze_an_ensemble_fits_the_pooled_profile(tiny_ensemble, capsys):
    ens = tiny_ensemble.ensemble_dir
    assert main(["dem", "status", str(ens)]) == 0
    assert "(2/2 realizations completed)" in capsys.readouterr().out
    assert main(["analyze", str(ens), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "ensemble of 2 realizations" in out and "stationary zone (pooled)" in out
    an = ens / "analysis"
    widths = pd.read_csv(an / "widths.csv")
    d = 0.002
    assert len(widths) == 8 and (widths["n_realizations"] == 2).all()
    ok = widths["surface: ok"].astype(bool)
    assert ok.sum() >= 6, widths
    w = widths.loc[ok, "surface: w"] / d
    assert ((w > 0.3) & (w < 10)).all()
    assert (widths.loc[ok, "surface: w_err"] > 0).all()
    summary = json.loads((an / "summary.json").read_text())
    ws = summary["stationary_zone"]["w [m]"] / d
    assert 0.3 < ws < 10 and math.isfinite(summary["stationary_zone"]["w_err [m]"])
    assert len(summary["realizations"]) == 2
    # each realization's own tables stay in its run directory
    for run in tiny_ensemble.run_dirs:
        assert (run / "analysis" / "widths.csv").is_file()
    prof = pd.read_csv(an / "profiles.csv")
    assert {"pair", "layer", "gamma [1]", "y [m]", "D [1]", "D_err [1]", "u [m]",
            "n [1]"} <= set(prof.columns)
    curve, meta = load_curve(ens)
    assert meta["n_realizations"] == 2 and meta["height_d"] == pytest.approx(5.0)
    assert len(curve) == ok.sum() and curve["w_err"].gt(0).all()
    pooled, singles = ensemble_curves(ens)
    assert len(singles) == 2 and pooled.equals(curve)
    assert main(["analyze", str(ens), "--bin-width", "0.5"]) == 2
    assert "--bin-width cannot be applied" in capsys.readouterr().err
