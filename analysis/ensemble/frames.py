"""Per-frame observables of an ensemble: the packing fraction in the zone centre and the rod
order (S, Θ_av), averaged over the realizations frame by frame.

Each realization's analysis writes one row per frame (``density.csv``: timestep, γ,
``phi_zone [1]``; ``order.csv`` for rods: γ, S, Θ_av, ...).  The realizations of an ensemble
share their frames (the pooling of the profiles checks it), so frame k of every realization
belongs to the same strain of the shear; the ensemble value at frame k is the mean over the
realizations, its error the standard error of that mean (the spread over realizations /
sqrt(N), NaN for one realization), and its γ the pooled strain of frame k
(:attr:`analysis.ensemble.pool.PoolEstimate.gamma_frames`) — the same γ as the pooled w(γ).
Each realization measures its quantity in its own zone centre, y0_s ± the zone half-width.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.io.tables import read_table

__all__ = ["err_column", "frame_means"]

#: Columns that describe the frame, not a measured quantity.
_FRAME_COLUMNS = ("timestep", "gamma [1]")


def err_column(col: str, suffix: str = "err") -> str:
    """``"phi_zone [1]"`` → ``"phi_zone_err [1]"`` (the tables' naming of errors; ``suffix``
    ``"min"``/``"max"`` names the realizations' range)."""
    m = re.fullmatch(r"(.*?) (\[.*\])", col)
    return f"{m.group(1)}_{suffix} {m.group(2)}" if m else f"{col}_{suffix}"


def frame_means(sources, name: str, gamma_frames) -> pd.DataFrame | None:
    """Mean and standard error over realizations of a per-frame table.

    Parameters
    ----------
    sources : sequence of path-like
        The realizations' analysis directories.
    name : str
        The table in each, e.g. ``"density.csv"`` or ``"order.csv"``.
    gamma_frames : array_like, shape (K + 1,)
        The ensemble's pooled strain at each frame.

    Returns
    -------
    pandas.DataFrame or None
        ``timestep`` (when the tables have it), ``gamma [1]`` (pooled), and for each numeric
        quantity ``Q [u]`` its mean, ``Q_err [u]`` and ``Q_min [u]``/``Q_max [u]`` over the
        realizations; ``n_realizations``.  None when a realization has no such table (order
        tables exist for rods only).

    Raises
    ------
    ValueError
        The tables' frames differ (row count or timesteps), or their frame count is not
        ``len(gamma_frames)``; the message names the file.
    """
    paths = [Path(s) / name for s in sources]
    if not paths or not all(p.is_file() for p in paths):
        return None
    tables = [read_table(p) for p in paths]
    gamma_frames = np.asarray(gamma_frames, dtype=float)
    ref = tables[0]
    for p, t in zip(paths, tables, strict=True):
        if len(t) != gamma_frames.size:
            raise ValueError(f"{p}: {len(t)} frames, expected {gamma_frames.size} (the "
                             "ensemble's frames; re-analyse the realization)")
        if list(t.columns) != list(ref.columns):
            raise ValueError(f"{p}: columns {list(t.columns)}, expected those of {paths[0]}: "
                             f"{list(ref.columns)}")
        if "timestep" in t and not np.array_equal(t["timestep"], ref["timestep"]):
            raise ValueError(f"{p}: timesteps differ from {paths[0]}'s (the realizations of "
                             "an ensemble must share their frames)")
    out = {}
    if "timestep" in ref:
        out["timestep"] = ref["timestep"].to_numpy()
    out["gamma [1]"] = gamma_frames
    for col in ref.columns:
        if col in _FRAME_COLUMNS or not pd.api.types.is_numeric_dtype(ref[col]):
            continue
        stack = np.stack([t[col].to_numpy(dtype=float) for t in tables])
        good = np.isfinite(stack).sum(axis=0)
        with warnings.catch_warnings():  # a frame without finite values gives NaN, quietly
            warnings.simplefilter("ignore", RuntimeWarning)
            out[col] = np.nanmean(stack, axis=0)
            sd = np.nanstd(stack, axis=0, ddof=1)
            out[err_column(col)] = np.where(good > 1, sd / np.sqrt(np.maximum(good, 1)),
                                            np.nan)
            out[err_column(col, "min")] = np.nanmin(stack, axis=0)
            out[err_column(col, "max")] = np.nanmax(stack, axis=0)
    out["n_realizations"] = len(tables)
    return pd.DataFrame(out)
