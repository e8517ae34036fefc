"""The run index: one SQLite file at a root recording every run, ensemble, band-model run and
calibration below it (:mod:`analysis.runs.scan`), queried by any key.

The directories stay the truth: the index is derived from their files and can be deleted at
any time; :func:`rebuild` recreates it, and :func:`refresh` (what :func:`find` does first)
records directories that are new or changed since (their ``run.json``, ``case.toml``,
``analysis/summary.json``, ... have another mtime or size) and drops the rows of those that
vanished.

Tables (schema :data:`SCHEMA`)::

    entries(path TEXT PRIMARY KEY, kind TEXT, stamp TEXT, recorded TEXT)
    params(path TEXT, key TEXT, num REAL, text TEXT, PRIMARY KEY (path, key))

``path`` is relative to the root (POSIX separators).  A value is stored as ``text`` (its
string form, ``true``/``false`` for booleans) and, when it is a number or a boolean, as
``num`` too, so that a filter compares numbers as numbers.

Writers (``dem run``, ``sweep`` and ``analyze`` of several processes at once, the tasks of a
dask sweep) serialise through SQLite's own lock: every write is one ``BEGIN IMMEDIATE``
transaction, and a writer waits up to :data:`TIMEOUT_S` for another's to end.  A reader sees
the index before or after a write, never half of one.
"""

from __future__ import annotations

import contextlib
import logging
import sqlite3
from collections.abc import Iterable, Iterator
from pathlib import Path

from splitbase.provenance import BOOKKEEPING_PREFIX, utc_now

from .scan import describe, stamp, walk

__all__ = ["INDEX_NAME", "SCHEMA", "TIMEOUT_S", "connect", "default_root", "index_path",
           "index_root", "runs_root_of",
           "record", "record_quietly", "rebuild", "refresh"]

log = logging.getLogger(__name__)

#: the index's file name, at its root (an output directory holding only it counts as empty:
#: :data:`splitbase.provenance.BOOKKEEPING_PREFIX`)
INDEX_NAME = BOOKKEEPING_PREFIX + "runs.sqlite"
SCHEMA = 1
#: how long a writer waits for another's transaction (s)
TIMEOUT_S = 120.0
_DDL = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS entries (path TEXT PRIMARY KEY, kind TEXT NOT NULL,
                                    stamp TEXT NOT NULL, recorded TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS params (path TEXT NOT NULL, key TEXT NOT NULL, num REAL, text TEXT,
                                   PRIMARY KEY (path, key));
CREATE INDEX IF NOT EXISTS params_key ON params (key, num);
"""


def index_path(root: str | Path) -> Path:
    """``ROOT/.splitbottom-runs.sqlite``."""
    return Path(root) / INDEX_NAME


def index_root(path: str | Path, default: str | Path | None = None) -> Path | None:
    """The root whose index records ``path``: the nearest of ``path`` and its ancestors that
    holds an index, else ``default`` (the runs root the command used; None: no index)."""
    p = Path(path).resolve()
    for d in (p, *p.parents):
        if index_path(d).is_file():
            return d
    return None if default is None else Path(default)


@contextlib.contextmanager
def connect(root: str | Path, *, create: bool = True) -> Iterator[sqlite3.Connection]:
    """A connection to the index of ``root`` (created with its tables when missing), closed
    on exit.  Transactions are explicit (``isolation_level=None``)."""
    path = index_path(root)
    if not create and not path.is_file():
        raise FileNotFoundError(f"{path}: no run index (splitbottom runs rebuild --root "
                                f"{root} makes one)")
    con = sqlite3.connect(path, timeout=TIMEOUT_S, isolation_level=None)
    try:
        con.execute(f"PRAGMA busy_timeout = {int(TIMEOUT_S * 1000)}")
        if create:
            with _write(con):
                for stmt in filter(str.strip, _DDL.split(";")):
                    con.execute(stmt)
                con.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA),))
        yield con
    finally:
        con.close()


@contextlib.contextmanager
def _write(con: sqlite3.Connection):
    """One write transaction, taken at once (``BEGIN IMMEDIATE``: another writer waits for
    the lock instead of failing later on a read lock upgraded)."""
    con.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        con.execute("ROLLBACK")
        raise
    con.execute("COMMIT")


def _rows(rel: str, values: dict) -> Iterable[tuple]:
    for k, v in values.items():
        if isinstance(v, bool):
            yield rel, k, float(v), "true" if v else "false"
        elif isinstance(v, int | float):
            yield rel, k, float(v), repr(v) if isinstance(v, float) else str(v)
        else:
            yield rel, k, None, str(v)


def _relative(path: Path, root: Path) -> str:
    rel = path.resolve().relative_to(root.resolve()).as_posix()
    return rel or "."


def _put(con: sqlite3.Connection, rel: str, kind: str, st: str, values: dict) -> None:
    con.execute("DELETE FROM params WHERE path = ?", (rel,))
    con.execute("INSERT OR REPLACE INTO entries VALUES (?, ?, ?, ?)", (rel, kind, st, utc_now()))
    con.executemany("INSERT INTO params VALUES (?, ?, ?, ?)", _rows(rel, values))


def _drop(con: sqlite3.Connection, rels: Iterable[str]) -> None:
    for rel in rels:
        con.execute("DELETE FROM params WHERE path = ?", (rel,))
        con.execute("DELETE FROM entries WHERE path = ?", (rel,))


def _under(rel: str, top: str) -> bool:
    return top == "." or rel == top or rel.startswith(top + "/")


def _sync(root: Path, top: Path, *, force: bool) -> dict:
    """Record the directories at or under ``top`` that are new or changed (all with
    ``force``), drop the rows under ``top`` whose directory is gone.

    The files are read before the write transaction, so that the lock is held only while
    the rows are written (a long rebuild never makes another writer wait for its reads)."""
    root = Path(root).resolve()
    top = Path(top).resolve()
    top_rel = _relative(top, root)
    found = {_relative(p, root): (p, k) for p, k in walk(top)}
    with connect(root) as con:
        old = dict(con.execute("SELECT path, stamp FROM entries"))
        new = {}
        for rel, (p, kind) in found.items():
            st = stamp(p, kind)  # before reading: a change while reading leaves it stale
            if force or old.get(rel) != st:
                new[rel] = (kind, st, describe(p, kind, root))
        with _write(con):
            present = [rel for (rel,) in con.execute("SELECT path FROM entries")
                       if _under(rel, top_rel)]
            gone = [rel for rel in present if rel not in found]
            _drop(con, gone)
            for rel, (kind, st, values) in new.items():
                _put(con, rel, kind, st, values)
    return {"recorded": len(new), "dropped": len(gone), "unchanged": len(found) - len(new)}


def record(path: str | Path, root: str | Path | None = None, *, force: bool = False) -> dict:
    """Record ``path`` (a run, an ensemble with its realizations, a sweep directory: every
    recorded kind of directory at or under it) in the index of ``root``.

    Parameters
    ----------
    path : path-like
        The directory.
    root : path-like, optional
        The index's root, an ancestor of ``path`` (or ``path``); default
        :func:`index_root` of ``path`` with ``path``'s parent as the default.
    force : bool
        Record every directory again, also those unchanged since they were recorded.

    Returns
    -------
    dict
        ``{"recorded": n, "dropped": n, "unchanged": n}``.
    """
    path = Path(path)
    root = Path(root) if root is not None else index_root(path, path.resolve().parent)
    if not path.resolve().is_relative_to(root.resolve()):
        raise ValueError(f"{path} is not under the index root {root}")
    return _sync(root, path, force=force)


def runs_root_of(path: str | Path) -> Path:
    """The runs root a run or ensemble directory is in: its parent, or for a realization
    (``ENS/realizations/rNNN-HASH``) its ensemble's parent."""
    p = Path(path).resolve()
    if p.parent.name == "realizations" and (p.parent.parent / "ensemble.json").is_file():
        return p.parent.parent.parent
    return p.parent


def record_quietly(path: str | Path, default_root: str | Path | None) -> Path | None:
    """The commands' hook: :func:`record` ``path`` in the index of
    :func:`index_root`\\ ``(path, default_root)`` (None: only into an existing index), and
    never fail the command for it (a read-only disk, a lock held past the timeout: a
    warning; :func:`refresh` records it later).  Returns the root, or None."""
    try:
        root = index_root(path, default_root)
        if root is None or not Path(path).exists():
            return None
        root.mkdir(parents=True, exist_ok=True)
        record(path, root)
        return root
    except (OSError, sqlite3.Error, ValueError) as exc:
        log.warning("run index: %s not recorded (%s); `splitbottom runs rebuild` records it",
                    path, exc)
        return None


def refresh(root: str | Path) -> dict:
    """Bring the index of ``root`` up to date with the directories (created when missing):
    new and changed directories recorded, vanished ones dropped."""
    if not Path(root).is_dir():
        raise FileNotFoundError(f"{root}: no such directory (the run index's root)")
    return _sync(Path(root), Path(root), force=False)


def rebuild(root: str | Path) -> dict:
    """Record every directory under ``root`` afresh (the index created when deleted)."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such directory (the run index's root)")
    return _sync(root, root, force=True)



def default_root(cwd: str | Path = ".", runs_root: str | Path = "runs") -> Path:
    """The root ``splitbottom runs`` queries without ``--root``: the nearest of ``cwd`` and
    its ancestors holding an index, else ``runs_root`` (``dem run``'s default runs root,
    relative to ``cwd``) when it is a directory, else ``cwd``."""
    found = index_root(cwd)
    if found is not None:
        return found
    rr = Path(cwd) / runs_root
    return rr if rr.is_dir() else Path(cwd)
