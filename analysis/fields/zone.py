"""The shear zone in the bulk from the coarse-grained velocity: w(z) and its centre.

At every height z of a :class:`~analysis.fields.Fields` grid the velocity across the cell is
normalised by the drive, ``D(a) = (u − u_fixed) / drive`` (``1 − D`` when it falls with a,
as for the cylinder), and the erf zone profile is fitted with :func:`analysis.fit.fit_erf`,
the one erf estimator of the package.  The kernel smooths an erf of width w into one of width
``sqrt(w² + s²)`` (s = :attr:`Kernel.std`); the fit removes it with the same correction that
removes a bin's box average, passing the equivalent bin width ``b = √12 s`` (``b²/12 = s²``).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from analysis.fit import fit_erf

__all__ = ["zone_width_profile"]


def zone_width_profile(fields, drive: float, fixed: float = 0.0, min_points: int = 5
                       ) -> pd.DataFrame:
    """Fit the zone width and centre at every height of a field.

    Parameters
    ----------
    fields : analysis.fields.Fields
        Coarse-grained fields (velocity in m/s or rad/s).
    drive : float
        Velocity of the moving side relative to the fixed one (``slider_speed`` or ``omega``).
    fixed : float
        Velocity of the fixed side.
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
        fit = fit_erf(a, d, bin_width=b)
        rows.append({"z [m]": z, "w [m]": fit.w, "w_err [m]": fit.w_err, "y0 [m]": fit.y0,
                     "y0_err [m]": fit.y0_err, "ok": fit.ok, "reason": fit.reason})
    return pd.DataFrame(rows, columns=["z [m]", "w [m]", "w_err [m]", "y0 [m]", "y0_err [m]",
                                       "ok", "reason"])
