"""Our calibrated band-model parameters next to the paper's, as a table for the docs.

:data:`PAPER` holds the values of the paper's fits (section "Model results", Fig. 8):
silica gel beads σ_r/m_r = 0.38, a = 3.1 (no γ0); corundum σ_r/m_r = 0.33, γ0 = 1,
a = 1.95.  The paper does not state the unit of a (grain diameters or mm; d = 1.8 mm for
both materials).  :func:`paper_table` adds a column per calibration result
(``calibration.json`` of ``splitbottom calibrate``: each parameter as its profile interval,
best value and 68 % interval, or the 95 % bound when the interval is one-sided at a bound
of the searched range); :func:`paper_table_rst` renders the
list-table included by the documentation (``docs/science/calibrated_values.py`` writes it).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

__all__ = ["PAPER", "a_ratio", "paper_table", "paper_table_rst"]

#: The paper's fitted values per material: σ_r/m_r, γ0 (None: not used), a (unit not stated).
PAPER = {
    "silica gel beads": {"ratio": 0.38, "gamma0": None, "a": 3.1},
    "corundum": {"ratio": 0.33, "gamma0": 1.0, "a": 1.95},
}

_NOT_YET = "not calibrated yet"


def _fmt(v, e=None, digits=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if e is None or not math.isfinite(e):
        return f"{v:.{digits}g}"
    return f"{v:.{digits}g} ± {e:.2g}"


def _interval(entry: dict, scale: float = 1.0, digits: int = 3) -> str:
    """One parameter's profile interval (``CalibrationResult.intervals`` entry) in words:
    ``best, 68 % [lo, hi]`` or, one-sided, the 95 % bound the data give (``≤ hi95`` when the
    interval is open towards the searched range's lower bound, ``≥ lo95`` towards its upper
    one); "unconstrained" when it spans the whole range."""
    def f(v):
        return _fmt(v * scale, None, digits)

    side = entry.get("one_sided")
    if side == "both":
        return f"{f(entry['best'])}, unconstrained in the searched range"
    if side == "lower":
        return f"{f(entry['best'])}, ≤ {f(entry['hi95'])} (95 %, one-sided)"
    if side == "upper":
        return f"{f(entry['best'])}, ≥ {f(entry['lo95'])} (95 %, one-sided)"
    return f"{f(entry['best'])} [{f(entry['lo68'])}, {f(entry['hi68'])}]"


def _value(cal: dict, key: str, err_key: str | None, scale: float = 1.0) -> str:
    """A parameter from the result's profile interval when it has one, else ``± err`` (a
    calibration.json written before the profile over H̃)."""
    iv = (cal.get("intervals") or {}).get(key)
    if iv and all(math.isfinite(float(iv[k])) for k in ("lo95", "hi95")):
        return _interval(iv, scale)
    e = cal.get(err_key, math.nan) if err_key else None
    v = cal.get(key, 1.0 if key == "strain_scale" else math.nan)  # s defaults to 1
    return _fmt(v * scale, None if e is None else e * scale)


def _ours(cal: dict) -> dict[str, str]:
    """Our columns from a ``calibration.json`` summary (profile intervals: best and 68 %
    interval, or the one-sided 95 % bound; ``±`` only for results without intervals)."""
    s = cal.get("strain_scale", 1.0)
    g0 = (_value(cal, "gamma0", "gamma0_err", s)
          if cal.get("fit_gamma0") or cal.get("gamma0", 0) > 0 else "off")
    lo, hi = (cal.get("config") or {}).get("gamma0_bounds", (math.nan, math.nan))
    for bound, sign in ((hi, "≥"), (lo, "≤")):  # at a bound the fit only bounds it
        if cal.get("fit_gamma0") and math.isclose(cal["gamma0"], bound, rel_tol=1e-3):
            g0 = f"{sign} {_fmt(cal['gamma0'] * s, None, 2)} (at its bound)"
    flag = "" if cal.get("reliable", True) else " (UNRELIABLE, forced)"
    return {
        "ours: σ_r/m_r": _value(cal, "ratio", "ratio_err_total") + flag,
        "ours: γ0 (measured strain)": g0,
        "ours: a [d]": _value(cal, "a_d", "a_err_d"),
        "ours: H̃": _value(cal, "H_tilde", None),
        "ours: strain scale s": _value(cal, "strain_scale", "strain_scale_err"),
        "ours: χ²/dof": _fmt(cal.get("chi2_red"), None, 3),
        "ours: DEM realizations": str(cal.get("n_realizations", 1)),
    }


def paper_table(calibrations: Mapping[str, str | Path | dict] | None = None) -> pd.DataFrame:
    """The paper's values and ours, one row per material.

    Parameters
    ----------
    calibrations : mapping, optional
        Material name (a key of :data:`PAPER`) -> ``calibration.json`` path or its parsed
        dict.  Materials without one get "not calibrated yet".

    Returns
    -------
    pandas.DataFrame
        ``material``, ``paper: σ_r/m_r``, ``paper: γ0``, ``paper: a``, and our columns.
    """
    calibrations = dict(calibrations or {})
    unknown = sorted(set(calibrations) - set(PAPER))
    if unknown:
        raise ValueError(f"paper_table: unknown material(s) {unknown}; known: {list(PAPER)}")
    rows = []
    for name, p in PAPER.items():
        row = {"material": name, "paper: σ_r/m_r": _fmt(p["ratio"]),
               "paper: γ0": _fmt(p["gamma0"]) if p["gamma0"] is not None else "—",
               "paper: a (unit not stated)": _fmt(p["a"])}
        cal = calibrations.get(name)
        if cal is None:
            row.update({k: _NOT_YET if k == "ours: σ_r/m_r" else ""
                        for k in _ours({"ratio": 0, "a_d": 0, "H_tilde": 0})})
        else:
            row.update(_ours(_load(cal)))
        rows.append(row)
    return pd.DataFrame(rows)


def _load(cal) -> dict:
    """A calibration: its parsed ``calibration.json``, or the path of one."""
    return cal if isinstance(cal, dict) else json.loads(Path(cal).read_text())


def _at_floor(cal: dict) -> bool:
    """Whether the calibration's H̃ interval reaches the band model's smallest lattice."""
    from analysis.calibration.profile import at_model_floor

    return at_model_floor("a_d", cal.get("intervals") or {})


def a_ratio(beads, corundum) -> dict:
    """a_beads / a_corundum (the paper: 3.1 / 1.95 = 1.59) from two calibrations' a
    intervals.

    Each end of the ratio's interval pairs one end of each material's interval (``lo_b /
    hi_c`` and ``hi_b / lo_c``): if both intervals hold their true a, so does this box, so its
    coverage is at least 1 − 2·(1 − level) (90 % from the 95 % intervals; 36 % from the 68 %
    ones, stated as such).  An end that rests on a material's interval ending at the band
    model's smallest lattice (``a = H/2``, H̃ = 2: :func:`~analysis.calibration.profile.
    at_model_floor`) is the model's, not the data's: ``floor_ends`` names them, and the ratio
    is ``determined`` only when neither end is.

    Parameters
    ----------
    beads, corundum : path-like or dict
        ``calibration.json`` of each (with ``intervals``).

    Returns
    -------
    dict
        ``best, lo68, hi68, lo95, hi95, paper, floor_ends, determined, text``.
    """
    b, c = _load(beads), _load(corundum)
    ib, ic = b["intervals"]["a_d"], c["intervals"]["a_d"]
    out = {"best": ib["best"] / ic["best"], "paper": PAPER["silica gel beads"]["a"]
           / PAPER["corundum"]["a"]}
    for lev in ("68", "95"):
        out[f"lo{lev}"] = ib[f"lo{lev}"] / ic[f"hi{lev}"]
        out[f"hi{lev}"] = ib[f"hi{lev}"] / ic[f"lo{lev}"]
    fb, fc = _at_floor(b), _at_floor(c)
    ends = (["lower (corundum's a at H/2)"] if fc else []) + (
        ["upper (the beads' a at H/2)"] if fb else [])
    out["floor_ends"], out["determined"] = ends, not ends
    inside = out["lo95"] <= out["paper"] <= out["hi95"]
    text = (f"a_beads / a_corundum = {out['best']:.2f}, 95 % box [{out['lo95']:.2f}, "
            f"{out['hi95']:.2f}] (coverage ≥ 90 %; 68 % box [{out['lo68']:.2f}, "
            f"{out['hi68']:.2f}]); the paper's {out['paper']:.2f} lies "
            f"{'inside' if inside else 'outside'} it")
    if ends:
        text += (f". Not determined by the data: its {' and '.join(ends)} end is the band "
                 f"model's smallest lattice (H̃ = 2), not a bound the data set")
    out["text"] = text
    return out


def paper_table_rst(calibrations=None, sources: Mapping[str, str] | None = None) -> str:
    """:func:`paper_table` as an RST list-table (the docs' generated include).

    Parameters
    ----------
    calibrations : mapping, optional
        As for :func:`paper_table`.
    sources : mapping, optional
        Material -> where its calibration comes from (preset, command), listed below.

    Returns
    -------
    str
    """
    t = paper_table(calibrations)
    lines = [".. This file is generated by docs/science/calibrated_values.py; do not edit.", "",
             ".. list-table::", "   :header-rows: 1", ""]
    for row in [list(t.columns)] + t.astype(str).values.tolist():
        for j, cell in enumerate(row):
            lines.append(("   * - " if j == 0 else "     - ") + (cell if cell else " "))
    lines.append("")
    for name, src in (sources or {}).items():
        lines.append(f"- {name}: {src}")
    cals = dict(calibrations or {})
    if {"silica gel beads", "corundum"} <= set(cals):
        r = a_ratio(cals["silica gel beads"], cals["corundum"])
        lines += ["", f"The paper's comparison: {r['text']}."]
    return "\n".join(lines) + "\n"
