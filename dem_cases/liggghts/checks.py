"""Checks of the dump frames a run writes: NaN/inf positions or velocities, runaway speeds."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import BlowUpError, DumpWriteError
from ..rundir import frame_steps
from .log import Limits

__all__ = ["FrameWatcher", "check_dump_frame"]


def check_dump_frame(path: str | os.PathLike, *, v_max: float | None = None,
                     stage: str | None = None) -> int:
    """Check one text dump frame for NaN/inf positions or velocities and speeds > ``v_max``.

    Returns the number of grains in the frame.  Frames without ``x``/``vx`` columns are only
    counted; a ``dump local`` frame (``ITEM: ENTRIES``, e.g. the contacts) is only checked for
    completeness (0 is returned).

    Raises
    ------
    BlowUpError
        On a non-finite coordinate or velocity, or a speed above ``v_max`` (m/s).
    DumpWriteError
        The frame is empty, its header is cut short, or it has fewer atom lines than its
        ``NUMBER OF ATOMS`` (LIGGGHTS could not write it: a full disk).
    """
    path = Path(path)
    with open(path) as fh:
        head = [fh.readline() for _ in range(9)]
        n_lines = sum(1 for line in fh if line.strip())
    step = int(head[1]) if head[1].strip().isdigit() else None
    local = head[8].startswith("ITEM: ENTRIES")  # a dump local (contacts): checked for size
    if not (head[8].startswith("ITEM: ATOMS") or local) or not head[3].strip().isdigit():
        _write_failed(path, "is empty" if not head[0] else "has an incomplete header", stage,
                      step)
    cols = head[8].split()[2:]
    n = int(head[3])
    if n_lines < n:
        _write_failed(path, f"holds {n_lines} of its {n} {'entry' if local else 'atom'} lines",
                      stage, step)
    if n == 0 or local:
        return 0
    want = [c for c in ("x", "y", "z", "vx", "vy", "vz") if c in cols]
    if not want:
        return n
    data = np.loadtxt(path, skiprows=9, usecols=[cols.index(c) for c in want], ndmin=2)
    bad = ~np.isfinite(data)
    if bad.any():
        i = int(np.argwhere(bad)[0][0])
        raise BlowUpError(f"non-finite position/velocity in dump frame {path.name} "
                          f"(row {i}: {data[i].tolist()})", stage=stage, step=step,
                          log_lines=[head[8].strip(), " ".join(map(str, data[i]))])
    vcols = [want.index(c) for c in ("vx", "vy", "vz") if c in want]
    if v_max is not None and vcols:
        speed = np.sqrt((data[:, vcols] ** 2).sum(axis=1))
        i = int(np.argmax(speed))
        if speed[i] > v_max:
            raise BlowUpError(f"grain speed {speed[i]:.4g} m/s in dump frame {path.name} "
                              f"exceeds the limit {v_max:.4g} m/s: the run blew up",
                              stage=stage, step=step,
                              log_lines=[head[8].strip(), " ".join(map(str, data[i]))])
    return n


def _write_failed(path: Path, what: str, stage: str | None, step: int | None) -> None:
    try:
        free = f"{shutil.disk_usage(path.parent).free / 2**20:.1f} MiB free"
    except OSError:
        free = "free space unknown"
    raise DumpWriteError(f"dump frame {path} {what}: LIGGGHTS could not write it (is the disk "
                         f"full? {free} on {path.parent})", stage=stage, step=step)


class FrameWatcher:
    """Checks each dump frame once it is complete (a newer frame of its kind exists, or the
    process ended)."""

    def __init__(self, dumps: Path, limits: Limits, stage: str, since: int | None,
                 prefix: str = "") -> None:
        self.dumps, self.limits, self.stage = dumps, limits, stage
        self.since, self.prefix = since, prefix
        self.checked: set[Path] = set()
        self.newest_step: int | None = None

    def poll(self, *, final: bool = False) -> None:
        for kind, steps in frame_steps(self.dumps, self.prefix).items():
            if not kind.startswith(self.prefix):
                continue
            if self.since is not None:
                steps = [s for s in steps if s >= self.since]
            if not steps:
                continue
            self.newest_step = max(self.newest_step or steps[-1], steps[-1])
            complete = steps if final else steps[:-1]
            if not self.limits.check_dumps:
                continue
            for s in complete:
                p = self.dumps / f"{kind}.{s}.txt"
                if p not in self.checked:
                    check_dump_frame(p, v_max=self.limits.v_max, stage=self.stage)
                    self.checked.add(p)
