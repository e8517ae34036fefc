"""A persistent numba cache directory for the ``splitbottom`` command.

numba caches compiled kernels beside their source files unless ``NUMBA_CACHE_DIR`` is set;
dask workers (:class:`analysis.sweep.engine.NumbaCachePlugin`) copy a *base* cache directory to
start warm.  :func:`ensure_cache_dir` gives the command one base for the parent and its workers
— ``$NUMBA_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/splitbottom/numba`` (``~/.cache``) —
so kernels compiled once are loaded by every later command and every worker.  numba reads the
variable when it is first imported, so this must run before any kernel module is imported.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["default_cache_dir", "ensure_cache_dir"]


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/splitbottom/numba`` (``~/.cache/splitbottom/numba``)."""
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "splitbottom" / "numba"


def ensure_cache_dir() -> str | None:
    """Set ``NUMBA_CACHE_DIR`` to the default when unset and numba is not imported yet.

    Returns
    -------
    str or None
        The cache directory in force, or None when numba was imported before without one (it
        then keeps caching beside the sources).
    """
    current = os.environ.get("NUMBA_CACHE_DIR")
    if current:
        return current
    if "numba" in sys.modules:
        return None
    path = default_cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # read-only home: numba caches beside the sources as before
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    return str(path)
