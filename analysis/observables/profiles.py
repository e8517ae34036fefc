"""Displacement profiles of the straight and cylindrical split-bottom cells, and the strain γ.

Straight cell
    The incremental x-displacement ``Δx`` of every grain between two frames (grains matched
    by id; periodic boundaries handled with image flags when given, otherwise by the minimum
    image), binned against ``y`` and normalised by the slider displacement:
    ``D(y) = <Δx>_bin / Δx_slider``.
Cylindrical cell
    The incremental angular displacement ``Δθ`` about the cell axis (angles unwrapped across
    ±π by wrapping the difference into (−π, π]), binned against the distance ``r`` from the
    axis and normalised by the disk rotation: ``D(r) = <Δθ>_bin / Δθ_disk``.

Grains are selected either in the *surface layer* — centre less than ``depth`` (default 1.5 d)
below the local free-surface height ``h`` of its bin, where ``h`` is the top ``z + radius``
of the grains in that bin (a quantile below 1 makes it robust to a few loose grains) — or
in a horizontal *slice* ``z_lo <= z < z_hi``, or all grains.  Each grain is binned at the
midpoint of its two positions.  Profiles are pandas DataFrames with units in the column
names; the zone width is :func:`analysis.erffit.fit_width` (a profile that falls with the
coordinate — the cylinder, or a cell whose moving side is at low ``y`` — is taken as ``1 − D``).

The strain γ is the paper's: the local shear strain of the *cumulative* displacement profile
averaged over the stationary zone ``[y0 − w_s, y0 + w_s]`` (:func:`analysis.zone_strain`);
in the cylinder the local strain of the azimuthal displacement ``r Δθ`` is ``r ∂(Δθ)/∂r``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.erffit import ErfFit, edge_noise_for, fit_width
from analysis.observables._base import Observable, as_array
from analysis.strain import local_strain, zone_strain

__all__ = [
    "CylinderProfile",
    "StraightProfile",
    "binned_mean",
    "ACCUMULATIONS",
    "cumulative_strain",
    "fit_zone",
    "match_displacements",
    "select_layer",
    "surface_height",
]


def match_displacements(ids0, pos0, ids1, pos1, box=None, periodic=None, image0=None,
                        image1=None):
    """Displacements of the grains present in both frames.

    Parameters
    ----------
    ids0, ids1 : array_like of int, shape (n0,), (n1,)
        Particle ids of the two frames (any order; counts may differ).
    pos0, pos1 : array_like, shape (n0, 3), (n1, 3)
        Positions (length unit of the dump).
    box : array_like, shape (3, 2), optional
        Box bounds ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]``; needed for periodic axes.
    periodic : sequence of 3 bool, optional
        Periodic axes.  Without image flags, a displacement along a periodic axis is taken as
        its minimum image (valid while grains move less than half a box length per step).
    image0, image1 : array_like of int, shape (n0, 3), (n1, 3), optional
        Image flags (``ix iy iz``); when both are given they unwrap exactly (also beyond half
        a period).  Do not pass the per-sphere flags of multisphere bodies (see
        ``_frame_args``): LIGGGHTS does not keep them consistent.

    Returns
    -------
    ids : numpy.ndarray, shape (m,)
        Common ids, sorted.
    start : numpy.ndarray, shape (m, 3)
        Positions in the first frame.
    disp : numpy.ndarray, shape (m, 3)
        Displacements ``pos1 − pos0`` (unwrapped).
    """
    ids0 = as_array(ids0, "ids0", (None,), dtype=np.int64)
    ids1 = as_array(ids1, "ids1", (None,), dtype=np.int64)
    pos0 = as_array(pos0, "pos0", (ids0.size, 3))
    pos1 = as_array(pos1, "pos1", (ids1.size, 3))
    ids, i0, i1 = np.intersect1d(ids0, ids1, assume_unique=True, return_indices=True)
    disp = pos1[i1] - pos0[i0]
    periodic = np.zeros(3, bool) if periodic is None else np.asarray(periodic, bool)
    if periodic.shape != (3,):
        raise ValueError(f"periodic must be 3 booleans, got {periodic!r}")
    if periodic.any():
        if box is None:
            raise ValueError("box (3, 2) is required when an axis is periodic")
        box = as_array(box, "box", (3, 2))
        length = box[:, 1] - box[:, 0]
        if image0 is not None and image1 is not None:
            im0 = as_array(image0, "image0", (ids0.size, 3))
            im1 = as_array(image1, "image1", (ids1.size, 3))
            disp = disp + (im1[i1] - im0[i0]) * length
        else:
            for ax in np.flatnonzero(periodic):
                disp[:, ax] -= length[ax] * np.round(disp[:, ax] / length[ax])
    return ids, pos0[i0], disp


def surface_height(coord, z, radius, edges, quantile=1.0):
    """Local free-surface height per bin: the top ``z + radius`` of the grains in the bin.

    Parameters
    ----------
    coord : array_like, shape (n,)
        Binned coordinate (``y`` or ``r``) of each grain.
    z, radius : array_like, shape (n,)
        Height of the centre and radius of each grain (same length unit).
    edges : array_like, shape (nbins + 1,)
        Increasing bin edges.
    quantile : float
        1 takes the highest grain top; a smaller value (e.g. 0.95) ignores a few loose grains.

    Returns
    -------
    numpy.ndarray, shape (nbins,)
        Surface height per bin, NaN for empty bins.
    """
    if not 0 < quantile <= 1:
        raise ValueError(f"quantile must lie in (0, 1], got {quantile}")
    coord = np.asarray(coord, float)
    top = np.asarray(z, float) + np.asarray(radius, float)
    edges = _check_edges(edges)
    idx = np.digitize(coord, edges) - 1
    frame = pd.DataFrame({"bin": idx, "top": top})
    frame = frame[(idx >= 0) & (idx < edges.size - 1)]
    h = frame.groupby("bin")["top"].quantile(quantile)
    out = np.full(edges.size - 1, np.nan)
    out[h.index.to_numpy()] = h.to_numpy()
    return out


def select_layer(coord, z, radius, edges, layer="surface", depth=None, z_range=None,
                 quantile=1.0):
    """Boolean mask of the grains in the chosen layer.

    Parameters
    ----------
    coord, z, radius : array_like, shape (n,)
        Binned coordinate, centre height and radius of each grain.
    edges : array_like, shape (nbins + 1,)
        Bin edges of ``coord`` (the surface height is computed per bin).
    layer : {"surface", "slice", "all"}
        ``surface``: centre less than ``depth`` below the local surface height; ``slice``:
        ``z_range[0] <= z < z_range[1]``; ``all``: every grain.
    depth : float, optional
        Surface-layer depth (length unit); required for ``surface``.
    z_range : (float, float), optional
        Slice bounds; required for ``slice``.
    quantile : float
        Passed to :func:`surface_height`.
    """
    z = np.asarray(z, float)
    if layer == "all":
        return np.ones(z.shape, bool)
    if layer == "slice":
        if z_range is None or len(z_range) != 2 or not z_range[0] < z_range[1]:
            raise ValueError(f"z_range must be (z_lo, z_hi) with z_lo < z_hi, got {z_range!r}")
        return (z >= z_range[0]) & (z < z_range[1])
    if layer != "surface":
        raise ValueError(f"layer must be 'surface', 'slice' or 'all', got {layer!r}")
    if depth is None or not depth > 0:
        raise ValueError(f"depth must be a length > 0 for the surface layer, got {depth!r}")
    edges = _check_edges(edges)
    h = surface_height(coord, z, radius, edges, quantile)
    idx = np.digitize(np.asarray(coord, float), edges) - 1
    inside = (idx >= 0) & (idx < h.size)
    mask = np.zeros(z.shape, bool)
    mask[inside] = z[inside] > h[idx[inside]] - depth
    return mask


def binned_mean(coord, values, edges):
    """Mean, standard error and count of ``values`` in bins of ``coord``.

    Returns
    -------
    mean, sem : numpy.ndarray, shape (nbins,)
        NaN for empty bins; ``sem = std(ddof=1)/sqrt(n)``, NaN when ``n < 2``.
    count : numpy.ndarray of int, shape (nbins,)
    """
    edges = _check_edges(edges)
    coord = np.asarray(coord, float)
    values = np.asarray(values, float)
    nb = edges.size - 1
    idx = np.digitize(coord, edges) - 1
    keep = (idx >= 0) & (idx < nb) & np.isfinite(values)
    idx, v = idx[keep], values[keep]
    n = np.bincount(idx, minlength=nb)
    s1 = np.bincount(idx, v, minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / n
        dev = v - mean[idx]
        var = np.bincount(idx, dev * dev, minlength=nb) / (n - 1)
        sem = np.sqrt(var / n)
    mean[n == 0] = np.nan
    sem[n < 2] = np.nan
    return mean, sem, n


class _ZoneProfile(Observable):
    """Shared part of the straight and cylinder profiles (binning, DataFrame, erf fit)."""

    coordinate = "y"
    disp_unit = "m"

    def __init__(self, edges, layer="surface", depth=None, z_range=None, quantile=1.0,
                 unit="m", bin_correction=False):
        super().__init__()
        self.bin_correction = bool(bin_correction)
        self.edges = _check_edges(edges)
        if layer not in ("surface", "slice", "all"):
            raise ValueError(f"layer must be 'surface', 'slice' or 'all', got {layer!r}")
        if layer == "surface" and (depth is None or not depth > 0):
            raise ValueError(f"depth must be a length > 0 for the surface layer, got {depth!r}")
        if layer == "slice" and (z_range is None or not z_range[0] < z_range[1]):
            raise ValueError(f"z_range must be (z_lo, z_hi) with z_lo < z_hi, got {z_range!r}")
        self.layer, self.depth, self.z_range, self.quantile = layer, depth, z_range, quantile
        self.unit = unit

    @property
    def centres(self) -> np.ndarray:
        """Bin centres, shape (nbins,)."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def compute_grains(self, coord, z, radius, disp, norm) -> _ZoneProfile:
        """Bin given per-grain displacements (e.g. accumulated since the start of shear).

        Parameters
        ----------
        coord, z : array_like, shape (m,)
            Binned coordinate and height of each grain.
        radius : array_like, shape (m,), optional
            Grain radii (for the surface height); 0 if None.
        disp : array_like, shape (m,)
            Displacement along the flow (length, or rad for the cylinder).
        norm : float
            The drive displacement over the same interval (!= 0).

        Returns
        -------
        self
        """
        self._finish(np.asarray(coord, float), np.asarray(z, float),
                     None if radius is None else np.asarray(radius, float),
                     np.asarray(disp, float), norm)
        return self

    def _compute_pair(self, ids0, pos0, ids1, pos1, norm, radius, box, periodic, image0,
                      image1):
        """The grains of two frames matched (:func:`match_displacements`), their coordinates
        and displacements along the flow (the subclass' ``grain_coordinates``) binned and
        normalised by ``norm``; self."""
        ids, start, disp = match_displacements(ids0, pos0, ids1, pos1, box, periodic,
                                               image0, image1)
        rad = _matched_radius(radius, ids0, ids)
        coord, z, along = self.grain_coordinates(start, disp)
        self._finish(coord, z, rad, along, norm)
        return self

    def _finish(self, coord, z, radius, disp, norm):
        if not (np.isfinite(norm) and norm != 0):
            raise ValueError(f"the normalising drive displacement must be finite and != 0, "
                             f"got {norm}")
        radius = np.zeros_like(z) if radius is None else np.broadcast_to(
            np.asarray(radius, float), z.shape)
        mask = select_layer(coord, z, radius, self.edges, self.layer, self.depth, self.z_range,
                            self.quantile)
        u, u_err, n = binned_mean(coord[mask], disp[mask], self.edges)
        self._set(u=u, u_err=u_err, count=n, norm=float(norm), n_grains=int(mask.sum()),
                  fit=None)

    @property
    def displacement(self) -> np.ndarray:
        """Mean displacement per bin (length for straight, rad for cylinder), NaN if empty."""
        return self._get("u")

    @property
    def displacement_err(self) -> np.ndarray:
        """Standard error of :attr:`displacement`."""
        return self._get("u_err")

    @property
    def count(self) -> np.ndarray:
        """Grains per bin."""
        return self._get("count")

    @property
    def normalised(self) -> np.ndarray:
        """D = displacement / drive displacement, shape (nbins,)."""
        return self._get("u") / self._get("norm")

    @property
    def normalised_err(self) -> np.ndarray:
        """Standard error of :attr:`normalised`."""
        return self._get("u_err") / abs(self._get("norm"))

    @property
    def n_grains(self) -> int:
        """Grains in the selected layer that were binned."""
        return self._get("n_grains")

    @property
    def profile(self) -> pd.DataFrame:
        """Profile table: coordinate, D, its error, raw displacement, its error, count."""
        c, du = self.coordinate, self.disp_unit
        return pd.DataFrame({
            f"{c} [{self.unit}]": self.centres,
            "D [1]": self.normalised,
            "D_err [1]": self.normalised_err,
            f"u [{du}]": self.displacement,
            f"u_err [{du}]": self.displacement_err,
            "n [1]": self.count,
        })

    @property
    def fit(self) -> ErfFit:
        """Zone width of :attr:`normalised` (``1 − D`` when the profile falls), errors from its
        standard errors, the width corrected for the bin width when the profile was made with
        ``bin_correction=True``."""
        if self._get("fit") is None:
            self._results["fit"] = fit_zone(self.centres, self.normalised,
                                            self.normalised_err, bin_width=self.fit_bin_width,
                                            geometry=self.geometry)
        return self._results["fit"]

    @property
    def fit_bin_width(self) -> float | None:
        """The bin width the fit corrects for (None without ``bin_correction``)."""
        return float(np.mean(np.diff(self.edges))) if self.bin_correction else None


def fit_zone(x, d, sigma=None, *, bin_width=None, geometry="straight") -> ErfFit:
    """Zone width and centre of a profile that may rise or fall with ``x`` (falling: ``1 − D``).

    The one estimator of the zone width, :func:`analysis.erffit.fit_width` (the standard
    deviation of dD/dy): DEM pairs, DEM ensembles and the band model call it (chosen by
    ``splitbottom bench estimator``, see :doc:`/science/definitions`).  A profile that does
    not contain its zone is returned flagged.

    Parameters
    ----------
    x : array_like, shape (n,)
        Bin centres.
    d : array_like, shape (n,)
        Normalised displacement profile.
    sigma : array_like, shape (n,), optional
        Standard errors of ``d``, propagated into the errors of ``w`` and ``y0`` (see
        :func:`analysis.erffit.fit_width`); points with a non-finite error are left out.
    bin_width : float, optional
        Correct the width for the averaging over bins of this width (``w² − b²/12``).
    geometry : {"straight", "cylinder"}
        The cylinder's window stops short of noisy ends (:func:`analysis.erffit.edge_noise_for`).

    Returns
    -------
    analysis.erffit.ErfFit
    """
    edge_noise = edge_noise_for(geometry)  # checks geometry first
    x, d = np.asarray(x, float), np.asarray(d, float)
    good = np.isfinite(d)
    if good.sum() >= 2:
        third, dg = max(1, good.sum() // 3), d[good]
        if np.median(dg[-third:]) < np.median(dg[:third]):  # medians: a few noisy bins
            d = 1.0 - d
    return fit_width(x, d, sigma, bin_width=bin_width, edge_noise=edge_noise)


class StraightProfile(_ZoneProfile):
    """Normalised incremental x-displacement profile D(y) of the straight cell.

    Parameters
    ----------
    y_edges : array_like, shape (nbins + 1,)
        Bin edges along y (length unit of the dump).
    layer : {"surface", "slice", "all"}
        Grain selection (see the module docstring).
    depth : float, optional
        Surface-layer depth, e.g. ``1.5 * d``.
    z_range : (float, float), optional
        Slice bounds for ``layer="slice"``.
    quantile : float
        Surface-height quantile per bin (1 = highest grain top).
    unit : str
        Length unit written into the column names.
    bin_correction : bool
        Correct the fitted width for the bin width (``w² − b²/12``, see
        :func:`analysis.fit_erf`); :class:`~analysis.observables.series.ShearSeries` turns it
        on by default (``CellParams.bin_correction``).

    Examples
    --------
    >>> prof = StraightProfile(edges, depth=1.5 * d).compute(ids0, x0, ids1, x1, v * dt)
    >>> prof.profile, prof.fit.w
    """

    geometry = "straight"
    coordinate = "y"

    def __init__(self, y_edges, layer="surface", depth=None, z_range=None, quantile=1.0,
                 unit="m", bin_correction=False):
        super().__init__(y_edges, layer, depth, z_range, quantile, unit, bin_correction)
        self.disp_unit = unit

    def compute(self, ids0, pos0, ids1, pos1, slider_dx, radius=None, box=None, periodic=None,
                image0=None, image1=None) -> StraightProfile:
        """Bin the x-displacements between two frames.

        Parameters
        ----------
        ids0, pos0, ids1, pos1, box, periodic, image0, image1
            As in :func:`match_displacements`.
        slider_dx : float
            Slider displacement between the two frames (length, != 0).
        radius : array_like, shape (n0,) or float, optional
            Grain radii of the first frame (used for the surface height); 0 if omitted.

        Returns
        -------
        StraightProfile
            self
        """
        return self._compute_pair(ids0, pos0, ids1, pos1, slider_dx, radius, box, periodic,
                                  image0, image1)

    @staticmethod
    def grain_coordinates(start, disp):
        """Binned coordinate ``y``, height ``z`` (both at the midpoint) and x-displacement.

        Parameters
        ----------
        start, disp : numpy.ndarray, shape (m, 3)
            Start positions and (unwrapped) displacement vectors.

        Returns
        -------
        coord, z, along : numpy.ndarray, shape (m,)
        """
        mid = start + 0.5 * disp
        return mid[:, 1], mid[:, 2], disp[:, 0]

    def compute_frames(self, frame0, frame1, slider_dx) -> StraightProfile:
        """:meth:`compute` on two reader frames (uses ``ix iy iz`` and ``radius`` if present)."""
        return self.compute(slider_dx=slider_dx, **_frame_args(frame0, frame1))


class CylinderProfile(_ZoneProfile):
    """Normalised angular displacement profile Δθ(r)/Δθ_disk of the cylindrical cell.

    Parameters
    ----------
    r_edges : array_like, shape (nbins + 1,)
        Bin edges of the distance from the cell axis.
    centre : (float, float)
        Position (x, y) of the vertical cell axis.
    layer, depth, z_range, quantile, unit, bin_correction
        As in :class:`StraightProfile`.
    """

    geometry = "cylinder"
    coordinate = "r"
    disp_unit = "rad"

    def __init__(self, r_edges, centre=(0.0, 0.0), layer="surface", depth=None, z_range=None,
                 quantile=1.0, unit="m", bin_correction=False):
        super().__init__(r_edges, layer, depth, z_range, quantile, unit, bin_correction)
        self.centre = np.asarray(centre, float)
        if self.centre.shape != (2,) or not np.all(np.isfinite(self.centre)):
            raise ValueError(f"centre must be two finite numbers (x, y), got {centre!r}")

    def compute(self, ids0, pos0, ids1, pos1, dtheta_disk, radius=None, box=None,
                periodic=None, image0=None, image1=None) -> CylinderProfile:
        """Bin the angular displacements about the axis between two frames.

        Parameters
        ----------
        dtheta_disk : float
            Rotation of the bottom disk between the frames (rad, != 0).
        others
            As in :meth:`StraightProfile.compute`.
        """
        return self._compute_pair(ids0, pos0, ids1, pos1, dtheta_disk, radius, box, periodic,
                                  image0, image1)

    def grain_coordinates(self, start, disp):
        """Mean distance ``r`` from the axis, midpoint height ``z`` and angle ``Δθ`` (wrapped
        into (−π, π]) of each grain.

        Parameters
        ----------
        start, disp : numpy.ndarray, shape (m, 3)
            Start positions and displacement vectors.

        Returns
        -------
        coord, z, along : numpy.ndarray, shape (m,)
        """
        p0 = start[:, :2] - self.centre
        p1 = start[:, :2] + disp[:, :2] - self.centre
        dtheta = np.angle(np.exp(1j * (np.arctan2(p1[:, 1], p1[:, 0])
                                       - np.arctan2(p0[:, 1], p0[:, 0]))))
        r = 0.5 * (np.hypot(*p0.T) + np.hypot(*p1.T))
        return r, start[:, 2] + 0.5 * disp[:, 2], dtheta

    def compute_frames(self, frame0, frame1, dtheta_disk) -> CylinderProfile:
        """:meth:`compute` on two reader frames."""
        return self.compute(dtheta_disk=dtheta_disk, **_frame_args(frame0, frame1))


#: how the strain of consecutive increments adds up (:func:`cumulative_strain`)
ACCUMULATIONS = ("net", "path")


def cumulative_strain(centres, increments, y0_s, w_s, geometry="straight",
                      accumulation="net"):
    """The paper's strain γ after each step, from incremental displacement profiles.

    Parameters
    ----------
    centres : array_like, shape (nbins,)
        Bin centres (``y`` or ``r``).
    increments : array_like, shape (nsteps, nbins)
        Mean incremental displacement per bin and step (length for the straight cell, rad
        for the cylinder); NaN bins are filled by linear interpolation within the step.
    y0_s, w_s : float
        Centre and width of the stationary zone.
    geometry : {"straight", "cylinder"}
        The cylinder's local strain is ``r ∂(Δθ)/∂r``.
    accumulation : {"net", "path"}
        ``net``: ``|Σ_k Δγ_k|``, the zone strain of the displacement since the first frame
        (the forward branch's rule).  ``path``: ``Σ_k |Δγ_k|``, the strain path length, which
        never decreases (the reversed branch's rule: a zone that still moves the old way
        after the drive reversed adds strain instead of taking it back).  The two agree while
        every increment shears the zone the same way.

    Returns
    -------
    numpy.ndarray, shape (nsteps,)
        γ accumulated up to and including each step (dimensionless, ≥ 0).
    """
    if geometry not in ("straight", "cylinder"):
        raise ValueError(f"geometry must be 'straight' or 'cylinder', got {geometry!r}")
    if accumulation not in ACCUMULATIONS:
        raise ValueError(f"accumulation must be one of {list(ACCUMULATIONS)}, got "
                         f"{accumulation!r}")
    x = np.asarray(centres, float)
    inc = np.atleast_2d(np.asarray(increments, float)).copy()
    if inc.shape[-1] != x.size:
        raise ValueError(f"increments must have shape (nsteps, {x.size}), got {inc.shape}")
    for row in inc:
        good = np.isfinite(row)
        if good.sum() < 2:
            raise ValueError("every step needs at least two non-empty bins to define a strain")
        row[~good] = np.interp(x[~good], x[good], row[good])
    if accumulation == "path":  # zone_strain is linear: the strain of each increment
        local = local_strain(x, inc)
        if geometry == "cylinder":
            local = local * x
        return np.cumsum(np.abs(zone_strain(x, local, y0_s, w_s)))
    cum = np.cumsum(inc, axis=0)
    local = local_strain(x, cum)
    if geometry == "cylinder":
        local = local * x
    return np.abs(zone_strain(x, local, y0_s, w_s))


def _check_edges(edges) -> np.ndarray:
    edges = np.asarray(edges, float)
    if edges.ndim != 1 or edges.size < 2 or not np.all(np.diff(edges) > 0):
        raise ValueError("edges must be a 1-D strictly increasing array of at least 2 values")
    return edges


def _matched_radius(radius, ids0, ids):
    if radius is None:
        return None
    rad = np.asarray(radius, float)
    if rad.ndim == 0:
        return np.full(ids.size, float(rad))
    ids0 = np.asarray(ids0, np.int64)
    if rad.shape != ids0.shape:
        raise ValueError(f"radius must be a scalar or have the shape of ids0 {ids0.shape}, "
                         f"got {rad.shape}")
    order = np.argsort(ids0)
    return rad[order[np.searchsorted(ids0, ids, sorter=order)]]


def frame_column(frame, name):
    """Column ``name`` of a reader frame, or None when the dump does not have it."""
    try:
        return frame[name]
    except (KeyError, LookupError):
        return None


def _frame_args(f0, f1) -> dict:
    """Keyword arguments of ``compute`` (ids, positions, radius, box, images) for two frames.

    Image flags are used only for frames without a body-id column: LIGGGHTS' ``fix
    multisphere`` does not keep the per-sphere ``ix iy iz`` up to date when a body's spheres
    are re-wrapped (seen in dem_cases rod runs: a sphere jumps by one period with unchanged
    flags, and sphere positions can lie outside the box), so multisphere frames use the
    minimum image.
    """
    multisphere = any(frame_column(f, c) is not None for f in (f0, f1)
                      for c in ("mol", "id_multisphere"))

    def cols(f):
        img = [frame_column(f, k) for k in ("ix", "iy", "iz")]
        img = None if multisphere or any(c is None for c in img) else np.column_stack(img)
        return f["id"], f.positions(unwrapped=False), img

    i0, p0, im0 = cols(f0)
    i1, p1, im1 = cols(f1)
    if im0 is None or im1 is None:
        im0 = im1 = None
    return dict(ids0=i0, pos0=p0, ids1=i1, pos1=p1, radius=frame_column(f0, "radius"),
                box=f0.box, periodic=f0.periodic, image0=im0, image1=im1)
