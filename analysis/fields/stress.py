"""Contact stress and friction μ = τ/p from pair forces (Weinhart et al. 2012).

A contact between grains 1 and 2 with force ``f`` on grain 1 and branch vector
``b = x_1 − x_2`` contributes along the segment from ``x_1`` to ``x_2`` (the branch-vector
line integral, which keeps the stress exact for kernels narrower than a grain)::

    σ_αβ(a, z) = Σ_contacts f_α b_β ∫₀¹ ψ(a − a(s), z − z(s)) ds / L,   x(s) = x_1 − s b

with ``L = L_x`` (straight cell) or ``L = Δθ r`` (cylinder, the θ-average, as for the packing
fraction); ``σ`` is compressive-positive (``f`` repulsive on grain 1 points along ``b``).  In
the cylinder ``f`` and ``b`` are taken in the local basis ``(e_r, e_θ, e_z)`` at the contact
midpoint, so ``σ`` is in ``(r, θ, z)``.  The integral is a Gauss–Legendre sum of ``n_quad``
points, each deposited with :func:`analysis.fields.kernels.deposit`.

Pressure ``p = tr σ / 3``, shear stress on the flow direction (x, θ)
``τ = sqrt(s_{1,a}² + s_{1,z}²)`` of the symmetric part ``s = (σ + σᵀ)/2``, friction
``μ = τ/p``.  Only grain–grain contacts enter (``compute pair/gran/local``): those between
flowing grains and with the grains of the rough base (real forces), not those among base
grains (see :func:`contacts_of_frame`); contacts with mesh walls are not in that output and
are excluded: read σ only farther than a kernel radius from the side walls and the base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.fields.kernels import Grid, Kernel, deposit

__all__ = ["CONTACT_COLUMNS", "Stress", "contact_stress", "contacts_of_frame"]

#: The columns of the dem_cases contact dump (``output.dumps = ["contacts"]``):
#: ``compute pair/gran/local pos id force``.
CONTACT_COLUMNS = ("x1", "y1", "z1", "x2", "y2", "z2", "id1", "id2", "periodic",
                   "fx", "fy", "fz")


@dataclass
class Stress:
    """Coarse-grained contact stress on a grid.

    Attributes
    ----------
    geometry : str
        ``"straight"`` (basis x, y, z) or ``"cylinder"`` (basis r, θ, z).
    a, z : numpy.ndarray
        Grid centres [m].
    sigma : numpy.ndarray, shape (3, 3, na, nz)
        Stress tensor [Pa], compressive positive.
    n_samples : int
        Frames averaged.
    """

    geometry: str
    a: np.ndarray
    z: np.ndarray
    sigma: np.ndarray
    n_samples: int

    @property
    def pressure(self) -> np.ndarray:
        """``p = tr σ / 3`` [Pa]."""
        return np.trace(self.sigma) / 3.0

    @property
    def shear_stress(self) -> np.ndarray:
        """``τ`` [Pa] on the flow direction (x or θ) of the symmetric part of σ."""
        s = 0.5 * (self.sigma + np.swapaxes(self.sigma, 0, 1))
        flow = 0 if self.geometry == "straight" else 1
        others = [k for k in range(3) if k != flow]
        return np.hypot(s[flow, others[0]], s[flow, others[1]])

    @property
    def mu(self) -> np.ndarray:
        """``μ = τ / p`` (NaN where p ≤ 0)."""
        p = self.pressure
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(p > 0, self.shear_stress / p, np.nan)


def contacts_of_frame(frame, box=None, periodic=None, ids=None):
    """``(x1, x2, f)`` arrays of shape (m, 3) from a frame of the contact dump.

    Parameters
    ----------
    frame : analysis.io.Frame
        A ``dump local`` frame with :data:`CONTACT_COLUMNS` (or named ``c_pairs[1..12]``).
    box, periodic : optional
        Box bounds (3, 2) and periodic axes; default the frame's.  The branch vector uses the
        minimum image along periodic axes.
    ids : array_like of int, optional
        Ids of the flowing grains: only contacts with at least one of them are kept.  The
        grains of the rough base are frozen in place and overlap each other by up to half a
        diameter, so their mutual "forces" are large and meaningless (measured on
        ``tiny_spheres_straight``: 1.3 N against 2·10⁻⁴ N between flowing grains); pass the
        ids of ``CellParams.types`` to drop them.

    Returns
    -------
    x1, x2, force : numpy.ndarray
    """
    cols = list(frame.columns)
    names = CONTACT_COLUMNS if "x1" in cols else tuple(f"c_pairs[{k}]" for k in range(1, 13))
    missing = [n for n in names if n not in cols]
    if missing:
        raise ValueError(f"contact dump {getattr(frame, 'source', '')}: columns {missing} "
                         f"missing; has {cols}")
    get = [np.asarray(frame[n], float) for n in names]
    if ids is not None:
        ids = np.asarray(ids, np.int64)
        keep = np.isin(get[6].astype(np.int64), ids) | np.isin(get[7].astype(np.int64), ids)
        get = [g[keep] for g in get]
    x1 = np.column_stack(get[0:3])
    x2 = np.column_stack(get[3:6])
    f = np.column_stack(get[9:12])
    box = frame.box if box is None else box
    periodic = frame.periodic if periodic is None else periodic
    if periodic is not None and np.any(periodic):
        length = np.asarray(box, float)[:, 1] - np.asarray(box, float)[:, 0]
        b = x1 - x2
        for ax in np.flatnonzero(periodic):
            x2[:, ax] = x1[:, ax] - (b[:, ax] - length[ax] * np.round(b[:, ax] / length[ax]))
    return x1, x2, f


def _local_basis(x1, x2, f, axis):
    """Force and branch vector in (e_r, e_θ, e_z) at the contact midpoints."""
    mid = 0.5 * (x1 + x2)
    dx, dy = mid[:, 0] - axis[0], mid[:, 1] - axis[1]
    r = np.hypot(dx, dy)
    cos, sin = dx / r, dy / r

    def rot(v):
        return np.column_stack([cos * v[:, 0] + sin * v[:, 1], -sin * v[:, 0] + cos * v[:, 1],
                                v[:, 2]])

    return rot(f), rot(x1 - x2)


def contact_stress(samples, grid: Grid, kernel: Kernel, geometry: str = "straight",
                   length: float = 1.0, theta_extent: float = 2 * math.pi, axis=(0.0, 0.0),
                   n_quad: int = 5) -> Stress:
    """Coarse-grained contact stress averaged over samples of contacts.

    Parameters
    ----------
    samples : iterable of (x1, x2, force)
        Per frame, arrays of shape (m, 3): the two grains' centres (branch vector already
        unwrapped, see :func:`contacts_of_frame`) and the force on the first [N].
    grid : Grid
        The (a, z) grid.
    kernel : Kernel
        The kernel (width in m).
    geometry : {"straight", "cylinder"}
        The cell.
    length : float
        Straight cell: length along x [m].
    theta_extent : float
        Cylinder: angular extent [rad].
    axis : (float, float)
        Cylinder axis (x, y) [m].
    n_quad : int
        Gauss–Legendre points of the line integral.

    Returns
    -------
    Stress
    """
    nodes, weights = np.polynomial.legendre.leggauss(int(n_quad))
    s_nodes, s_weights = 0.5 * (nodes + 1.0), 0.5 * weights
    out = tuple(np.zeros((9, grid.na, grid.nz)) for _ in range(3))
    n = 0
    for x1, x2, f in samples:
        x1, x2, f = (np.asarray(v, float).reshape(-1, 3) for v in (x1, x2, f))
        n += 1
        if geometry == "straight":
            b = x1 - x2
            fl, bl = f, b
        else:
            fl, bl = _local_basis(x1, x2, f, axis)
            b = x1 - x2
        fb = (fl[:, :, None] * bl[:, None, :]).reshape(-1, 9).T  # (9, m)
        for s, ws in zip(s_nodes, s_weights, strict=True):
            p = x1 - s * b
            if geometry == "straight":
                a_pt = p[:, 1]
            else:
                a_pt = np.hypot(p[:, 0] - axis[0], p[:, 1] - axis[1])
            deposit(a_pt, p[:, 2], ws * fb, grid, kernel, out=out)
    val = out[0] / max(n, 1)
    if geometry == "straight":
        val = val / length
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            val = val / (theta_extent * grid.a)[None, :, None]
    return Stress(geometry, grid.a, grid.z, val.reshape(3, 3, grid.na, grid.nz), n)
