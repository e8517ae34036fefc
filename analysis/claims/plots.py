"""The claims' figures: the random-start decrease of every material with its onset and end
strains, the reversed branches against the random start's initial width, and one panel a
material of both branches with the reversal's windows (the claims page's figure).

Each figure is drawn once, by a ``*_figure`` function of :class:`Branch` curves: the claims
pipeline (:func:`plot_decrease`, :func:`plot_reversal`, from its materials' curves) and
the documentation (``docs/science/claims_*.py``, from their CSV files, on a pyplot figure)
call the same functions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from analysis.claims import estimators as est
from analysis.claims.measure import Curve
from analysis.figures import save_figure

__all__ = ["Branch", "branches", "decrease_figure", "plot_decrease", "plot_reversal",
           "reversal_figure", "reversal_panels_figure"]

#: ``(forward, reverse)`` branches of a material; ``reverse`` None without a reversed branch
Pair = tuple["Branch", "Branch | None"]


@dataclass(frozen=True)
class Branch:
    """One pooled branch as the figures draw it.

    Attributes
    ----------
    curve : Curve
        The pooled w(γ) in grain diameters; its ``w_err`` the error bars (none drawn where
        unknown).
    n : int
        Realizations pooled.
    ringed : numpy.ndarray of bool or None
        Pairs drawn ringed (the claims page: a pooled fit whose leave-one-out fits failed, so
        without an error); None rings none.
    """

    curve: Curve
    n: int
    ringed: np.ndarray | None = None


def branches(data: Mapping) -> dict[str, Pair]:
    """The pooled ``(forward, reverse)`` branches of each material of ``data`` (name →
    :class:`analysis.claims.table.Material`)."""
    return {name: (Branch(m.forward.full, m.forward.n),
                   None if m.reverse is None else Branch(m.reverse.full, m.reverse.n))
            for name, m in data.items()}


def _draw_branch(ax, b: Branch, color: str, label: str) -> None:
    c = b.curve
    yerr = np.full(c.w.size, np.nan) if c.w_err is None else c.w_err
    ax.errorbar(c.gamma, c.w, yerr=yerr, fmt="o-", ms=3, lw=0.8, color=color, label=label)
    if b.ringed is not None:
        ax.plot(c.gamma[b.ringed], c.w[b.ringed], "o", ms=7, mfc="none", color="k")


def decrease_figure(forward: Mapping[str, Branch], figure: Callable = Figure):
    """w(γ) of each material's random start (pooled ± jackknife), γ_on and γ_end marked.

    Parameters
    ----------
    forward : mapping of str to Branch
        Each material's random-start branch.
    figure : callable
        Makes the figure from ``figsize``: :class:`matplotlib.figure.Figure`, or
        ``matplotlib.pyplot.figure`` for one that pyplot keeps (Sphinx's ``plot`` directive).

    Returns
    -------
    matplotlib.figure.Figure
        Not yet laid out.
    """
    fig = figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    for i, (name, b) in enumerate(forward.items()):
        c = b.curve
        _draw_branch(ax, b, f"C{i}", f"{name} (N = {b.n}), w_s = {c.w_s:.2f} d")
        on, end = est.decrease_strains(c.gamma, c.w, c.w_s)
        for g, ls in ((on, ":"), (end, "--")):
            if math.isfinite(g):
                ax.axvline(g, color=f"C{i}", ls=ls, lw=0.9)
    ax.set_xscale("log")
    ax.set_xlabel("strain γ (random start)")
    ax.set_ylabel("zone width w / d")
    ax.set_title("dotted: γ_on, dashed: γ_end (10 % levels of w0 − w_s)", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def reversal_figure(pairs: Mapping[str, Pair], figure: Callable = Figure):
    """w(γ) after the reversal (γ from the reversal) of each material with a reversed branch,
    the random start's w0 dashed, the plateau window shaded (parameters and return as
    :func:`decrease_figure`; ``pairs`` each material's ``(forward, reverse)``)."""
    fig = figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    ax.axvspan(*est.PLATEAU, color="0.9", label="plateau window")
    for i, (name, (fwd, rev)) in enumerate(pairs.items()):
        if rev is None:
            continue
        _draw_branch(ax, rev, f"C{i}", f"{name} reversed (N = {rev.n})")
        f = fwd.curve
        ax.axhline(est.initial_width(f.gamma, f.w), color=f"C{i}", ls="--", lw=0.9,
                   label=f"{name}: w0 of the random start")
    ax.set_xlabel("strain γ from the reversal")
    ax.set_ylabel("zone width w / d")
    ax.legend(fontsize=8)
    return fig


def _window_line(ax, c: Curve, lo: float, hi: float, color: str) -> float:
    """The least-squares line of :func:`~analysis.claims.estimators.slope` over
    ``lo <= γ <= hi``; its slope."""
    g, w = c.gamma, c.w
    s = est.slope(g, w, lo, hi)
    sel = (g >= lo) & (g <= hi)
    if np.isfinite(s):
        x = np.array([max(lo, g[sel].min()), min(hi, g[sel].max())])
        b = np.mean(w[sel]) - s * np.mean(g[sel])
        ax.plot(x, b + s * x, color=color, lw=2.2, alpha=0.6)
    return s


def _reversal_panel(ax, name: str, fwd: Branch, rev: Branch) -> None:
    ax.axvspan(*est.PLATEAU, color="0.92")
    ax.axvspan(*est.AFTER, color="0.97")
    w0 = {}
    labels = {"forward": "forward, γ from the random start",
              "reverse": "reversed, γ from the reversal"}
    for i, (branch, b) in enumerate((("forward", fwd), ("reverse", rev))):
        _draw_branch(ax, b, f"C{i}", f"{labels[branch]} (N = {b.n})")
        w0[branch] = est.initial_width(b.curve.gamma, b.curve.w)
        ax.plot(b.curve.gamma[:2], [w0[branch]] * 2, color=f"C{i}", lw=3, alpha=0.5)
    s1 = _window_line(ax, rev.curve, *est.PLATEAU, "C3")
    s2 = _window_line(ax, rev.curve, *est.AFTER, "C2")
    (p0, p1), (a0, a1) = est.PLATEAU, est.AFTER
    ax.set_xscale("log")
    ax.set_xlabel("strain γ")
    ax.set_ylabel("zone width w / d")
    ax.set_title(f"{name}: w0 forward {w0['forward']:.2f} d, reversed {w0['reverse']:.2f} d "
                 f"(jump {w0['reverse'] - w0['forward']:+.2f} d); reversed dw/dγ "
                 f"{s1:+.2f} d on [{p0}, {p1}] (red), {s2:+.2f} d on [{a0}, {a1}] (green)",
                 fontsize=8, wrap=True)
    ax.legend(fontsize=8, loc="upper right")


def reversal_panels_figure(pairs: Mapping[str, Pair], figure: Callable = Figure):
    """One panel a material with a reversed branch: both branches (forward γ from the random
    start, reversed γ from the reversal) ± jackknife, each branch's w0 as a short thick line,
    the reversed branch's least-squares lines over the plateau window (red) and the window
    after it (green), both shaded, the slopes and the jump in the title (parameters and return
    as :func:`decrease_figure`)."""
    rows = [(name, fwd, rev) for name, (fwd, rev) in pairs.items() if rev is not None]
    if not rows:
        raise ValueError("reversal panels: no material with a reversed branch")
    fig = figure(figsize=(6.4, 4.8 * len(rows)))
    axes = fig.subplots(len(rows), 1, squeeze=False)
    for ax, (name, fwd, rev) in zip(axes[:, 0], rows, strict=True):
        _reversal_panel(ax, name, fwd, rev)
    return fig


def plot_decrease(data: dict, path) -> Path:
    """:func:`decrease_figure` of the materials' random starts (``data``: name →
    :class:`analysis.claims.table.Material`), written to ``path``."""
    return save_figure(decrease_figure({k: f for k, (f, _) in branches(data).items()}), path)


def plot_reversal(data: dict, path) -> Path:
    """:func:`reversal_figure` of the materials (``data`` as :func:`plot_decrease`), written
    to ``path``."""
    return save_figure(reversal_figure(branches(data)), path)
