"""The frame container, the lazy trajectory, and the reader errors and warnings.

A :class:`Frame` is a plain container (meshio ``Mesh`` style): timestep, box, periodicity and
named per-particle (or per-body, for ``dump local``) columns, all sorted by ``id``.  It checks
array lengths and holds no analysis logic.  A :class:`Trajectory` is a lazy sequence of frames
that a reader has indexed; it parses a frame only when it is asked for.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from analysis.io.unwrap import unwrap

__all__ = [
    "DumpFormatError",
    "FINITE_COLUMNS",
    "Frame",
    "INT_COLUMNS",
    "MissingColumnError",
    "TruncatedFrameWarning",
    "check_finite",
    "Trajectory",
    "UnknownFormatError",
]

#: Columns that LIGGGHTS writes as integers; they are returned as ``int64`` arrays.
INT_COLUMNS = frozenset(
    {"id", "type", "mol", "id_multisphere", "ix", "iy", "iz", "proc", "procp1", "index"}
)

#: Column triples that hold a position, in the order :meth:`Frame.positions` prefers them.
WRAPPED_POSITIONS = (("x", "y", "z"), ("xs", "ys", "zs"))
UNWRAPPED_POSITIONS = (("xu", "yu", "zu"), ("xsu", "ysu", "zsu"))
IMAGE_COLUMNS = ("ix", "iy", "iz")


class UnknownFormatError(ValueError):
    """``read`` was given a format name (or a file) that no reader handles."""


class DumpFormatError(ValueError):
    """A dump file is malformed.

    Attributes
    ----------
    path : str
        The file.
    frame : int or None
        Index of the frame in the trajectory (0-based), when known.
    timestep : int or None
        Timestep of that frame, when it could be read.
    line : int or None
        1-based line number in the (uncompressed) file.
    """

    def __init__(self, reason, path, frame=None, timestep=None, line=None):
        self.reason = reason
        self.path = str(path)
        self.frame = frame
        self.timestep = timestep
        self.line = None if line is None else int(line)
        where = [f"file {self.path}"]
        if frame is not None:
            where.append(f"frame {frame}")
        if timestep is not None:
            where.append(f"timestep {timestep}")
        if line is not None:
            where.append(f"line {self.line}")
        super().__init__(f"{', '.join(where)}: {reason}")


class MissingColumnError(KeyError):
    """A frame lacks a column; the message names the file and the timestep."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


#: per-atom columns that must be finite for an analysis (:func:`check_finite`)
FINITE_COLUMNS = ("x", "y", "z", "xu", "yu", "zu", "xs", "ys", "zs", "vx", "vy", "vz",
                  "radius")


def check_finite(frame, index: int | None = None) -> None:
    """Refuse a frame with NaN or inf positions, velocities or radii.

    Raises
    ------
    DumpFormatError
        Naming the file, the frame index, the timestep and, per column, how many atoms.
    """
    bad = {}
    for name in FINITE_COLUMNS:
        if name in frame:
            n = int(np.count_nonzero(~np.isfinite(np.asarray(frame[name], dtype=float))))
            if n:
                bad[name] = n
    if bad:
        what = ", ".join(f"{name}: {n}" for name, n in bad.items())
        raise DumpFormatError(f"non-finite (NaN or inf) values in {max(bad.values())} of "
                              f"{frame.n} atoms ({what}); the run blew up or the file is "
                              f"damaged — no grain is dropped silently", frame.source or "?",
                              frame=index, timestep=frame.timestep)


class TruncatedFrameWarning(UserWarning):
    """The last frame of a dump is incomplete (the run is still writing, or was killed)."""


def user_stacklevel() -> int:
    """``stacklevel`` for :func:`warnings.warn` that points at the first caller outside
    ``analysis.io`` (call it from the function that warns)."""
    here = os.path.dirname(os.path.abspath(__file__))
    frame = sys._getframe(1)
    level = 1
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame = frame.f_back
        level += 1
    return level


def _as_box(box) -> np.ndarray:
    arr = np.array(box, dtype=np.float64)
    if arr.shape != (3, 2):
        raise ValueError(f"box must have shape (3, 2) (lo, hi per axis), got {arr.shape}")
    return arr


class Frame:
    """One snapshot of a dump.

    Parameters
    ----------
    timestep : int
        LIGGGHTS timestep of the snapshot.
    box : array_like, shape (3, 2)
        ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in length units.
    periodic : tuple of 3 bool
        Periodicity of x, y, z (from the ``pp``/``ff``/``fm``/``ss`` boundary flags).
    data : mapping of str to numpy.ndarray
        Columns, each of shape (n,), in the order of the dump (or of the selection).  The
        rows must already be sorted by ``id`` when an ``id`` column is present.
    boundary : tuple of 3 str, optional
        The raw boundary flags (e.g. ``("pp", "pp", "fm")``).
    source : str, optional
        File the frame came from (for messages).

    Attributes
    ----------
    n : int
        Number of rows (particles, or bodies for ``dump local``).
    columns : tuple of str
        Column names.
    """

    __slots__ = ("timestep", "box", "periodic", "boundary", "source", "_data", "n")

    def __init__(self, timestep, box, periodic, data: Mapping[str, np.ndarray], boundary=None,
                 source=None):
        self.timestep = int(timestep)
        self.box = _as_box(box)
        self.periodic = tuple(bool(p) for p in periodic)
        if len(self.periodic) != 3:
            raise ValueError(f"periodic must have 3 entries, got {len(self.periodic)}")
        self.boundary = tuple(boundary) if boundary is not None else None
        self.source = source
        self._data = {}
        n = None
        for name, arr in data.items():
            arr = np.asarray(arr)
            if arr.ndim != 1:
                raise ValueError(f"column {name!r} must be 1-D, got shape {arr.shape}")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise ValueError(
                    f"column {name!r} has {arr.shape[0]} rows, the others have {n}"
                )
            self._data[name] = arr
        self.n = 0 if n is None else int(n)

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self._data)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._data[name]
        except KeyError:
            raise MissingColumnError(
                f"{self._where()}: no column {name!r} in this frame; columns: "
                f"{', '.join(self._data)}"
            ) from None

    def _where(self) -> str:
        """``file F, timestep T`` for messages (the file when known)."""
        return (f"file {self.source}, " if self.source else "") + f"timestep {self.timestep}"

    def __contains__(self, name) -> bool:
        return name in self._data

    def get(self, name, default=None):
        return self._data.get(name, default)

    def as_dict(self) -> dict[str, np.ndarray]:
        """The columns as a new dict of arrays (the arrays themselves are not copied)."""
        return dict(self._data)

    @property
    def lengths(self) -> np.ndarray:
        """Box edge lengths, shape (3,)."""
        return self.box[:, 1] - self.box[:, 0]

    def positions(self, unwrapped: bool = False) -> np.ndarray:
        """Particle positions, shape (n, 3), length units.

        Parameters
        ----------
        unwrapped : bool
            False: the wrapped positions ``x y z`` (or the scaled ``xs ys zs`` converted to
            box units, or ``xu yu zu`` when nothing else is there).  True: unwrapped
            positions, from ``xu yu zu`` (or ``xsu``...), else ``x + ix * Lx`` from the image
            flags.  Without image flags use :meth:`Trajectory.unwrapped`, which unwraps
            from frame-to-frame minimum-image displacements.

        Returns
        -------
        numpy.ndarray, shape (n, 3), float64
            Positions in the dump's length unit, rows sorted by id.

        Raises
        ------
        ValueError
            When the frame has no usable position (or image) columns.
        """
        lo = self.box[:, 0]
        length = self.lengths
        if unwrapped:
            if all(c in self._data for c in UNWRAPPED_POSITIONS[0]):
                return self._stack(UNWRAPPED_POSITIONS[0])
            if all(c in self._data for c in UNWRAPPED_POSITIONS[1]):
                return lo + self._stack(UNWRAPPED_POSITIONS[1]) * length
            if all(c in self._data for c in IMAGE_COLUMNS):
                images = self._stack(IMAGE_COLUMNS).astype(np.float64)
                return self.positions(unwrapped=False) + images * length
            raise ValueError(
                f"{self._where()}: frame has no unwrapped positions (xu yu zu) and no image "
                "flags (ix iy iz); use Trajectory.unwrapped() to unwrap from minimum-image "
                "displacements"
            )
        if all(c in self._data for c in WRAPPED_POSITIONS[0]):
            return self._stack(WRAPPED_POSITIONS[0])
        if all(c in self._data for c in WRAPPED_POSITIONS[1]):
            return lo + self._stack(WRAPPED_POSITIONS[1]) * length
        if all(c in self._data for c in UNWRAPPED_POSITIONS[0] + IMAGE_COLUMNS):
            images = self._stack(IMAGE_COLUMNS).astype(np.float64)
            return self._stack(UNWRAPPED_POSITIONS[0]) - images * length
        if all(c in self._data for c in UNWRAPPED_POSITIONS[0]):
            return self._stack(UNWRAPPED_POSITIONS[0])
        raise ValueError(
            f"{self._where()}: frame has no position columns (x y z, xs ys zs or xu yu zu); "
            f"columns: {', '.join(self._data)}"
        )

    def _stack(self, names) -> np.ndarray:
        return np.column_stack([self._data[c].astype(np.float64, copy=False) for c in names])

    def __repr__(self) -> str:
        return (
            f"<Frame timestep={self.timestep} n={self.n} periodic={self.periodic} "
            f"columns={list(self._data)}>"
        )


class Trajectory(Sequence):
    """A lazy sequence of frames indexed by a reader.

    ``len(traj)``, ``traj[i]`` (negative too), ``traj[a:b:c]`` (a lazy sub-trajectory) and
    iteration are supported; each access parses only the frame it returns.

    Parameters
    ----------
    reader : object
        Has ``n_frames``, ``timestep(i)`` and ``read_frame(i, columns)``.
    indices : sequence of int, optional
        Frames of the reader in this view (all by default).
    """

    def __init__(self, reader, indices=None):
        self._reader = reader
        self._indices = (
            np.arange(reader.n_frames) if indices is None else np.asarray(indices, dtype=int)
        )

    @property
    def reader(self):
        return self._reader

    @property
    def path(self) -> str:
        return str(self._reader.path)

    @property
    def format(self) -> str:
        return self._reader.format

    @property
    def columns(self) -> tuple[str, ...]:
        """Columns each frame carries (those of the first frame)."""
        return self._reader.columns

    @property
    def timesteps(self) -> np.ndarray:
        """Timesteps of the frames, shape (len(self),), without parsing the frames."""
        return np.array([self._reader.timestep(int(i)) for i in self._indices], dtype=np.int64)

    def __len__(self) -> int:
        return len(self._indices)

    def __getitem__(self, item):
        if isinstance(item, slice):
            return Trajectory(self._reader, self._indices[item])
        if isinstance(item, (int, np.integer)):
            i = int(item)
            if i < 0:
                i += len(self)
            if not 0 <= i < len(self):
                raise IndexError(f"frame index {item} out of range for {len(self)} frames")
            return self._reader.read_frame(int(self._indices[i]))
        if isinstance(item, (Sequence, np.ndarray)):
            return Trajectory(self._reader, self._indices[np.asarray(item, dtype=int)])
        raise TypeError(f"frame index must be an int or a slice, got {type(item).__name__}")

    def __iter__(self) -> Iterator[Frame]:
        ahead = getattr(self._reader, "iter_frames", None)
        if ahead is not None:  # frames parsed ahead by the reader's threads, in order
            yield from ahead(self._indices)
            return
        for i in self._indices:
            yield self._reader.read_frame(int(i))

    def close(self) -> None:
        """Release open files (a gzip stream kept between reads); frames stay readable."""
        close = getattr(self._reader, "close", None)
        if close is not None:
            close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def unwrapped(self, method: str = "auto"):
        """Iterate over ``(frame, unwrapped_positions)`` pairs; see :func:`analysis.io.unwrap`."""
        return unwrap(self, method=method)

    def __repr__(self) -> str:
        return f"<Trajectory {self.format} {Path(self.path).name!r} frames={len(self)}>"
