"""Run LIGGGHTS on rendered split-bottom cases, watch it, and never fail silently.

Two layers:

* :func:`run_input` runs one LIGGGHTS input file (``liggghts -in in.X -log log.X -screen
  screen.X`` with the run directory as working directory, under ``mpirun`` for ``np > 1``),
  tails the log as it grows (:class:`LogMonitor`), reports progress through a callback, checks
  new dump frames, and turns every failure into a :mod:`dem_cases.errors` exception.
* :func:`run_case` renders a :class:`dem_cases.case.Case` stage by stage into a run directory,
  reuses cached settled packings, resumes interrupted runs from the last complete restart, and
  records everything in ``run.json``.

Library code: nothing here prints; progress goes to the ``progress`` callback, messages to
``logging``.
"""

from __future__ import annotations

import collections
import logging
import math
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import render as _render
from .errors import (
    BlowUpError,
    DEMRunError,
    DoubleIntegrationError,
    LiggghtsCrash,
    LiggghtsInputError,
    LiggghtsNotFound,
    LostGrainsError,
    RestartError,
    RunDirError,
    WallLimitExceeded,
)
from .rundir import PackingCache, RunDir, default_run_dir, frame_steps, utc_now

__all__ = [
    "Limits",
    "LogMonitor",
    "Progress",
    "RestartInfo",
    "RunResult",
    "StageRun",
    "ThermoBlock",
    "check_dump_frame",
    "ensure_thermo_flush",
    "find_liggghts",
    "last_good_restart",
    "liggghts_command",
    "parse_log",
    "processor_grid",
    "processors_line",
    "run_case",
    "run_input",
    "set_processors",
    "verify_restart",
]

log = logging.getLogger(__name__)

INSTALL_HINT = (
    "install it with `sudo apt-get install liggghts` (Debian/Ubuntu package, LIGGGHTS-PUBLIC "
    "3.8.0) or run `make bootstrap` in the splitbottom checkout"
)
DOUBLE_INTEGRATION = "time integrated more than once"
_NUM = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|nan|inf|-?nan|-?inf)"
_ROW_RE = re.compile(rf"^\s*{_NUM}(?:\s+{_NUM})*\s*$", re.IGNORECASE)
_VERSION_RE = re.compile(r"LIGGGHTS \(Version ([^,)]+)")
_LOST_RE = re.compile(r"Lost atoms: original (\d+) current (\d+)")
FRAME_POLL_S = 1.0  # seconds between scans of dumps/ for new frames


# -------------------------------------------------------------------------------------------
# log parsing
# -------------------------------------------------------------------------------------------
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


def check_dump_frame(path: str | os.PathLike, *, v_max: float | None = None,
                     stage: str | None = None) -> int:
    """Check one text dump frame for NaN/inf positions or velocities and speeds > ``v_max``.

    Returns the number of grains in the frame.  Frames without ``x``/``vx`` columns are only
    counted.

    Raises
    ------
    BlowUpError
        On a non-finite coordinate or velocity, or a speed above ``v_max`` (m/s).
    """
    path = Path(path)
    with open(path) as fh:
        head = [fh.readline() for _ in range(9)]
    step = int(head[1]) if head[1].strip().isdigit() else None
    if not head[8].startswith("ITEM: ATOMS"):
        return 0
    cols = head[8].split()[2:]
    n = int(head[3]) if head[3].strip().isdigit() else 0
    if n == 0:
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


# -------------------------------------------------------------------------------------------
# processes
# -------------------------------------------------------------------------------------------
def find_liggghts(binary: str | None = None) -> str:
    """Absolute path of the LIGGGHTS binary (``$LIGGGHTS`` or ``liggghts`` on PATH).

    Raises
    ------
    LiggghtsNotFound
        With installation instructions.
    """
    name = binary or os.environ.get("LIGGGHTS") or "liggghts"
    path = shutil.which(name)
    if path is None:
        raise LiggghtsNotFound(f"LIGGGHTS binary {name!r} not found on PATH: {INSTALL_HINT}")
    return path


def processor_grid(np_: int, lengths: Sequence[float] | None = None) -> tuple[int, int, int]:
    """MPI processor grid ``(px, py, 1)`` for ``np_`` ranks: never split along z (gravity
    piles the grains at the bottom), and split x/y so that sub-domains are as close to square
    as the cell's horizontal extents ``lengths = (Lx, Ly[, Lz])`` allow.

    Without ``lengths`` returns ``(0, 0, 1)``, meaning ``processors * * 1`` (LIGGGHTS chooses).
    """
    if np_ < 1:
        raise ValueError(f"np must be >= 1, got {np_}")
    if lengths is None:
        return (0, 0, 1)
    lx, ly = float(lengths[0]), float(lengths[1])
    if not (lx > 0 and ly > 0):
        raise ValueError(f"cell lengths must be positive, got {lengths}")
    best = None
    for px in range(1, np_ + 1):
        if np_ % px:
            continue
        py = np_ // px
        # interface area per unit height between sub-domains; ties broken by squareness
        cut = (px - 1) * ly + (py - 1) * lx
        shape = abs(math.log((lx / px) / (ly / py)))
        key = (cut, shape)
        if best is None or key < best[0]:
            best = (key, (px, py, 1))
    return best[1]


def processors_line(grid: tuple[int, int, int]) -> str:
    return "processors " + " ".join("*" if g == 0 else str(g) for g in grid)


def set_processors(input_file: str | os.PathLike, grid: tuple[int, int, int]) -> None:
    """Put a ``processors`` line into a rendered input: replace an existing one, else insert it
    before the first box-defining command (``create_box``/``read_restart``/``read_data``)."""
    path = Path(input_file)
    lines = path.read_text().splitlines()
    new = processors_line(grid)
    for i, line in enumerate(lines):
        if line.split()[:1] == ["processors"]:
            lines[i] = new
            break
    else:
        for i, line in enumerate(lines):
            if line.split()[:1] and line.split()[0] in ("create_box", "read_restart",
                                                        "read_data", "region"):
                lines.insert(i, new)
                break
        else:
            lines.insert(0, new)
    path.write_text("\n".join(lines) + "\n")


def ensure_thermo_flush(input_file: str | os.PathLike) -> bool:
    """Append ``flush yes`` to every ``thermo_modify`` line (and add ``thermo_modify flush
    yes`` after a ``thermo_style`` not followed by one): LIGGGHTS block-buffers its log, and
    the runner reads progress and failures from the log as it grows.  Returns True if changed.
    """
    path = Path(input_file)
    lines = path.read_text().splitlines()
    out, changed = [], False
    for i, line in enumerate(lines):
        words = line.split("#")[0].split()
        if words[:1] == ["thermo_modify"] and "flush" not in words:
            line = line.rstrip() + " flush yes"
            changed = True
        out.append(line)
        if words[:1] == ["thermo_style"]:
            # a thermo_modify before the next run gets "flush yes" appended above
            later = []
            for ln in lines[i + 1:]:
                w = ln.split("#")[0].split()[:1]
                if w in (["run"], ["thermo_style"]):
                    break
                later.append(w)
            if ["thermo_modify"] not in later:
                out.append("thermo_modify flush yes")
                changed = True
    if changed:
        path.write_text("\n".join(out) + "\n")
    return changed


def liggghts_command(input_name: str, log_name: str, screen_name: str, *, np: int = 1,
                     binary: str | None = None, extra: Sequence[str] = ()) -> list[str]:
    """The command line: ``[mpirun [--allow-run-as-root] -np N] liggghts -in .. -log ..
    -screen ..`` (``--allow-run-as-root`` when running as root, ``--oversubscribe`` when N
    exceeds the cores)."""
    if np < 1:
        raise ValueError(f"np must be >= 1, got {np}")
    exe = find_liggghts(binary)
    cmd = [exe, "-in", input_name, "-log", log_name, "-screen", screen_name, *extra]
    if np == 1:
        return cmd
    mpirun = shutil.which(os.environ.get("MPIRUN", "mpirun"))
    if mpirun is None:
        raise LiggghtsNotFound(f"--np {np} needs mpirun, which is not on PATH: install Open MPI "
                               "(`sudo apt-get install openmpi-bin`, pulled in by `liggghts`)")
    pre = [mpirun]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        pre.append("--allow-run-as-root")
    if np > (os.cpu_count() or 1):
        pre.append("--oversubscribe")
    return [*pre, "-np", str(np), *cmd]


@dataclass
class Progress:
    """A progress report passed to the ``progress`` callback.

    ``step`` is the newest timestep seen (thermo or dump frame); ``first_step``/``last_step``
    bound the stage (``last_step`` None: open-ended, e.g. settling); ``values`` is the newest
    thermo row by column name.
    """

    stage: str
    step: int | None
    first_step: int
    last_step: int | None
    atoms: int | None
    elapsed_s: float
    values: dict[str, float] = field(default_factory=dict)
    done: bool = False


@dataclass
class StageRun:
    """Outcome of one successful :func:`run_input` call."""

    stage: str
    command: list[str]
    returncode: int
    wall_s: float
    step: int | None
    atoms: int | None
    version: str | None
    warnings: list[str]
    thermo: list[ThermoBlock]
    frames_checked: int
    log: Path
    screen: Path


def _kill(proc: subprocess.Popen, grace: float = 3.0) -> None:
    """Stop ``proc`` (SIGTERM, which mpirun forwards to its ranks; SIGKILL after ``grace`` s)."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Linux: deliver SIGKILL to LIGGGHTS when the runner dies, so a killed runner never
    leaves an orphan simulation writing into the run directory."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _signal_name(returncode: int) -> str | None:
    sig = -returncode if returncode < 0 else returncode - 128 if returncode > 128 else None
    if sig is None:
        return None
    try:
        return signal.Signals(sig).name
    except ValueError:
        return None


class _FrameWatcher:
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


def run_input(input_file: str | os.PathLike, *, cwd: str | os.PathLike | None = None,
              stage: str | None = None, log_name: str | None = None,
              screen_name: str | None = None, stdout_name: str | None = None, np: int = 1,
              first_step: int = 0, last_step: int | None = None,
              limits: Limits | None = None, atoms_expected: int | None = None,
              progress: Callable[[Progress], None] | None = None,
              deadline: float | None = None, dumps_dir: str | os.PathLike | None = "dumps",
              poll_interval: float = 0.25, binary: str | None = None,
              on_start: Callable[[subprocess.Popen], None] | None = None,
              frame_prefix: str = "") -> StageRun:
    """Run one LIGGGHTS input and watch it until it ends.

    Parameters
    ----------
    input_file : path-like
        The input; relative paths inside it resolve against ``cwd``.
    cwd : path-like, optional
        Working directory (the run directory); default: the input's directory.
    stage : str, optional
        Name used for the log files (``log.<stage>``...) and in errors; default: input stem.
    np : int
        MPI ranks; ``np > 1`` runs under ``mpirun``.
    first_step, last_step : int
        Timestep range of the run, for progress (``last_step`` None: unknown).
    limits : Limits, optional
        Blow-up/lost-grain thresholds.
    atoms_expected : int, optional
        Grain count at the start (e.g. from the restart): a lower count is a loss.
    progress : callable, optional
        Called with a :class:`Progress` at every poll that saw something new, and at the end.
    deadline : float, optional
        ``time.monotonic()`` value at which the run is stopped (:class:`WallLimitExceeded`).
    dumps_dir : path-like or None
        Directory (relative to ``cwd``) of ``<kind>.<step>.txt`` frames to check and to read
        progress from; None disables.
    poll_interval : float
        Seconds between polls of the log (the process's exit is noticed at once).
    on_start : callable, optional
        Called with the ``Popen`` object right after the process started (tests use it).
    frame_prefix : str
        Only frames whose kind starts with this are this run's (``"<stage>_"`` in cases).

    Returns
    -------
    StageRun

    Raises
    ------
    DEMRunError
        The subclass that names the failure; the process is stopped first.
    """
    input_file = Path(input_file)
    cwd = Path(cwd) if cwd is not None else input_file.parent
    stage = stage or input_file.stem.removeprefix("in.")
    log_name = log_name or f"log.{stage}"
    screen_name = screen_name or f"screen.{stage}"
    stdout_name = stdout_name or f"stdout.{stage}"
    limits = limits or Limits()
    in_arg = os.path.relpath(input_file.resolve(), cwd.resolve())
    cmd = liggghts_command(in_arg, log_name, screen_name, np=np, binary=binary)
    for name in (log_name, screen_name):
        (cwd / name).unlink(missing_ok=True)
    mon = LogMonitor(cwd / log_name, limits=limits, stage=stage, atoms_expected=atoms_expected)
    frames = (_FrameWatcher(cwd / dumps_dir, limits, stage, since=first_step,
                            prefix=frame_prefix)
              if dumps_dir is not None else None)
    t0 = time.monotonic()
    log.info("stage %s: %s (cwd %s)", stage, " ".join(cmd), cwd)
    with open(cwd / stdout_name, "wb") as out:
        try:
            # same process group as the runner: Ctrl-C reaches LIGGGHTS too
            proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)
        except OSError as exc:
            raise LiggghtsNotFound(f"could not start {cmd[0]}: {exc}; {INSTALL_HINT}",
                                   stage=stage) from exc
        if on_start is not None:
            on_start(proc)
        last_report = None
        last_frames = t0
        # a thread blocks in waitpid and sets `ended`: the loop sleeps on the event, so the
        # runner wakes once per poll_interval (Popen.wait(timeout) would poll every 50 ms,
        # stealing the core from LIGGGHTS on a busy machine) and still notices the exit at once
        ended = threading.Event()
        threading.Thread(target=lambda: (proc.wait(), ended.set()), daemon=True,
                         name=f"wait-{stage}").start()
        try:
            while True:
                exited = ended.wait(poll_interval)
                mon.poll(final=exited)
                now = time.monotonic()
                if frames is not None and (exited or now - last_frames >= FRAME_POLL_S):
                    # listing dumps/ costs more than reading the log: once a second
                    frames.poll(final=exited)
                    last_frames = now
                if progress is not None:
                    step = mon.step
                    if frames is not None and frames.newest_step is not None:
                        step = max(step or 0, frames.newest_step)
                    report = (step, mon.atoms)
                    if report != last_report or exited:
                        last_report = report
                        progress(Progress(stage, step, first_step, last_step, mon.atoms,
                                          time.monotonic() - t0, dict(mon.last_values)))
                if exited:
                    break
                if deadline is not None and time.monotonic() > deadline:
                    raise WallLimitExceeded(
                        f"wall-clock limit reached after {time.monotonic() - t0:.1f} s in this "
                        "stage; run again to resume (shear/reverse continue from their last "
                        "restart, settling starts over)",
                        log_lines=list(mon.recent), stage=stage, step=mon.step)
        except BaseException:
            _kill(proc)
            raise
    wall = time.monotonic() - t0
    rc = proc.returncode
    # ERROR lines may reach only the screen stream (error->one on a rank): look there too
    screen_errors = _error_lines(cwd / screen_name)
    if screen_errors:
        raise LiggghtsInputError(f"LIGGGHTS error: {screen_errors[0]}",
                                 log_lines=list(mon.recent)[-10:] + screen_errors[:5],
                                 stage=stage, step=mon.step)
    if rc != 0:
        tail = list(mon.recent) + _tail(cwd / stdout_name, 10)
        sig = _signal_name(rc)
        what = f"killed by signal {sig}" if sig else f"exited with code {rc}"
        raise LiggghtsCrash(f"LIGGGHTS {what} without an ERROR line", returncode=rc,
                            signal_name=sig, log_lines=tail, stage=stage, step=mon.step)
    if progress is not None:
        progress(Progress(stage, mon.step, first_step, last_step, mon.atoms, wall,
                          dict(mon.last_values), done=True))
    return StageRun(stage=stage, command=cmd, returncode=rc, wall_s=wall, step=mon.step,
                    atoms=mon.atoms, version=mon.version, warnings=mon.warnings,
                    thermo=mon.blocks, frames_checked=len(frames.checked) if frames else 0,
                    log=cwd / log_name, screen=cwd / screen_name)


def _error_lines(path: Path) -> list[str]:
    """Lines of ``path`` that start with ``ERROR`` (a plain scan, no thermo parsing)."""
    try:
        with open(path, errors="replace") as fh:
            return [ln.strip() for ln in fh if ln.startswith("ERROR")]
    except OSError:
        return []


def _tail(path: Path, n: int) -> list[str]:
    try:
        return path.read_text(errors="replace").splitlines()[-n:]
    except OSError:
        return []


_RESTART_ATOMS_RE = re.compile(r"^\s*(\d+) atoms\s*$", re.MULTILINE)
_RESTART_STEP_RE = re.compile(r"^RESTART_STEP (\d+)\s*$", re.MULTILINE)


@dataclass
class RestartInfo:
    """What a readable restart file holds."""

    path: Path
    step: int
    atoms: int


def verify_restart(path: str | os.PathLike, *, binary: str | None = None,
                   timeout: float = 60.0) -> RestartInfo:
    """Check that LIGGGHTS can read a restart file completely (a file truncated by a killed
    run fails with "Did not assign all atoms correctly"), and return its step and grain count.

    Runs ``read_restart`` in a scratch directory (a fraction of a second) with the screen on
    a line-buffered stdout (``stdbuf -oL``): for multisphere restarts LIGGGHTS complains at exit
    that the body data was not claimed and segfaults while shutting down, after the file was
    read; only what it printed up to then counts.

    Raises
    ------
    RestartError
        When the file is missing or LIGGGHTS cannot read it.
    """
    import tempfile

    path = Path(path).resolve()
    if not path.is_file() or path.stat().st_size == 0:
        raise RestartError(f"restart file {path} is missing or empty")
    exe = find_liggghts(binary)
    stdbuf = shutil.which("stdbuf")
    with tempfile.TemporaryDirectory(prefix="sb-restart-") as tmp:
        (Path(tmp) / "in.check").write_text(
            f"read_restart {path}\nvariable sbstep equal step\n"
            'print "RESTART_STEP ${sbstep}"\n')
        cmd = [exe, "-in", "in.check", "-log", "log.check"]
        if stdbuf:
            cmd = [stdbuf, "-oL", *cmd]  # screen = stdout, line-buffered
        else:
            cmd += ["-screen", "screen.check"]
        try:
            proc = subprocess.run(cmd, cwd=tmp, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                                  timeout=timeout, check=False, start_new_session=True)
        except subprocess.TimeoutExpired as exc:
            raise RestartError(f"reading restart {path} timed out") from exc
        text = proc.stdout.decode(errors="replace")
        for name in ("screen.check", "log.check"):
            f = Path(tmp) / name
            if f.exists():
                text += "\n" + f.read_text(errors="replace")
    m_step = _RESTART_STEP_RE.search(text)
    m_atoms = _RESTART_ATOMS_RE.search(text)
    before = text[: m_step.start()] if m_step else text
    if "ERROR" in before or not m_step or not m_atoms:
        lines = [ln for ln in text.splitlines() if ln.strip()][-8:]
        raise RestartError(f"restart file {path.name} is incomplete or unreadable",
                           log_lines=lines)
    return RestartInfo(path=path, step=int(m_step[1]), atoms=int(m_atoms[1]))


def last_good_restart(candidates: Iterable[tuple[int, Path]], *, binary: str | None = None,
                      atoms: int | None = None) -> tuple[RestartInfo | None, list[str]]:
    """Newest readable restart among ``(step, path)`` candidates (tried newest first).

    Returns the :class:`RestartInfo` (None if none is usable) and the reasons the newer ones
    were rejected.  A file whose stored step differs from its name, or whose grain count
    differs from ``atoms``, is rejected too.
    """
    rejected = []
    for step, p in sorted(candidates, reverse=True):
        try:
            info = verify_restart(p, binary=binary)
        except RestartError as exc:
            rejected.append(f"{p.name}: {exc.message}")
            continue
        if info.step != step:
            rejected.append(f"{p.name}: holds step {info.step}")
            continue
        if atoms is not None and info.atoms != atoms:
            rejected.append(f"{p.name}: {info.atoms} grains, expected {atoms}")
            continue
        return info, rejected
    return None, rejected


# -------------------------------------------------------------------------------------------
# whole cases
# -------------------------------------------------------------------------------------------
#: thermo columns of the rendered inputs (dem_cases.render): grains, KE per grain, max speed
# (LIGGGHTS prints v_name columns as "name" in the thermo header; both spellings are checked)
CASE_KE_COLUMNS = ("kegrain", "v_kegrain")
CASE_V_COLUMNS = ("vmax", "v_vmax")
#: blow-up limit: speeds beyond this multiple of the case's characteristic velocity
V_LIMIT_FACTOR = 10.0
V_LIMIT_FLOOR = 1.0  # m/s
LOCK_FILE = ".lock"


@dataclass
class RunResult:
    """Outcome of :func:`run_case`.

    Attributes
    ----------
    run_dir : Path
        The run directory.
    status : str
        ``"completed"`` (the only status a returned result has; failures raise).
    state : dict
        The final ``run.json`` content.
    wall_s : float
        Wall time of this call (s).
    resumed : bool
        Whether this call resumed an interrupted run.
    packing_cache_hit : bool
        Whether the settled packing came from the cache.
    frames : dict
        ``{kind: number of frames}``.
    """

    run_dir: Path
    status: str
    state: dict
    wall_s: float
    resumed: bool
    packing_cache_hit: bool
    frames: dict[str, int]

    def summary_lines(self) -> list[str]:
        """Human-readable summary (the CLI prints it)."""
        st = self.state
        lines = [f"run directory  {self.run_dir}",
                 f"status         {self.status}" + ("  (resumed)" if self.resumed else "")]
        for name, s in st.get("stages", {}).items():
            extra = ""
            if s.get("status") == "cached":
                extra = "  (settled packing from the cache)"
            elif s.get("resumed_from") is not None:
                extra = f"  (resumed from step {s['resumed_from']})"
            steps = s.get("last_step")
            lines.append(f"  {name:<8} {s.get('status', '?'):<10} {s.get('wall_s', 0.0):8.1f} s"
                         + (f"  to step {steps}" if steps is not None else "") + extra)
        for kind, n in self.frames.items():
            lines.append(f"  frames {kind}: {n}  ({st.get('dumps', {}).get(kind, '')})")
        lines.append(f"grains         {st.get('n_grains')}   timestep {st.get('timestep_s')} s   "
                     f"inertial number {st.get('inertial_number', float('nan')):.3g}")
        lines.append(f"wall time      {self.wall_s:.1f} s (this call)")
        return lines


def _case_limits(case) -> Limits:
    """Blow-up limits of a case: speeds above ``V_LIMIT_FACTOR`` times the characteristic
    velocity (free fall from the insertion top, or the drive), at least ``V_LIMIT_FLOOR``."""
    v_max = max(V_LIMIT_FACTOR * float(case.characteristic_velocity), V_LIMIT_FLOOR)
    return Limits(ke_max=0.5 * float(case.grain_mass) * v_max**2, v_max=v_max,
                  ke_columns=CASE_KE_COLUMNS, v_columns=CASE_V_COLUMNS)


def _cell_lengths(case) -> tuple[float, float]:
    g = case.geometry
    if case.kind == "straight":
        return float(g["length"]), float(g["width"])
    r = float(g["outer_radius"])
    return 2 * r, 2 * r


def _geometry_record(case) -> dict:
    g, p = case.geometry, case.protocol
    rec = {"kind": case.kind, "d_m": case.d, "fill_height_m": g["fill_height"],
           "drive_speed_m_s": case.drive_speed, "z_bottom_m": case.base_height}
    if case.kind == "straight":
        rec.update(length_m=g["length"], width_m=g["width"], speed_m_s=p["speed"],
                   split="y = 0, the y > 0 half-bottom moves along +x")
    else:
        rec.update(outer_radius_m=g["outer_radius"], split_radius_m=g["split_radius"],
                   angular_velocity_rad_s=p["angular_velocity"], axis_m=[0.0, 0.0],
                   split="the bottom disk r < split_radius rotates about z at the origin")
    rec["cell_size_m"] = list(_cell_lengths(case)) + [float(g["fill_height"])]
    return rec


def _seeds(case) -> dict:
    """The case seed and the LIGGGHTS seeds (primes) the rendered inputs derive from it."""
    liggghts_seed = _render.liggghts_seed
    out = {"seed": case.seed, "insert": liggghts_seed(case.seed, "insert"),
           "distribution": liggghts_seed(case.seed, "distribution")}
    n_templates = len(case.templates) if case.is_multisphere else len(case.size_classes)
    out["templates"] = [liggghts_seed(case.seed, f"template{i}") for i in range(n_templates)]
    return out


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _acquire_lock(run_dir: Path) -> Path:
    lock = run_dir / LOCK_FILE
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        try:
            pid = int(lock.read_text().strip() or 0)
        except (OSError, ValueError):
            pid = 0
        if pid and pid != os.getpid() and _pid_alive(pid):
            raise RunDirError(f"{run_dir} is being run by process {pid}") from None
        lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    with os.fdopen(fd, "w") as fh:
        fh.write(str(os.getpid()))
    return lock


def run_case(case, run_dir: str | os.PathLike | None = None, *, np: int = 1,
             progress: Callable[[Progress], None] | None = None,
             wall_limit: float | None = None, resume: bool = True,
             cache_dir: str | os.PathLike | None = None, use_cache: bool = True,
             runs_root: str | os.PathLike = "runs", binary: str | None = None,
             poll_interval: float = 0.25,
             on_start: Callable[[subprocess.Popen], None] | None = None) -> RunResult:
    """Render and run every stage of a case, resuming where an earlier run stopped.

    Parameters
    ----------
    case : dem_cases.case.Case
        The validated case.
    run_dir : path-like, optional
        Run directory; default ``<runs_root>/<case.name>-<case.hash()>``.
    np : int
        MPI ranks (``>= 1``); ``np > 1`` runs ``mpirun -np N`` with a ``processors px py 1``
        line chosen from the cell's horizontal extents (:func:`processor_grid`).
    progress : callable, optional
        Receives :class:`Progress` reports (the CLI draws a tqdm bar from them).
    wall_limit : float, optional
        Wall-clock budget of this call in seconds; when it runs out LIGGGHTS is stopped,
        run.json says ``"interrupted"`` and :class:`WallLimitExceeded` is raised.  Calling
        again resumes.
    resume : bool
        True: continue an interrupted run from its last complete restart (or return at once
        if it is complete).  False: delete the outputs and start afresh.
    cache_dir : path-like, optional
        Packing cache; default ``$SPLITBOTTOM_CACHE`` or ``<run_dir parent>/.cache``.
    use_cache : bool
        Reuse / store the settled packing by ``case.packing_hash()``.
    binary : str, optional
        LIGGGHTS executable (default ``$LIGGGHTS`` or ``liggghts``).
    on_start : callable, optional
        Called with each LIGGGHTS ``Popen`` (tests use it to kill a run).

    Returns
    -------
    RunResult

    Raises
    ------
    ValueError
        Bad ``np``/``wall_limit`` (before anything runs).
    DEMRunError
        A subclass naming the failure; run.json records status and reason.
    """
    if not isinstance(np, int) or np < 1:
        raise ValueError(f"np: expected an integer >= 1, got {np!r}")
    if wall_limit is not None and not wall_limit > 0:
        raise ValueError(f"wall_limit: expected a positive number of seconds, got {wall_limit!r}")
    case.summary()  # derived quantities (timestep limit, ...): a CaseError before any file
    exe = find_liggghts(binary)
    if np > 1:
        liggghts_command("x", "x", "x", np=np, binary=exe)  # fails early without mpirun
    t0 = time.monotonic()
    deadline = t0 + wall_limit if wall_limit is not None else None
    rd = RunDir(run_dir if run_dir is not None else default_run_dir(case, runs_root))
    rd.path.mkdir(parents=True, exist_ok=True)
    lock = _acquire_lock(rd.path)
    try:
        return _run_case_locked(case, rd, np=np, progress=progress, deadline=deadline,
                                resume=resume, cache_dir=cache_dir, use_cache=use_cache,
                                exe=exe, poll_interval=poll_interval, on_start=on_start, t0=t0)
    finally:
        lock.unlink(missing_ok=True)


def _run_case_locked(case, rd: RunDir, *, np, progress, deadline, resume, cache_dir,
                     use_cache, exe, poll_interval, on_start, t0) -> RunResult:
    old = rd.load() if rd.exists() else {}
    if old and old.get("case", {}).get("hash") != case.hash():
        raise RunDirError(f"{rd.path} holds case {old.get('case', {}).get('name')!r} "
                          f"(hash {old.get('case', {}).get('hash')}), not {case.name!r} "
                          f"(hash {case.hash()}): choose another -o directory")
    if old and resume and old.get("status") == "completed":
        return RunResult(rd.path, "completed", old, time.monotonic() - t0, resumed=False,
                         packing_cache_hit=bool(old.get("packing_cache", {}).get("hit")),
                         frames={k: len(v) for k, v in rd.frames().items()})
    if old and not resume:
        rd.clean_outputs()
        old = {}
    rd.create()
    resumed = bool(old)
    case.to_toml(rd.case_toml)
    specs = _render.stages(case)
    summary = case.summary()
    grid = processor_grid(np, _cell_lengths(case)) if np > 1 else (1, 1, 1)
    cache_root = Path(cache_dir or os.environ.get("SPLITBOTTOM_CACHE")
                      or rd.path.parent / ".cache")
    cache = PackingCache(cache_root)
    limits = _case_limits(case)

    # stage step ranges (global steps; settle counts its own, bounded by settle_max_steps)
    plan: list[dict] = []
    for spec in specs:
        if spec.steps is None:
            plan.append({"name": spec.name, "steps": None, "first_step": 0,
                         "last_step": int(case.settle_max_steps)})
        else:
            plan.append({"name": spec.name, "steps": int(spec.steps),
                         "first_step": int(spec.first_step),
                         "last_step": int(spec.first_step) + int(spec.steps)})

    old_stages = old.get("stages", {})
    state = {
        "status": "running",
        "reason": None,
        "error": None,
        "created": old.get("created", utc_now()),
        "case": {"name": case.name, "hash": case.hash(), "packing_hash": case.packing_hash(),
                 "file": "case.toml"},
        "liggghts": {"binary": exe, "version": old.get("liggghts", {}).get("version"),
                     "np": np, "mpirun": np > 1,
                     "processors": processors_line(grid).removeprefix("processors ")
                     if np > 1 else None},
        "seeds": _seeds(case),
        "timestep_s": case.timestep,
        "inertial_number": case.inertial_number,
        "n_grains": case.n_grains,
        "geometry": _geometry_record(case),
        "dump_every": summary.get("dump_every"),
        "restart_every": case.output.restart_every,
        "dumps": {},
        "frames": {},
        "limits": {"v_max_m_s": limits.v_max, "ke_max_J": limits.ke_max},
        "packing_cache": {"dir": str(cache_root), "hash": case.packing_hash(), "hit": False,
                          "stored": False},
        "stages": {},
        "resumes": old.get("resumes", 0) + (1 if resumed else 0),
        "case_summary": summary,
        "wall_s": old.get("wall_s", 0.0),
    }
    for p in plan:
        prev = old_stages.get(p["name"], {})
        state["stages"][p["name"]] = {
            "status": prev.get("status", "pending"), "steps": p["steps"],
            "first_step": p["first_step"], "last_step": p["last_step"],
            "wall_s": prev.get("wall_s", 0.0), "attempts": prev.get("attempts", []),
            "input": f"in.{p['name']}.liggghts", "resumed_from": None,
        }
    if "packing_cache" in old:
        state["packing_cache"].update({k: old["packing_cache"][k] for k in ("hit", "stored",
                                       "source") if k in old["packing_cache"]})
    rd.save(state)

    cache_hit = False
    atoms = None
    current = None
    prev_end: str | None = None
    try:
        for p in plan:
            name = p["name"]
            current = name
            st = state["stages"][name]
            if p["steps"] is None:
                # ---------------- settle: cached, already done, or from scratch
                settled = rd.settled_restart
                if st["status"] in ("completed", "cached") and settled.is_file():
                    info = verify_restart(settled, binary=exe)
                    atoms = info.atoms
                    st.update(atoms=atoms, last_step=info.step)
                    prev_end = "restart/settled.restart"
                    cache_hit = st["status"] == "cached"
                    continue
                hit = cache.get(case.packing_hash()) if use_cache else None
                if hit is not None:
                    try:
                        info = verify_restart(hit, binary=exe)
                    except RestartError:
                        hit = None
                if hit is not None:
                    cache.copy_to(case.packing_hash(), settled)
                    atoms = info.atoms
                    cache_hit = True
                    st.update(status="cached", atoms=atoms, last_step=info.step)
                    state["packing_cache"].update(hit=True, source=str(hit),
                                                  meta=cache.meta(case.packing_hash()))
                    rd.save(state)
                    prev_end = "restart/settled.restart"
                    continue
                settled.unlink(missing_ok=True)
                # an interrupted settle continues from its newest readable periodic restart
                read_restart, start = None, 0
                if st["attempts"] and resume:
                    began = min(a.get("started_epoch", 0.0) for a in st["attempts"])
                    cands = [(s, f) for s, f in rd.periodic_restarts("settle")
                             if 0 < s < case.settle_max_steps
                             and f.stat().st_mtime >= began - 1.0]
                    info, rejected = last_good_restart(cands, binary=exe)
                    st["rejected_restarts"] = rejected
                    if info is not None:
                        read_restart, start = f"restart/{info.path.name}", info.step
                        st["resumed_from"] = start
                if read_restart is None:
                    rd.remove_frames(after=-1, prefix=f"{name}_")
                    rd.remove_restarts(after=-1, prefix="settle")
                else:
                    rd.remove_restarts(after=start, prefix="settle")
                res = _attempt(case, rd, state, p, read_restart=read_restart, start_step=start,
                               steps=None, np=np, grid=grid, limits=limits, exe=exe,
                               progress=progress, deadline=deadline,
                               poll_interval=poll_interval, on_start=on_start,
                               atoms_expected=None)
                if not settled.is_file():
                    raise DEMRunError("settle stage ended without writing restart/"
                                      "settled.restart", log_lines=_tail(res.log, 15),
                                      stage=name, step=res.step)
                # its periodic restarts are only for a resume of the stage
                rd.remove_restarts(after=-1, prefix="settle")
                # LIGGGHTS wrote it and exited cleanly: complete (no extra read_restart pass,
                # which would cost ~0.3 s per run); grain count from the last thermo line
                atoms = res.atoms
                st.update(status="completed", atoms=atoms, last_step=res.step)
                if use_cache:
                    cache.put(case.packing_hash(), settled,
                              {"case": case.name, "case_hash": case.hash(),
                               "run_dir": str(rd.path.resolve()), "atoms": atoms,
                               "step": res.step, "liggghts": state["liggghts"]["version"]},
                              extra_files=[res.log])
                    state["packing_cache"].update(stored=True)
                rd.save(state)
                prev_end = "restart/settled.restart"
                continue

            # -------------------- shear / reverse
            end = rd.end_restart(name)
            first, last = p["first_step"], p["last_step"]
            if st["status"] == "completed" and end.is_file():
                atoms = verify_restart(end, binary=exe).atoms
                prev_end = f"restart/{name}.end.restart"
                continue
            read_restart, start = prev_end, first
            if st["attempts"] and resume:
                began = min(a.get("started_epoch", 0.0) for a in st["attempts"])
                cands = [(s, f) for s, f in rd.periodic_restarts()
                         if first < s <= last and f.stat().st_mtime >= began - 1.0]
                info, rejected = last_good_restart(cands, binary=exe, atoms=atoms)
                st["rejected_restarts"] = rejected
                if info is not None:
                    read_restart = f"restart/{info.path.name}"
                    start = info.step
                    st["resumed_from"] = start
            if read_restart is None:
                raise RestartError(f"stage {name} has no restart to start from")
            # frames after the restart step are written again by the resumed run
            removed = rd.remove_frames(after=start, prefix=f"{name}_")
            rd.remove_restarts(after=start, before=last + 1)
            end.unlink(missing_ok=True)
            if removed:
                log.info("stage %s: removed %d frames after step %d", name, len(removed),
                         start)
            res = _attempt(case, rd, state, p, read_restart=read_restart, start_step=start,
                           steps=last - start, np=np, grid=grid, limits=limits, exe=exe,
                           progress=progress, deadline=deadline, poll_interval=poll_interval,
                           on_start=on_start, atoms_expected=atoms)
            if not end.is_file():
                raise DEMRunError(f"stage {name} ended without writing restart/{end.name}",
                                  log_lines=_tail(res.log, 15), stage=name, step=res.step)
            if res.step is not None and res.step != last:
                raise DEMRunError(f"stage {name} ended at step {res.step}, expected {last}",
                                  log_lines=_tail(res.log, 15), stage=name, step=res.step)
            st.update(status="completed", atoms=res.atoms)
            atoms = res.atoms if res.atoms is not None else atoms
            prev_end = f"restart/{name}.end.restart"
            rd.save(state)
        current = None
    except BaseException as exc:
        err = exc if isinstance(exc, DEMRunError) else None
        status = err.status if err is not None else (
            "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed")
        state.update(status=status,
                     reason=err.reason if err is not None else type(exc).__name__,
                     error=err.to_dict() if err is not None else
                     {"type": type(exc).__name__, "message": str(exc)})
        if current is not None:
            state["stages"][current]["status"] = status
        _finish_state(rd, state, t0)
        raise
    state.update(status="completed", reason=None, error=None)
    _finish_state(rd, state, t0)
    return RunResult(rd.path, "completed", state, time.monotonic() - t0, resumed=resumed,
                     packing_cache_hit=cache_hit,
                     frames={k: v["count"] for k, v in state["frames"].items()})


def _finish_state(rd, state: dict, t0: float) -> None:
    frames = rd.frames()
    state["frames"] = {k: {"count": len(v), "first_step": v[0], "last_step": v[-1]}
                       for k, v in frames.items() if v}
    state["dumps"] = {k: f"dumps/{k}.*.txt" for k in frames}
    state["wall_s"] = state.get("wall_s", 0.0) + (time.monotonic() - t0)
    rd.save(state)


def _attempt(case, rd: RunDir, state, p, *, read_restart, start_step, steps, np, grid, limits,
             exe, progress, deadline, poll_interval, on_start, atoms_expected) -> StageRun:
    """Render and run one attempt of a stage; record it in ``state`` (saved to run.json)."""
    name = p["name"]
    st = state["stages"][name]
    suffix = "" if read_restart is None or start_step == p["first_step"] else f".r{start_step}"
    log_name, screen_name, stdout_name = (f"{x}.{name}{suffix}" for x in ("log", "screen",
                                                                           "stdout"))
    input_path = _render.render_stage(case, name, rd.path, read_restart=read_restart,
                              start_step=start_step, steps=steps)
    ensure_thermo_flush(input_path)
    if np > 1:
        set_processors(input_path, grid)
    attempt = {"started": utc_now(), "started_epoch": time.time(), "start_step": start_step,
               "read_restart": read_restart, "log": log_name, "screen": screen_name,
               "stdout": stdout_name, "status": "running"}
    st["attempts"].append(attempt)
    st["status"] = "running"
    rd.save(state)
    try:
        res = run_input(input_path, cwd=rd.path, stage=name, log_name=log_name,
                        screen_name=screen_name, stdout_name=stdout_name, np=np,
                        first_step=start_step,
                        last_step=p["last_step"], limits=limits, atoms_expected=atoms_expected,
                        progress=progress, deadline=deadline, poll_interval=poll_interval,
                        binary=exe, on_start=on_start, frame_prefix=f"{name}_")
    except BaseException as exc:
        attempt.update(status=getattr(exc, "status", "failed"), ended=utc_now(),
                       wall_s=time.time() - attempt["started_epoch"])
        st["wall_s"] = st.get("wall_s", 0.0) + attempt["wall_s"]
        raise
    attempt.update(status="completed", ended=utc_now(), wall_s=res.wall_s, end_step=res.step,
                   command=res.command, warnings=res.warnings[-20:],
                   frames_checked=res.frames_checked)
    st["wall_s"] = st.get("wall_s", 0.0) + res.wall_s
    if res.version:
        state["liggghts"]["version"] = res.version
    return res
