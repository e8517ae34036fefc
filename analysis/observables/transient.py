"""The pieces of the transient's definition that sit between the frames and the profiles.

* :func:`keep_types`: the flowing grains of a frame, by LIGGGHTS atom type (the rough base of
  the ``dem_cases`` cells is type 2, the grains type 1; a foreign dump says which types flow).
* :func:`pre_shear_strain`: the strain γ0 accumulated between the start of shear and the first
  analysed frame, when the dumps begin after the shear started.
* :class:`CumulativeDisplacement`: per-grain displacement since the first analysed frame, the
  input of the ``profile = "cumulative"`` option.
"""

from __future__ import annotations

import numpy as np

from analysis.io.frame import Frame

__all__ = ["CumulativeDisplacement", "keep_types", "pre_shear_strain"]


def keep_types(frame, types):
    """The frame restricted to the grains whose ``type`` is in ``types``.

    Parameters
    ----------
    frame : analysis.io.Frame
        A reader frame.
    types : sequence of int or None
        Atom types to keep; None keeps every grain.  A frame without a ``type`` column is
        returned unchanged (nothing to select on).

    Returns
    -------
    analysis.io.Frame
        ``frame`` itself when nothing is removed, else a new frame with the kept rows.
    """
    if types is None or "type" not in frame.columns:
        return frame
    keep = np.isin(np.asarray(frame["type"]).astype(np.int64), np.asarray(types, np.int64))
    if keep.all():
        return frame
    data = {name: np.asarray(frame[name])[keep] for name in frame.columns}
    return Frame(frame.timestep, frame.box, frame.periodic, data, boundary=frame.boundary,
                 source=frame.source)


def pre_shear_strain(first_increment_gamma, first_drive, pre_drive):
    """Strain accumulated before the first frame, at the zone strain per drive of the first pair.

    Between the start of shear and the first dump frame there is no displacement data; the
    drive moved by ``pre_drive``.  The zone strain per unit drive is taken as that of the first
    measured increment (the nearest measurement of the same, early, zone): ``γ0 = pre_drive ·
    γ_1 / drive_1``.  This is exact while the early zone keeps its shape and makes a run whose
    first frames are missing agree with the full run to the change of that ratio over the
    missing interval.

    Parameters
    ----------
    first_increment_gamma : float
        Zone strain of the first pair's increment.
    first_drive : float
        Drive displacement of the first pair (!= 0), or its duration at constant drive speed.
    pre_drive : float
        Drive displacement (or duration, as ``first_drive``) from the start of shear to the
        first frame.

    Returns
    -------
    float
        γ0 (dimensionless, >= 0).
    """
    if not (np.isfinite(first_drive) and first_drive != 0):
        raise ValueError(f"the first pair's drive must be finite and != 0, got {first_drive}")
    return float(abs(first_increment_gamma * pre_drive / first_drive))


class CumulativeDisplacement:
    """Displacement of every grain since a reference frame, accumulated pair by pair.

    Summing the unwrapped pair displacements keeps periodic crossings and (for the cylinder)
    rotations beyond ±π exact as long as every pair is; grains missing from a pair (lost,
    inserted) leave the set.

    Parameters
    ----------
    ids : array_like of int, shape (n,)
        Grain ids of the reference frame.
    pos : array_like, shape (n, 3)
        Their positions.
    radius : array_like, shape (n,), optional
        Their radii.
    """

    def __init__(self, ids, pos, radius=None):
        order = np.argsort(np.asarray(ids, np.int64))
        self.ids = np.asarray(ids, np.int64)[order]
        self.start = np.asarray(pos, float)[order]
        self.radius = None if radius is None else np.asarray(radius, float)[order]
        self.disp = np.zeros_like(self.start)
        self.along = np.zeros(self.ids.size)
        self.drive = 0.0

    def add(self, ids, disp, along, drive) -> None:
        """Add one pair: matched ids, their displacement vectors and flow displacement.

        Parameters
        ----------
        ids : array_like of int, shape (m,)
            Sorted ids matched in the pair.
        disp : array_like, shape (m, 3)
            Unwrapped displacement vectors of the pair.
        along : array_like, shape (m,)
            Displacement along the flow (x, or Δθ) of the pair.
        drive : float
            Drive displacement of the pair.
        """
        common, i_self, i_pair = np.intersect1d(self.ids, np.asarray(ids, np.int64),
                                                assume_unique=True, return_indices=True)
        self.ids, self.start = common, self.start[i_self]
        self.radius = None if self.radius is None else self.radius[i_self]
        self.disp = self.disp[i_self] + np.asarray(disp, float)[i_pair]
        self.along = self.along[i_self] + np.asarray(along, float)[i_pair]
        self.drive += float(drive)
