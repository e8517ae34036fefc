"""The claims sections of the report: the table of the paper's claims (ours ± error and a
verdict each) with its figures, and the ensembles' pooled quantities, from a ``splitbottom
claims -o`` directory (``claims.json``, ``materials.csv``, ``decrease.png``,
``reversal.png``)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from analysis.report.numbers import fmt_value

__all__ = ["claims_sections"]

#: the figures of a claims directory and what they show
_FIGURES = {
    "decrease.png": "The pooled forward w(γ) of each material (γ from the random start) with "
                    "jackknife errors; dotted: the onset γ_on, dashed: the end γ_end of the "
                    "decrease (claims 1–7)",
    "reversal.png": "Per material: the pooled forward w(γ) and the pooled reversed w(γ) (γ "
                    "from the reversal), each branch's w0 (the jump of claim 9 is their "
                    "difference) and the reversed branch's slopes over 0.1–0.5 and 0.5–1.5 "
                    "(claim 10)",
}


def _claims_table(claims: list[dict]) -> pd.DataFrame:
    rows = []
    for c in claims:
        unit = c.get("unit") or ""
        rows.append({"claim": f"({c['id']}) {c['claim']}", "paper": c["paper"],
                     "quantity": c["quantity"], "rule": c["rule"],
                     "ours": fmt_value(c.get("value"), c.get("err"), unit)
                     if c.get("value") is not None else "–",
                     "N": int(c.get("n") or 0), "verdict": c["verdict"],
                     "figure": c.get("figure") or ""})
    return pd.DataFrame(rows)


def _materials_table(path: Path) -> pd.DataFrame:
    m = pd.read_csv(path)
    return pd.DataFrame({
        "material": m["material"], "case": m["case"], "H/d": m["H/d"].map(lambda v: f"{v:.1f}"),
        "N": m["N"].astype(int), "reversed": m["reversed"].map(lambda v: "yes" if v else "no"),
        "w0 [d]": [fmt_value(v, e) for v, e in zip(m["w0 [d]"], m["w0_err [d]"], strict=True)],
        "w_s [d]": [fmt_value(v, e) for v, e in zip(m["w_s [d]"], m["w_s_err [d]"],
                                                     strict=True)],
        "γ_on": [fmt_value(v, e) for v, e in zip(m["gamma_on"], m["gamma_on_err"], strict=True)],
        "γ_end": [fmt_value(v, e) for v, e in zip(m["gamma_end"], m["gamma_end_err"],
                                                   strict=True)]})


def claims_sections(target: Path, png, html) -> dict:
    """``{section id: section}`` for a claims directory; ``png`` encodes an image file,
    ``html`` renders a table."""
    target = Path(target)
    data = json.loads((target / "claims.json").read_text())
    claims = data.get("claims") or []
    n = {v: sum(c["verdict"] == v for c in claims)
         for v in ("reproduced", "not reproduced", "not resolved", "missing")}
    images = [{"data": png(target / name), "alt": cap, "caption": f"{cap}; from {target}."}
              for name, cap in _FIGURES.items() if (target / name).exists()]
    out = {"claims": {
        "text": (f"{len(claims)} rows: {n['reproduced']} reproduced, {n['not reproduced']} not "
                 f"reproduced, {n['not resolved']} not resolved at their N, {n['missing']} "
                 f"missing an ensemble; values ± jackknife errors over the realizations, "
                 f"verdicts from the errors (docs: science/claims)"),
        "tables": [html(_claims_table(claims))],
        "notes": [data["depth_note"]] if data.get("depth_note") else [],
        "images": images}}
    if (target / "materials.csv").exists():
        out["claims_materials"] = {
            "text": "per material: the ensemble's pooled w0, w_s and the decrease's onset and "
                    "end strains, ± jackknife errors (materials.csv)",
            "tables": [html(_materials_table(target / "materials.csv"))]}
    return out
