"""Benchmark results as data: one JSON file per run under ``benchmarks/results/``.

Every ``bench_*.py`` prints its figures and then calls :func:`write_result` with the same
figures, which adds what is needed to compare runs later (commit, machine, CPU count, load
average, time, command) and writes ``<dir>/<bench>-<short commit>-<UTC time>[-quick].json``.

``<dir>`` is ``benchmarks/results/`` of the source tree, or ``$SPLITBOTTOM_BENCH_RESULTS``
when that is set (the smoke tests point it at a temporary directory, so that they never write
into the repository); a benchmark run from an installed package (no source tree around it)
writes into ``./benchmark-results/`` of the working directory.  The commit is
:func:`splitbase.buildinfo.commit`'s: git's in a checkout, the wheel's build file
otherwise.  The documentation renders the newest file of each benchmark.

``figures`` is a mapping of section name to either a mapping of scalar figures (one row per
figure) or a list of mappings with the same keys (a table, one mapping per row).
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import socket
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from splitbase import buildinfo
from splitbase.files import write_json

#: Environment variable that redirects the results directory (used by the smoke tests).
ENV_VAR = "SPLITBOTTOM_BENCH_RESULTS"
#: Version of the layout of a result file.
SCHEMA = 1
REPO = Path(__file__).resolve().parents[1]
#: a source tree (pyproject.toml beside benchmarks/), not site-packages
IN_SOURCE_TREE = (REPO / "pyproject.toml").is_file()
DEFAULT_DIR = (REPO / "benchmarks" / "results" if IN_SOURCE_TREE
               else Path("benchmark-results").absolute())

__all__ = ["DEFAULT_DIR", "ENV_VAR", "SCHEMA", "claim_directory", "git_commit", "machine_info",
           "results_dir", "write_result"]


def claim_directory(root: Path, spec: Mapping[str, Any], bench: str, name: str) -> None:
    """A benchmark directory holds one benchmark: ``root/name`` records ``spec`` (what its
    runs and tables depend on); a directory with another spec is refused instead of mixing
    the two (``--quick`` into a full study's directory, another preset, ...).

    Parameters
    ----------
    root : Path
        The benchmark's resumable directory (``-o``).
    spec : mapping
        JSON-able identity of the benchmark's runs.
    bench : str
        The command, for the message (``"bench accuracy"``).
    name : str
        File name of the record (``study.json``, ``bench.json``).

    Raises
    ------
    SystemExit
        ``root`` holds a benchmark of another spec (the message names both).
    """
    import json

    path = root / name
    if path.is_file():
        old = json.loads(path.read_text())
        new = json.loads(json.dumps(spec))
        if old != new:
            diff = ", ".join(f"{k} {old.get(k)!r} (asked: {new.get(k)!r})"
                             for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k))
            raise SystemExit(f"{bench}: {root} holds another benchmark ({path}: {diff}); use "
                             f"another -o DIR")
        return
    root.mkdir(parents=True, exist_ok=True)
    write_json(path, spec)


def results_dir() -> Path:
    """Where results go: ``$SPLITBOTTOM_BENCH_RESULTS`` or ``benchmarks/results/``.

    Under pytest without the variable (a smoke test that forgot to set it) they go to the
    temporary directory instead: tests never write into the repository.
    """
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    if os.environ.get("PYTEST_CURRENT_TEST"):
        return Path(tempfile.gettempdir()) / "splitbottom_bench_results"
    return DEFAULT_DIR


def git_commit() -> dict[str, Any]:
    """The commit of the code: full and short hash, and whether the tree had local changes
    (:func:`splitbase.buildinfo.commit`; from an installed wheel its build's commit)."""
    c = buildinfo.commit()
    return {k: c[k] for k in ("commit", "commit_short", "dirty")}


def machine_info() -> dict[str, Any]:
    """Host name, platform, Python, CPU count and load average at the time of the call."""
    try:
        load = list(os.getloadavg())
    except OSError:  # pragma: no cover - not on Unix
        load = None
    return {
        "hostname": socket.gethostname(),
        "machine": platform.machine(),
        "platform": platform.platform(),
        "processor": platform.processor() or None,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "load_average": load,
    }


def write_result(name: str, figures: Mapping[str, Any], *, args: Any = None,
                 quick: bool = False, started: _dt.datetime | None = None) -> Path:
    """Write one benchmark run as JSON and return the file's path.

    Parameters
    ----------
    name : str
        Benchmark name (``band`` for ``bench_band.py``).
    figures : mapping
        Every figure the benchmark printed, by section (see the module docstring).
    args : argparse.Namespace or mapping, optional
        The parsed options, stored with the command line.
    quick : bool
        A ``--quick`` smoke run (marked in the file name and the record).
    started : datetime, optional
        Start of the run (UTC); default now.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    now = _dt.datetime.now(_dt.UTC)
    started = started or now
    commit = git_commit()
    if args is not None and not isinstance(args, Mapping):
        args = vars(args)
    plain = (str, int, float, bool, type(None), list, tuple)
    args = {k: v if isinstance(v, plain) else str(v) for k, v in (args or {}).items()}
    record = {
        "schema": SCHEMA,
        "bench": name,
        "quick": bool(quick),
        **commit,
        **machine_info(),
        "started": started.isoformat(timespec="seconds"),
        "timestamp": now.isoformat(timespec="seconds"),
        "wall_s": (now - started).total_seconds(),
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv else [],
        "args": args,
        "figures": dict(figures),
    }
    stamp = now.strftime("%Y%m%dT%H%M%SZ")
    out = results_dir()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}-{commit['commit_short']}-{stamp}{'-quick' if quick else ''}.json"
    write_json(path, record)
    return path
