"""The dask engine options shared by the commands that run many tasks (``dem run`` of an
ensemble, ``sweep``): parsing only; the engine itself is :class:`analysis.sweep.engine.Engine`."""

from __future__ import annotations

import contextlib
import logging

from splitbase.extras import optional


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


@contextlib.contextmanager
def engine(args, threads_per_worker: int = 1, n_tasks: int | None = None, warmup=None):
    """The engine the options ask for (None with ``--sequential``), started and closed.

    An embedded cluster gets at most ``n_tasks`` workers (no idle worker processes);
    ``warmup`` runs here before the workers start (:class:`analysis.sweep.engine.Engine`).
    """
    if args.sequential:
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
    with Engine(args.scheduler, args.scheduler_file, n_workers=workers,
                threads_per_worker=threads_per_worker, warmup=warmup) as eng:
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
