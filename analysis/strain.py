"""The paper's strain: local shear strain averaged inside the stationary zone.

The paper defines the strain γ of a shear step as the local strain averaged over the region of
the final (stationary) zone, ``[y0 − w_s, y0 + w_s]``.  The same two functions serve DEM,
experiment and the band model, so that all w(γ) curves share one definition.
"""

from __future__ import annotations

import numpy as np

__all__ = ["local_strain", "zone_strain"]


def local_strain(y, u):
    """Local shear strain du/dy of a displacement profile.

    Parameters
    ----------
    y : array_like, shape (n,)
        Strictly increasing bin centres along the shear gradient.
    u : array_like, shape (..., n)
        Displacement along the flow (same length unit as ``y``), one profile per leading index.

    Returns
    -------
    numpy.ndarray, shape (..., n)
        Second-order finite-difference gradient (``numpy.gradient``); dimensionless.
    """
    y = _check_y(y)
    u = np.asarray(u, dtype=float)
    if u.shape[-1] != y.size:
        raise ValueError(f"local_strain: u must end with the length of y ({y.size}), got {u.shape}")
    return np.gradient(u, y, axis=-1)


def zone_strain(y, local, y0, w_s):
    """Average local strain inside the stationary zone ``[y0 − w_s, y0 + w_s]``.

    Each value of ``local`` belongs to the cell around its bin centre (cell edges half-way
    between neighbouring centres, the outer cells symmetric); the average weights every cell by
    its overlap with the zone, so a lattice column or a DEM bin that is half inside counts half.

    Parameters
    ----------
    y : array_like, shape (n,)
        Strictly increasing bin centres.
    local : array_like, shape (..., n)
        Local strain per bin (for the band model: accumulated δ/a per column).
    y0, w_s : float
        Centre and width of the stationary zone (``w_s > 0``), unit of ``y``.

    Returns
    -------
    numpy.ndarray or float
        The zone-averaged strain, one value per leading index of ``local``.
    """
    y = _check_y(y)
    local = np.asarray(local, dtype=float)
    if local.shape[-1] != y.size:
        raise ValueError(
            f"zone_strain: local must end with the length of y ({y.size}), got {local.shape}"
        )
    if not (np.isfinite(w_s) and w_s > 0):
        raise ValueError(f"zone_strain: w_s must be a finite width > 0, got {w_s}")
    if not np.isfinite(y0):
        raise ValueError(f"zone_strain: y0 must be finite, got {y0}")
    if y.size == 1:
        edges = np.array([y[0] - 0.5, y[0] + 0.5])
    else:
        mid = 0.5 * (y[1:] + y[:-1])
        edges = np.concatenate([[2 * y[0] - mid[0]], mid, [2 * y[-1] - mid[-1]]])
    lo, hi = y0 - w_s, y0 + w_s
    overlap = np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None)
    total = overlap.sum()
    if total <= 0:
        raise ValueError(
            f"zone_strain: the zone [{lo:g}, {hi:g}] does not overlap the bins "
            f"[{edges[0]:g}, {edges[-1]:g}]"
        )
    return local @ overlap / total


def _check_y(y) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or y.size == 0:
        raise ValueError(f"y must be a non-empty 1-D array, got shape {y.shape}")
    if y.size > 1 and not np.all(np.diff(y) > 0):
        raise ValueError("y must be strictly increasing")
    return y
