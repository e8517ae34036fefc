"""Exact ensemble profiles of the band model from histograms of path columns, and their erf fits.

The definitions (moved fraction, its error, the sandwich error of the width) are those of
:mod:`analysis.band`.  All lengths are in lattice units ``a``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace

import numpy as np

from analysis.erffit import ErfFit, edge_noise_for, erf_profile, fit_width

__all__ = [
    "fit_profile",
    "profile_covariance",
    "quarter_circle",
    "select_events",
    "surface_profile",
]


def surface_profile(hist, n_real, geometry: str = "straight"):
    """Exact ensemble displacement profile from a histogram of path columns.

    Parameters
    ----------
    hist : array_like, shape (..., W)
        Counts of the path's column per lattice column (any leading shape, e.g. one row per
        event).  Non-negative.
    n_real : int or array_like, shape (...)
        Number of realizations each histogram row sums over (``R`` for the surface; the row sum
        for bulk rows).  Rows with ``n_real == 0`` give NaN.
    geometry : {"straight", "cylinder"}
        Straight cell: sites with larger ``y`` than the path move.  Cylinder: sites with smaller
        ``y`` (smaller radius, the disk side) move.

    Returns
    -------
    d : numpy.ndarray, shape (..., W)
        Fraction of realizations in which the site moved (the path's own site counts ½).
    d_err : numpy.ndarray, shape (..., W)
        Standard error of ``d`` (floored at half a realization, see the module docstring).

    Raises
    ------
    ValueError
        For negative counts, an unknown geometry or histograms with more counts than
        ``n_real``.
    """
    h = np.asarray(hist, dtype=float)
    if h.ndim < 1 or h.shape[-1] < 1:
        raise ValueError(f"hist must have a last axis of columns, got shape {h.shape}")
    if np.any(h < 0):
        raise ValueError("hist: counts must be >= 0")
    if geometry not in ("straight", "cylinder"):
        raise ValueError(f"geometry must be 'straight' or 'cylinder', got {geometry!r}")
    n = np.asarray(n_real, dtype=float)
    n = np.broadcast_to(n, h.shape[:-1])[..., None]
    total = h.sum(axis=-1, keepdims=True)
    if np.any(total > n * (1 + 1e-12)):
        raise ValueError("hist: a row holds more counts than n_real")
    if geometry == "cylinder":
        h = h[..., ::-1]
    below = np.cumsum(h, axis=-1) - h  # paths strictly left of y (right of y for the cylinder)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = (below + 0.5 * h) / n
        second = (below + 0.25 * h) / n  # E[X^2] with X in {1, 1/2, 0}
        var = np.clip(second - d * d, 0.0, None)
        p = 0.5 / n
        var = np.maximum(var, p * (1 - p))
        d_err = np.sqrt(var / n)
    if geometry == "cylinder":
        d, d_err = d[..., ::-1], d_err[..., ::-1]
    # the cumulative sum above counts paths left of y; in the straight cell those sites are
    # right of the path and moved.
    bad = (n[..., 0] <= 0)
    d[bad] = np.nan
    d_err[bad] = np.nan
    return d, d_err


def profile_covariance(d, p, n):
    """Exact covariance matrix of a moved-fraction profile of ``n`` independent paths.

    A realization contributes ``X(y) ∈ {1, ½, 0}``; for two sites the product ``X(y1)X(y2)``
    equals the value at the site farther on the moving side, so
    ``Cov = (min(D_i, D_j) − D_i D_j − δ_ij p_i / 4) / n`` with ``p`` the fraction of paths in
    each column.

    Parameters
    ----------
    d : array_like, shape (W,)
        Moved fraction (monotonic).
    p : array_like, shape (W,)
        Fraction of the paths through each column.
    n : float
        Number of paths.

    Returns
    -------
    numpy.ndarray, shape (W, W)
    """
    d = np.asarray(d, dtype=float)
    cov = np.minimum.outer(d, d) - np.multiply.outer(d, d)
    cov[np.diag_indices_from(cov)] -= 0.25 * np.asarray(p, dtype=float)
    return cov / n


def fit_profile(y, d, geometry: str, p=None, n=None, d_err=None, bin_width=None,
                absolute_sigma=True) -> ErfFit:
    """Zone width of a moved-fraction profile (:func:`analysis.erffit.fit_width`, the
    package's one estimator); the cylinder's is reflected (1 − D).

    The errors come from ``d_err`` (independent points); when the column fractions ``p`` of
    ``n`` independent paths are given, from the exact covariance of the profile
    (:func:`profile_covariance`) instead: the points of a cumulative profile are strongly
    correlated, and independent errors would misstate the error of ``w``.

    Parameters
    ----------
    y : numpy.ndarray, shape (W,)
        Column positions.
    d : numpy.ndarray, shape (W,)
        Moved fraction (:func:`surface_profile`).
    geometry : {"straight", "cylinder"}
    p : numpy.ndarray, shape (W,), optional
        Fraction of the paths through each column (for the exact covariance).
    n : float, optional
        Number of independent paths behind ``d``.
    d_err : numpy.ndarray, shape (W,), optional
        Standard errors of ``d`` (:func:`surface_profile`); no errors when None (and no
        ``p``).
    bin_width : float, optional
        Correct the width for averaging over bins of this width (see
        :func:`analysis.erffit.fit_width`); the band model's own widths are not corrected
        (its lattice sites are the model, not bins of an analysis).
    absolute_sigma : bool
        False (with ``d_err`` and no ``p``): the errors are scaled by ``sqrt(χ²/dof)`` of the
        residuals from the erf of the width and centre found, as a least-squares fit with
        relative weights would (for correlated points such as a window of events).

    Returns
    -------
    analysis.erffit.ErfFit
    """
    target = d if geometry == "straight" else 1.0 - d
    if p is None:
        fit = fit_width(y, target, d_err, bin_width=bin_width,
                        edge_noise=edge_noise_for(geometry))
        if absolute_sigma or d_err is None or not fit.ok:
            return fit
        return _scaled_by_residuals(fit, y, target, d_err, bin_width)
    good = np.isfinite(target) & (np.isfinite(d_err) if d_err is not None else True)
    cov = profile_covariance(np.asarray(d, float)[good], np.asarray(p, float)[good], n)
    return fit_width(np.asarray(y, float)[good], target[good], None, bin_width=bin_width,
                     cov=cov, edge_noise=edge_noise_for(geometry))


def _scaled_by_residuals(fit: ErfFit, y, target, d_err, bin_width) -> ErfFit:
    """``fit`` with its errors scaled by ``sqrt(χ²/dof)`` of the residuals from its erf."""
    y, target, d_err = (np.asarray(a, float) for a in (y, target, d_err))
    good = np.isfinite(target) & np.isfinite(d_err) & (d_err > 0)
    w_raw = fit.w if bin_width is None else float(np.sqrt(fit.w**2 + bin_width**2 / 12.0))
    r = (target[good] - erf_profile(y[good], fit.y0, w_raw)) / d_err[good]
    dof = max(int(good.sum()) - 2, 1)
    scale = float(np.sqrt(np.sum(r * r) / dof))
    return replace(fit, w_err=fit.w_err * scale, y0_err=fit.y0_err * scale)


def quarter_circle(z_over_h):
    """The quarter-circle bulk zone profile ``w(z)/w_top = sqrt(1 − (1 − z/H)²)``.

    Parameters
    ----------
    z_over_h : array_like
        Height above the bottom over the filling height, in [0, 1].

    Returns
    -------
    numpy.ndarray
        The normalised width; 0 at the split (z = 0) and 1 at the surface.
    """
    x = np.clip(np.asarray(z_over_h, dtype=float), 0.0, 1.0)
    return np.sqrt(1.0 - (1.0 - x) ** 2)


def select_events(
    T: int,
    events: Iterable[int] | None = None,
    every: int | None = None,
    n_log: int | None = None,
) -> np.ndarray:
    """Choose the (1-based) events to analyse.

    Parameters
    ----------
    T : int
        Number of events of the run.
    events : iterable of int, optional
        Explicit events, 1..T.
    every : int, optional
        Every ``every``-th event (``every, 2·every, ...``) plus the last one.
    n_log : int, optional
        About ``n_log`` log-spaced events from 1 to T (duplicates removed).

    Returns
    -------
    numpy.ndarray of int64
        Sorted unique events; all events 1..T when no option is given.

    Raises
    ------
    ValueError
        For more than one option, events outside 1..T, ``every < 1`` or ``n_log < 1``.
    """
    given = [o is not None for o in (events, every, n_log)]
    if sum(given) > 1:
        raise ValueError("select_events: give at most one of events, every, n_log")
    if T < 1:
        raise ValueError(f"T must be >= 1, got {T}")
    if events is not None:
        ev = np.unique(np.asarray(list(events), dtype=np.int64))
        if ev.size and (ev[0] < 1 or ev[-1] > T):
            raise ValueError(f"events must lie in 1..{T}, got {ev[0]}..{ev[-1]}")
        return ev
    if every is not None:
        if int(every) < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        ev = np.arange(int(every), T + 1, int(every), dtype=np.int64)
        return np.unique(np.append(ev, T))
    if n_log is not None:
        if int(n_log) < 1:
            raise ValueError(f"n_log must be >= 1, got {n_log}")
        ev = np.rint(np.geomspace(1, T, int(n_log))).astype(np.int64)
        return np.unique(ev)
    return np.arange(1, T + 1, dtype=np.int64)
