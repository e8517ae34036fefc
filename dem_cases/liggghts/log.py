"""Parsing and checking LIGGGHTS logs: thermo blocks, ERROR/WARNING lines, blow-ups, lost grains.

:class:`LogMonitor` reads a log incrementally (a growing file while LIGGGHTS runs) and raises
the matching :mod:`dem_cases.errors` exception as soon as a line shows a failure;
:func:`parse_log` reads a whole log.
"""

from __future__ import annotations

import collections
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import BlowUpError, DoubleIntegrationError, LiggghtsInputError, LostGrainsError

__all__ = ["DOUBLE_INTEGRATION", "Limits", "LogMonitor", "ThermoBlock", "parse_log"]

DOUBLE_INTEGRATION = "time integrated more than once"
_NUM = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|nan|inf|-?nan|-?inf)"
_ROW_RE = re.compile(rf"^\s*{_NUM}(?:\s+{_NUM})*\s*$", re.IGNORECASE)
_VERSION_RE = re.compile(r"LIGGGHTS \(Version ([^,)]+)")
_LOST_RE = re.compile(r"Lost atoms: original (\d+) current (\d+)")


@dataclass
class ThermoBlock:
    """Thermo output of one ``run`` command: column names and rows (floats, NaN kept)."""

    columns: list[str]
    rows: list[list[float]] = field(default_factory=list)

    def column(self, name: str) -> np.ndarray:
        """One column as a float array, shape (n_rows,)."""
        i = self.columns.index(name)
        return np.array([r[i] for r in self.rows], dtype=float)


@dataclass
class Limits:
    """Thresholds of the blow-up and lost-grain checks.

    Parameters
    ----------
    ke_max : float or None
        Largest allowed kinetic energy per grain (J) in the ``ke_columns``.
    v_max : float or None
        Largest allowed grain speed (m/s) in the ``v_columns`` and in dump frames
        (columns ``vx vy vz``).
    ke_columns : tuple of str
        Thermo columns holding a per-grain kinetic energy (J).  NaN/inf there is a blow-up.
        The plain ``KinEng`` column is not checked for NaN: LIGGGHTS prints ``nan`` for runs
        with frozen wall grains restored from a restart while the grains are fine.
    v_columns : tuple of str
        Thermo columns holding a speed (m/s), e.g. a ``compute reduce max`` of the velocity.
    atoms_column : str
        Thermo column with the grain count; a drop below its running maximum is a loss.
    check_dumps : bool
        Read every completed dump frame and check positions/velocities for NaN and ``v_max``.
    """

    ke_max: float | None = None
    v_max: float | None = None
    ke_columns: tuple[str, ...] = ()
    v_columns: tuple[str, ...] = ()
    atoms_column: str = "Atoms"
    check_dumps: bool = True


def _to_float(tok: str) -> float:
    t = tok.lower()
    if "nan" in t:
        return math.nan
    return float(t)


def _is_header(tokens: list[str]) -> bool:
    return bool(tokens) and tokens[0] == "Step"


class LogMonitor:
    """Incremental parser and checker of a LIGGGHTS log (or screen) file.

    Feed it lines (:meth:`feed`) or let it tail a growing file (:meth:`poll`).  It collects the
    thermo blocks, ERROR and WARNING lines and the LIGGGHTS version, and raises the matching
    :class:`~dem_cases.errors.DEMRunError` as soon as a line shows a failure.

    Parameters
    ----------
    path : path-like, optional
        File to tail with :meth:`poll`.
    limits : Limits, optional
        Blow-up and lost-grain thresholds.
    stage : str, optional
        Stage name put into the exceptions.
    atoms_expected : int, optional
        Grain count the run starts with (e.g. read from a restart); a lower count is a loss.
    context : int
        How many recent lines the exceptions carry.
    """

    def __init__(self, path: str | os.PathLike | None = None, *, limits: Limits | None = None,
                 stage: str | None = None, atoms_expected: int | None = None,
                 context: int = 25) -> None:
        self.path = Path(path) if path is not None else None
        self.limits = limits or Limits()
        self.stage = stage
        self.blocks: list[ThermoBlock] = []
        self.errors: list[str] = []
        self.warnings: list[str] = []
        self.version: str | None = None
        self.step: int | None = None
        self.atoms: int | None = None
        self.atoms_max: int | None = atoms_expected
        self.last_values: dict[str, float] = {}
        self.loop_times: list[float] = []
        self.recent: collections.deque[str] = collections.deque(maxlen=context)
        self._offset = 0
        self._partial = ""
        self._in_block = False

    # -- input -----------------------------------------------------------------------------
    def poll(self, *, final: bool = False) -> int:
        """Read what was appended to the file since the last call; return the line count.

        The last, unterminated line is kept back until it is complete (or ``final``).
        """
        if self.path is None or not self.path.exists():
            return 0
        with open(self.path, "rb") as fh:
            fh.seek(self._offset)
            data = fh.read()
        if not data and not (final and self._partial):
            return 0
        self._offset += len(data)
        text = self._partial + data.decode("utf-8", errors="replace")
        lines = text.split("\n")
        self._partial = lines.pop()
        if final and self._partial:
            lines.append(self._partial)
            self._partial = ""
        for line in lines:
            self.feed(line)
        return len(lines)

    def feed(self, line: str) -> None:
        """Parse one line; raise a DEMRunError if it shows a failure."""
        line = line.rstrip("\r\n")
        self.recent.append(line)
        stripped = line.strip()
        if not stripped:
            return
        if self.version is None:
            m = _VERSION_RE.search(line)
            if m:
                self.version = m.group(1).strip()
        if stripped.startswith("ERROR"):
            self.errors.append(stripped)
            m = _LOST_RE.search(stripped)
            if m:
                raise LostGrainsError(
                    f"LIGGGHTS stopped: grains lost (from {m[1]} to {m[2]})",
                    log_lines=list(self.recent), stage=self.stage, step=self.step)
            raise LiggghtsInputError(f"LIGGGHTS error: {stripped}", log_lines=list(self.recent),
                                     stage=self.stage, step=self.step)
        if stripped.startswith("WARNING"):
            self.warnings.append(stripped)
            m = _LOST_RE.search(stripped)  # `thermo_modify lost warn`
            if m and int(m[2]) < int(m[1]):
                raise LostGrainsError(
                    f"grains lost: {int(m[1]) - int(m[2])} of {m[1]} left the box",
                    log_lines=list(self.recent), stage=self.stage, step=self.step)
            if DOUBLE_INTEGRATION in stripped:
                raise DoubleIntegrationError(
                    "grains are integrated by more than one fix (LIGGGHTS warning 'One or more "
                    "atoms are time integrated more than once'): check the fix nve/sphere, fix "
                    "move and fix multisphere groups",
                    log_lines=list(self.recent), stage=self.stage, step=self.step)
            return
        if stripped.startswith("Loop time of"):
            self._in_block = False
            try:
                self.loop_times.append(float(stripped.split()[3]))
            except (IndexError, ValueError):
                pass
            return
        tokens = stripped.split()
        if _is_header(tokens):
            self.blocks.append(ThermoBlock(columns=tokens))
            self._in_block = True
            return
        if self._in_block and _ROW_RE.match(stripped):
            block = self.blocks[-1]
            if len(tokens) != len(block.columns):
                return
            row = [_to_float(t) for t in tokens]
            block.rows.append(row)
            self._check_row(block.columns, row)

    # -- checks ----------------------------------------------------------------------------
    def _check_row(self, columns: list[str], row: list[float]) -> None:
        values = dict(zip(columns, row, strict=True))
        self.last_values = values
        step = values.get("Step")
        if step is not None and math.isfinite(step):
            self.step = int(step)
        lim = self.limits
        for name in lim.ke_columns:
            v = values.get(name)
            if v is None:
                continue
            if not math.isfinite(v):
                raise BlowUpError(f"kinetic energy per grain {name} = {v} (NaN/inf): the run "
                                  "blew up (timestep too large or overlapping grains?)",
                                  log_lines=list(self.recent), stage=self.stage, step=self.step)
            if lim.ke_max is not None and v > lim.ke_max:
                raise BlowUpError(f"kinetic energy per grain {name} = {v:.4g} J exceeds the limit "
                                  f"{lim.ke_max:.4g} J: the run blew up (timestep too large?)",
                                  log_lines=list(self.recent), stage=self.stage, step=self.step)
        for name in lim.v_columns:
            v = values.get(name)
            if v is None:
                continue
            if not math.isfinite(v) or (lim.v_max is not None and abs(v) > lim.v_max):
                raise BlowUpError(f"grain speed {name} = {v:.4g} m/s exceeds the limit "
                                  f"{lim.v_max} m/s or is not finite: the run blew up",
                                  log_lines=list(self.recent), stage=self.stage, step=self.step)
        atoms = values.get(lim.atoms_column)
        if atoms is not None and math.isfinite(atoms):
            n = int(atoms)
            if self.atoms_max is not None and n < self.atoms_max:
                raise LostGrainsError(
                    f"grains lost: {self.atoms_max - n} of {self.atoms_max} left the box "
                    f"({n} remain)", log_lines=list(self.recent), stage=self.stage,
                    step=self.step)
            self.atoms = n
            self.atoms_max = n if self.atoms_max is None else max(self.atoms_max, n)


def parse_log(path_or_text: str | os.PathLike, *, limits: Limits | None = None) -> LogMonitor:
    """Parse a whole LIGGGHTS log (a path, or the text itself when it contains a newline).

    Returns the :class:`LogMonitor` (``blocks``, ``errors``, ``warnings``, ``version``,
    ``step``, ``atoms``); raises the DEMRunError the log shows, if any.
    """
    mon = LogMonitor(limits=limits)
    text = str(path_or_text)
    if "\n" not in text and Path(text).exists():
        text = Path(text).read_text(errors="replace")
    for line in text.split("\n"):
        mon.feed(line)
    return mon


