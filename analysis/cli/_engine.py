"""The dask engine shared by the commands that run many tasks (``sweep``, ``dem run`` of an
ensemble, ``regress record|check``): its options, its start and close, and one behaviour on
Ctrl-C for all of them.

Ctrl-C
    The first Ctrl-C (or SIGTERM) stops the work: the engine's running tasks are cancelled
    with its workers (which ignore SIGINT, :class:`analysis.sweep.engine.IgnoreSigintPlugin`),
    what finished stays on disk, and the command prints one line on stderr, made by
    :func:`stop_line` (what it stopped, how much is complete and where it is kept, the command
    that resumes it), and exits with 130.  :class:`CtrlC` makes sure that first Ctrl-C is not
    lost in a callback of dask.

Parsing and printing only; the engine itself is :class:`analysis.sweep.engine.Engine`.
"""

from __future__ import annotations

import _thread
import contextlib
import logging
import shlex
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from splitbase.extras import optional

#: exit status of a command stopped by Ctrl-C (128 + SIGINT, as a shell reports it)
EXIT_STOPPED = 130

#: the command line of this process's command (:func:`remember_command_line`)
_COMMAND_LINE: list[str] = []


def add_engine_options(p, what: str) -> None:
    """Add ``--scheduler``, ``--scheduler-file``, ``--workers`` and ``--sequential`` to ``p``."""
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use a running dask scheduler (tcp://host:8786)")
    p.add_argument("--scheduler-file", default=None, metavar="FILE",
                   help="use a running dask cluster by its scheduler file")
    p.add_argument("--workers", type=int, default=None,
                   help="embedded LocalCluster: worker processes (default cores // np)")
    p.add_argument("--sequential", action="store_true",
                   help=f"no dask: run the {what} here one after another")


class CtrlC:
    """SIGINT raises KeyboardInterrupt until one reaches the end of the engine's block.

    Python raises the KeyboardInterrupt of a signal in whatever code runs then; in a weakref
    callback or a ``__del__`` (dask's futures have both) it is printed as "Exception ignored"
    and lost, and the work went on to its end (seen once in five runs of the sweep's Ctrl-C
    test).  So the handler raises again every second, from a timer thread
    (:func:`_thread.interrupt_main`), until :meth:`caught` (or the end of the ``with`` block)
    sees the exception leave, and the lost one is not printed (:data:`sys.unraisablehook`); a
    Ctrl-C after that (during the cluster's shutdown) raises as usual.  Outside the main
    thread (no signal handler can be set there) it does nothing.
    """

    def __init__(self):
        self.seen = False
        self.old = None
        self.hook = sys.unraisablehook

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._handler)
            sys.unraisablehook = self._unraisable
        return self

    def __exit__(self, *exc) -> None:
        self.seen = True  # no timer raises again once the block is left, however it ends
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
            sys.unraisablehook = self.hook

    def _unraisable(self, info) -> None:
        """A KeyboardInterrupt lost in a callback is not printed (it is raised again); other
        unraisable exceptions are, by the hook there was."""
        if not issubclass(info.exc_type, KeyboardInterrupt):
            self.hook(info)

    def _handler(self, signum, frame) -> None:
        if not self.seen:
            timer = threading.Timer(1.0, self._again)
            timer.daemon = True
            timer.start()
        raise KeyboardInterrupt

    def _again(self) -> None:
        if not self.seen:
            _thread.interrupt_main(signal.SIGINT)

    @contextlib.contextmanager
    def caught(self):
        """The innermost block of the work: a KeyboardInterrupt leaving it was not lost."""
        try:
            yield
        except KeyboardInterrupt:
            self.seen = True
            raise


@contextlib.contextmanager
def engine(args, threads_per_worker: int = 1, n_tasks: int | None = None, warmup=None):
    """The engine the options ask for (None with ``--sequential``), started and closed, with
    Ctrl-C handled by :class:`CtrlC` (also with ``--sequential``).

    An embedded cluster gets at most ``n_tasks`` workers (no idle worker processes);
    ``warmup`` runs here before the workers start (:class:`analysis.sweep.engine.Engine`).
    The block's KeyboardInterrupt propagates (the command prints :func:`stop_line`).
    """
    if args.sequential:
        with CtrlC() as ctrl_c, ctrl_c.caught():
            yield None
        return
    # imported here, not through analysis.cli._lazy: the import fails without the distributed
    # extra, and must fail as MissingExtra on every call (a lazy proxy whose first import
    # failed stays half-initialised in sys.modules)
    with optional("distributed", "the dask engine (--sequential runs without it)"):
        from analysis.sweep.engine import Engine, available_cores

    embedded = args.scheduler is None and args.scheduler_file is None
    if embedded and threads_per_worker > available_cores():
        raise ValueError(f"each task asks for {threads_per_worker} cores (--np) but this machine "
                         f"gives this process {available_cores()}: expected --np <= "
                         f"{available_cores()}, or --scheduler with larger workers")
    if not getattr(args, "verbose", False):  # dask logs its start-up at INFO by default
        logging.getLogger("distributed").setLevel(logging.WARNING)

    workers = args.workers
    if workers is None and n_tasks is not None and embedded:
        workers = max(1, min(n_tasks, available_cores() // threads_per_worker))
    with CtrlC() as ctrl_c, Engine(args.scheduler, args.scheduler_file, n_workers=workers,
                                   threads_per_worker=threads_per_worker,
                                   warmup=warmup) as eng, ctrl_c.caught():
        yield eng


def dashboard_line(eng) -> str | None:
    """The one line that gives the dask dashboard of a started engine (None: no engine,
    ``--sequential``)."""
    if eng is None:
        return None
    link = eng.dashboard_link
    if link is None:
        return ("dask dashboard: not served (bokeh>=3.1 is missing: "
                "pip install 'splitbottom[distributed]')")
    return f"dask dashboard: {link}"


# ---- the stop line -----------------------------------------------------------------------
def remember_command_line(argv: Sequence[str]) -> None:
    """Keep the arguments of this process's command (after ``splitbottom``), for the command
    that resumes it (:func:`resume_command`); called by :func:`analysis.cli.main.main`."""
    _COMMAND_LINE[:] = [str(a) for a in argv]


def resume_command(drop: Sequence[str] = ()) -> str:
    """The command that resumes this one: the same command line, without the flags in
    ``drop`` (``--fresh``, ``--overwrite``: a resume must not discard what was kept)."""
    words = [a for a in _COMMAND_LINE if a not in drop]
    return shlex.join(["splitbottom", *words])


def stop_line(what: str, done: int | None, total: int | None, unit: str, kept: str,
              drop: Sequence[str] = ()) -> str:
    """The one line a command stopped by Ctrl-C prints on stderr.

    Parameters
    ----------
    what : str
        What stopped (``sweep NAME``, ``dem run NAME``, ``regress record``).
    done, total : int or None
        The units complete, of how many (None: not known).
    unit : str
        The unit, plural (``points``, ``realizations``).
    kept : str
        Where the complete units are (a directory).
    drop : sequence of str
        Flags left out of the resuming command (:func:`resume_command`).

    Examples
    --------
    >>> remember_command_line(["sweep", "s.toml", "-o", "out"])
    >>> stop_line("sweep s", 1, 4, "points", "out")
    'sweep s: stopped (Ctrl-C) with 1 of 4 points complete, kept in out; the same command \
resumes it: splitbottom sweep s.toml -o out'
    """
    count = ("no count" if done is None else f"{done}" if total is None
             else f"{done} of {total}")
    return (f"{what}: stopped (Ctrl-C) with {count} {unit} complete, kept in {kept}; the same "
            f"command resumes it: {resume_command(drop)}")


class Tally:
    """A ``(done, total)`` progress callback that passes every call on and counts the units
    done over all its runs (one run per case: each counts from 0), for :func:`stop_line`.

    Parameters
    ----------
    progress : callable, optional
        The callback fed (a :class:`analysis.cli._progress.Counter`).
    """

    def __init__(self, progress: Callable | None = None):
        self.progress = progress
        self.before = 0  # done in the runs before this one
        self.current = 0
        self.total: int | None = None

    def __call__(self, done: int, total: int | None = None) -> None:
        if done < self.current or (self.total is not None and total != self.total):
            self.before += self.current  # a new run
        self.current, self.total = int(done), total
        if self.progress is not None:
            self.progress(done, total)

    @property
    def done(self) -> int:
        """Units done over all the runs so far."""
        return self.before + self.current
