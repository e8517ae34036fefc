"""The claims registry and the claims table.

Each :class:`Claim` names the paper's observation, the quantity we measure for it, the range
the paper's statement puts it in (the verdict's [lo, hi], :mod:`analysis.claims.verdict`),
the ensembles it needs and the figure that shows it.  :func:`claims_table` measures every
claim whose ensembles are there and marks the others ``missing``.

The data of one material (:class:`Material`): the forward :class:`CurveSet`, the reversed one
(or None) and the realizations' analysis directories (for the rod order tables).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.claims import estimators as est
from analysis.claims.measure import CurveSet, Measured, combine, jackknife_measure
from analysis.claims.verdict import verdict
from analysis.io.tables import read_table
from splitbase.stats import jackknife

__all__ = ["CLAIMS", "MATERIALS", "Claim", "Material", "claims_table", "order_change"]

#: the materials of the paper's claims and what stands for them here
MATERIALS = {"beads": "spheres (silica gel / glass beads)",
             "corundum": "irregular grains (corundum)",
             "rods": "glass rods L/d = 3.5"}

#: the missing-ensemble marker of a row
MISSING = "missing"


@dataclass
class Material:
    """One material's ensemble curves."""

    forward: CurveSet
    reverse: CurveSet | None = None
    sources: tuple = ()
    note: str = ""

    def strains(self) -> tuple[Measured, Measured]:
        """(γ_on, γ_end) ± jackknife."""
        return (jackknife_measure(lambda c: est.decrease_strains(c.gamma, c.w, c.w_s)[0],
                                  self.forward),
                jackknife_measure(lambda c: est.decrease_strains(c.gamma, c.w, c.w_s)[1],
                                  self.forward))


class Missing(LookupError):
    """A claim needs an ensemble (or a branch) that is not there."""


def _need(data: dict, name: str, branch: str = "forward") -> Material:
    m = data.get(name)
    if m is None:
        raise Missing(f"{name} ({branch})")
    if branch == "reverse" and m.reverse is None:
        raise Missing(f"{name} (reverse)")
    if branch == "order" and not m.sources:
        raise Missing(f"{name} (order tables)")
    return m


def _ratio0(m: Material) -> Measured:
    return jackknife_measure(lambda c: est.initial_width(c.gamma, c.w) / c.w_s, m.forward)


def _ws(m: Material) -> Measured:
    return jackknife_measure(lambda c: c.w_s, m.forward)


def _late(m: Material) -> Measured:
    g_end = est.decrease_strains(m.forward.full.gamma, m.forward.full.w, m.forward.full.w_s)[1]
    return jackknife_measure(lambda c: est.late_slope(c.gamma, c.w, g_end), m.forward)


def _rise(m: Material) -> Measured:
    g_on = est.decrease_strains(m.forward.full.gamma, m.forward.full.w, m.forward.full.w_s)[0]
    return jackknife_measure(lambda c: est.early_rise(c.gamma, c.w, g_on), m.forward)


def _jump(m: Material) -> Measured:
    return jackknife_measure(lambda r, f: est.reversal_jump(r.gamma, r.w, f.gamma, f.w),
                             m.reverse, m.forward)


def _contrast(m: Material) -> Measured:
    return jackknife_measure(lambda r: est.reversal_contrast(r.gamma, r.w), m.reverse)


def _plateau(m: Material) -> Measured:
    return jackknife_measure(lambda r: est.slope(r.gamma, r.w, *est.PLATEAU), m.reverse)


def order_change(sources, column: str, sign: float = 1.0) -> Measured:
    """``sign`` × (mean of ``column`` over the last third of the frames − its first finite
    value) of each realization's ``order.csv``, averaged over the realizations; the error is
    the jackknife of the mean (the standard error over realizations)."""
    deltas = []
    for s in sources:
        path = Path(s) / "order.csv"
        if not path.is_file():
            raise Missing(f"{path} (rods' order table)")
        t = read_table(path)
        if column not in t:
            raise ValueError(f"{path}: no column {column!r}; have {list(t.columns)}")
        v = t[column].to_numpy(float)
        v = v[np.isfinite(v)]
        if v.size < 3:
            deltas.append(math.nan)
            continue
        deltas.append(sign * (float(np.mean(v[-max(1, v.size // 3):])) - float(v[0])))
    d = np.array(deltas)
    n = d.size
    loo = [float(np.mean(np.delete(d, i))) for i in range(n)] if n > 1 else []
    return Measured(float(np.mean(d)), jackknife(float(np.mean(d)), loo) if loo else math.nan,
                    n, "mean over realizations, jackknife")


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    id: str
    claim: str
    paper: str
    quantity: str
    lo: float
    hi: float
    rule: str
    figure: str
    measure: Callable[[dict], Measured] = field(repr=False)
    unit: str = ""


INF = math.inf
CLAIMS: tuple[Claim, ...] = (
    Claim("1", "the decrease of w is more pronounced for irregular grains",
          "(w0/w_s) corundum / beads ≈ 1.1 at H/d = 15.6 (1.4 sand / glass at H/d = 68)",
          "(w0/w_s)_corundum / (w0/w_s)_beads", 1.0, INF, "> 1", "decrease.png",
          lambda d: combine(lambda a, b: a / b, _ratio0(_need(d, "corundum")),
                            _ratio0(_need(d, "beads")))),
    Claim("2a", "w starts decreasing at γ ≈ 0.1 (irregular grains)", "γ_on ≈ 0.1",
          "γ_on corundum", 0.05, 0.2, "within a factor 2 of 0.1", "decrease.png",
          lambda d: _need(d, "corundum").strains()[0]),
    Claim("2b", "... and stops around γ ≈ 1 (irregular grains)", "γ_end ≈ 1",
          "γ_end corundum", 0.5, 2.0, "within a factor 2 of 1", "decrease.png",
          lambda d: _need(d, "corundum").strains()[1]),
    Claim("2c", "these strains are about 2× smaller for spherical beads",
          "γ_on corundum / beads ≈ 2", "γ_on corundum / γ_on beads", 2 / 1.5, 3.0,
          "within a factor 1.5 of 2", "decrease.png",
          lambda d: combine(lambda a, b: a / b, _need(d, "corundum").strains()[0],
                            _need(d, "beads").strains()[0])),
    Claim("2d", "(the end strain)", "γ_end corundum / beads ≈ 2",
          "γ_end corundum / γ_end beads", 2 / 1.5, 3.0, "within a factor 1.5 of 2",
          "decrease.png",
          lambda d: combine(lambda a, b: a / b, _need(d, "corundum").strains()[1],
                            _need(d, "beads").strains()[1])),
    Claim("3", "w_s (in d) is about 30 % larger for beads than for irregular grains",
          "w_s beads / corundum ≈ 1.3", "w_s beads / w_s corundum", 1.15, 1.45,
          "1.3 ± 0.15", "decrease.png",
          lambda d: combine(lambda a, b: a / b, _ws(_need(d, "beads")),
                            _ws(_need(d, "corundum")))),
    Claim("4a", "the rapid decrease is followed by a slight increase (beads)",
          "dw/dγ > 0 after the decrease", "dw/dγ (γ > γ_end) beads", 0.0, INF, "> 0",
          "decrease.png", lambda d: _late(_need(d, "beads")), "d"),
    Claim("4b", "(corundum)", "dw/dγ > 0 after the decrease", "dw/dγ (γ > γ_end) corundum",
          0.0, INF, "> 0", "decrease.png", lambda d: _late(_need(d, "corundum")), "d"),
    Claim("5", "rods: w slightly increases before it decreases",
          "mean w before γ_on − w0 > 0", "early rise rods", 0.0, INF, "> 0", "decrease.png",
          lambda d: _rise(_need(d, "rods")), "d"),
    Claim("6a", "rods: the strain of the decrease is 3–6× larger (than corundum)",
          "γ_end rods / corundum in 3–6", "γ_end rods / γ_end corundum", 3.0, 6.0, "in [3, 6]",
          "decrease.png",
          lambda d: combine(lambda a, b: a / b, _need(d, "rods").strains()[1],
                            _need(d, "corundum").strains()[1])),
    Claim("6b", "(than silica gel beads)", "γ_end rods / beads in 3–6",
          "γ_end rods / γ_end beads", 3.0, 6.0, "in [3, 6]", "decrease.png",
          lambda d: combine(lambda a, b: a / b, _need(d, "rods").strains()[1],
                            _need(d, "beads").strains()[1])),
    Claim("6c", "rods: the late increase is significant", "dw/dγ > 0 after the decrease",
          "dw/dγ (γ > γ_end) rods", 0.0, INF, "> 0", "decrease.png",
          lambda d: _late(_need(d, "rods")), "d"),
    Claim("7", "rods: w_s lies between the beads' and the irregular grains'",
          "w_s corundum < w_s rods < w_s beads",
          "(w_s rods − w_s cor) / (w_s beads − w_s cor)", 0.0, 1.0, "in (0, 1)",
          "decrease.png",
          lambda d: combine(lambda r, c, b: (r - c) / (b - c), _ws(_need(d, "rods")),
                            _ws(_need(d, "corundum")), _ws(_need(d, "beads")))),
    Claim("8a", "rods order under shear (S grows)", "S increases with shear",
          "S(late) − S(start) rods", 0.0, INF, "> 0", "rods/forward/order_vs_gamma.png",
          lambda d: order_change(_need(d, "rods", "order").sources, "S [1]")),
    Claim("8b", "rods align (Θ_av falls towards the streamlines)", "Θ_av decreases",
          "Θ_av(start) − Θ_av(late) rods", 0.0, INF, "> 0", "rods/forward/order_vs_gamma.png",
          lambda d: order_change(_need(d, "rods", "order").sources, "theta_av [deg]", -1.0),
          "deg"),
    *(Claim(f"9{c}", f"reversal: w jumps above the random start's w0 ({m})",
            "w0(reversed) − w0(random) > 0", f"jump {m}", 0.0, INF, "> 0", "reversal.png",
            (lambda mm: lambda d: _jump(_need(d, mm, "reverse")))(m), "d")
      for c, m in zip("abc", MATERIALS, strict=True)),
    *(Claim(f"10{c}", f"reversal: w stops decreasing until γ ≈ 0.5, then shrinks ({m})",
            "slope on 0.1–0.5 above the slope on 0.5–1.5",
            f"dw/dγ[0.1, 0.5] − dw/dγ[0.5, 1.5] {m}", 0.0, INF, "> 0", "reversal.png",
            (lambda mm: lambda d: _contrast(_need(d, mm, "reverse")))(m), "d")
      for c, m in zip("abc", MATERIALS, strict=True)),
    Claim("10d", "reversal: rods' w even increases on the plateau", "dw/dγ[0.1, 0.5] > 0",
          "dw/dγ[0.1, 0.5] rods", 0.0, INF, "> 0", "reversal.png",
          lambda d: _plateau(_need(d, "rods", "reverse")), "d"),
)


def claims_table(data: dict[str, Material], missing_hint: Callable[[str], str] | None = None
                 ) -> pd.DataFrame:
    """Measure every claim.

    Parameters
    ----------
    data : dict of str to Material
        Keys among :data:`MATERIALS`.
    missing_hint : callable, optional
        ``hint(what) -> str``: how to get a missing ensemble (the command that runs it).

    Returns
    -------
    pandas.DataFrame
        Per claim: ``id, claim, paper, quantity, rule, value, err, unit, n, verdict, figure,
        note`` (``verdict`` ``missing`` and the hint in ``note`` when an ensemble is not
        there).
    """
    unknown = sorted(set(data) - set(MATERIALS))
    if unknown:
        raise ValueError(f"materials: expected among {list(MATERIALS)}, got {unknown}")
    rows = []
    for c in CLAIMS:
        row = {"id": c.id, "claim": c.claim, "paper": c.paper, "quantity": c.quantity,
               "rule": c.rule, "unit": c.unit, "figure": c.figure}
        try:
            m = c.measure(data)
        except Missing as exc:
            rows.append(row | {"value": math.nan, "err": math.nan, "n": 0,
                               "verdict": MISSING,
                               "note": f"needs {exc}" + (f": {missing_hint(str(exc))}"
                                                         if missing_hint else "")})
            continue
        rows.append(row | {"value": m.value, "err": m.err, "n": m.n,
                           "verdict": verdict(m.value, m.err, c.lo, c.hi),
                           "note": m.method})
    return pd.DataFrame(rows)
