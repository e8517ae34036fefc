"""Whether the band-model kernels are in numba's on-disk cache, and one line when they are not.

numba compiles a kernel on its first call in a process unless ``$NUMBA_CACHE_DIR`` (or the
directory beside the sources) holds it already; the ensemble kernel
:func:`bandmodel._events.run_chunk` takes tens of seconds to compile, silently.
:func:`announce` tells the user once per process, on stderr (a WARNING of this module's logger,
which Python prints even when logging is not configured), when the cache is cold:
:func:`cache_is_cold` reads the kernels' index files through numba's own cache object (an
index written for another version of the source does not count).  :func:`bandmodel.run` calls
:func:`announce` before its first kernel call; :mod:`bandmodel.warm` compiles everything once.
"""

from __future__ import annotations

import logging

__all__ = ["MESSAGE", "announce", "cache_is_cold"]

log = logging.getLogger(__name__)

#: The line logged before a first compilation (``python -m bandmodel.warm`` prints the time it
#: took).
MESSAGE = "compiling the band-model kernels, once, ~40 s"

_announced = False


def _kernels():
    from bandmodel import _events

    return (_events.prepare, _events.run_chunk)


def cache_is_cold() -> bool:
    """Whether the first ensemble run of this process will compile the kernels.

    True when a kernel is neither compiled in this process nor indexed in numba's cache for
    the current source (the index numba keeps per kernel and cache directory, with the source
    file's stamp).  False when numba's cache internals are not the expected ones (nothing is
    said then rather than something wrong).
    """
    for disp in _kernels():
        if disp.signatures:
            continue
        cache_file = getattr(getattr(disp, "_cache", None), "_cache_file", None)
        load = getattr(cache_file, "_load_index", None)
        if load is None:
            return False
        try:
            if not load():
                return True
        except Exception:  # an unreadable index: numba recompiles
            return True
    return False


def announce() -> bool:
    """Log :data:`MESSAGE` once per process when the cache is cold; whether it was logged."""
    global _announced
    if _announced or not cache_is_cold():
        return False
    _announced = True
    log.warning(MESSAGE)
    return True
