"""The shear zone in the bulk from the coarse-grained velocity: w(z) and its centre.

At every height z of a :class:`~analysis.fields.Fields` grid the velocity across the cell is
normalised by the drive, ``D(a) = (u − u_fixed) / drive`` (``1 − D`` when it falls with a,
as for the cylinder), and the zone width is :func:`analysis.erffit.fit_width`,
the one erf estimator of the package.  The kernel smooths an erf of width w into one of width
``sqrt(w² + s²)`` (s = :attr:`Kernel.std`); the fit removes it with the same correction that
removes a bin's box average, passing the equivalent bin width ``b = √12 s`` (``b²/12 = s²``).

:func:`bulk_zone` compares that w(z) with the quarter circle of the stationary bulk zone,
``w(z) = w_top sqrt(1 − (1 − z/H)²)`` (:func:`analysis.band.quarter_circle`), with the bed
height H measured from the packing fraction (where the column's φ falls to half its bulk
value) and ``w_top`` fitted by least squares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.band.profiles import quarter_circle
from analysis.erffit import fit_width

__all__ = ["BulkZone", "bed_height", "bulk_zone", "zone_width_profile"]


def zone_width_profile(fields, drive: float, fixed: float = 0.0, min_points: int = 5
                       ) -> pd.DataFrame:
    """Fit the zone width and centre at every height of a field.

    Parameters
    ----------
    fields : analysis.fields.Fields
        Coarse-grained fields (velocity in m/s or rad/s).
    drive : float
        The drive: speed [m/s] of the moving side relative to the fixed one (straight,
        ``CellParams.speed``) or angular velocity [rad/s] of the disk (cylinder,
        ``CellParams.angular_velocity``).
    fixed : float
        Straight cell: speed of the fixed side [m/s] (``CellParams.fixed_speed``); 0 for the
        cylinder.
    min_points : int
        Heights with fewer grid points reached by grains are skipped.

    Returns
    -------
    pandas.DataFrame
        One row per height: ``z [m]``, ``w [m]``, ``w_err [m]``, ``y0 [m]`` (the centre, r0
        in the cylinder), ``y0_err [m]``, ``ok``, ``reason``.
    """
    if not (math.isfinite(drive) and drive != 0):
        raise ValueError(f"drive = {drive!r} is invalid: allowed a finite number != 0")
    b = math.sqrt(12.0) * fields.kernel.std
    rows = []
    for j, z in enumerate(fields.z):
        u = fields.velocity[:, j]
        ok = np.isfinite(u)
        if ok.sum() < min_points:
            continue
        a, d = fields.a[ok], (u[ok] - fixed) / drive
        if np.polyfit(a, d, 1)[0] < 0:
            d = 1.0 - d
        fit = fit_width(a, d, bin_width=b)
        rows.append({"z [m]": z, "w [m]": fit.w, "w_err [m]": fit.w_err, "y0 [m]": fit.y0,
                     "y0_err [m]": fit.y0_err, "ok": fit.ok, "reason": fit.reason})
    return pd.DataFrame(rows, columns=["z [m]", "w [m]", "w_err [m]", "y0 [m]", "y0_err [m]",
                                       "ok", "reason"])


def bed_height(fields, z_bottom: float, a_range=None) -> float:
    """Height of the bed's free surface above ``z_bottom`` [m] from the packing fraction.

    The column profile ``φ(z)`` (the mean over a, within ``a_range`` when given) is compared
    with its bulk value (the median over the rows between a quarter and a half of the
    highest row where φ is positive); the surface is where φ falls through half of it
    (linear interpolation between grid rows).  The kernel smooths the surface step
    symmetrically, so the half-value height is the step's position.

    Parameters
    ----------
    fields : analysis.fields.Fields
        Coarse-grained fields.
    z_bottom : float
        Height of the split (the top of the base) [m].
    a_range : (float, float), optional
        Restrict the column average to ``a_range[0] < a < a_range[1]`` [m].

    Returns
    -------
    float
    """
    sel = np.ones(fields.a.size, bool) if a_range is None else (
        (fields.a > a_range[0]) & (fields.a < a_range[1]))
    col = np.nanmean(np.nan_to_num(fields.packing[sel]), axis=0)
    z = fields.z
    filled = np.flatnonzero(col > 0)
    if filled.size < 4:
        raise ValueError("bed height: fewer than 4 grid rows hold grains")
    z_hi = z[filled[-1]]
    mid = (z > z_bottom + 0.25 * (z_hi - z_bottom)) & (z < z_bottom + 0.5 * (z_hi - z_bottom))
    half = 0.5 * float(np.median(col[mid]))
    above = np.flatnonzero((col < half) & (z > z_bottom + 0.5 * (z_hi - z_bottom)))
    if above.size == 0 or above[0] == 0:
        raise ValueError("bed height: φ does not fall to half its bulk value below the top "
                         "of the grid")
    j = above[0]
    frac = (col[j - 1] - half) / (col[j - 1] - col[j])
    return float(z[j - 1] + frac * (z[j] - z[j - 1]) - z_bottom)


@dataclass
class BulkZone:
    """The bulk zone profile w(z) against the quarter circle.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per fitted height: the columns of :func:`zone_width_profile` and
        ``z_over_H`` (height above the split over H), ``w_over_w_top`` and
        ``quarter_circle`` (its value at ``z_over_H``).
    height : float
        Bed height H above the split [m] (:func:`bed_height`).
    w_top : float
        ``w_top`` [m] of the least-squares fit ``w = w_top · quarter_circle(z/H)``.
    rms : float
        Root-mean-square of ``w/w_top − quarter_circle`` over the rows used.
    """

    table: pd.DataFrame
    height: float
    w_top: float
    rms: float


def bulk_zone(fields, drive: float, z_bottom: float, fixed: float = 0.0,
              a_range=None) -> BulkZone:
    """Fit w(z) at every height below the surface and compare it with the quarter circle.

    Parameters
    ----------
    fields : analysis.fields.Fields
        Coarse-grained fields averaged over the stationary state.
    drive, fixed : float
        As for :func:`zone_width_profile`.
    z_bottom : float
        Height of the split [m] (``CellParams.z_bottom``).
    a_range : (float, float), optional
        Columns used for the bed height (:func:`bed_height`).

    Returns
    -------
    BulkZone
        Rows with ``0 < z − z_bottom < H`` and a successful fit.
    """
    height = bed_height(fields, z_bottom, a_range)
    table = zone_width_profile(fields, drive, fixed)
    zh = (table["z [m]"] - z_bottom) / height
    table = table[(zh > 0) & (zh < 1) & table["ok"]].copy()
    if len(table) < 3:
        raise ValueError(f"bulk zone: only {len(table)} heights below the surface fitted")
    table["z_over_H"] = (table["z [m]"] - z_bottom) / height
    q = quarter_circle(table["z_over_H"].to_numpy())
    w = table["w [m]"].to_numpy()
    w_top = float(np.sum(w * q) / np.sum(q * q))
    table["w_over_w_top"] = w / w_top
    table["quarter_circle"] = q
    rms = float(np.sqrt(np.mean((w / w_top - q) ** 2)))
    return BulkZone(table.reset_index(drop=True), height, w_top, rms)
