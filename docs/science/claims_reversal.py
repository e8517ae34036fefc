"""The reversal figure of the claims page: forward and reversed w(γ) of a reversal ensemble.

Two uses:

- ``python docs/science/claims_reversal.py OUT`` (from the repository root) writes
  ``docs/science/claims_reversal.csv`` from a ``splitbottom claims -o OUT`` directory: per
  material with a reversed branch, the pooled forward w(γ) (γ from the random start,
  ``OUT/<material>/forward/widths.csv``) and the pooled reversed w(γ) (γ from the reversal,
  ``OUT/<material>/reverse/widths.csv``), in d, with their jackknife errors, and the ensemble's
  N (``OUT/materials.csv``).  Every pair with a pooled fit is kept (the estimators of
  ``splitbottom claims`` take them all); ``ok`` is False where a leave-one-out fit failed and
  the pair has no error;
- the documentation build draws the figure from that CSV (:func:`draw`, called by a ``plot``
  directive on the claims page) with :func:`analysis.claims.plots.reversal_panels_figure`,
  the quantities of claims 9 and 10 computed by :mod:`analysis.claims.estimators`, the
  estimators of ``splitbottom claims``: both branches'
  w0 (the jump is their difference) and the least-squares lines over the plateau window
  (:data:`~analysis.claims.estimators.PLATEAU`) and the window after it
  (:data:`~analysis.claims.estimators.AFTER`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.claims.measure import Curve
from analysis.claims.plots import Branch, reversal_panels_figure

HERE = Path(__file__).resolve().parent
CSV = HERE / "claims_reversal.csv"
BRANCHES = ("forward", "reverse")


def collect(out_dir) -> pd.DataFrame:
    """The rows of :data:`CSV` from a claims output directory."""
    out = Path(out_dir)
    materials = pd.read_csv(out / "materials.csv")
    rows = []
    for _, m in materials[materials["reversed"].astype(bool)].iterrows():
        for branch in BRANCHES:
            b = out / m["material"] / branch
            d = json.loads((b / "summary.json").read_text())["params"]["d"]
            w = pd.read_csv(b / "widths.csv")
            fit = np.isfinite(w["surface: w"]) & np.isfinite(w["gamma [1]"])
            rows.append(pd.DataFrame({
                "material": m["material"], "branch": branch, "N": int(m["N"]),
                "pair": w["pair"][fit], "gamma": w["gamma [1]"][fit],
                "w [d]": w["surface: w"][fit] / d, "w_err [d]": w["surface: w_err"][fit] / d,
                "ok": w["surface: ok"][fit].astype(bool)}))
    if not rows:
        raise ValueError(f"{out / 'materials.csv'}: no material with a reversed branch "
                         f"(column 'reversed' all False)")
    return pd.concat(rows, ignore_index=True)


def branches(csv=CSV) -> dict[str, tuple[Branch, Branch]]:
    """Each material's pooled ``(forward, reverse)`` branches from :data:`CSV`, the pairs
    without a jackknife error (``ok`` False) ringed; w_s unknown (NaN: the CSV has none and
    the figure draws none)."""
    pairs = {}
    for name, c in pd.read_csv(csv).groupby("material", sort=False):
        pair = []
        for branch in BRANCHES:
            b = c[c["branch"] == branch]
            curve = Curve(b["gamma"].to_numpy(), b["w [d]"].to_numpy(), np.nan,
                          b["w_err [d]"].to_numpy())
            pair.append(Branch(curve, int(b["N"].iloc[0]), ~b["ok"].to_numpy(bool)))
        pairs[name] = tuple(pair)
    return pairs


def draw(csv=CSV):
    """The figure (pyplot: the ``plot`` directive saves the current figure)."""
    import matplotlib.pyplot as plt

    fig = reversal_panels_figure(branches(csv), figure=plt.figure)
    fig.tight_layout()
    return fig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("claims_dir", help="a splitbottom claims -o directory")
    ap.add_argument("-o", "--output", default=str(CSV))
    ap.add_argument("--pairs", type=int, default=12, help="fitted pairs printed per branch")
    a = ap.parse_args(argv)
    t = collect(a.claims_dir)
    t.to_csv(a.output, index=False, float_format="%.6g")
    print(f"{a.output}: {len(t)} points of {t['material'].nunique()} materials "
          f"({', '.join(t['material'].unique())})")
    for (name, branch), c in t.groupby(["material", "branch"], sort=False):
        c = c.head(a.pairs)
        print(f"{name} {branch}, the first {len(c)} fitted pairs (ok False: no jackknife error)")
        print(c[["pair", "gamma", "w [d]", "w_err [d]", "ok"]].to_string(
            index=False, float_format=lambda v: f"{v:.3f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
