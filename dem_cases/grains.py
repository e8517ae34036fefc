"""Grain geometry: sphere size classes, multisphere rods and irregular clumps.

All lengths are in metres.  A multisphere template is a set of overlapping spheres fixed in
a body frame; LIGGGHTS (``fix particletemplate/multisphere``) computes mass, centre of mass
and inertia of the union by Monte Carlo with ``density constant``, so the mass of a body is
``density * union volume``.  The volumes computed here are the same union volumes, so that
grain counts, masses and packing fractions agree with what LIGGGHTS integrates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "MultisphereTemplate",
    "SizeClass",
    "clump_templates",
    "rod_ripple",
    "rod_template",
    "sphere_classes",
    "union_volume",
]


@dataclass(frozen=True)
class SizeClass:
    """One sphere size of a (discretised) size distribution.

    Attributes
    ----------
    diameter : float
        Sphere diameter (m).
    number_fraction : float
        Fraction of grains by number.
    mass_fraction : float
        Fraction of the total mass (what ``particledistribution/discrete`` expects).
    """

    diameter: float
    number_fraction: float
    mass_fraction: float


@dataclass(frozen=True)
class MultisphereTemplate:
    """A rigid body made of overlapping spheres, centred on its centre of volume.

    Attributes
    ----------
    centers : numpy.ndarray, shape (n, 3)
        Sphere centres in the body frame (m).
    radii : numpy.ndarray, shape (n,)
        Sphere radii (m).
    volume : float
        Volume of the union of the spheres (m^3).
    """

    centers: np.ndarray
    radii: np.ndarray
    volume: float

    @property
    def n_spheres(self) -> int:
        """Number of spheres in the body."""
        return int(self.radii.size)

    @property
    def equivalent_diameter(self) -> float:
        """Diameter of the sphere with the same volume (m)."""
        return float((6.0 * self.volume / math.pi) ** (1.0 / 3.0))

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest centred sphere that contains the body (m)."""
        return float(np.max(np.linalg.norm(self.centers, axis=1) + self.radii))

    def liggghts_spheres(self) -> str:
        """The ``spheres x1 y1 z1 r1 ...`` argument list of particletemplate/multisphere."""
        return " ".join(
            f"{x:.9g} {y:.9g} {z:.9g} {r:.9g}"
            for (x, y, z), r in zip(self.centers, self.radii, strict=True)
        )


def sphere_classes(diameter: float, polydispersity: float, n_classes: int = 5) -> list[SizeClass]:
    """Discretise a truncated normal diameter distribution into a few size classes.

    Parameters
    ----------
    diameter : float
        Mean diameter (m) of the untruncated normal.
    polydispersity : float
        Relative standard deviation ``sigma_d / d``; 0 gives one class.
    n_classes : int
        Number of equal-width classes spanning ``d (1 ± 2 polydispersity)``.

    Returns
    -------
    list of SizeClass
        Classes with number and mass fractions, each summing to 1.
    """
    if polydispersity == 0.0:
        return [SizeClass(diameter, 1.0, 1.0)]
    sigma = polydispersity * diameter
    edges = np.linspace(diameter - 2 * sigma, diameter + 2 * sigma, n_classes + 1)
    # Gaussian truncated to +-2 sigma: class probabilities are differences of the normal CDF
    # (the truncation only normalises them); math.erf, no scipy.stats import (~0.6 s)
    cdf = np.array([0.5 * (1.0 + math.erf((e - diameter) / (sigma * math.sqrt(2.0))))
                    for e in edges])
    number = np.diff(cdf)
    number /= number.sum()
    centres = 0.5 * (edges[1:] + edges[:-1])
    mass = number * centres**3
    mass /= mass.sum()
    return [
        SizeClass(float(d), float(p), float(m))
        for d, p, m in zip(centres, number, mass, strict=True)
    ]


def union_volume(centers: np.ndarray, radii: np.ndarray, n_points: int = 400_000,
                 seed: int = 2024) -> float:
    """Volume of a union of spheres by Monte Carlo sampling of its bounding box.

    Parameters
    ----------
    centers : array_like, shape (n, 3)
        Sphere centres (m).
    radii : array_like, shape (n,)
        Sphere radii (m).
    n_points : int
        Number of uniform samples; the relative error is about ``1/sqrt(n_points)``.
    seed : int
        Seed of the sampler (the result is deterministic).

    Returns
    -------
    float
        Union volume (m^3).
    """
    centers = np.asarray(centers, dtype=float)
    radii = np.asarray(radii, dtype=float)
    lo = (centers - radii[:, None]).min(axis=0)
    hi = (centers + radii[:, None]).max(axis=0)
    rng = np.random.default_rng(seed)
    inside = np.zeros(n_points, dtype=bool)
    chunk = 100_000
    for start in range(0, n_points, chunk):
        m = min(chunk, n_points - start)
        pts = lo + (hi - lo) * rng.random((m, 3))
        d2 = ((pts[:, None, :] - centers[None, :, :]) ** 2).sum(axis=2)
        inside[start:start + m] = (d2 <= radii[None, :] ** 2).any(axis=1)
    return float(np.prod(hi - lo) * inside.mean())


def _rod_union_volume(xs: np.ndarray, r: float, n_grid: int = 20_001) -> float:
    """Exact-to-quadrature volume of collinear equal spheres (solid of revolution)."""
    x = np.linspace(xs.min() - r, xs.max() + r, n_grid)
    rho2 = np.max(np.clip(r * r - (x[:, None] - xs[None, :]) ** 2, 0.0, None), axis=1)
    return float(math.pi * np.trapezoid(rho2, x))


def rod_template(diameter: float, aspect_ratio: float, max_spacing: float) -> MultisphereTemplate:
    """A straight rod of overlapping equal spheres along the body x axis.

    Parameters
    ----------
    diameter : float
        Rod (sphere) diameter d (m).
    aspect_ratio : float
        End-to-end length over diameter, L/d (the end caps are the outer sphere halves).
    max_spacing : float
        Largest allowed centre spacing in units of d; the actual spacing is the largest
        value ``<= max_spacing`` that puts the end spheres exactly at ``±(L - d)/2``.

    Returns
    -------
    MultisphereTemplate
        The rod, centred at the origin, axis along x.
    """
    r = 0.5 * diameter
    span = (aspect_ratio - 1.0) * diameter
    n = max(2, math.ceil(span / (max_spacing * diameter) - 1e-9) + 1)
    xs = np.linspace(-0.5 * span, 0.5 * span, n)
    centers = np.column_stack([xs, np.zeros(n), np.zeros(n)])
    radii = np.full(n, r)
    return MultisphereTemplate(centers, radii, _rod_union_volume(xs, r))


def rod_ripple(spacing: float) -> float:
    """Depth of the surface ripple between neighbouring spheres of a rod, in units of d.

    Parameters
    ----------
    spacing : float
        Centre spacing in units of d (< 1).
    """
    return 0.5 - math.sqrt(max(0.25 - 0.25 * spacing**2, 0.0))


def clump_templates(equivalent_diameter: float, n_spheres: int, n_templates: int,
                    spread: float, seed: int) -> list[MultisphereTemplate]:
    """Random irregular clumps (sand-like grains) of a given volume-equivalent diameter.

    Each clump has ``n_spheres`` spheres with radii uniform in ``[0.6, 1.0] r0`` whose centres
    are drawn uniformly in a ball of radius ``spread * r0`` (``r0`` a provisional radius);
    the clump is then shifted to its centre of volume and scaled so that its union volume
    equals that of a sphere of ``equivalent_diameter``.

    Parameters
    ----------
    equivalent_diameter : float
        Diameter of the sphere with the clump's volume (m).
    n_spheres : int
        Spheres per clump.
    n_templates : int
        Number of distinct random shapes.
    spread : float
        Radius of the ball of sphere centres in units of the provisional sphere radius.
    seed : int
        Seed: the same arguments always give the same shapes.

    Returns
    -------
    list of MultisphereTemplate
    """
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_templates):
        radii = rng.uniform(0.6, 1.0, n_spheres)
        direction = rng.normal(size=(n_spheres, 3))
        direction /= np.linalg.norm(direction, axis=1)[:, None]
        dist = spread * rng.random(n_spheres) ** (1.0 / 3.0)
        centers = direction * dist[:, None]
        # centre of volume by Monte Carlo of the provisional shape
        vol = union_volume(centers, radii, seed=seed + k)
        com = _union_centroid(centers, radii, seed=seed + k)
        centers = centers - com
        scale = (math.pi / 6.0 * equivalent_diameter**3 / vol) ** (1.0 / 3.0)
        centers = centers * scale
        radii = radii * scale
        out.append(MultisphereTemplate(centers, radii, math.pi / 6.0 * equivalent_diameter**3))
    return out


def _union_centroid(centers: np.ndarray, radii: np.ndarray, n_points: int = 200_000,
                    seed: int = 7) -> np.ndarray:
    lo = (centers - radii[:, None]).min(axis=0)
    hi = (centers + radii[:, None]).max(axis=0)
    rng = np.random.default_rng(seed)
    pts = lo + (hi - lo) * rng.random((n_points, 3))
    d2 = ((pts[:, None, :] - centers[None, :, :]) ** 2).sum(axis=2)
    inside = (d2 <= radii[None, :] ** 2).any(axis=1)
    return pts[inside].mean(axis=0)


def rough_base(kind: str, base_diameter: float, spacing: float, jitter: float, seed: int, *,
               length: float = 0.0, width: float = 0.0,
               outer_radius: float = 0.0) -> np.ndarray:
    """Centres of the glued spheres of the rough bottom (a jittered triangular lattice).

    The lattice spacing ``a = spacing * base_diameter`` is below one diameter, so the spheres
    overlap (they are glued, never integrated) and leave no hole through which a grain could
    reach the floor; the random in-plane shifts (uniform, ``± jitter * a``) and heights
    (``z = r (1 + 0.3 u)``, u uniform in [0, 1)) make the bottom rough and aperiodic.

    Parameters
    ----------
    kind : {"straight", "cylinder"}
        Straight cell: ``x`` in [0, length) periodic (the lattice fits it exactly), ``y``
        within the side walls ±width/2.  Cylinder: the disk of radius ``outer_radius``.
    base_diameter, spacing, jitter : float
        Sphere diameter (m), lattice spacing / diameter, shift / spacing.
    seed : int
        Seed of the shifts.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Sphere centres (m).
    """
    rng = np.random.default_rng(seed)
    r = 0.5 * base_diameter
    a = spacing * base_diameter
    dy = a * math.sqrt(3.0) / 2.0
    if kind == "straight":
        nx = max(1, round(length / a))
        ax = length / nx
        ys = np.arange(-0.5 * width + 0.5 * r, 0.5 * width - 0.5 * r + 1e-12, dy)
        pts = [((i + 0.5 * (j % 2)) * ax, y) for j, y in enumerate(ys) for i in range(nx)]
        xy = np.array(pts)
        xy[:, 0] += rng.uniform(-jitter, jitter, len(xy)) * ax
        xy[:, 1] += rng.uniform(-jitter, jitter, len(xy)) * a
        xy[:, 0] %= length
        xy[:, 1] = np.clip(xy[:, 1], -0.5 * width + 0.5 * r, 0.5 * width - 0.5 * r)
    elif kind == "cylinder":
        rmax = outer_radius - 0.5 * r
        n = int(math.ceil(rmax / a)) + 1
        pts = [((i + 0.5 * (j % 2)) * a, j * dy) for j in range(-n, n + 1)
               for i in range(-n - 1, n + 1)]
        xy = np.array(pts)
        xy += rng.uniform(-jitter, jitter, xy.shape) * a
        # rows |j| > n: the rows above cover only n * dy = 0.87 n a < rmax, which left holes at
        # the top and bottom of large disks; the extra rows come after (their shifts drawn
        # only when a row can reach the disk), so smaller disks keep their exact bottom
        ny = int(math.ceil((rmax + a) / dy)) + 1
        extra = np.array([((i + 0.5 * (j % 2)) * a, j * dy)
                          for j in [*range(-ny, -n), *range(n + 1, ny + 1)]
                          for i in range(-n - 1, n + 1)]).reshape(-1, 2)
        extra = extra[np.abs(extra[:, 1]) - jitter * a <= rmax + 0.5 * a]
        if len(extra):
            extra += rng.uniform(-jitter, jitter, extra.shape) * a
            xy = np.concatenate([xy, extra])
        # keep a full ring at the rim: points just outside are pulled onto r = rmax instead
        # of being dropped (dropping them leaves holes next to the container wall)
        rad = np.hypot(xy[:, 0], xy[:, 1])
        xy = xy[rad <= rmax + 0.5 * a]
        rad = np.hypot(xy[:, 0], xy[:, 1])
        xy *= np.minimum(1.0, rmax / np.maximum(rad, 1e-300))[:, None]
    else:
        raise ValueError(f"rough_base: kind must be 'straight' or 'cylinder', got {kind!r}")
    z = r * (1.0 + 0.3 * rng.random(len(xy)))
    return np.column_stack([xy, z])


def largest_hole(base: np.ndarray, kind: str, *, length: float = 0.0, width: float = 0.0,
                 outer_radius: float = 0.0, margin: float = 0.0, n_grid: int = 20_000) -> float:
    """Radius of the largest empty circle of the rough bottom's footprint (m).

    The floor is sampled on a grid (about ``n_grid`` points, periodic images included for the
    straight cell, ``margin`` kept from the side walls / container); the result is the largest
    distance from a sample to the nearest bottom-sphere centre in the plane.

    A sphere of radius R touching the floor at horizontal distance h from a bottom sphere
    (radius r_b, centre height >= r_b) does not overlap it when ``h >= 2 sqrt(r_b R)``, so
    grains reach the floor only if ``R <= hole**2 / (4 r_b)``.
    """
    xy = base[:, :2]
    if kind == "straight":
        xy = np.concatenate([xy + [s * length, 0.0] for s in (-1, 0, 1)])
        nx = max(2, int(math.sqrt(n_grid * length / width)))
        ny = max(2, n_grid // nx)
        gx, gy = np.meshgrid(np.linspace(0.0, length, nx),
                             np.linspace(-0.5 * width + margin, 0.5 * width - margin, ny))
        grid = np.column_stack([gx.ravel(), gy.ravel()])
    else:
        n = max(2, int(math.sqrt(n_grid * 4 / math.pi)))
        g = np.linspace(-outer_radius, outer_radius, n)
        gx, gy = np.meshgrid(g, g)
        grid = np.column_stack([gx.ravel(), gy.ravel()])
        grid = grid[np.hypot(grid[:, 0], grid[:, 1]) <= outer_radius - margin]
    dist, _ = cKDTree(xy).query(grid)
    return float(dist.max())
