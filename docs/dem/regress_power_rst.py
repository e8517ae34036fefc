"""The power and false-alarm tables of docs/dem/regress.rst, as RST, from a
``splitbottom bench regress_power -o DIR`` directory (its ``power_table.csv``,
``false_alarms.csv`` and ``false_alarm_family.csv``).

Usage: ``python docs/dem/regress_power_rst.py DIR`` (prints; writes nothing).
"""

import sys
from pathlib import Path

import pandas as pd

KEYS = (("w_s", "w_s"), ("drive_force", "drive force"), ("phi_bulk_sheared", "φ (sheared bulk)"))


def list_table(title: str, header: list[str], rows: list[list[str]]) -> str:
    out = [f".. list-table:: {title}", "   :header-rows: 1", ""]
    for row in [header, *rows]:
        out += [f"   * - {row[0]}"] + [f"     - {c}" for c in row[1:]]
    return "\n".join(out) + "\n"


def pct(v: float) -> str:
    return "–" if pd.isna(v) else f"{100 * v:.2g} %" if abs(v) < 0.1 else f"{100 * v:.0f} %"


def flagged(v) -> str:
    """The flagged observables, the φ(z) bins counted."""
    if not isinstance(v, str) or not v:
        return "–"
    names = v.split(";")
    bins = [n for n in names if n.startswith("phi(z=")]
    rest = [n for n in names if not n.startswith("phi(z=")]
    return ", ".join(rest + ([f"{len(bins)} × phi(z)"] if bins else []))


def main(root: Path) -> None:
    t = pd.read_csv(root / "power_table.csv")
    fa = pd.read_csv(root / "false_alarms.csv")
    alpha = float(fa["alpha"].iloc[0])
    det = t.groupby(["M", "N"]).first().reset_index()  # the stated change: the baseline's
    print(list_table(f"Smallest change detected with 80 % power (relative to the baseline "
                     f"mean; from the baseline's spread), α = {alpha:g}, Holm over "
                     f"{int(t['tested'].max())} observables",
                     ["M (baseline)", "N (check)"] + [k for _, k in KEYS],
                     [[str(r["M"]), str(r["N"])] + [pct(r[f"{c} detects"]) for c, _ in KEYS]
                      for r in det.to_dict("records")]))
    ns = sorted(t["N"].unique())
    rows = []
    for (change, m), g in t.groupby(["change", "M"], sort=False):
        g = g.set_index("N")
        shift = g.loc[max(ns)]
        rows.append([change.replace("->", " → "), str(m)]
                    + [flagged(g.loc[n, "flagged"]) for n in ns]
                    + [pct(shift[f"{c} shift"]) for c, _ in KEYS])
    print(list_table(f"What the statistical check flagged (α = {alpha:g}, Holm), and the shifts "
                     f"measured at N = {max(ns)}",
                     ["change", "M"] + [f"flagged at N = {n}" for n in ns]
                     + [f"{k} shift" for _, k in KEYS], rows))
    keys = [c for c, _ in KEYS] + ["gamma_final"]
    fam = pd.read_csv(root / "false_alarm_family.csv").set_index(["M", "N"])
    rows = []
    for (m, n), g in fa.groupby(["M", "N"]):
        g = g.set_index("observable")
        worst = g["p<alpha"].idxmax()
        f = fam.loc[(m, n)]
        rows.append([str(m), str(n), str(int(f["independent_checks"])),
                     f"{f['family_wise']:.3f}",
                     f"{f['normal p<alpha median']:.4f} / {f['normal p<alpha p95']:.4f}"]
                    + [f"{g.loc[k, 'p<alpha']:.4f}" for k in keys]
                    + [f"{worst} {g.loc[worst, 'p<alpha']:.4f}"])
    print(list_table(f"False alarms of the unchanged case, α = {alpha:g}: "
                     f"{int(fam['draws'].iloc[0])} draws of M + N of the "
                     f"{int(fam['pool'].iloc[0])} pooled unchanged realizations; "
                     f"family-wise rate (any flag after Holm; at most α if the test's "
                     f"assumptions hold); per observable the fraction of draws with its own "
                     f"p < α (expected α; for normal scatter and a pool of this size: median / "
                     f"95th percentile)",
                     ["M", "N", "disjoint checks", "family-wise", "normal: median / 95 %"]
                     + keys + ["worst observable"], rows))

if __name__ == "__main__":
    main(Path(sys.argv[1]))
