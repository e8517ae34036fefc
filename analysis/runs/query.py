"""Queries of the run index: ``KEY=VALUE`` filters, the matching rows as a DataFrame.

A filter is ``KEY OP VALUE`` with ``OP`` one of ``=``, ``!=``, ``<=``, ``>=``, ``<``, ``>``.
A value that reads as a number (``0.02``, ``1e-3``) is compared with the stored numbers
(booleans are 1 and 0, ``true``/``false`` too); any other value with the stored text (``=``
and ``!=`` with shell-style wildcards ``*`` and ``?``; the order operators compare text
lexicographically).  A row without the key matches no filter on it, ``!=`` neither.
"""

from __future__ import annotations

import logging
import re
import sqlite3
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from splitbase.errors import InputError

from .index import connect, index_path, refresh

__all__ = ["Filter", "UnknownKeyError", "find", "known_keys", "parse_filter"]

log = logging.getLogger(__name__)

_FILTER = re.compile(r"^\s*(?P<key>[^<>=!\s]+)\s*(?P<op><=|>=|!=|=|<|>)\s*(?P<value>.*?)\s*$")
#: the columns in front, when present (then the rest, sorted)
FRONT = ("path", "kind", "status", "preset", "material", "shape", "friction", "I", "N", "seed",
         "realizations", "w_s", "w_s_err", "gamma_final")


class UnknownKeyError(InputError, KeyError):
    """A filter or a column names a key no row of the index has."""

    def __str__(self) -> str:  # KeyError's would quote the message
        return self.args[0] if self.args else ""


@dataclass(frozen=True)
class Filter:
    """One parsed filter: ``key``, ``op`` (SQL), ``value`` as given, its number (or None)."""

    key: str
    op: str
    value: str
    number: float | None

    def sql(self, column: str = "text") -> tuple[str, list]:
        """The condition on ``params`` (or on the text ``column`` of ``entries``) and its
        arguments."""
        if self.number is not None and column == "text":
            if self.op == "=":  # a hash of digits only is still matched as text
                return "(num = ? OR text = ?)", [self.number, self.value]
            if self.op == "!=":
                return "(NOT (num IS NOT NULL AND num = ?) AND text != ?)", [self.number,
                                                                             self.value]
            return f"num {self.op} ?", [self.number]
        if self.op in ("=", "!=") and any(c in self.value for c in "*?["):
            return ("" if self.op == "=" else "NOT ") + f"{column} GLOB ?", [self.value]
        return f"{column} {self.op} ?", [self.value]


def _number(text: str) -> float | None:
    low = text.lower()
    if low in ("true", "false"):
        return 1.0 if low == "true" else 0.0
    try:
        x = float(text)
    except ValueError:
        return None
    return x if x == x else None  # "nan" compares with nothing


def parse_filter(text: str) -> Filter:
    """``"I<=0.02"`` -> :class:`Filter`; an error naming the filter and the forms."""
    m = _FILTER.match(text)
    if m is None or m.group("value") == "" or m.group("value")[0] in "<>=!":
        raise InputError(f"filter {text!r}: expected KEY=VALUE, KEY!=VALUE, KEY<=VALUE, "
                         f"KEY>=VALUE, KEY<VALUE or KEY>VALUE")
    v = m.group("value")
    return Filter(m.group("key"), m.group("op"), v, _number(v))


def _filters(args: Iterable[str], kwargs: dict) -> list[Filter]:
    out = [parse_filter(a) for a in args]
    for k, v in kwargs.items():
        text = ("true" if v else "false") if isinstance(v, bool) else str(v)
        out.append(Filter(k, "=", text, _number(text)))
    return out


def known_keys(con: sqlite3.Connection) -> list[str]:
    """Every key some row of the index has (``path`` and ``kind`` too)."""
    return ["kind", "path"] + [k for (k,) in con.execute(
        "SELECT DISTINCT key FROM params ORDER BY key")]


def _unknown(bad: list[str], known: list[str], root: Path) -> UnknownKeyError:
    return UnknownKeyError(f"unknown key{'s' if len(bad) > 1 else ''} {', '.join(bad)}: no "
                           f"row of the run index {index_path(root)} has "
                           f"{'them' if len(bad) > 1 else 'it'}; the known keys: "
                           f"{', '.join(known)}")


def _select(filters: list[Filter]) -> tuple[str, list]:
    """The query of the paths of the entries every filter matches, and its arguments."""
    where, args = [], []
    for f in filters:
        if f.key in ("path", "kind"):
            cond, a = f.sql(f"e.{f.key}")
            where.append(cond)
        else:
            cond, a = f.sql()
            where.append(f"e.path IN (SELECT path FROM params WHERE key = ? AND {cond})")
            a = [f.key, *a]
        args += a
    return "SELECT e.path FROM entries e" + (
        " WHERE " + " AND ".join(where) if where else ""), args


def _typed(text: pd.Series, num: pd.Series) -> pd.Series:
    """A column as numbers when every value present is one (booleans as bool, integers as
    ``Int64`` beside the rows without the key), else its text."""
    present = text.notna()
    if not present.any() or num[present].isna().any():
        return text.astype(object).where(present, None)
    given = text[present].astype(str)
    if given.isin(["true", "false"]).all():
        return (text == "true").astype(object).where(present, None)
    if given.str.fullmatch(r"-?\d+").all():  # integers stay integers beside NaN
        return num.round().astype("Int64")
    return num.astype(float)


def find(root: str | Path, *filters: str, columns: Iterable[str] | None = None,
         refresh_first: bool = True, **equal) -> pd.DataFrame:
    """The rows of the run index of ``root`` that match every filter, one per directory.

    Parameters
    ----------
    root : path-like
        The index's root (its index created when missing).
    *filters : str
        ``"KEY=VALUE"``, ``"KEY<=VALUE"``, ... (module docstring).
    columns : iterable of str, optional
        The columns returned (``path`` first always); default every key of the rows found,
        :data:`FRONT` first.
    refresh_first : bool
        Record new and changed directories and drop vanished ones first
        (:func:`analysis.runs.index.refresh`): the rows are those of the directories now.
    **equal
        ``KEY=VALUE`` filters as keywords (``material="corundum"``).

    Returns
    -------
    pandas.DataFrame
        ``path`` (relative to ``root``), ``kind`` and the keys; numbers as numbers.

    Raises
    ------
    UnknownKeyError
        A filter or a column names a key no row has (the message lists the known ones).
    """
    root = Path(root)
    parsed = _filters(filters, equal)
    if refresh_first:
        try:
            refresh(root)
        except (sqlite3.OperationalError, PermissionError) as exc:
            if not index_path(root).is_file():
                raise
            # a read-only root: the index as it is (what it misses is not shown)
            log.warning("run index %s not brought up to date (%s): its rows as recorded",
                        index_path(root), exc)
    with connect(root, create=False) as con:
        known = known_keys(con)
        cols = list(columns) if columns is not None else None
        bad = sorted({f.key for f in parsed} - set(known) | set(cols or ()) - set(known))
        if bad:
            raise _unknown(bad, known, root)
        sel, args = _select(parsed)
        entries = pd.read_sql_query(f"SELECT e.path, e.kind FROM entries e WHERE e.path IN "
                                    f"({sel}) ORDER BY e.path", con, params=args)
        long = pd.read_sql_query(f"SELECT p.path, p.key, p.num, p.text FROM params p WHERE "
                                 f"p.path IN ({sel})", con, params=args)
    text = long.pivot(index="path", columns="key", values="text").reindex(entries["path"])
    num = long.pivot(index="path", columns="key", values="num").reindex(entries["path"])
    df = pd.concat([entries.set_index("path")["kind"]] + [
        _typed(text[c], num[c]).rename(c) for c in text.columns], axis=1)
    df = df.rename_axis("path").reset_index()
    front = [c for c in FRONT if c in df.columns]
    order = front + sorted(c for c in df.columns if c not in front)
    if cols is not None:
        order = ["path"] + [c for c in cols if c != "path"]
        df = df.reindex(columns=order)
    return df[order].reset_index(drop=True)
