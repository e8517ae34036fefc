"""``dump local`` text, e.g. the per-body properties of ``compute multisphere``.

LIGGGHTS writes ``dump local`` frames like ``dump custom`` ones, with ``ITEM: NUMBER OF
ENTRIES`` and ``ITEM: ENTRIES c_ID c_ID[1] ...`` instead of ``ATOMS``; the reader is the text
reader with that header.  A row is an entry (one body for ``compute multisphere``), there is
no ``id`` column, so rows keep the file order unless ``id_column`` names one, e.g. the
column of ``compute X all multisphere property id_multisphere``::

    traj = analysis.read("post/dump.bodies", format="local", id_column="c_msid")
    ex = analysis.io.local.vector(traj[0], "c_msex")        # (n_bodies, 3) from c_msex[1..3]
"""

from __future__ import annotations

import numpy as np

from analysis.io.text import TextDumpReader

__all__ = ["LocalDumpReader", "vector"]


class LocalDumpReader(TextDumpReader):
    """:class:`~analysis.io.text.TextDumpReader` for ``ITEM: ENTRIES`` frames."""

    def __init__(self, paths, columns=None, id_column=None, periodic=None):
        super().__init__(paths, kind="local", columns=columns, id_column=id_column,
                         periodic=periodic)


def vector(frame, name: str) -> np.ndarray:
    """The 3-vector ``name[1] name[2] name[3]`` of a frame, shape (n, 3).

    Raises
    ------
    KeyError
        When a component is missing; the message lists the frame's columns.
    """
    missing = [f"{name}[{k}]" for k in (1, 2, 3) if f"{name}[{k}]" not in frame]
    if missing:
        raise KeyError(f"no columns {missing} in this frame; columns: {', '.join(frame.columns)}")
    return np.column_stack([frame[f"{name}[{k}]"] for k in (1, 2, 3)])
