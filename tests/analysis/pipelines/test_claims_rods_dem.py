"""The rods' rows of ``splitbottom claims`` on real dumps (LIGGGHTS): two realizations of
``tiny_rods_straight_reversal`` (about 233 multisphere rods L/d = 3, 2 d forward and 2 d
reversed, frames every 0.25 d) run through the pipeline as the rods' ensemble.  The order rows
(8a: S grows, 8b: Θ_av falls) are measured from the realizations' ``order.csv`` of the forward
branch, with a jackknife error over the 2 realizations, and agree with a direct reading of
those files; the reversed branch has S and Θ_av against γ from the reversal, whose γ only
grows."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.pipelines.claims import run_claims

TINY = {"rods": "tiny_rods_straight_reversal"}
VERDICTS = ("reproduced", "not reproduced", "not resolved")


def _change(order: pd.DataFrame, column: str) -> float:
    """Mean of the last third of the frames minus the first finite value (claims' rule)."""
    v = order[column].to_numpy(float)
    v = v[np.isfinite(v)]
    return float(v[-max(1, v.size // 3):].mean() - v[0])


@pytest.mark.dem
@pytest.mark.slow
def test_rods_order_rows_on_a_tiny_reversal_ensemble(tmp_path, liggghts_bin):
    res = run_claims(tmp_path / "out", run=["rods"], presets=TINY, runs_root=tmp_path / "runs",
                     n=2)
    t = res.table.set_index("id")
    fwd_dir = tmp_path / "out" / "rods" / "realizations" / "forward"
    rev_dir = tmp_path / "out" / "rods" / "realizations" / "reverse"
    fwd = {p.name: pd.read_csv(p / "order.csv") for p in sorted(fwd_dir.iterdir())}
    rev = {p.name: pd.read_csv(p / "order.csv") for p in sorted(rev_dir.iterdir())}
    assert len(fwd) == 2 and fwd.keys() == rev.keys()
    for name, (col, sign) in {"8a": ("S [1]", 1.0), "8b": ("theta_av [deg]", -1.0)}.items():
        assert t.loc[name, "n"] == 2 and t.loc[name, "verdict"] in VERDICTS
        deltas = np.array([sign * _change(o, col) for o in fwd.values()])
        assert t.loc[name, "value"] == pytest.approx(deltas.mean(), rel=1e-9, abs=1e-12)
        # the jackknife error of a mean over 2 realizations: half their difference
        assert t.loc[name, "err"] == pytest.approx(abs(deltas[0] - deltas[1]) / 2, rel=1e-6)
    for branch in (fwd, rev):
        for o in branch.values():
            g, s, th = (o[c].to_numpy(float) for c in ("gamma [1]", "S [1]", "theta_av [deg]"))
            assert np.isfinite(s).sum() >= 0.8 * s.size and np.isfinite(th).sum() >= 0.8 * s.size
            assert np.nanmin(s) >= -0.5 and np.nanmax(s) <= 1.0  # S of 3-d rods: [-1/2, 1]
            assert np.nanmin(th) >= -90 and np.nanmax(th) <= 90
            assert (np.diff(g[np.isfinite(g)]) >= 0).all(), g
    # the reversed branch: γ from the reversal (it starts again near 0)
    for name in rev:
        assert rev[name]["gamma [1]"].iloc[0] < 0.5 * fwd[name]["gamma [1]"].iloc[-1]
    widths = pd.read_csv(tmp_path / "out" / "rods" / "reverse" / "widths.csv")
    assert (np.diff(widths["gamma [1]"]) > 0).all()
    # the other materials' rows are missing, the rods' own reversal rows are measured
    assert (t.loc[["1", "3", "6a", "7"], "verdict"] == "missing").all()
    assert np.isfinite(t.loc["10d", "value"]) or t.loc["10d", "verdict"] == "not resolved"
