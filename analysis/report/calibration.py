"""The calibration sections of the report: the calibrated band model (its values rounded to
their errors, the calibration and comparison plots), the profile intervals, the χ² profile
over H̃ and the corner plot, from a ``splitbottom calibrate`` output directory."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from analysis.report.numbers import fmt_number, fmt_value

__all__ = ["calibration_sections"]

#: parameter: (label, unit) of the intervals table
_PARAMS = {"ratio": ("σ_r/m_r", "1"), "H_tilde": ("H̃", "lattice rows"),
           "a_d": ("a", "d"), "strain_scale": ("s (strain scale)", "1"),
           "gamma0": ("γ0", "1")}


def _nan(v) -> float:
    return float("nan") if v is None else float(v)


def _gamma_text(cal: Path, summary: dict) -> str:
    n = summary.get("n_realizations")
    txt = "one run" if n in (None, 1) else f"{n} realizations"
    try:
        g = pd.read_csv(cal / "calibration.csv")["gamma"]
        txt += f", {fmt_number(g.min(), 2)} ≤ γ ≤ {fmt_number(g.max(), 2)}"
    except (FileNotFoundError, KeyError, ValueError):
        pass
    return txt


def _quoted(s: dict, name: str, value: str, err: str) -> str:
    """``value ± err`` rounded to the error; an integer (H̃) as it is; a one-sided interval
    as its 95 % bound (the error is NaN then), as the plot titles show it."""
    v, e = s.get(value), _nan(s.get(err))
    iv = (s.get("intervals") or {}).get(name) or {}
    if iv.get("one_sided") == "lower":
        return f"{fmt_number(v, 3)} (≤ {fmt_number(iv['hi95'], 3)} at 95 %)"
    if iv.get("one_sided") == "upper":
        return f"{fmt_number(v, 3)} (≥ {fmt_number(iv['lo95'], 3)} at 95 %)"
    if isinstance(v, int) and not isinstance(v, bool):
        return f"{v} ± {fmt_number(e, 2)}" if e == e else str(v)
    return fmt_value(v, e)


def _results(s: dict) -> pd.DataFrame:
    """The quoted values: the ratio's error is ``ratio_err_total`` (half the 68 % profile
    interval, the interval the plot titles quote); the curvature error ``ratio_err`` and the
    seed and bootstrap spreads are diagnostics and not shown."""
    g = s.get
    rows = [("σ_r/m_r", "1", _quoted(s, "ratio", "ratio", "ratio_err_total"),
             "the plot title's interval: ± ratio_err_total (half the 68 % profile "
             "interval), or the 95 % bound when one-sided"),
            ("H̃", "lattice rows", _quoted(s, "H_tilde", "H_tilde", "H_tilde_err"),
             "best lattice; ± half its 68 % interval"),
            ("a", "d", _quoted(s, "a_d", "a_d", "a_err_d"), "lattice length a = H/H̃"),
            ("s", "1", _quoted(s, "strain_scale", "strain_scale",
                                 "strain_scale_err"),
             "strain scale" + ("" if g("fit_strain_scale") else " (fixed)")),
            ("γ0", "1", fmt_value(g("gamma0"), _nan(g("gamma0_err"))),
             "fitted" if g("fit_gamma0") else "fixed"),
            ("w_s", "d", fmt_value(g("w_stationary_d"), _nan(g("w_stationary_err_d"))),
             "stationary width of the data"),
            ("χ² / dof", "1", f"{fmt_number(g('chi2'), 4)} / {g('dof')} = "
             f"{fmt_number(g('chi2_red'), 3)}", "weighted" if g("weighted") else "unweighted"),
            ("reliable", "–", str(g("reliable")), "; ".join(g("failures") or []) or "–"),
            ("realizations / bootstrap", "1", f"{g('n_realizations')} / {g('n_boot')}",
             "DEM realizations fitted / bootstrap resamples")]
    return pd.DataFrame(rows, columns=["quantity", "unit", "value", "note"])


def _intervals(iv: dict) -> pd.DataFrame:
    rows = []
    for name, e in iv.items():
        label, unit = _PARAMS.get(name, (name, "–"))
        rows.append({"parameter": label, "unit": unit,
                     "best [unit]": fmt_number(e.get("best"), 3),
                     "68 % [unit]": f"[{fmt_number(e.get('lo68'), 3)}, "
                                    f"{fmt_number(e.get('hi68'), 3)}]",
                     "95 % [unit]": f"[{fmt_number(e.get('lo95'), 3)}, "
                                    f"{fmt_number(e.get('hi95'), 3)}]",
                     "note": (f"one-sided ({e['one_sided']})" if e.get("one_sided") else "")
                     + ("" if e.get("identifiable", True) else " not identifiable")})
    return pd.DataFrame(rows)


def _html(df: pd.DataFrame) -> str:
    return df.to_html(index=False, border=0, na_rep="–")


def calibration_sections(cal: Path, png) -> dict:
    """Sections ``calibration``, ``intervals``, ``profile`` and ``posterior`` (those the
    directory has) of the calibration directory ``cal``; ``png(path)`` embeds a PNG."""
    s = json.loads((cal / "calibration.json").read_text())
    src = _gamma_text(cal, s)
    best = f"best lattice H̃ = {s.get('H_tilde')}"
    figs = {"calibration.png": f"Left: measured w [d] against γ (filled: fitted; open: below "
                               f"γ_min or the model's first event) with the band model at the "
                               f"{best} and its error band; right: χ² against σ_r/m_r at that "
                               f"lattice with the 68 % interval",
            "comparison.png": "w/w_s of the data and w̃/w̃_s of the band model against γ, "
                              "with the residuals below",
            "profile.png": "The profile over H̃: χ²_tot, the shape's scaled χ² and the height "
                           "term against H̃ with the 68 % and 95 % thresholds; a = H/H̃ on "
                           "the right axis",
            "corner.png": "Corner plot of the calibrated parameters: their joint posterior "
                          "samples and marginals"}

    def images(*names):
        return [{"data": png(cal / n), "alt": f"{figs[n]}; {src}.",
                 "caption": f"{figs[n]}; {src}."} for n in names if (cal / n).exists()]

    out = {"calibration": {
        "text": f"from {cal}; fitted DEM curve: {src}.",
        "tables": [_html(_results(s))], "notes": list(s.get("notes") or []),
        "images": images("calibration.png", "comparison.png")}}
    if s.get("intervals"):
        out["intervals"] = {"text": "profile-likelihood intervals over H̃ (calibration.json "
                                    "intervals); a one-sided interval is bounded by the "
                                    "scanned range", "tables": [_html(_intervals(s["intervals"]))]}
    out["profile"] = {"images": images("profile.png")}
    out["posterior"] = {"images": images("corner.png")}
    return out
