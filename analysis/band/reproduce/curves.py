"""Characteristic numbers of w/w_s(γ) curves: decay strain, minimum, collapse exponent β."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from analysis.band.reproduce.scales import TRANSIENT_EXCESS

__all__ = ["collapse_beta", "curve_features"]


def _smooth(r: np.ndarray) -> np.ndarray:
    """Running mean over three neighbouring log-spaced bins (ends: two)."""
    if r.size < 3:
        return r.copy()
    out = np.convolve(r, np.ones(3) / 3, mode="same")
    out[0] = r[:2].mean()
    out[-1] = r[-2:].mean()
    return out


def curve_features(binned: pd.DataFrame) -> dict[str, float]:
    """Characteristic numbers of a w/w_s(γ) curve from :meth:`BandRun.wgamma_binned`.

    Returns
    -------
    dict
        ``r0``: initial w/w_s (mean of the first three bins, i.e. events 1-3);
        ``gamma_c``, ``event_c``: the decay strain and event count,
        ``ln γ_c = ln γ_1 + ∫ (r − 1) d ln γ / (r0 − 1)`` over the run (the area of the excess
        width in log strain; for ``r = 1 + A exp(−γ/g)`` it is ∝ g), NaN when r0 <= 1;
        ``r_min``, ``gamma_min``: the smallest w/w_s of the curve smoothed over three bins and
        its position (NaN when it lies in the last three bins or is not below 1, i.e. no
        interior minimum);
        ``depth = 1 − r_min``.
    """
    d = binned[binned["fit_ok"] & (binned["gamma"] > 0)]
    g = d["gamma"].to_numpy()
    ev = d["event"].to_numpy()
    r = d["w_over_w_stationary"].to_numpy()
    nan = float("nan")
    out = {"r0": nan, "r_min": nan, "gamma_min": nan, "gamma_c": nan, "event_c": nan,
           "depth": nan}
    if r.size < 4:
        return out
    r0 = float(r[:3].mean())
    out["r0"] = r0
    rs = _smooth(r)
    i = int(np.argmin(rs))
    out["r_min"] = float(rs[i])
    out["depth"] = 1.0 - float(rs[i])
    if i < rs.size - 3 and rs[i] < 1.0:
        out["gamma_min"] = float(g[i])
    if r0 > 1:
        for key, x in (("gamma_c", g), ("event_c", ev)):
            lx = np.log(x)
            area = float(np.trapezoid(r - 1.0, lx))
            out[key] = float(np.exp(lx[0] + area / (r0 - 1.0)))
    return out


def collapse_beta(curves: list[tuple[float, pd.DataFrame]],
                  betas=None) -> tuple[float, np.ndarray]:
    """β that best collapses w/w_s(γ/H̃^β) curves of several heights.

    The cost of a β is the mean squared difference between every pair of curves (smoothed
    over three bins, interpolated linearly in log γ*) on their common γ* range, each pair on
    30 points, each curve up to where it first settles within :data:`TRANSIENT_EXCESS` of
    w_s (the stationary tails carry no information on β).  A β at which some pair overlaps
    over less than half of the shorter curve's log-strain range is not admissible (cost NaN):
    sliding the curves apart until little overlaps would otherwise look like a collapse.

    Parameters
    ----------
    curves : list of (H, binned DataFrame)
    betas : array_like, optional
        Grid scanned (default −2 to 3 in steps of 0.01).

    Returns
    -------
    beta : float
        The minimiser (NaN when no pair overlaps).
    cost : numpy.ndarray
        The cost on the grid.
    """
    betas = np.linspace(-2.0, 3.0, 501) if betas is None else np.asarray(betas, float)
    prepared = []
    for H, b in curves:
        d = b[b["fit_ok"] & (b["gamma"] > 0)]
        x, r = np.log(d["gamma"].to_numpy()), _smooth(d["w_over_w_stationary"].to_numpy())
        settled = np.nonzero(r <= 1.0 + TRANSIENT_EXCESS)[0]
        end = int(settled[0]) + 1 if settled.size and settled[0] >= 3 else x.size
        prepared.append((math.log(H), x[:end], r[:end]))
    cost = np.full(len(betas), np.nan)
    for k, beta in enumerate(betas):
        tot, n, admissible = 0.0, 0, True
        for i in range(len(prepared)):
            for j in range(i + 1, len(prepared)):
                hi, xi, ri = prepared[i]
                hj, xj, rj = prepared[j]
                xi_, xj_ = xi - beta * hi, xj - beta * hj
                lo, up = max(xi_[0], xj_[0]), min(xi_[-1], xj_[-1])
                shorter = min(xi[-1] - xi[0], xj[-1] - xj[0])
                if up - lo < 0.5 * shorter:
                    admissible = False
                    break
                grid = np.linspace(lo, up, 30)
                tot += float(np.mean((np.interp(grid, xi_, ri) - np.interp(grid, xj_, rj)) ** 2))
                n += 1
            if not admissible:
                break
        if admissible and n:
            cost[k] = tot / n
    if not np.any(np.isfinite(cost)):
        return float("nan"), cost
    return float(betas[int(np.nanargmin(cost))]), cost
