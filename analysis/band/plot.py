"""Figures of band-model runs (matplotlib, no pyplot state: safe in tests and batch jobs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.figure import Figure

__all__ = ["new_figure", "plot_profiles", "plot_run", "plot_wgamma", "save"]


def new_figure(nrows: int = 1, ncols: int = 1, width: float = 5.0, height: float = 3.8):
    """A Figure with a grid of axes (``squeeze=False``) in constrained layout."""
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save(fig: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Write the figure as PNG and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


def plot_wgamma(ax, df: pd.DataFrame, label: str | None = None, normalized: bool = True,
                x: str = "gamma", color=None, marker: str = "o", errorbars: bool = True):
    """w(γ) curve on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    df : pandas.DataFrame
        A :meth:`analysis.band.BandRun.wgamma` table (only ``fit_ok`` rows are drawn).
    normalized : bool
        Plot ``w/w_stationary`` (True) or ``w`` in lattice units.
    x : str
        Column for the abscissa (``gamma`` or a scaled strain column).
    """
    d = df[df["fit_ok"] & (df[x] > 0)]
    ycol, ecol = (
        ("w_over_w_stationary", "w_over_w_stationary_err") if normalized
        else ("w_lattice", "w_err_lattice")
    )
    line = ax.plot(d[x], d[ycol], marker=marker, ms=3, lw=1, label=label, color=color)[0]
    if errorbars:
        ax.fill_between(d[x], d[ycol] - d[ecol], d[ycol] + d[ecol], color=line.get_color(),
                        alpha=0.2, lw=0)
    ax.set_xscale("log")
    ax.set_xlabel("γ (zone-averaged strain)" if x == "gamma" else x)
    ax.set_ylabel("w / w_stationary" if normalized else "w̃ (lattice units a)")
    if normalized:
        ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
    ax.grid(True, which="both", alpha=0.25)
    return line


def plot_profiles(ax, prof: pd.DataFrame, gammas: dict[int, float] | None = None,
                  y_centre: float | None = None, half_range: float | None = None):
    """Surface profiles (points) with their erf fits (lines), one colour per event."""
    events = sorted(prof["event"].unique())
    cmap = _cmap(len(events))
    for i, e in enumerate(events):
        p = prof[prof["event"] == e]
        y = p["y_lattice"].to_numpy() - (y_centre or 0.0)
        lab = f"event {e}" + (f", γ={gammas[e]:.2g}" if gammas and e in gammas else "")
        w = p["w_lattice"].iloc[0]
        if np.isfinite(w):
            lab += f", w̃={w:.2f}"
        ax.plot(y, p["D"], "o", ms=3, color=cmap[i], label=lab)
        ax.plot(y, p["D_fit"], "-", lw=1, color=cmap[i])
    if half_range:
        ax.set_xlim(-half_range, half_range)
    ax.set_xlabel("y − y0_stationary (lattice units a)" if y_centre is not None
                  else "y (lattice units a)")
    ax.set_ylabel("D(y): fraction of realizations moved")
    ax.grid(True, alpha=0.25)
    ax.legend(fontsize=7, loc="upper left")


def plot_run(wg: pd.DataFrame, prof: pd.DataFrame, gammas: dict[int, float], title: str) -> Figure:
    """The two-panel figure of ``splitbottom band run``: w(γ) and surface profiles with fits."""
    fig, axes = new_figure(1, 2)
    a, b = axes[0]
    plot_wgamma(a, wg, normalized=False)
    ws = wg.attrs.get("w_stationary_lattice")
    if ws:
        a.axhline(ws, color="k", lw=0.8, ls="--", label=f"w_stationary = {ws:.2f} a")
        a.legend(fontsize=8)
    a.set_title("zone width vs strain", fontsize=10)
    y0 = wg.attrs.get("y0_stationary_lattice")
    half = 4 * max(np.nanmax(prof["w_lattice"]) if len(prof) else 1.0, ws or 1.0)
    plot_profiles(b, prof, gammas=gammas, y_centre=y0, half_range=half)
    b.set_title("surface profiles (points) and erf fits (lines)", fontsize=10)
    fig.suptitle(title, fontsize=10)
    return fig


def _cmap(n: int):
    cm = colormaps["viridis"]
    return [cm(x) for x in np.linspace(0.0, 0.85, max(n, 1))]
