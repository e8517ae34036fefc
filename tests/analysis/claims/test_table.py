"""The claims table on synthetic ensembles whose claims hold by construction, and with
ensembles missing."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.claims import synthetic as sc
from analysis.claims.table import CLAIMS, Material, claims_table
from analysis.claims.verdict import NOT_REPRODUCED, REPRODUCED


def _material(rng, n, **kw):
    return Material(sc.curve_set(sc.forward_mean(**kw), rng, n, sigma=0.05),
                    sc.curve_set(sc.reverse_mean(w_s=kw.get("w_s", 4.5)), rng, n, sigma=0.05))


def test_claims_that_hold_by_construction_are_reproduced():
    rng = np.random.default_rng(0)
    data = {"beads": _material(rng, 8, w_s=4.5, delta=1.0, ga=0.05, gb=0.5, slope=0.3),
            "corundum": _material(rng, 8, w_s=3.5, delta=1.5, ga=0.1, gb=1.0, slope=0.3)}
    t = claims_table(data).set_index("id")
    assert len(t) == len(CLAIMS)
    # (w0/w_s) cor = 5/3.5 = 1.43 vs beads 5.5/4.5 = 1.22: ratio 1.17 > 1
    assert t.loc["1", "verdict"] == REPRODUCED
    assert t.loc["4a", "verdict"] == REPRODUCED and t.loc["4b", "verdict"] == REPRODUCED
    assert t.loc["9a", "verdict"] == REPRODUCED and t.loc["10a", "verdict"] == REPRODUCED
    # w_s beads / cor is 4.5/3.5 (+ the slope's share of the last third) ≈ 1.27: in 1.3 ± 0.15
    assert t.loc["3", "verdict"] == REPRODUCED
    assert 1.15 < t.loc["3", "value"] < 1.45
    # the rods rows say what they need and how to get it
    assert t.loc["5", "verdict"] == "missing" and "rods" in t.loc["5", "note"]
    assert t.loc["9c", "verdict"] == "missing"


def test_a_false_claim_is_not_reproduced():
    rng = np.random.default_rng(1)
    data = {"beads": _material(rng, 8, w_s=3.0, delta=1.0),    # beads narrower: claim 3 false
            "corundum": _material(rng, 8, w_s=4.5, delta=1.0)}
    t = claims_table(data).set_index("id")
    assert t.loc["3", "verdict"] == NOT_REPRODUCED


def test_hint_names_the_command():
    t = claims_table({}, lambda what: f"run it: {what}")
    assert (t["verdict"] == "missing").all()
    assert t.set_index("id").loc["9a", "note"] == "needs beads (reverse): run it: beads (reverse)"


def test_order_change_over_realizations(tmp_path):
    from analysis.claims.table import order_change

    dirs = []
    for r, (s0, s1) in enumerate([(0.1, 0.5), (0.2, 0.5), (0.1, 0.7)]):
        d = tmp_path / f"r{r}"
        d.mkdir()
        s = np.r_[s0, np.linspace(s0, s1, 8)[1:], [s1] * 4]
        pd.DataFrame({"gamma [1]": np.arange(s.size), "S [1]": s,
                      "theta_av [deg]": 60 - 80 * s}).to_csv(d / "order.csv", index=False)
        dirs.append(d)
    m = order_change(dirs, "S [1]")
    deltas = np.array([0.4, 0.3, 0.6])
    assert m.value == pytest.approx(deltas.mean())
    assert m.err == pytest.approx(deltas.std(ddof=1) / np.sqrt(3))  # jackknife of a mean
    assert order_change(dirs, "theta_av [deg]", -1.0).value == pytest.approx(80 * deltas.mean())
    with pytest.raises(ValueError, match="no column 'phi'"):
        order_change(dirs, "phi")
