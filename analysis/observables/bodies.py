"""Multisphere bodies: group spheres by body id, unwrap them, and compute body volumes.

The spheres of one LIGGGHTS multisphere body overlap, so summing their volumes over-counts
the body.  :func:`body_volume` gives the true volume of the union of a body's spheres:
exactly for collinear spheres of equal radius (rods made as a chain of spheres, the usual
multisphere rod) and by quasi-Monte Carlo (scrambled Sobol points, relative error ~1e-4)
otherwise.  Bodies of one template share a shape, so volumes are cached by shape.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

from analysis.observables._base import as_array

__all__ = ["body_volume", "chain_volume", "group_bodies", "sphere_weights"]


def group_bodies(mol, pos, box=None, periodic=None):
    """Group spheres by body and unwrap each body across periodic boundaries.

    Every sphere is moved to the periodic image nearest to the first sphere of its body
    (valid while a body is shorter than half the box along each periodic axis).

    Parameters
    ----------
    mol : array_like of int, shape (n,)
        Body id of each sphere (``mol`` or ``id_multisphere`` column).
    pos : array_like, shape (n, 3)
        Sphere centres.
    box : array_like, shape (3, 2), optional
        Box bounds; required when an axis is periodic.
    periodic : sequence of 3 bool, optional

    Returns
    -------
    bodies : numpy.ndarray, shape (nb,)
        Sorted unique body ids.
    inverse : numpy.ndarray of int, shape (n,)
        Index into ``bodies`` of each sphere.
    unwrapped : numpy.ndarray, shape (n, 3)
        Sphere centres with every body made whole.
    """
    mol = as_array(mol, "mol", (None,), dtype=np.int64)
    pos = as_array(pos, "pos", (mol.size, 3))
    bodies, first, inverse = np.unique(mol, return_index=True, return_inverse=True)
    unwrapped = pos.copy()
    periodic = np.zeros(3, bool) if periodic is None else np.asarray(periodic, bool)
    if periodic.any():
        if box is None:
            raise ValueError("box (3, 2) is required when an axis is periodic")
        box = as_array(box, "box", (3, 2))
        length = box[:, 1] - box[:, 0]
        rel = pos - pos[first[inverse]]
        for ax in np.flatnonzero(periodic):
            unwrapped[:, ax] -= length[ax] * np.round(rel[:, ax] / length[ax])
    return bodies, inverse, unwrapped


def chain_volume(positions, radius):
    """Exact volume of the union of equal spheres whose centres lie on one line.

    The cross-section of such a union at axial coordinate ``t`` is a disk of radius²
    ``R² − min_i (t − t_i)²``, so a gap ``g <= 2R`` between neighbouring centres adds
    ``π (R² g − g³/12)`` to one sphere's volume, and a larger gap a whole sphere.

    Parameters
    ----------
    positions : array_like, shape (k,)
        Axial coordinates of the centres.
    radius : float
    """
    t = np.sort(np.asarray(positions, float))
    r = float(radius)
    g = np.diff(t)
    seg = np.where(g < 2 * r, np.pi * (r * r * g - g**3 / 12.0), 4.0 / 3.0 * np.pi * r**3)
    return 4.0 / 3.0 * np.pi * r**3 + float(seg.sum())


def body_volume(centres, radii, n_samples=2**17, seed=0, line_tol=1e-2):
    """Volume of the union of overlapping spheres (one multisphere body).

    Parameters
    ----------
    centres : array_like, shape (k, 3)
        Sphere centres of the body (unwrapped).
    radii : array_like, shape (k,)
    n_samples : int
        Quasi-Monte Carlo points for non-chain shapes (a power of 2).
    seed : int
        Seed of the scrambled Sobol sequence (the result is reproducible).
    line_tol : float
        A body is a chain when every centre lies within ``line_tol * max(radii)`` of the
        best line (dump positions carry ~6 significant digits) and the radii agree to 1e-6.

    Returns
    -------
    float
        The union volume (length³); exact for collinear equal spheres.
    """
    c = as_array(centres, "centres", (None, 3))
    r = as_array(radii, "radii", (c.shape[0],))
    if c.shape[0] == 0 or np.any(r <= 0):
        raise ValueError("a body needs at least one sphere and positive radii")
    scale = float(r.max())
    if c.shape[0] == 1:
        return 4.0 / 3.0 * np.pi * r[0] ** 3
    mean = c.mean(axis=0)
    _, _, vt = np.linalg.svd(c - mean, full_matrices=False)
    off_line = np.linalg.norm((c - mean) - np.outer((c - mean) @ vt[0], vt[0]), axis=1)
    if np.ptp(r) <= 1e-6 * scale and off_line.max() <= line_tol * scale:
        return chain_volume((c - mean) @ vt[0], r[0])
    lo = (c - r[:, None]).min(axis=0)
    hi = (c + r[:, None]).max(axis=0)
    pts = qmc.scale(qmc.Sobol(3, scramble=True, seed=seed).random(n_samples), lo, hi)
    inside = np.zeros(n_samples, bool)
    for ci, ri in zip(c, r, strict=True):
        inside |= np.sum((pts - ci) ** 2, axis=1) <= ri * ri
    return float(np.prod(hi - lo) * inside.mean())


#: Relative rounding of a body's sorted pair distances and radii in the shape key; dump
#: positions carry ~6 significant digits, and the volume changes far less than this.
SHAPE_DECIMALS = 3
_VOLUME_CACHE: dict = {}


def _body_volumes(inverse, nb, pos, radius, line_tol=1e-2) -> np.ndarray:
    """Union volume of every body, vectorised per sphere count.

    Chains of equal spheres (every centre within ``line_tol`` radii of the best line) get
    the exact :func:`chain_volume`, body by body; other shapes are computed once per
    distinct shape (sorted radii and pair distances in units of the largest radius, rounded
    to :data:`SHAPE_DECIMALS`) by :func:`body_volume`, cached across calls.
    """
    order = np.argsort(inverse, kind="stable")
    count = np.bincount(inverse, minlength=nb)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    vb = np.empty(nb)
    for k in np.unique(count):
        sel = np.flatnonzero(count == k)
        idx = order[start[sel][:, None] + np.arange(k)[None, :]]  # (nbk, k) sphere indices
        c, r = pos[idx], radius[idx]
        rmax = r.max(axis=1)
        if k == 1:
            vb[sel] = 4.0 / 3.0 * np.pi * r[:, 0] ** 3
            continue
        rel = c - c.mean(axis=1, keepdims=True)
        _, _, vt = np.linalg.svd(rel, full_matrices=False)
        t = np.einsum("bkj,bj->bk", rel, vt[:, 0])
        off = np.linalg.norm(rel - t[:, :, None] * vt[:, 0][:, None, :], axis=-1).max(axis=1)
        chain = (np.ptp(r, axis=1) <= 1e-6 * rmax) & (off <= line_tol * rmax)
        if chain.any():
            g = np.diff(np.sort(t[chain], axis=1), axis=1)
            rc = rmax[chain][:, None]
            seg = np.where(g < 2 * rc, np.pi * (rc * rc * g - g**3 / 12.0),
                           4.0 / 3.0 * np.pi * rc**3)
            vb[sel[chain]] = 4.0 / 3.0 * np.pi * rc[:, 0] ** 3 + seg.sum(axis=1)
        other = np.flatnonzero(~chain)
        if other.size == 0:
            continue
        c, r, rm = c[other], r[other], rmax[other][:, None]
        iu = np.triu_indices(k, 1)
        dist = np.linalg.norm(c[:, :, None] - c[:, None, :], axis=-1)[:, iu[0], iu[1]]
        # the shape in units of the largest radius; the volume scales with rmax³
        key = np.column_stack([np.round(np.sort(r, axis=1) / rm, SHAPE_DECIMALS),
                               np.round(np.sort(dist, axis=1) / rm, SHAPE_DECIMALS)])
        uniq, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
        unit_vols = np.empty(len(uniq))
        for u, (row, j) in enumerate(zip(uniq, first, strict=True)):
            tkey = (int(k), *row.tolist())
            if tkey not in _VOLUME_CACHE:
                if len(_VOLUME_CACHE) > 4096:
                    _VOLUME_CACHE.clear()
                _VOLUME_CACHE[tkey] = body_volume(c[j] / rm[j], r[j] / rm[j], line_tol=0)
            unit_vols[u] = _VOLUME_CACHE[tkey]
        vb[sel[other]] = unit_vols[inv.ravel()] * rm[:, 0] ** 3
    return vb


def sphere_weights(mol, pos, radius, box=None, periodic=None, volumes=None):
    """Per-sphere volume weights that make a body's spheres add up to its true volume.

    Each sphere of a body gets the weight ``V_body / Σ_i (4/3) π r_i³`` (the overlap is
    removed in proportion to the sphere volumes), so that a packing fraction counts every
    body once with its true volume.

    Parameters
    ----------
    mol : array_like of int, shape (n,)
        Body id per sphere.
    pos : array_like, shape (n, 3)
    radius : array_like, shape (n,)
    box, periodic
        As in :func:`group_bodies`.
    volumes : dict or float, optional
        Known body volume (one value for all bodies, or ``{body_id: volume}``); computed with
        :func:`body_volume` (cached by shape) when omitted.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Weights in (0, 1].
    """
    radius = as_array(radius, "radius", (np.asarray(mol).size,))
    bodies, inverse, unwrapped = group_bodies(mol, pos, box, periodic)
    sphere_vol = 4.0 / 3.0 * np.pi * radius**3
    total = np.bincount(inverse, sphere_vol, minlength=bodies.size)
    if volumes is None:
        vb = _body_volumes(inverse, bodies.size, unwrapped, radius)
    elif np.ndim(volumes) == 0 and not isinstance(volumes, dict):
        vb = np.full(bodies.size, float(volumes))
    else:
        missing = [b for b in bodies if b not in volumes]
        if missing:
            raise ValueError(f"volumes has no entry for body ids {missing[:5]}")
        vb = np.array([float(volumes[b]) for b in bodies])
    return (vb / total)[inverse]
