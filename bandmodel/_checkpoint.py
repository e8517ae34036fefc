"""Checkpoints of :func:`bandmodel.run` between kernel calls, and interrupts deferred to them.

A checkpoint holds everything the kernel needs to continue bit for bit: the batch and the
events it has done, the batch's state arrays (lattice, costs, strain, path memory, strip
bounds), its xoshiro256** states and the outputs accumulated so far (histograms, path costs,
final fields of earlier batches, snapshots).  The chunking of events into kernel calls does
not change any result (:func:`bandmodel.run`), so a run continued from a checkpoint equals
the uninterrupted run.  Written atomically (a temporary file in the same folder, then
``os.replace``): a checkpoint on disk is always a whole one.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import signal
import tempfile
import threading
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

#: Format of the checkpoint file (a different one is not resumed from).  2: the strip state
#: of refresh ``path`` lattices of FULL_STRIP_MIN_H <= H < STRIP_MIN_H rows (one strip).
#: 3: the spacing of the directed path's costings (``st_dstate``).
VERSION = 3
#: A checkpoint is written at most this often while a run goes on (and always at a deferred
#: interrupt): the state of a batch can be ~256 MB (``bandmodel.model.BATCH_MEMORY``).
CHECKPOINT_SECONDS = 30.0
#: ... and at most this fraction of the run's wall time goes into periodic saves: a save of
#: 256 MiB took 1.1-2.1 s here (with fsync), so the interval grows with the save's cost.
MAX_SAVE_FRACTION = 0.05


def fingerprint(params, seed: int, first: int, batch: int) -> str:
    """What a checkpoint is of: the parameters, the seed, the first realization and the
    batch size (the shape of the saved state)."""
    key = repr((sorted(asdict(params).items()), int(seed), int(first), int(batch), VERSION))
    return hashlib.sha256(key.encode()).hexdigest()


class Checkpoint:
    """The checkpoint file of one run (``path``), of one :func:`fingerprint`.

    Parameters
    ----------
    path : path-like
        The file (``.npz``); its folder must exist.
    key : str
        :func:`fingerprint` of the run; a file of another key is not resumed from.
    """

    def __init__(self, path, key: str):
        self.path = Path(path)
        self.key = key
        self.saved_at = time.monotonic()
        self.save_cost = 0.0

    def load(self) -> dict | None:
        """The saved arrays (``None``: no checkpoint, or one of another run — logged)."""
        if not self.path.is_file():
            return None
        try:
            with np.load(self.path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            log.warning("%s: unreadable checkpoint (%s): starting from the beginning",
                        self.path, exc)
            return None
        if str(data.pop("key", "")) != self.key:
            log.warning("%s: a checkpoint of another run: starting from the beginning",
                        self.path)
            return None
        return data

    def due(self) -> bool:
        """True when :data:`CHECKPOINT_SECONDS` have passed since the last save, and enough
        for the last save's cost to be :data:`MAX_SAVE_FRACTION` of the time."""
        wait = max(CHECKPOINT_SECONDS, self.save_cost / MAX_SAVE_FRACTION)
        return time.monotonic() - self.saved_at >= wait

    def save(self, arrays: dict[str, np.ndarray]) -> None:
        """Write ``arrays`` (and the key) atomically to :attr:`path`."""
        t0 = time.monotonic()
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                   dir=self.path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, key=np.array(self.key), **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        self.saved_at = time.monotonic()
        self.save_cost = self.saved_at - t0

    def remove(self) -> None:
        """Remove the checkpoint (the run's results are written)."""
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


class DeferredInterrupt:
    """Defer the first SIGINT / SIGTERM to the next :meth:`pending` check (between two kernel
    calls, where the state is whole); a second one raises at once.  Only in the main thread
    (elsewhere signals cannot be handled: nothing is deferred)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum = None
        self._old = {}

    def _handler(self, signum, frame) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt(f"signal {signal.Signals(signum).name} (second)")
        self.signum = signum
        log.info("signal %s: stopping after the current kernel call", signum)

    def __enter__(self) -> DeferredInterrupt:
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)

    def pending(self) -> bool:
        """True when a signal came since the last kernel call."""
        return self.signum is not None

    def raise_it(self) -> None:
        """Raise the deferred signal as KeyboardInterrupt (as the command line takes both)."""
        raise KeyboardInterrupt(f"signal {signal.Signals(self.signum).name}")
