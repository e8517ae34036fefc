"""Periodic unwrapping of particle trajectories.

Two methods:

``image``
    ``x + ix * Lx`` (per axis) from the image flags ``ix iy iz`` that LIGGGHTS dumps, or the
    ``xu yu zu`` columns themselves.  Exact, needs those columns.
``minimum_image``
    Accumulate, per particle id, the minimum-image displacement between consecutive frames
    on the periodic axes.  Correct as long as no particle moves more than half a box length
    between two frames.  A particle that appears for the first time starts at its wrapped
    position; one that disappears and comes back restarts from its wrapped position (its
    history is lost while it is absent).
"""

from __future__ import annotations

import numpy as np

__all__ = ["unwrap", "UNWRAP_METHODS"]

UNWRAP_METHODS = ("auto", "image", "minimum_image")


def _has_images(frame) -> bool:
    return all(c in frame for c in ("ix", "iy", "iz")) or all(
        c in frame for c in ("xu", "yu", "zu")
    ) or all(c in frame for c in ("xsu", "ysu", "zsu"))


def unwrap(frames, method: str = "auto"):
    """Iterate over ``(frame, positions)`` with unwrapped positions.

    Parameters
    ----------
    frames : Trajectory or iterable of Frame
        Frames in time order; each needs an ``id`` column and positions.
    method : {"auto", "image", "minimum_image"}
        ``auto`` uses the image flags when the first frame has them, else minimum image.

    Yields
    ------
    frame : Frame
    positions : numpy.ndarray, shape (frame.n, 3)
        Unwrapped positions (length units), rows in the frame's (id-sorted) order.

    Notes
    -----
    The two methods differ by a constant per particle, ``L * image flag`` of the frame in
    which the particle was first seen: ``image`` gives absolute unwrapped positions,
    ``minimum_image`` positions continuous from the first wrapped position.  Displacements
    between frames agree.
    """
    if method not in UNWRAP_METHODS:
        raise ValueError(f"method must be one of {', '.join(UNWRAP_METHODS)}, got {method!r}")
    it = iter(frames)
    prev_ids = prev_wrapped = prev_unwrapped = None
    for frame in it:
        if method == "auto":
            method = "image" if _has_images(frame) else "minimum_image"
        if method == "image":
            yield frame, frame.positions(unwrapped=True)
            continue
        if "id" not in frame:
            raise ValueError(
                "minimum-image unwrapping needs an 'id' column to follow particles; "
                f"columns: {', '.join(frame.columns)}"
            )
        ids = frame["id"]
        wrapped = frame.positions(unwrapped=False)
        out = wrapped.copy()
        if prev_ids is not None and ids.size and prev_ids.size:
            # ids are sorted in every frame: match them with searchsorted
            pos = np.searchsorted(prev_ids, ids)
            pos_c = np.minimum(pos, prev_ids.size - 1)
            seen = prev_ids[pos_c] == ids
            j = pos_c[seen]
            d = wrapped[seen] - prev_wrapped[j]
            length = frame.lengths
            for axis in range(3):
                if frame.periodic[axis]:
                    d[:, axis] -= length[axis] * np.round(d[:, axis] / length[axis])
            out[seen] = prev_unwrapped[j] + d
        prev_ids, prev_wrapped, prev_unwrapped = ids, wrapped, out
        yield frame, out
