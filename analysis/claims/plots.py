"""The claims' figures: the random-start decrease of every material with its onset and end
strains, and the reversed branches against the random start's initial width."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from analysis.claims import estimators as est
from analysis.figures import save_figure

__all__ = ["plot_decrease", "plot_reversal"]


def _errors(cs) -> np.ndarray:
    """The pooled curve's pointwise jackknife errors (the ensemble analysis'), NaN when
    unknown."""
    e = cs.full.w_err
    return np.full(cs.full.w.size, np.nan) if e is None else e


def plot_decrease(data: dict, path) -> Path:
    """w(γ) of each material's random start (pooled ± jackknife), γ_on and γ_end marked."""
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    for i, (name, m) in enumerate(data.items()):
        c = m.forward.full
        ax.errorbar(c.gamma, c.w, yerr=_errors(m.forward), fmt="o-", ms=3, lw=0.8,
                    color=f"C{i}", label=f"{name} (N = {m.forward.n}), w_s = {c.w_s:.2f} d")
        on, end = est.decrease_strains(c.gamma, c.w, c.w_s)
        for g, ls in ((on, ":"), (end, "--")):
            if math.isfinite(g):
                ax.axvline(g, color=f"C{i}", ls=ls, lw=0.9)
    ax.set_xscale("log")
    ax.set_xlabel("strain γ (random start)")
    ax.set_ylabel("zone width w / d")
    ax.set_title("dotted: γ_on, dashed: γ_end (10 % levels of w0 − w_s)", fontsize=9)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_reversal(data: dict, path) -> Path:
    """w(γ) after the reversal (γ from the reversal) of each material with a reversed branch,
    the random start's w0 dashed, the plateau window shaded."""
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    ax.axvspan(*est.PLATEAU, color="0.9", label="plateau window")
    for i, (name, m) in enumerate(data.items()):
        if m.reverse is None:
            continue
        c = m.reverse.full
        ax.errorbar(c.gamma, c.w, yerr=_errors(m.reverse), fmt="o-", ms=3, lw=0.8,
                    color=f"C{i}", label=f"{name} reversed (N = {m.reverse.n})")
        f = m.forward.full
        ax.axhline(est.initial_width(f.gamma, f.w), color=f"C{i}", ls="--", lw=0.9,
                   label=f"{name}: w0 of the random start")
    ax.set_xlabel("strain γ from the reversal")
    ax.set_ylabel("zone width w / d")
    ax.legend(fontsize=8)
    return save_figure(fig, path)
