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
  directive on the claims page), with the quantities of claims 9 and 10 computed by
  :mod:`analysis.claims.estimators`, the estimators of ``splitbottom claims``: both branches'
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


def _window_line(ax, g, w, lo, hi, color):
    """The least-squares line of the estimator over ``lo <= γ <= hi``; its slope."""
    from analysis.claims.estimators import slope

    s = slope(g, w, lo, hi)
    sel = (g >= lo) & (g <= hi)
    if np.isfinite(s):
        x = np.array([max(lo, g[sel].min()), min(hi, g[sel].max())])
        b = np.mean(w[sel]) - s * np.mean(g[sel])
        ax.plot(x, b + s * x, color=color, lw=2.2, alpha=0.6)
    return s


def draw(csv=CSV):
    """The figure (pyplot: the ``plot`` directive saves the current figure)."""
    import matplotlib.pyplot as plt

    from analysis.claims.estimators import AFTER, PLATEAU, initial_width

    t = pd.read_csv(csv)
    fig, axes = plt.subplots(t["material"].nunique(), 1, squeeze=False,
                             figsize=(6.4, 4.8 * t["material"].nunique()))
    for ax, (name, c) in zip(axes[:, 0], t.groupby("material", sort=False), strict=True):
        ax.axvspan(*PLATEAU, color="0.92")
        ax.axvspan(*AFTER, color="0.97")
        w0 = {}
        for i, branch in enumerate(BRANCHES):
            b = c[c["branch"] == branch]
            g, w = b["gamma"].to_numpy(), b["w [d]"].to_numpy()
            label = ("forward, γ from the random start" if branch == "forward"
                     else "reversed, γ from the reversal")
            ax.errorbar(g, w, yerr=b["w_err [d]"], fmt="o-", ms=3, lw=0.8, color=f"C{i}",
                        label=f"{label} (N = {b['N'].iloc[0]})")
            bad = ~b["ok"].to_numpy(bool)
            ax.plot(g[bad], w[bad], "o", ms=7, mfc="none", color="k")
            w0[branch] = initial_width(g, w)
            ax.plot(g[:2], [w0[branch]] * 2, color=f"C{i}", lw=3, alpha=0.5)
        r = c[c["branch"] == "reverse"]
        g, w = r["gamma"].to_numpy(), r["w [d]"].to_numpy()
        s1 = _window_line(ax, g, w, *PLATEAU, "C3")
        s2 = _window_line(ax, g, w, *AFTER, "C2")
        ax.set_xscale("log")
        ax.set_xlabel("strain γ")
        ax.set_ylabel("zone width w [d]")
        ax.set_title(f"{name}: w0 forward {w0['forward']:.2f} d, reversed {w0['reverse']:.2f} d "
                     f"(jump {w0['reverse'] - w0['forward']:+.2f} d); reversed dw/dγ "
                     f"{s1:+.2f} d on [{PLATEAU[0]}, {PLATEAU[1]}] (red), {s2:+.2f} d on "
                     f"[{AFTER[0]}, {AFTER[1]}] (green)", fontsize=8, wrap=True)
        ax.legend(fontsize=8, loc="upper right")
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
