"""The claims page's committed data agree with its committed table: the reversal rows (9, 10)
of ``claims_table.inc``, recomputed by the estimators of ``splitbottom claims`` from
``claims_reversal.csv`` (the curves the page's figure draws), and the table is the list-table
``claims_tables.py`` cuts from a ``claims.rst``."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pandas as pd
import pytest

from analysis.claims import estimators as est
from analysis.pipelines.claims import rst

SCIENCE = Path(__file__).resolve().parents[2] / "docs" / "science"
sys.path.insert(0, str(SCIENCE))
import claims_tables  # noqa: E402


def _ours(claim_id: str) -> tuple[float, int]:
    """The value of a row's "ours" cell and its number of decimals."""
    text = (SCIENCE / "claims_table.inc").read_text()
    row = text.split(f"\\({claim_id})", 1)[1].split("   * - ", 1)[0]
    cell = row.splitlines()[4].strip()  # claim, paper, quantity, rule, ours
    m = re.match(r"- \\?(-?\d+\.(\d+)) ±", cell)
    assert m, (claim_id, cell)
    return float(m.group(1)), len(m.group(2))


def _branch(t: pd.DataFrame, branch: str):
    b = t[(t["material"] == "beads") & (t["branch"] == branch)]
    return b["gamma"].to_numpy(), b["w [d]"].to_numpy()


@pytest.mark.parametrize("claim_id", ["9a", "10a"])
def test_the_reversal_rows_follow_from_the_figures_csv(claim_id):
    t = pd.read_csv(SCIENCE / "claims_reversal.csv")
    (gr, wr), (gf, wf) = _branch(t, "reverse"), _branch(t, "forward")
    value = (est.reversal_jump(gr, wr, gf, wf) if claim_id == "9a"
             else est.reversal_contrast(gr, wr))
    ours, decimals = _ours(claim_id)
    assert round(value, decimals) == ours, (claim_id, value, ours)


def test_the_list_table_is_cut_from_claims_rst(tmp_path):
    table = rst(pd.DataFrame({"claim": ["(1) a", "(2) b"], "ours": ["1.0 ± 0.1", "—"]}))
    (tmp_path / "claims.rst").write_text(table + "\nThe depth note.\n\nMissing: x\n")
    assert claims_tables.claims_list_table(tmp_path) == table
    (tmp_path / "claims.rst").write_text("no table\n")
    with pytest.raises(ValueError, match="claims.rst: expected"):
        claims_tables.claims_list_table(tmp_path)


@pytest.mark.parametrize("script", ["claims_decrease", "claims_reversal"])
def test_the_page_figures_are_the_librarys_drawing_of_the_committed_csv(script):
    """What the ``plot`` directive runs: ``draw()`` gives a figure pyplot keeps (the
    directive saves those), drawn by :mod:`analysis.claims.plots` from the CSV's curves."""
    import importlib

    import matplotlib.pyplot as plt

    mod = importlib.import_module(script)
    t = pd.read_csv(mod.CSV)
    fig = mod.draw()
    try:
        assert fig.number in plt.get_fignums()
        drawn = [ln.get_ydata() for ax in fig.axes for ln in ax.get_lines()
                 if ln.get_marker() == "o" and ln.get_linestyle() == "-"]
        keys = ["material", "branch"] if "branch" in t else ["material"]
        want = [c["w [d]"].to_numpy() for _, c in t.groupby(keys, sort=False)]
        assert len(drawn) == len(want) and all(
            (a == b).all() for a, b in zip(drawn, want, strict=True))
        assert all(ax.get_ylabel() == "zone width w / d" for ax in fig.axes)
    finally:
        plt.close(fig)
