"""``splitbottom claims`` end to end on a tiny real ensemble (LIGGGHTS): two realizations of
``tiny_spheres_straight_reversal`` (4 d forward, 4 d reversed; about 17 s of LIGGGHTS CPU
each) run through the pipeline as the beads' ensemble, both branches analysed and pooled,
the table written with the other materials missing; a second call reuses the runs and leaves
an ensemble given with ``ensembles=`` untouched."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from analysis.claims.table import CLAIMS
from analysis.cli.main import main
from analysis.pipelines.claims import run_claims
from dem_cases.ensemble import EnsembleDir
from tests.support.browser import check_page, render, rendered_attrs

TINY = {"beads": "tiny_spheres_straight_reversal"}


def _listing(path):
    return sorted((str(p.relative_to(path)), p.stat().st_mtime_ns) for p in path.rglob("*"))


@pytest.mark.dem
@pytest.mark.slow
def test_claims_pipeline_on_a_tiny_reversal_ensemble(tmp_path, liggghts_bin, capsys):
    runs = tmp_path / "runs"
    res = run_claims(tmp_path / "out", run=["beads"], presets=TINY, runs_root=runs, n=2)
    ens = res.ensembles["beads"]
    assert [r["status"] for r in EnsembleDir(ens).records()] == ["completed"] * 2
    t = pd.read_csv(tmp_path / "out" / "claims.csv").set_index("id")
    assert list(t.index.astype(str)) == [c.id for c in CLAIMS]
    # the jump needs the beads alone: measured, with a jackknife error over 2 realizations
    assert np.isfinite(t.loc["9a", "value"]) and np.isfinite(t.loc["9a", "err"])
    assert t.loc["9a", "n"] == 2
    assert t.loc["9a", "verdict"] in ("reproduced", "not reproduced", "not resolved")
    mat = pd.read_csv(tmp_path / "out" / "materials.csv").set_index("material")
    for col in ("w0 [d]", "w0_err [d]", "w_s [d]", "w_s_err [d]", "gamma_on", "gamma_on_err"):
        assert np.isfinite(mat.loc["beads", col]), col
    assert mat.loc["beads", "H/d"] == pytest.approx(5.0) and mat.loc["beads", "N"] == 2
    assert (t.loc[["1", "5", "9b", "9c"], "verdict"] == "missing").all()
    # the reversed branch: γ from the reversal, pooled over the same realizations
    fwd = pd.read_csv(tmp_path / "out" / "beads" / "forward" / "widths.csv")
    rev = pd.read_csv(tmp_path / "out" / "beads" / "reverse" / "widths.csv")
    # (it starts again from 0: its first pair far below the forward branch's end)
    assert rev["gamma [1]"].iloc[0] < 0.5 * fwd["gamma [1]"].iloc[-1]
    assert (rev["n_realizations"] == 2).all() and rev["surface: ok"].sum() >= 3
    # γ of the reversed branch is the strain path length: it only grows (with the bottom's
    # jump at the reversal, fixed, it read 0.10, 0.19, 0.15, 0.08, ...: docs/science/claims.rst)
    assert (np.diff(rev["gamma [1]"]) > 0).all(), rev["gamma [1]"].tolist()
    m = json.loads((tmp_path / "out" / "claims.json").read_text())
    assert m["materials"][0]["reversed"] is True and "H/d = 68" in m["depth_note"]
    assert (tmp_path / "out" / "reversal.png").is_file()
    # the ensemble directory is read, never written (its realizations were analysed under -o)
    assert not (ens / "analysis").exists()
    before = _listing(ens)
    code = main(["claims", "-o", str(tmp_path / "again"), "--ensemble", f"beads={ens}",
                 "--runs-root", str(runs), "--no-progress"])
    assert code == 0
    assert _listing(ens) == before
    out = capsys.readouterr().out
    assert "jump beads" in out and "missing corundum" in out
    again = pd.read_csv(tmp_path / "again" / "claims.csv").set_index("id")
    pd.testing.assert_series_equal(again["value"], t["value"])
    # the report of a claims run: the table and its figures, read in headless Chromium
    assert main(["report", str(tmp_path / "out"), "-o", str(tmp_path / "rep")]) == 0
    html = tmp_path / "rep" / "index.html"
    dom, log = render(html, tmp_path)
    attrs = rendered_attrs(dom)
    assert attrs["images-total"] == attrs["images-ok"] == 2  # decrease.png, reversal.png
    assert check_page(dom, attrs) == ["provenance", "claims", "claims_materials"]
    claims = re.search(r'<section id="claims">(.*?)</section>', dom, re.S).group(1)
    assert claims.count("<tr>") == len(CLAIMS) and "(9a) reversal" in claims  # body rows
    row = re.search(r"<td>\(9a\).*?</tr>", claims, re.S).group(0)
    assert " ± " in row and t.loc["9a", "verdict"] in row
    n_missing = int((t["verdict"] == "missing").sum())
    assert f"{n_missing} missing an ensemble" in claims
