"""The two tables the claims page includes, from ``splitbottom claims -o`` directories.

``python docs/science/claims_tables.py OUT [MORE ...]`` (from the repository root) writes

- ``docs/science/claims_table.inc``: the ``list-table`` of ``OUT/claims.rst`` as
  ``splitbottom claims`` wrote it (the lines before the depth note, which the page states in
  its own words, and before the list of missing ensembles);
- ``docs/science/claims_materials.inc``: one row per material of ``OUT/materials.csv`` and
  then of each ``MORE/materials.csv`` (e.g. a run on another ensemble of the same material),
  values ± jackknife errors formatted as in the claims table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from analysis.pipelines.claims import _fmt, rst

HERE = Path(__file__).resolve().parent
TABLE = HERE / "claims_table.inc"
MATERIALS = HERE / "claims_materials.inc"


def claims_list_table(out_dir) -> str:
    """The ``list-table`` block at the head of ``OUT/claims.rst``."""
    path = Path(out_dir) / "claims.rst"
    lines = path.read_text().splitlines()
    if not lines or lines[0] != ".. list-table::":
        raise ValueError(f"{path}: expected a file that starts with '.. list-table::' "
                         f"(written by splitbottom claims)")
    end = next((i for i, line in enumerate(lines[3:], 3) if not line.startswith("   ")),
               len(lines))
    return "\n".join(lines[:end]) + "\n"


def materials_table(out_dirs) -> str:
    """The materials of the runs as a ``list-table``."""
    rows = []
    for out in out_dirs:
        for _, m in pd.read_csv(Path(out) / "materials.csv").iterrows():
            rows.append({
                "material": m["material"], "ensemble": m["ensemble"],
                "H/d": f"{m['H/d']:.1f}", "N": int(m["N"]),
                "reversed": "yes" if bool(m["reversed"]) else "no",
                "γ max": f"{m['gamma_max']:.2f}", "γ of w0": f"{m['gamma_of_w0']:.2g}",
                "w0 [d]": _fmt(m["w0 [d]"], m["w0_err [d]"]),
                "w_s [d]": _fmt(m["w_s [d]"], m["w_s_err [d]"]),
                "γ_on": _fmt(m["gamma_on"], m["gamma_on_err"]),
                "γ_end": _fmt(m["gamma_end"], m["gamma_end_err"])})
    return rst(pd.DataFrame(rows))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("claims_dir", help="the splitbottom claims -o directory of the table")
    ap.add_argument("more", nargs="*", help="more claims directories (materials rows only)")
    a = ap.parse_args(argv)
    TABLE.write_text(claims_list_table(a.claims_dir))
    MATERIALS.write_text(materials_table([a.claims_dir, *a.more]))
    print(f"{TABLE}\n{MATERIALS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
