"""The execution engine of sweeps: a dask.distributed client with a ``cores`` resource.

:class:`Engine` is a context manager around a :class:`distributed.Client`: by default an
embedded :class:`distributed.LocalCluster` sized to the machine (worker processes on the
loopback interface), or an existing cluster (``scheduler`` address or ``scheduler_file``, e.g.
a dask-jobqueue ``SLURMCluster``).

Cores
    Every worker advertises the resource ``cores`` (its thread count on the embedded cluster).
    A task submitted with ``cores=k`` holds ``k`` of them while it runs (``resources={"cores":
    k}``), so a DEM point run with ``mpirun -np k`` never shares its cores: the scheduler runs
    at most ``cores / k`` of them at once on a worker.  Asking for more cores than any worker
    has raises ValueError at once (such a task would wait forever).
numba's cache
    numba's on-disk cache written by several processes at once can be corrupted (numba issues
    #4807, #10128).  Every worker gets its own ``NUMBA_CACHE_DIR`` (a copy of the parent's
    warm cache when there is one, see :class:`NumbaCachePlugin`), set before the worker
    imports any kernel; kernels compiled on a worker go to its own directory while it runs.
    When the worker closes, the kernels it compiled that the base lacks are copied back under
    a file lock, each file written to a temporary name and renamed into place (readers never
    see half a file, and an existing file of the base is never replaced), so the next engine
    starts warm.  The ``splitbottom`` command gives numba a persistent base
    (:func:`splitbase.numbacache.ensure_cache_dir`).
Retries
    :meth:`Engine.submit` retries a task that raised (``retries``); a task lost with its worker
    is rescheduled by the scheduler itself.  Task functions that must not be retried (a
    validation error, a physics failure) return their failure instead of raising it (see
    :mod:`analysis.sweep.tasks`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import itertools
import logging
import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
import threading
from concurrent.futures import Executor
from pathlib import Path

from filelock import FileLock

from splitbase.environment import available_cores
from splitbase.extras import optional

with optional("distributed", "the dask engine (sweeps, ensembles in parallel)"):
    from distributed.cfexecutor import ClientExecutor
    from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["DEFAULT_RETRIES", "Engine", "IgnoreSigintPlugin", "NumbaCachePlugin",
           "QuietRetriesPlugin", "available_cores", "merge_cache"]

#: Retries of a task that raised (a LIGGGHTS crash, an I/O error) before it counts as failed.
DEFAULT_RETRIES = 2


#: dask settings of the embedded cluster.  Its tasks are single-core LIGGGHTS processes and
#: numba kernels that keep every core busy, so dask's own background work steals from them:
#: every process's event-loop tick runs every 20 ms, the scheduler's work stealing every
#: 100 ms, the statistical profiler samples every thread every 10 ms, the GIL monitor every
#: 1 ms, the system and memory monitors every 0.5 s / 0.1 s.  Measured with 2 workers whose
#: tasks sleep 20 s (this machine): 5.2 s of CPU with dask's defaults (a quarter of a core:
#: 9 % per worker, 10 % for scheduler and client), 0.67 s with these settings.  Tasks last
#: seconds to hours, their results are small and nobody reads the profiles of an embedded
#: cluster, so: profiling and GIL monitoring off, tick 0.5 s, stealing 1 s, monitors slower.
#: An existing scheduler keeps its own configuration.
QUIET_CONFIG = {
    "distributed.admin.tick.interval": "500ms",
    "distributed.scheduler.work-stealing-interval": "1s",
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _worker_key(name) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in str(name))


class NumbaCachePlugin(WorkerPlugin):
    """Worker plugin: a ``NUMBA_CACHE_DIR`` of its own for every worker process, and numba's
    threads limited to the worker's thread count.

    The directory is ``<base>/workers/<worker name>-<pid>``, a copy of ``<base>`` (without its
    ``workers/``) when ``<base>`` holds a warm cache.  ``base`` defaults to the worker's
    ``$NUMBA_CACHE_DIR`` or ``<tmp>/splitbottom-numba``.  The plugin must run before the worker
    imports numba kernels; dask runs it when the worker starts, before any task.

    Parameters
    ----------
    base : str, optional
        The shared (read-only) cache directory.
    """

    name = "splitbottom-numba-cache"

    def __init__(self, base: str | None = None):
        self.base = base
        self.path: str | None = None

    def setup(self, worker) -> None:
        """Create and select the worker's cache directory."""
        base = Path(self.base or os.environ.get("NUMBA_CACHE_DIR")
                    or Path(tempfile.gettempdir()) / "splitbottom-numba")
        mine = base / "workers" / f"{_worker_key(worker.name)}-{os.getpid()}"
        if not mine.exists():
            if base.is_dir():
                shutil.copytree(base, mine, ignore=shutil.ignore_patterns("workers"),
                                dirs_exist_ok=True)
            else:
                mine.mkdir(parents=True, exist_ok=True)
        os.environ["NUMBA_CACHE_DIR"] = str(mine)
        try:  # numba already imported in this process: point its config there as well
            config = sys.modules.get("numba.core.config")
            if config is not None:
                config.CACHE_DIR = str(mine)
        except AttributeError:  # pragma: no cover
            pass
        self.path = str(mine)
        self._limit_numba_threads(worker)

    @staticmethod
    def _limit_numba_threads(worker) -> None:
        """numba's threads on a worker: its thread count, not the machine's cores.

        Without it every worker's ``prange`` kernels start one thread per core of the machine,
        and n workers oversubscribe the cores n times.
        """
        n = getattr(getattr(worker, "state", None), "nthreads", None) or getattr(
            worker, "nthreads", None)
        if not n:
            return
        os.environ["NUMBA_NUM_THREADS"] = str(int(n))
        # numba is not imported here: it reads NUMBA_NUM_THREADS (and NUMBA_CACHE_DIR) when it
        # is first imported, so this module (unpickled on every worker before the plugin's
        # setup) must not import it; when it is loaded already, limit its pool instead
        numba = sys.modules.get("numba")
        if numba is not None:
            numba.set_num_threads(min(int(n), numba.config.NUMBA_NUM_THREADS))

    def teardown(self, worker) -> None:
        """Copy the kernels this worker compiled back into the base, then remove its copy."""
        if self.path:
            try:
                merge_cache(Path(self.path), Path(self.path).parent.parent)
            finally:
                shutil.rmtree(self.path, ignore_errors=True)


class _DropComputeFailed(logging.Filter):
    """Drops distributed.worker's "Compute Failed" records (an exception with its traceback)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Compute Failed")


class QuietRetriesPlugin(WorkerPlugin):
    """Worker plugin of the embedded cluster: a task that raised is not logged by the worker.

    dask's worker logs every exception of a task at ERROR with its traceback, also when
    :meth:`Engine.submit`'s retries then recover it (a LIGGGHTS crash that the rerun from the
    last restart survives).  The failures that remain after the retries reach the client as
    the task's exception, and the sweep and ensemble runners report them (a failed point,
    a failed realization, with the message), so nothing real goes unsaid.
    """

    name = "splitbottom-quiet-retries"

    def setup(self, worker) -> None:
        """Install the filter on the worker process's ``distributed.worker`` logger."""
        log = logging.getLogger("distributed.worker")
        if not any(isinstance(f, _DropComputeFailed) for f in log.filters):
            log.addFilter(_DropComputeFailed())


class IgnoreSigintPlugin(WorkerPlugin):
    """Worker plugin of the embedded cluster: its worker processes ignore SIGINT.

    A Ctrl-C at the terminal sends SIGINT to the whole foreground process group, the worker
    processes with it: each then printed a KeyboardInterrupt traceback from the middle of its
    task, and the nannies warned about the workers that died.  The process that owns the
    cluster stops it instead (:meth:`Engine.close`).  The workers are started with SIGINT
    ignored (:func:`_sigint_ignored`, inherited through ``exec``); this plugin keeps it so
    in a worker the nanny restarts later.
    """

    name = "splitbottom-ignore-sigint"

    def setup(self, worker) -> None:
        """Ignore SIGINT in the worker process (its main thread); never in the process that
        runs the command (an in-process worker: the command's own Ctrl-C must still work)."""
        if multiprocessing.parent_process() is None:  # not a worker process of a nanny
            return
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this process while the block starts child processes (they inherit
    it: an ignored signal stays ignored across ``exec``, and Python keeps it so); a no-op
    outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def merge_cache(mine: Path, base: Path) -> list[Path]:
    """Copy numba cache entries of ``mine`` that ``base`` lacks into ``base``; return them.

    An entry is an index file (``*.nbi``) with its data files (``<stem>.<n>.nbc``); it is copied
    only when the base has no index of that name, data files first and the index last, each
    through a temporary file renamed into place, under ``base/.merge.lock``.  A base index is
    never replaced, so a reader sees either the old entry or the complete new one.

    Parameters
    ----------
    mine, base : pathlib.Path
        The worker's cache directory and the shared base.

    Returns
    -------
    list of pathlib.Path
        The index files added to the base.
    """
    if not mine.is_dir():
        return []
    base.mkdir(parents=True, exist_ok=True)
    added = []
    with FileLock(str(base / ".merge.lock"), timeout=60):
        for nbi in sorted(mine.rglob("*.nbi")):
            rel = nbi.relative_to(mine)
            if "workers" in rel.parts or (base / rel).exists():
                continue
            stem = nbi.name[: -len(".nbi")]
            for f in sorted(nbi.parent.glob(f"{stem}.*.nbc")) + [nbi]:
                dest = base / f.relative_to(mine)
                dest.parent.mkdir(parents=True, exist_ok=True)
                tmp = dest.with_name(f".{dest.name}.{os.getpid()}.tmp")
                shutil.copyfile(f, tmp)
                os.replace(tmp, dest)
            added.append(base / rel)
    return added


class Engine:
    """A dask client for sweeps: an embedded LocalCluster or an existing cluster.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``).
    scheduler_file : path-like, optional
        Scheduler file of a running cluster (``dask scheduler --scheduler-file``).
    n_workers : int, optional
        Embedded cluster: worker processes (default ``available_cores() //
        threads_per_worker``, at least 1).
    threads_per_worker : int
        Embedded cluster: threads, and so ``cores``, of each worker (``>= 1``).  A sweep of
        ``--np k`` points wants ``threads_per_worker >= k``.
    processes : bool
        Embedded cluster: worker processes (True) or threads of this process (False).
    retries : int
        Default retries of :meth:`submit` and :meth:`executor`.
    numba_cache : str, optional
        Base of the per-worker numba caches (default ``$NUMBA_CACHE_DIR``).
    warmup : callable, optional
        Called in this process before the workers start (compile numba kernels once into the
        base cache, which every worker then copies).

    Examples
    --------
    >>> with Engine(n_workers=2) as eng:                        # doctest: +SKIP
    ...     futs = eng.map(pow, [1, 2, 3], [2, 2, 2], cores=1)
    ...     [f.result() for f in futs]
    [1, 4, 9]
    """

    def __init__(self, scheduler: str | None = None, scheduler_file=None,
                 n_workers: int | None = None, threads_per_worker: int = 1, *,
                 processes: bool = True, retries: int = DEFAULT_RETRIES,
                 numba_cache: str | None = None, warmup=None):
        if scheduler is not None and scheduler_file is not None:
            raise ValueError("Engine: give scheduler or scheduler_file, not both")
        for name, v in (("n_workers", n_workers), ("threads_per_worker", threads_per_worker)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"Engine: {name} must be an integer >= 1, got {v!r}")
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise ValueError(f"Engine: retries must be an integer >= 0, got {retries!r}")
        self.scheduler = scheduler
        self.scheduler_file = None if scheduler_file is None else str(scheduler_file)
        self.threads_per_worker = threads_per_worker
        self.n_workers = n_workers
        self.processes = processes
        self.retries = retries
        self.numba_cache = numba_cache or os.environ.get("NUMBA_CACHE_DIR")
        self.warmup = warmup
        self.cluster = None
        self.client = None
        self._submitted = itertools.count()  # FIFO priorities (see _fifo_priority)

    def _fifo_priority(self) -> int:
        """The dask priority of the next task: decreasing with each submission.  Among tasks of
        equal priority dask runs the newest first (measured: 12 tasks submitted to one worker
        ran 0, 11, 10, ..., 1), so a study submitted base first ran its base last; with these
        priorities tasks start in the order they were submitted."""
        return -next(self._submitted)

    # ---- life cycle ----------------------------------------------------------------------
    @property
    def embedded(self) -> bool:
        """Whether the engine runs its own LocalCluster."""
        return self.scheduler is None and self.scheduler_file is None

    def start(self) -> Engine:
        """Start the cluster (embedded) or connect to it; idempotent."""
        if self.client is not None:
            return self
        with optional("distributed", "the dask engine (sweeps, ensembles in parallel)"):
            import dask
            from distributed import Client, LocalCluster

        if self.warmup is not None:
            self.warmup()
        if self.embedded and self.threads_per_worker > available_cores():
            raise ValueError(
                f"an embedded cluster's worker cannot have {self.threads_per_worker} threads "
                f"(cores): this machine gives this process {available_cores()}")
        if self.embedded:
            n = self.n_workers or max(1, available_cores() // self.threads_per_worker)
            net = {"host": "127.0.0.1", "scheduler_port": 0} if self.processes else {}
            with dask.config.set(QUIET_CONFIG), _sigint_ignored():  # inherited by the workers
                self.cluster = LocalCluster(
                    n_workers=n, threads_per_worker=self.threads_per_worker,
                    processes=self.processes, dashboard_address=":0",
                    resources={"cores": self.threads_per_worker}, silence_logs=40, **net)
            self.client = Client(self.cluster)
        else:
            self.client = Client(address=self.scheduler, scheduler_file=self.scheduler_file)
        if self.processes or not self.embedded:
            self.client.register_plugin(NumbaCachePlugin(self.numba_cache if self.embedded
                                                         else None))
        if self.embedded:
            self.client.register_plugin(QuietRetriesPlugin())
            if self.processes:
                self.client.register_plugin(IgnoreSigintPlugin())
            self.client.wait_for_workers(len(self.cluster.workers))
        return self

    @property
    def dashboard_link(self) -> str | None:
        """The address of the dask dashboard (``http://127.0.0.1:PORT/status`` on the
        embedded cluster), or None before :meth:`start` and when bokeh (>= 3.1, the
        ``distributed`` extra), which serves it, is not importable: without it the address
        opens on "Dask needs bokeh>=3.1.0" only."""
        if self.client is None or importlib.util.find_spec("bokeh") is None:
            return None
        return self.client.dashboard_link

    def close(self, interrupted: bool = False) -> None:
        """Close the client (and the embedded cluster).

        Parameters
        ----------
        interrupted : bool
            Closing because of a Ctrl-C (the ``with`` block's KeyboardInterrupt): the tasks
            still running are cancelled with their workers, and dask's warnings about that
            (tasks it cannot reschedule, worker processes killed after the close timeout)
            are not logged; what the interruption left is the caller's to report.
        """
        quiet = contextlib.nullcontext() if not interrupted else _logs_below(logging.CRITICAL)
        with quiet:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        self.client = self.cluster = None

    def __enter__(self) -> Engine:
        return self.start()

    def __exit__(self, exc_type, *exc) -> None:
        self.close(interrupted=exc_type is not None and issubclass(exc_type, KeyboardInterrupt))

    # ---- resources -----------------------------------------------------------------------
    def worker_cores(self) -> dict[str, float]:
        """``{worker address: cores}`` of the workers connected now."""
        info = self._client().scheduler_info(n_workers=-1)["workers"]
        return {addr: float(w.get("resources", {}).get("cores", 0)) for addr, w in info.items()}

    def total_cores(self) -> float:
        """Sum of the ``cores`` resource of the connected workers."""
        return sum(self.worker_cores().values())

    def check_cores(self, cores) -> dict:
        """The task resources ``{"cores": cores}``; ValueError when no worker has that many.

        Parameters
        ----------
        cores : int
            Cores a task would hold.

        Returns
        -------
        dict
        """
        if isinstance(cores, bool) or not isinstance(cores, int) or cores < 1:
            raise ValueError(f"cores must be an integer >= 1, got {cores!r}")
        have = self.worker_cores()
        if have and max(have.values()) < cores:
            raise ValueError(
                f"a task asks for {cores} cores but the largest worker has "
                f"{max(have.values()):g} (resource 'cores'); start workers with "
                f"--resources cores={cores} (or more threads per worker)")
        return {"cores": cores}

    def _client(self):
        if self.client is None:
            raise RuntimeError("Engine: not started (use it as a context manager)")
        return self.client

    # ---- work ----------------------------------------------------------------------------
    def executor(self, cores: int = 1, retries: int | None = None) -> Executor:
        """A :class:`concurrent.futures.Executor` whose tasks each hold ``cores`` cores.

        Parameters
        ----------
        cores : int
            Cores (resource ``cores``) held by each task.
        retries : int, optional
            Retries of a task that raised (default: the engine's).

        Returns
        -------
        concurrent.futures.Executor
            dask's ``ClientExecutor`` (its futures are :class:`concurrent.futures.Future`),
            whose tasks start in the order they were submitted.
        """
        return _FifoExecutor(self._client(), self._fifo_priority,
                             resources=self.check_cores(cores), pure=False,
                             retries=self.retries if retries is None else retries)

    def submit(self, fn, *args, cores: int = 1, retries: int | None = None, key=None,
               **kwargs):
        """Submit ``fn(*args, **kwargs)`` as a task holding ``cores`` cores.

        Parameters
        ----------
        fn : callable
            A picklable (module-level) function.
        *args, **kwargs
            Its arguments.
        cores : int
            Cores held by the task.
        retries : int, optional
            Retries when it raises (default: the engine's).
        key : str, optional
            The task's key (default: a fresh one).

        Returns
        -------
        distributed.Future
            Tasks start in the order they were submitted (priority decreasing by one each).
        """
        return self._client().submit(fn, *args, resources=self.check_cores(cores),
                                     retries=self.retries if retries is None else retries,
                                     pure=False, key=key, priority=self._fifo_priority(),
                                     **kwargs)

    def map(self, fn, *iterables, cores: int = 1, retries: int | None = None) -> list:
        """Submit ``fn`` over ``iterables`` (like :func:`map`); one task each.

        Parameters
        ----------
        fn : callable
            A picklable function.
        *iterables
            Its arguments.
        cores : int
            Cores held by each task.
        retries : int, optional
            Retries when a task raises.

        Returns
        -------
        list of distributed.Future
        """
        return [self.submit(fn, *args, cores=cores, retries=retries)
                for args in zip(*iterables, strict=True)]


@contextlib.contextmanager
def _logs_below(level: int):
    """The ``distributed`` loggers of this process (scheduler, nannies, client) log only
    records at ``level`` and above inside the block."""
    log = logging.getLogger("distributed")
    old = log.level
    log.setLevel(level)
    try:
        yield
    finally:
        log.setLevel(old)


class _FifoExecutor(ClientExecutor):
    """dask's ``ClientExecutor`` whose tasks start in the order they were submitted (each gets
    the engine's next FIFO priority; see :meth:`Engine._fifo_priority`)."""

    def __init__(self, client, priority, **kwargs):
        super().__init__(client, **kwargs)
        self._priority = priority

    def submit(self, fn, *args, **kwargs):
        # ClientExecutor passes keyword arguments to Client.submit, not to fn
        return super().submit(fn, *args, priority=self._priority(), **kwargs)
