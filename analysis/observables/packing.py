"""Packing fraction profiles with exact sphere–slab overlap volumes.

The volume of a sphere (centre ``c``, radius ``R``) below the plane ``t`` is the spherical
cap formula ``V(t) = π (R + s)² (2R − s) / 3`` with ``s = clip(t − c, −R, R)``, so the part of
the sphere inside the slab ``lo <= t < hi`` is ``V(hi) − V(lo)`` — exact, with no
discretisation.  A bin along the profile axis is the slab times the *cross-section*: the box
extent (or the ``region`` bounds) along the two other axes.  Along those axes grains are
selected by their centre (``lo <= centre < hi``), which counts every selected grain with its
whole volume: unbiased for the mean density across the cross-section, and exact for a
periodic lattice.  Along a periodic profile axis the images at ±L are included.

Cylindrical cell: :class:`RadialPackingProfile` bins the distance ``ρ`` from the vertical axis
in annuli ``r1 <= ρ < r2`` of volume ``π (r2² − r1²) Δz``.  The volume of a sphere inside the
cylinder ``ρ < a`` is integrated over the sphere's height with 48-point Gauss–Legendre
quadrature (in the angle ``t = R sin φ``), each horizontal slice being the analytic
intersection area of two circles (:func:`sphere_cylinder_volume`); the error is below 1e-3
of the sphere volume (worst 4e-4 on a grid of ρ and a against quasi-Monte Carlo; the
integrand has kinks where a slice touches the cylinder), and the annuli add up to the sphere.

Multisphere bodies: pass ``mol`` and every sphere is weighted by
``V_body / Σ V_sphere`` of its body (:func:`analysis.observables.bodies.sphere_weights`), so a
body counts once with its true (union) volume.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.observables._base import Observable, as_array
from analysis.observables.bodies import sphere_weights

__all__ = [
    "PackingProfile",
    "RadialPackingProfile",
    "cap_volume_below",
    "slab_overlap",
    "sphere_cylinder_volume",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)

_AXES = "xyz"


def cap_volume_below(t, centre, radius):
    """Volume of the sphere below the plane at coordinate ``t`` (spherical cap formula).

    Parameters
    ----------
    t : array_like
        Plane coordinate(s), broadcast against ``centre`` and ``radius``.
    centre, radius : array_like
        Sphere centre coordinate along the plane normal and radius.
    """
    r = np.asarray(radius, float)
    s = np.clip(np.asarray(t, float) - np.asarray(centre, float), -r, r)
    return np.pi * (r + s) ** 2 * (2.0 * r - s) / 3.0


def slab_overlap(lo, hi, centre, radius):
    """Exact volume of a sphere inside the slab ``lo <= t < hi``."""
    return cap_volume_below(hi, centre, radius) - cap_volume_below(lo, centre, radius)


def _disk_overlap(s, rho, a):
    """Area of the disk (radius ``s``, centre at distance ``rho``) inside the disk of radius
    ``a`` about the origin (circle–circle intersection; broadcasting)."""
    s, rho, a = np.broadcast_arrays(np.asarray(s, float), np.asarray(rho, float),
                                    np.asarray(a, float))
    with np.errstate(invalid="ignore", divide="ignore"):
        c1 = np.clip((rho**2 + s**2 - a**2) / (2 * rho * s), -1, 1)
        c2 = np.clip((rho**2 + a**2 - s**2) / (2 * rho * a), -1, 1)
        k = (-rho + s + a) * (rho + s - a) * (rho - s + a) * (rho + s + a)
        lens = s**2 * np.arccos(c1) + a**2 * np.arccos(c2) - 0.5 * np.sqrt(np.clip(k, 0, None))
    out = np.where(rho + s <= a, np.pi * s**2,
                   np.where(rho >= a + s, 0.0,
                            np.where(rho + a <= s, np.pi * a**2, lens)))
    return np.where(s > 0, out, 0.0)


def sphere_cylinder_volume(a, rho, radius):
    """Volume of a sphere inside the infinite vertical cylinder of radius ``a``.

    Parameters
    ----------
    a : array_like
        Cylinder radius (>= 0), broadcast against ``rho`` and ``radius``.
    rho : array_like
        Distance of the sphere centre from the cylinder axis.
    radius : array_like
        Sphere radius.

    Returns
    -------
    numpy.ndarray
        ``∫ A(√(R² − t²), ρ, a) dt`` over the sphere's height, by 48-point Gauss–Legendre
        quadrature in ``t = R sin φ``; exact for a sphere wholly inside or outside.
    """
    a, rho, r = np.broadcast_arrays(np.asarray(a, float), np.asarray(rho, float),
                                    np.asarray(radius, float))
    out = np.where(rho + r <= a, 4.0 / 3.0 * np.pi * r**3, 0.0)
    cut = (rho + r > a) & (rho < a + r)  # the cylinder surface crosses the sphere
    if cut.any():
        cos = np.cos(0.5 * np.pi * _GL_X)
        rc, pc, ac = r[cut][:, None], rho[cut][:, None], a[cut][:, None]
        area = _disk_overlap(rc * cos, pc, ac)
        out[cut] = 0.5 * np.pi * np.sum(_GL_W * area * rc * cos, axis=-1)
    return out


class PackingProfile(Observable):
    """Packing fraction in slabs along one axis, with exact overlap volumes.

    Parameters
    ----------
    edges : array_like, shape (nbins + 1,)
        Slab edges along ``axis`` (length unit of the dump).
    axis : {0, 1, 2, "x", "y", "z"}
        Profile axis (``"y"`` across the straight cell, ``"z"`` for height).
    region : dict, optional
        Bounds ``{axis: (lo, hi)}`` of the cross-section along the other axes (grains
        selected by centre); missing axes use the box.
    unit : str
        Length unit for the column names.
    chunk : int
        Spheres per vectorised block (memory ~ chunk × nbins × 8 bytes).

    Examples
    --------
    >>> phi = PackingProfile(edges, axis="y", region={"z": (z1, z2)}).compute(pos, rad, box)
    >>> phi.profile
    """

    def __init__(self, edges, axis="y", region=None, unit="m", chunk=65536):
        super().__init__()
        self.edges = np.asarray(edges, float)
        if self.edges.ndim != 1 or self.edges.size < 2 or not np.all(np.diff(self.edges) > 0):
            raise ValueError("edges must be a 1-D strictly increasing array of >= 2 values")
        self.axis = _axis(axis)
        self.region = {}
        for key, bounds in (region or {}).items():
            ax = _axis(key)
            if ax == self.axis:
                raise ValueError(f"region must not bound the profile axis {_AXES[ax]}")
            lo, hi = (float(b) for b in bounds)
            if not lo < hi:
                raise ValueError(f"region[{_AXES[ax]!r}] must be (lo, hi) with lo < hi")
            self.region[ax] = (lo, hi)
        self.unit = unit
        self.chunk = int(chunk)

    @property
    def centres(self) -> np.ndarray:
        """Slab centres, shape (nbins,)."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def compute(self, pos, radius, box, periodic=None, mol=None, volumes=None,
                weights=None, select=None, area=None) -> PackingProfile:
        """Packing fraction per slab.

        Parameters
        ----------
        pos : array_like, shape (n, 3)
            Sphere centres.
        radius : array_like, shape (n,) or float
            Sphere radii.
        box : array_like, shape (3, 2)
            Box bounds: the cross-section along axes not in ``region``, and the period.
        periodic : sequence of 3 bool, optional
        mol : array_like of int, shape (n,), optional
            Body id per sphere for multisphere grains (see the module docstring).
        volumes : float or dict, optional
            Known body volume(s), passed to ``sphere_weights``.
        weights : array_like, shape (n,), optional
            Explicit per-sphere volume weights (overrides ``mol``).
        select : array_like of bool, shape (n,), optional
            Extra selection of spheres by centre (e.g. ``ρ < R`` in a cylinder), combined
            with ``region``; give the matching cross-section as ``area``.
        area : float, optional
            Cross-section of a bin (length²), overriding the region/box product.

        Returns
        -------
        PackingProfile
            self
        """
        pos, radius, box, periodic, w = _grain_inputs(
            pos, radius, box, periodic, mol, volumes, weights)
        n = pos.shape[0]
        section = 1.0
        keep = np.ones(n, bool)
        for ax in range(3):
            if ax == self.axis:
                continue
            lo, hi = self.region.get(ax, tuple(box[ax]))
            section *= hi - lo
            if ax in self.region:
                keep &= (pos[:, ax] >= lo) & (pos[:, ax] < hi)
        if select is not None:
            keep &= as_array(select, "select", (n,), dtype=bool)
        if area is not None:
            if not area > 0:
                raise ValueError(f"area must be > 0, got {area}")
            section = float(area)
        c, r, w = pos[keep, self.axis], radius[keep], w[keep]
        shifts = [0.0]
        if periodic[self.axis]:
            length = box[self.axis, 1] - box[self.axis, 0]
            shifts = [0.0, -length, length]
        solid = np.zeros(self.edges.size - 1)
        for start in range(0, c.size, self.chunk):
            cc, rr, ww = (a[start:start + self.chunk, None] for a in (c, r, w))
            for sh in shifts:
                below = cap_volume_below(self.edges[None, :], cc + sh, rr)
                solid += (ww * np.diff(below, axis=1)).sum(axis=0)
        volume = np.diff(self.edges) * section
        self._set(phi=solid / volume, solid=solid, volume=volume, n=int(keep.sum()))
        return self

    def compute_frame(self, frame, mol=None, volumes=None) -> PackingProfile:
        """:meth:`compute` on a reader frame; ``mol="mol"`` (or ``"id_multisphere"``) names
        the body-id column for multisphere grains."""
        body = frame[mol] if isinstance(mol, str) else mol
        return self.compute(frame.positions(unwrapped=False), frame["radius"], frame.box,
                            frame.periodic, mol=body, volumes=volumes)

    @property
    def phi(self) -> np.ndarray:
        """Packing fraction per slab, shape (nbins,)."""
        return self._get("phi")

    @property
    def solid_volume(self) -> np.ndarray:
        """Grain volume inside each slab (length³)."""
        return self._get("solid")

    @property
    def n_spheres(self) -> int:
        """Spheres selected by the region."""
        return self._get("n")

    @property
    def profile(self) -> pd.DataFrame:
        """Table with the slab centre, its width and the packing fraction."""
        ax = _AXES[self.axis]
        return pd.DataFrame({
            f"{ax} [{self.unit}]": self.centres,
            f"width [{self.unit}]": np.diff(self.edges),
            "phi [1]": self.phi,
        })


def _axis(axis) -> int:
    if isinstance(axis, str):
        if axis not in _AXES:
            raise ValueError(f"axis must be one of 'x', 'y', 'z' or 0, 1, 2, got {axis!r}")
        return _AXES.index(axis)
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be one of 'x', 'y', 'z' or 0, 1, 2, got {axis!r}")
    return int(axis)


class RadialPackingProfile(PackingProfile):
    """Packing fraction in annuli about a vertical axis (cylindrical cell).

    Parameters
    ----------
    edges : array_like, shape (nbins + 1,)
        Annulus radii (>= 0, increasing).
    centre : (float, float)
        Position (x, y) of the axis.
    z_range : (float, float), optional
        Height window (grains selected by centre); the box z extent by default.
    unit, chunk
        As in :class:`PackingProfile`.
    """

    def __init__(self, edges, centre=(0.0, 0.0), z_range=None, unit="m", chunk=65536):
        region = None if z_range is None else {"z": z_range}
        super().__init__(edges, axis="x", region=None, unit=unit, chunk=chunk)
        if self.edges[0] < 0:
            raise ValueError("edges of a radial profile must be >= 0")
        self.centre = np.asarray(centre, float)
        if self.centre.shape != (2,):
            raise ValueError(f"centre must be (x, y), got {centre!r}")
        self.z_range = None if region is None else tuple(float(v) for v in z_range)
        if self.z_range is not None and not self.z_range[0] < self.z_range[1]:
            raise ValueError(f"z_range must be (z_lo, z_hi) with z_lo < z_hi, got {z_range!r}")

    def compute(self, pos, radius, box, periodic=None, mol=None, volumes=None,
                weights=None) -> RadialPackingProfile:
        """Packing fraction per annulus; arguments as in :meth:`PackingProfile.compute`."""
        pos, radius, box, periodic, w = _grain_inputs(
            pos, radius, box, periodic, mol, volumes, weights)
        zlo, zhi = self.z_range if self.z_range is not None else tuple(box[2])
        keep = (pos[:, 2] >= zlo) & (pos[:, 2] < zhi)
        rho = np.hypot(pos[keep, 0] - self.centre[0], pos[keep, 1] - self.centre[1])
        r, w = radius[keep], w[keep]
        solid = np.zeros(self.edges.size - 1)
        for start in range(0, rho.size, self.chunk):
            cc, rr, ww = (a[start:start + self.chunk, None] for a in (rho, r, w))
            inside = sphere_cylinder_volume(self.edges[None, :], cc, rr)
            solid += (ww * np.diff(inside, axis=1)).sum(axis=0)
        volume = np.pi * np.diff(self.edges**2) * (zhi - zlo)
        self._set(phi=solid / volume, solid=solid, volume=volume, n=int(keep.sum()))
        return self

    @property
    def profile(self) -> pd.DataFrame:
        """Table with the annulus centre, its width and the packing fraction."""
        return pd.DataFrame({
            f"r [{self.unit}]": self.centres,
            f"width [{self.unit}]": np.diff(self.edges),
            "phi [1]": self.phi,
        })


def _grain_inputs(pos, radius, box, periodic, mol, volumes, weights):
    """Validated positions (n, 3), radii (n,), box (3, 2), periodic flags (3,) and the volume
    weight of each sphere.

    The weight is ``weights`` when given; else, for multisphere grains (``mol``), the share of
    its body's true volume that each sphere carries (:func:`sphere_weights`); else 1.
    """
    pos = as_array(pos, "pos", (None, 3))
    n = pos.shape[0]
    radius = np.broadcast_to(np.asarray(radius, float), (n,)).copy()
    if np.any(radius <= 0):
        raise ValueError("radius must be > 0")
    box = as_array(box, "box", (3, 2))
    periodic = np.zeros(3, bool) if periodic is None else np.asarray(periodic, bool)
    if weights is not None:
        w = as_array(weights, "weights", (n,))
    elif mol is not None:
        w = sphere_weights(mol, pos, radius, box, periodic, volumes)
    else:
        w = np.ones(n)
    return pos, radius, box, periodic, w
