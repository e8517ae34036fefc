"""The power and false-alarm tables of docs/dem/regress.rst, as RST, from a
``splitbottom bench regress_power -o DIR`` directory (its ``power_table.csv`` and
``false_alarms.csv``).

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
                    + [(g.loc[n, "flagged"] if isinstance(g.loc[n, "flagged"], str)
                        and g.loc[n, "flagged"] else "–").replace(";", ", ") for n in ns]
                    + [pct(shift[f"{c} shift"]) for c, _ in KEYS])
    print(list_table(f"What the statistical check flagged (α = {alpha:g}, Holm), and the shifts "
                     f"measured at N = {max(ns)}",
                     ["change", "M"] + [f"flagged at N = {n}" for n in ns]
                     + [f"{k} shift" for _, k in KEYS], rows))
    keys = [c for c, _ in KEYS] + ["gamma_final"]
    rows = []
    for (m, n), g in fa.groupby(["M", "N"]):
        g = g.set_index("observable")
        worst = g["p<alpha"].idxmax()
        rows.append([str(m), str(n)] + [f"{g.loc[k, 'p<alpha']:.3f}" for k in keys]
                    + [f"{worst} {g.loc[worst, 'p<alpha']:.3f}",
                       f"{g['flagged (Holm)'].max():.3f}"])
    print(list_table(f"False alarms of the unchanged case: fraction of draws in which an "
                     f"observable's own p < α = {alpha:g} (expected α), the worst observable, "
                     f"and the largest fraction flagged after Holm",
                     ["M", "N"] + keys + ["worst (p < α)", "max flagged (Holm)"], rows))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
