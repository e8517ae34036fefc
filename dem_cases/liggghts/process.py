"""Running LIGGGHTS: finding the binary, the command line and MPI processor grid, and one
watched run of an input file (:func:`run_input`)."""

from __future__ import annotations

import contextlib
import ctypes
import logging
import math
import os
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from splitbase.environment import available_cores

from ..errors import (
    DumpWriteError,
    LiggghtsCrash,
    LiggghtsInputError,
    LiggghtsNotFound,
    WallLimitExceeded,
)
from .checks import FrameWatcher
from .log import Limits, LogMonitor, ThermoBlock

__all__ = [
    "FRAME_POLL_S",
    "INSTALL_HINT",
    "Progress",
    "StageRun",
    "ensure_thermo_flush",
    "find_liggghts",
    "liggghts_command",
    "processor_grid",
    "processors_line",
    "run_input",
    "set_processors",
]

log = logging.getLogger("dem_cases.runner")

INSTALL_HINT = (
    "install it with `sudo apt-get install liggghts` (Debian/Ubuntu package, LIGGGHTS-PUBLIC "
    "3.8.0) or run `make bootstrap` in the splitbottom checkout"
)
FRAME_POLL_S = 1.0  # seconds between scans of dumps/ for new frames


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
    -screen ..`` (``--allow-run-as-root`` when running as root).

    Raises
    ------
    ValueError
        ``np`` below 1 or above the cores this process may use
        (:func:`splitbase.environment.available_cores`): an oversubscribed MPI run is slower
        than a smaller one and fails in ways that name neither np nor the cores.
    """
    if np < 1:
        raise ValueError(f"np must be >= 1, got {np}")
    if np > available_cores():
        raise ValueError(f"np = {np} MPI ranks, but this machine gives this process "
                         f"{available_cores()} cores: expected np <= {available_cores()}")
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
    #: CPU time (user + system) of the LIGGGHTS process and its ranks, from wait4 (None when
    #: unknown)
    cpu_s: float | None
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


def _cpu_of(proc: subprocess.Popen, timeout: float = 5.0) -> float | None:
    """``proc.cpu_s`` once :func:`_reap` has set it (it may still be running after a kill)."""
    end = time.monotonic() + timeout
    while not hasattr(proc, "cpu_s") and time.monotonic() < end:
        time.sleep(0.01)
    return getattr(proc, "cpu_s", None)


def _reap(proc: subprocess.Popen) -> None:
    """Wait for ``proc`` with ``os.wait4``, which gives this child's own resource usage (its
    ranks' too: mpirun reaps them), and set ``proc.returncode`` and ``proc.cpu_s`` (user +
    system seconds; None when unknown).

    ``getrusage(RUSAGE_CHILDREN)`` deltas would mix the stages that an ensemble runs at once
    on a thread pool; ``wait4`` is per child.  Popen's own lock keeps its ``poll`` from
    reaping the child first.
    """
    cpu = None
    try:
        with getattr(proc, "_waitpid_lock", contextlib.nullcontext()):
            if proc.returncode is None:
                try:
                    _, status, usage = os.wait4(proc.pid, 0)
                except ChildProcessError:  # reaped elsewhere: the exit code is Popen's
                    pass
                else:
                    cpu = usage.ru_utime + usage.ru_stime
                    proc.returncode = os.waitstatus_to_exitcode(status)
        proc.wait()
    finally:
        proc.cpu_s = cpu


# util-linux's setpriv sets the parent-death signal and execs LIGGGHTS (the pid stays the same):
# with it Popen needs no preexec_fn and starts the child by vfork, so no fork handlers run in
# the child (numba's TBB layer prints "Attempted to fork from a non-main thread" on every fork
# from a dask worker's task thread) and no Python code runs between fork and exec
_SETPRIV = ["setpriv", "--pdeathsig", "KILL"] if shutil.which("setpriv") else []


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Linux: deliver SIGKILL to LIGGGHTS when the runner dies, so a killed runner never
    leaves an orphan simulation writing into the run directory."""
    try:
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
    names = _Names(log_name or f"log.{stage}", screen_name or f"screen.{stage}",
                   stdout_name or f"stdout.{stage}")
    limits = limits or Limits()
    in_arg = os.path.relpath(input_file.resolve(), cwd.resolve())
    cmd = liggghts_command(in_arg, names.log, names.screen, np=np, binary=binary)
    mon, frames = _watchers(cwd, names, limits, stage, atoms_expected, dumps_dir, first_step,
                            frame_prefix)
    t0 = time.monotonic()
    log.info("stage %s: %s (cwd %s)", stage, " ".join(cmd), cwd)
    with open(cwd / names.stdout, "wb") as out:
        proc = _start(cmd, cwd, out, stage, on_start)
        with _stopped_on_error(proc, mon, cwd, names, stage):
            _watch(proc, mon, frames, stage=stage, t0=t0, span=(first_step, last_step),
                   progress=progress, deadline=deadline, poll_interval=poll_interval)
    wall = time.monotonic() - t0
    _check_exit(proc.returncode, mon, cwd, names, stage)
    if progress is not None:
        progress(Progress(stage, mon.step, first_step, last_step, mon.atoms, wall,
                          dict(mon.last_values), done=True))
    return StageRun(stage=stage, command=cmd, returncode=proc.returncode, wall_s=wall,
                    cpu_s=_cpu_of(proc), step=mon.step, atoms=mon.atoms, version=mon.version,
                    warnings=mon.warnings, thermo=mon.blocks,
                    frames_checked=len(frames.checked) if frames else 0,
                    log=cwd / names.log, screen=cwd / names.screen)


@contextlib.contextmanager
def _stopped_on_error(proc: subprocess.Popen, mon: LogMonitor, cwd: Path, names: _Names,
                      stage: str) -> Iterator[None]:
    """Stop ``proc`` when the watch raises; the error carries the attempt's CPU time
    (``cpu_s``, recorded in run.json).  A short dump frame of a process that had already
    exited by itself is reported as its crash when it crashed (a crash leaves its last frame
    short too)."""
    try:
        yield
    except DumpWriteError as exc:
        exited = proc.poll() is not None
        _kill(proc)
        exc.cpu_s = _cpu_of(proc)
        if exited:
            _check_exit(proc.returncode, mon, cwd, names, stage)
        raise
    except BaseException as exc:
        _kill(proc)
        exc.cpu_s = _cpu_of(proc)
        raise


def _watchers(cwd: Path, names: _Names, limits: Limits, stage: str,
              atoms_expected: int | None, dumps_dir, first_step: int,
              frame_prefix: str) -> tuple[LogMonitor, FrameWatcher | None]:
    """Remove the log/screen of an earlier attempt; the log monitor and the frame watcher."""
    for name in (names.log, names.screen):
        (cwd / name).unlink(missing_ok=True)
    mon = LogMonitor(cwd / names.log, limits=limits, stage=stage, atoms_expected=atoms_expected)
    frames = (FrameWatcher(cwd / dumps_dir, limits, stage, since=first_step,
                           prefix=frame_prefix)
              if dumps_dir is not None else None)
    return mon, frames


def _start(cmd: list[str], cwd: Path, out, stage: str,
           on_start: Callable[[subprocess.Popen], None] | None) -> subprocess.Popen:
    """Start LIGGGHTS with stdout/stderr to ``out``, dying with the runner."""
    try:
        # same process group as the runner: Ctrl-C reaches LIGGGHTS too
        proc = subprocess.Popen(_SETPRIV + cmd, cwd=cwd, stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                preexec_fn=None if _SETPRIV else _die_with_parent)
    except OSError as exc:
        raise LiggghtsNotFound(f"could not start {cmd[0]}: {exc}; {INSTALL_HINT}",
                               stage=stage) from exc
    if on_start is not None:
        on_start(proc)
    return proc


@dataclass(frozen=True)
class _Names:
    """File names (in the working directory) of one run: log, screen and stdout streams."""

    log: str
    screen: str
    stdout: str


def _watch(proc: subprocess.Popen, mon: LogMonitor, frames: FrameWatcher | None, *,
           stage: str, t0: float, span: tuple[int, int | None],
           progress: Callable[[Progress], None] | None, deadline: float | None,
           poll_interval: float) -> None:
    """Poll the log and the frames until ``proc`` exits; report progress; enforce the deadline.

    A thread blocks in waitpid and sets ``ended``: the loop sleeps on the event, so the runner
    wakes once per ``poll_interval`` (``Popen.wait(timeout)`` would poll every 50 ms, stealing
    the core from LIGGGHTS on a busy machine) and still notices the exit at once.
    """
    last_report = None
    last_frames = t0
    ended = threading.Event()
    def reap() -> None:
        try:
            _reap(proc)
        finally:
            ended.set()

    threading.Thread(target=reap, daemon=True, name=f"wait-{stage}").start()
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
                progress(Progress(stage, step, span[0], span[1], mon.atoms,
                                  time.monotonic() - t0, dict(mon.last_values)))
        if exited:
            return
        if deadline is not None and time.monotonic() > deadline:
            raise WallLimitExceeded(
                f"wall-clock limit reached after {time.monotonic() - t0:.1f} s in this "
                "stage; run again to resume (shear/reverse continue from their last "
                "restart, settling starts over)",
                log_lines=list(mon.recent), stage=stage, step=mon.step)


def _check_exit(rc: int, mon: LogMonitor, cwd: Path, names: _Names, stage: str) -> None:
    """Raise for an ERROR on the screen stream or a non-zero exit code."""
    # ERROR lines may reach only the screen stream (error->one on a rank): look there too
    screen_errors = _error_lines(cwd / names.screen)
    if screen_errors:
        raise LiggghtsInputError(f"LIGGGHTS error: {screen_errors[0]}",
                                 log_lines=list(mon.recent)[-10:] + screen_errors[:5],
                                 stage=stage, step=mon.step)
    if rc != 0:
        tail = list(mon.recent) + _tail(cwd / names.stdout, 10)
        sig = _signal_name(rc)
        what = f"killed by signal {sig}" if sig else f"exited with code {rc}"
        raise LiggghtsCrash(f"LIGGGHTS {what} without an ERROR line", returncode=rc,
                            signal_name=sig, log_lines=tail, stage=stage, step=mon.step)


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
