"""Shared helpers of the dem_cases unit tests: the golden base cases and a field setter."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent.parent / "dem_cases" / "golden"
BASE = tomllib.loads((GOLDEN / "unit_straight.toml").read_text())
CYL = tomllib.loads((GOLDEN / "unit_cylinder.toml").read_text())


def with_(base: dict, path: str, value) -> dict:
    """Copy of ``base`` with ``section.key`` set (value ``...`` deletes it)."""
    d = copy.deepcopy(base)
    *secs, key = path.split(".")
    target = d
    for s in secs:
        target = target[s]
    if value is ...:
        target.pop(key, None)
    else:
        target[key] = value
    return d
