"""Orientational order of rods: body axes, the order tensor Q, S, the director and Θ_av.

Axes
    :func:`axes_from_spheres` takes the principal axis (largest eigenvalue of the gyration
    tensor) of the sphere centres of each multisphere body, unwrapped across periodic
    boundaries; :func:`axes_from_inertia` takes, from a ``dump local`` of
    ``compute multisphere``, the one of ``ex_space, ey_space, ez_space`` with the smallest
    principal moment of inertia (a rod spins most easily about its axis).
Order tensor
    ``Q = < (3/2) u⊗u − (1/2) I >`` over the rods, ``S`` its largest eigenvalue (1 for
    perfect alignment, → 0 as ~N^-1/2 for N isotropic rods, 1/4 for rods isotropic in a
    plane) and the director ``n`` its eigenvector.  Axes are head-tail symmetric (``u`` and
    ``−u`` give the same Q).
Streamline frame and Θ_av
    Every rod axis is expressed in the local frame of the flow at the rod's centre:
    ``e1`` the streamline (x in the straight cell, the azimuthal tangent in the cylinder),
    ``e3`` vertical, ``e2 = e3 × e1`` (y, or −r in the cylinder).  Q is computed from these
    local components, so rods aligned with a circular streamline count as aligned.
    Following the paper ("the deviation of the average orientation of the particles with
    respect to the streamlines"), ``theta_av`` is the angle between the director and the
    streamline, ``arccos |n·e1|`` in [0°, 90°].  ``theta_mean`` is also given: the mean of
    the per-rod angles ``arccos |u·e1|`` (larger, since it includes the spread of the rods).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.observables._base import Observable, as_array
from analysis.observables.bodies import group_bodies

__all__ = [
    "Nematic",
    "axes_from_inertia",
    "axes_from_local_frame",
    "axes_from_spheres",
    "cylinder_tangent",
]


def axes_from_spheres(mol, pos, box=None, periodic=None):
    """Rod axis and centre of every multisphere body from its sphere centres.

    Parameters
    ----------
    mol : array_like of int, shape (n,)
        Body id per sphere.
    pos : array_like, shape (n, 3)
        Sphere centres.
    box, periodic
        Box (3, 2) and periodic axes, for unwrapping bodies that straddle a boundary.

    Returns
    -------
    bodies : numpy.ndarray, shape (nb,)
        Body ids.
    centres : numpy.ndarray, shape (nb, 3)
        Mean of the sphere centres (may lie outside the box for a straddling body).
    axes : numpy.ndarray, shape (nb, 3)
        Unit axis vectors; NaN for bodies with a single sphere.
    """
    bodies, inv, p = group_bodies(mol, pos, box, periodic)
    nb = bodies.size
    count = np.bincount(inv, minlength=nb).astype(float)
    centre = np.stack([np.bincount(inv, p[:, k], nb) for k in range(3)], axis=1) / count[:, None]
    rel = p - centre[inv]
    gyr = np.empty((nb, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            gyr[:, a, b] = gyr[:, b, a] = np.bincount(inv, rel[:, a] * rel[:, b], nb)
    _, vec = np.linalg.eigh(gyr)
    axes = vec[:, :, -1]
    axes[count < 2] = np.nan
    return bodies, centre, axes


def axes_from_inertia(ex, ey, ez, inertia):
    """Rod axes from the principal axes and moments of a ``compute multisphere`` dump local.

    Parameters
    ----------
    ex, ey, ez : array_like, shape (nb, 3)
        ``ex_space``, ``ey_space``, ``ez_space`` of each body.
    inertia : array_like, shape (nb, 3)
        Principal moments belonging to ex, ey, ez.

    Returns
    -------
    numpy.ndarray, shape (nb, 3)
        The unit principal axis with the smallest moment.
    """
    e = np.stack([as_array(v, name, (None, 3)) for v, name in
                  ((ex, "ex"), (ey, "ey"), (ez, "ez"))], axis=1)
    inertia = as_array(inertia, "inertia", (e.shape[0], 3))
    pick = np.argmin(inertia, axis=1)
    u = e[np.arange(e.shape[0]), pick]
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def axes_from_local_frame(frame, ex="c_msex", ey="c_msey", ez="c_msez", inertia="c_msi",
                          body_id="c_msid", xcm="c_msx"):
    """Body ids, centres and rod axes from a ``dump local`` frame of ``compute multisphere``.

    Parameters
    ----------
    frame : Frame
        One frame of ``analysis.read(path, format="local")``.
    ex, ey, ez, inertia, xcm : str
        Names of the per-body vector computes (``ex_space``, ``ey_space``, ``ez_space``,
        ``inertia``, ``xcm``); the columns are ``NAME[1]``, ``NAME[2]``, ``NAME[3]``.
    body_id : str
        Column of ``compute multisphere property id_multisphere``.

    Returns
    -------
    bodies : numpy.ndarray of int, shape (nb,)
    centres : numpy.ndarray, shape (nb, 3)
    axes : numpy.ndarray, shape (nb, 3)
    """
    def vec(name):
        try:
            return np.column_stack([frame[f"{name}[{k}]"] for k in (1, 2, 3)])
        except KeyError as exc:
            raise ValueError(f"dump local has no vector {name!r} ({name}[1..3]); columns: "
                             f"{', '.join(frame.columns)}") from exc

    axes = axes_from_inertia(vec(ex), vec(ey), vec(ez), vec(inertia))
    try:
        ids = np.asarray(frame[body_id]).astype(np.int64)
    except KeyError as exc:
        raise ValueError(f"dump local has no body-id column {body_id!r}") from exc
    order = np.argsort(ids)
    return ids[order], vec(xcm)[order], axes[order]


def cylinder_tangent(centres, axis_xy=(0.0, 0.0)):
    """Unit azimuthal tangent ``e_θ`` at each point about a vertical axis.

    Parameters
    ----------
    centres : array_like, shape (n, 3)
    axis_xy : (float, float)
        Position of the vertical cell axis.
    """
    c = as_array(centres, "centres", (None, 3))
    dx = c[:, 0] - axis_xy[0]
    dy = c[:, 1] - axis_xy[1]
    r = np.hypot(dx, dy)
    if np.any(r == 0):
        raise ValueError("a point lies on the cylinder axis, where the tangent is undefined")
    return np.column_stack([-dy / r, dx / r, np.zeros_like(r)])


class Nematic(Observable):
    """Order tensor, S, director and alignment angle Θ_av of a set of rod axes.

    Examples
    --------
    >>> nem = Nematic().compute(axes)                        # straight cell: flow along x
    >>> nem.S, nem.director, nem.theta_av
    >>> Nematic().compute(axes, flow=cylinder_tangent(centres))   # cylindrical cell
    """

    def compute(self, axes, flow=(1.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)) -> Nematic:
        """Compute Q in the streamline frame.

        Parameters
        ----------
        axes : array_like, shape (n, 3)
            Rod axes (any length; NaN rows are dropped).
        flow : array_like, shape (3,) or (n, 3)
            Streamline direction, one for all rods or one per rod.
        up : array_like, shape (3,)
            Vertical; with ``flow`` it fixes the local frame (see the module docstring).

        Returns
        -------
        Nematic
            self

        Raises
        ------
        ValueError
            For no valid axis, zero-length axes, or a flow parallel to ``up``.
        """
        u = as_array(axes, "axes", (None, 3))
        flow = np.asarray(flow, float)
        if flow.shape == (3,):
            flow = np.broadcast_to(flow, u.shape)
        elif flow.shape != u.shape:
            raise ValueError(f"flow must have shape (3,) or {u.shape}, got {flow.shape}")
        good = np.all(np.isfinite(u), axis=1) & np.all(np.isfinite(flow), axis=1)
        u, flow = u[good], flow[good]
        if u.shape[0] == 0:
            raise ValueError("axes: no finite rod axis to compute the order tensor from")
        norm = np.linalg.norm(u, axis=1)
        if np.any(norm == 0):
            raise ValueError("axes: zero-length rod axis")
        u = u / norm[:, None]
        up = np.asarray(up, float) / np.linalg.norm(up)
        e1 = flow - (flow @ up)[:, None] * up
        n1 = np.linalg.norm(e1, axis=1)
        if np.any(n1 < 1e-12):
            raise ValueError("flow: a streamline direction is parallel to the vertical `up`")
        e1 /= n1[:, None]
        e3 = np.broadcast_to(up, e1.shape)
        e2 = np.cross(e3, e1)
        local = np.column_stack([np.sum(u * e1, 1), np.sum(u * e2, 1), np.sum(u * e3, 1)])
        q = 1.5 * np.einsum("ni,nj->ij", local, local) / local.shape[0] - 0.5 * np.eye(3)
        val, vec = np.linalg.eigh(q)
        director = vec[:, -1]
        director = director * (1 if director[0] >= 0 else -1)
        theta_av = np.degrees(np.arccos(min(1.0, abs(director[0]))))
        theta_rod = np.degrees(np.arccos(np.clip(np.abs(local[:, 0]), 0.0, 1.0)))
        self._set(Q=q, S=float(val[-1]), director=director, theta_av=float(theta_av),
                  theta_mean=float(theta_rod.mean()), n=int(local.shape[0]),
                  eigenvalues=val)
        return self

    @property
    def Q(self) -> np.ndarray:  # noqa: N802 (the paper's symbol)
        """Order tensor in the streamline frame (e1, e2, e3), shape (3, 3)."""
        return self._get("Q")

    @property
    def S(self) -> float:  # noqa: N802
        """Largest eigenvalue of Q."""
        return self._get("S")

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of Q, ascending."""
        return self._get("eigenvalues")

    @property
    def director(self) -> np.ndarray:
        """Unit eigenvector of the largest eigenvalue in the streamline frame, e1 >= 0."""
        return self._get("director")

    @property
    def theta_av(self) -> float:
        """Angle between director and streamline, degrees in [0, 90]."""
        return self._get("theta_av")

    @property
    def theta_mean(self) -> float:
        """Mean per-rod angle to the streamline, degrees in [0, 90]."""
        return self._get("theta_mean")

    @property
    def n_rods(self) -> int:
        """Rods used."""
        return self._get("n")

    @property
    def summary(self) -> pd.DataFrame:
        """One-row table of S, Θ_av, Θ_mean and the number of rods."""
        return pd.DataFrame({"S [1]": [self.S], "theta_av [deg]": [self.theta_av],
                             "theta_mean [deg]": [self.theta_mean], "n_rods [1]": [self.n_rods]})
