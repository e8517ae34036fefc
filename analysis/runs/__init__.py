"""The run index: every run, ensemble, band-model run and calibration under a root, recorded
in one SQLite file at the root with its case parameters, provenance and key results, and
queried by any key (``splitbottom runs find KEY=VALUE ...``).

>>> from analysis import runs
>>> runs.find("runs", "I<=0.02", material="corundum")     # doctest: +SKIP

The directories stay the truth; the index is rebuilt from them (:func:`rebuild`) and brought
up to date before every query (:func:`refresh`).  Which root: the nearest ancestor holding an
index, else the runs root of the command (:func:`index_root`; ``docs/runs.rst``).
"""

from __future__ import annotations

from .index import (
    INDEX_NAME,
    default_root,
    index_path,
    index_root,
    rebuild,
    record,
    record_quietly,
    refresh,
    runs_root_of,
)
from .query import FRONT, UnknownKeyError, find, known_keys, parse_filter
from .scan import ALIASES, KINDS, describe, kind_of

__all__ = ["ALIASES", "FRONT", "INDEX_NAME", "KINDS", "UnknownKeyError", "default_root",
           "describe", "find", "known_keys",
           "index_path", "index_root", "kind_of", "parse_filter", "rebuild", "record",
           "record_quietly", "refresh", "runs_root_of"]
