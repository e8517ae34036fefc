"""What a calibration is fitted to: a pooled curve and, optionally, the realizations behind it.

A :class:`CalibrationTarget` holds

- ``curve``: the pooled w(γ) of an ensemble (or one run's): columns ``gamma`` [1], ``w`` [d],
  ``w_err`` [d] (the ensemble's jackknife error of w per point; optional), ``gamma_err`` [1]
  (optional);
- ``realizations``: the per-realization inputs of the pool (any objects, e.g. each
  realization's widths table or run directory), opaque to the calibration;
- ``pool``: ``pool(realizations_subset) -> curve`` (a table like ``curve``), called by the
  bootstrap with realizations drawn with replacement (a realization may appear twice).

:func:`curve_from_widths` turns a widths table (a single run's ``widths.csv`` with
``gamma [1]``, ``surface: w``, ``surface: w_err``, ``surface: ok``; or a pooled ensemble table
with ``gamma [1]``, ``gamma_err``, ``w [m]``, ``w_err``) into such a curve, and
:func:`mean_pool` is a stand-in pool for per-realization curves (the mean of w over
realizations at each pair, its standard error as ``w_err``); the real ensemble pool fits the
pooled profiles instead and is passed in by the caller.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["CalibrationTarget", "as_target", "curve_from_widths", "mean_pool"]


@dataclass
class CalibrationTarget:
    """A measured curve to calibrate against, with the realizations it was pooled from.

    Parameters
    ----------
    curve : pandas.DataFrame
        The pooled curve: ``gamma`` [1], ``w`` [d], optional ``w_err`` [d] and ``gamma_err``.
    realizations : sequence, optional
        Per-realization inputs of ``pool`` (needed, with ``pool``, for the bootstrap).
    pool : callable, optional
        ``pool(list_of_realizations) -> pandas.DataFrame`` with the columns of ``curve``.
    meta : dict
        Free metadata (source, height, ...), not used by the fit.
    """

    curve: pd.DataFrame
    realizations: Sequence[Any] | None = None
    pool: Callable[[Sequence[Any]], pd.DataFrame] | None = None
    meta: dict = field(default_factory=dict)

    @property
    def n_realizations(self) -> int:
        """Number of realizations (1 when none are given: a single run)."""
        return len(self.realizations) if self.realizations is not None else 1

    @property
    def can_bootstrap(self) -> bool:
        """True when there are >= 2 realizations and a pool to re-pool them."""
        return self.pool is not None and self.realizations is not None \
            and len(self.realizations) >= 2


def as_target(curve_or_target) -> CalibrationTarget:
    """A :class:`CalibrationTarget` from a target or a bare curve (no realizations).

    Parameters
    ----------
    curve_or_target : CalibrationTarget or pandas.DataFrame

    Returns
    -------
    CalibrationTarget
    """
    if isinstance(curve_or_target, CalibrationTarget):
        return curve_or_target
    return CalibrationTarget(curve=curve_or_target)


def curve_from_widths(widths: pd.DataFrame, d: float) -> pd.DataFrame:
    """The calibration curve (w in grain diameters) of a widths table.

    Parameters
    ----------
    widths : pandas.DataFrame
        Either a pooled ensemble table (``gamma [1]``, ``w [m]``, optional ``w_err`` [m],
        ``gamma_err``, ``pair``) or a single run's ``widths.csv`` (``gamma [1]``,
        ``surface: w`` [m], optional ``surface: w_err`` [m] and ``surface: ok``).
    d : float
        Grain diameter [m].

    Returns
    -------
    pandas.DataFrame
        ``gamma``, ``w``, ``w_err`` (NaN when absent) in d, ``gamma_err`` when given, and
        ``pair`` when given; rows whose fit failed (``surface: ok`` false, or non-finite w)
        are left out.
    """
    if not (np.isfinite(d) and d > 0):
        raise ValueError(f"curve_from_widths: d = {d!r} is invalid: allowed a grain diameter "
                         f"> 0 in m")
    if "w [m]" in widths.columns:
        w, we = widths["w [m]"], widths.get("w_err")
    elif "surface: w" in widths.columns:
        w, we = widths["surface: w"], widths.get("surface: w_err")
    else:
        raise ValueError(f"curve_from_widths: no width column ('w [m]' or 'surface: w'); have "
                         f"{list(widths.columns)}")
    if "gamma [1]" not in widths.columns:
        raise ValueError(f"curve_from_widths: column 'gamma [1]' is missing; have "
                         f"{list(widths.columns)}")
    out = pd.DataFrame({"gamma": widths["gamma [1]"].to_numpy(float),
                        "w": w.to_numpy(float) / d,
                        "w_err": (we.to_numpy(float) / d if we is not None
                                  else np.full(len(widths), np.nan))})
    if "gamma_err" in widths.columns:
        out["gamma_err"] = widths["gamma_err"].to_numpy(float)
    if "pair" in widths.columns:
        out["pair"] = widths["pair"].to_numpy()
    ok = np.isfinite(out["w"].to_numpy()) & np.isfinite(out["gamma"].to_numpy())
    if "surface: ok" in widths.columns:
        ok &= widths["surface: ok"].astype(bool).to_numpy()
    return out[ok].reset_index(drop=True)


def mean_pool(curves: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Stand-in pool: mean w and γ over per-realization curves, with standard errors.

    The realizations must share their frame pairs (same case, different seeds): rows are
    matched by ``pair`` when every curve has it, else by position (the shortest length).

    Parameters
    ----------
    curves : sequence of pandas.DataFrame
        Per-realization curves (``gamma``, ``w`` [d]); a curve may appear more than once.

    Returns
    -------
    pandas.DataFrame
        ``gamma``, ``w``, ``w_err`` (standard error over the curves, ``ddof = 1``) and
        ``gamma_err``; ``w_err`` is NaN for a single curve.
    """
    if len(curves) == 0:
        raise ValueError("mean_pool: no curves")
    if all("pair" in c.columns for c in curves):
        common = set(curves[0]["pair"])
        for c in curves[1:]:
            common &= set(c["pair"])
        pairs = sorted(common)
        stack = [c.set_index("pair").loc[pairs] for c in curves]
    else:
        n = min(len(c) for c in curves)
        stack = [c.iloc[:n].reset_index(drop=True) for c in curves]
    g = np.stack([s["gamma"].to_numpy(float) for s in stack])
    w = np.stack([s["w"].to_numpy(float) for s in stack])
    k = len(curves)
    se = (lambda a: a.std(axis=0, ddof=1) / np.sqrt(k)) if k > 1 else (
        lambda a: np.full(a.shape[1], np.nan))
    return pd.DataFrame({"gamma": g.mean(axis=0), "w": w.mean(axis=0), "w_err": se(w),
                         "gamma_err": se(g)})
