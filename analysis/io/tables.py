"""CSV tables that splitbottom wrote and reads back (analysis tables, realizations, curves)."""

from __future__ import annotations

import os

import pandas as pd

__all__ = ["read_table"]


def read_table(path: str | os.PathLike, **kwargs) -> pd.DataFrame:
    """:func:`pandas.read_csv` of ``path``; an unreadable file (binary, not UTF-8, empty, not
    a table) raises ValueError naming the file instead of a bare codec or parser error.

    Parameters
    ----------
    path : path-like
    **kwargs
        Passed to :func:`pandas.read_csv`.
    """
    try:
        return pd.read_csv(path, **kwargs)
    except (UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        kind = "not UTF-8 text" if isinstance(exc, UnicodeDecodeError) else "not a CSV table"
        raise ValueError(f"{path}: cannot read it as a CSV table ({kind}: {exc}); expected the "
                         f"table splitbottom writes there (rerun the command that wrote it)"
                         ) from None
