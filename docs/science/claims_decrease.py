"""The figure of the claims page: the pooled w(γ) of the beads and corundum ensembles.

Two uses:

- ``python docs/science/claims_decrease.py OUT`` (from the repository root) writes
  ``docs/science/claims_decrease.csv`` from a ``splitbottom claims -o OUT`` directory: per
  material the pooled forward w(γ) (``OUT/<material>/forward/widths.csv``, in d, with its
  jackknife error) and the ensemble's w_s and N (``OUT/materials.csv``);
- the documentation build draws the figure from that CSV (:func:`draw`, called by a ``plot``
  directive on the claims page) with :func:`analysis.claims.plots.decrease_figure`, the
  drawing of ``splitbottom claims``' ``decrease.png`` (the onset and end of the decrease
  computed by :func:`analysis.claims.estimators.decrease_strains`, its estimator).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from analysis.claims.measure import Curve
from analysis.claims.plots import Branch, decrease_figure

HERE = Path(__file__).resolve().parent
CSV = HERE / "claims_decrease.csv"


def collect(out_dir) -> pd.DataFrame:
    """The rows of :data:`CSV` from a claims output directory."""
    out = Path(out_dir)
    materials = pd.read_csv(out / "materials.csv")
    rows = []
    for _, m in materials.iterrows():
        fwd = out / m["material"] / "forward"
        d = json.loads((fwd / "summary.json").read_text())["params"]["d"]
        w = pd.read_csv(fwd / "widths.csv")
        ok = w["surface: ok"].astype(bool)
        rows.append(pd.DataFrame({
            "material": m["material"], "N": int(m["N"]), "w_s [d]": m["w_s [d]"],
            "gamma": w["gamma [1]"][ok], "w [d]": w["surface: w"][ok] / d,
            "w_err [d]": w["surface: w_err"][ok] / d}))
    return pd.concat(rows, ignore_index=True)


def branches(csv=CSV) -> dict[str, Branch]:
    """Each material's pooled forward branch, from :data:`CSV`."""
    return {name: Branch(Curve(c["gamma"].to_numpy(), c["w [d]"].to_numpy(),
                               float(c["w_s [d]"].iloc[0]), c["w_err [d]"].to_numpy()),
                         int(c["N"].iloc[0]))
            for name, c in pd.read_csv(csv).groupby("material", sort=False)}


def draw(csv=CSV):
    """The figure (pyplot: the ``plot`` directive saves the current figure)."""
    import matplotlib.pyplot as plt

    fig = decrease_figure(branches(csv), figure=plt.figure)
    fig.tight_layout()
    return fig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("claims_dir", help="a splitbottom claims -o directory")
    ap.add_argument("-o", "--output", default=str(CSV))
    a = ap.parse_args(argv)
    t = collect(a.claims_dir)
    t.to_csv(a.output, index=False, float_format="%.6g")
    print(f"{a.output}: {len(t)} points of {t['material'].nunique()} materials")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
