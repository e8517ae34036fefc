"""Shipped case presets: ``<name>.toml`` files in this package directory.

Each preset may carry a ``[preset]`` table that is not part of the case: ``expected_runtime_s``
(measured wall time of settle + all stages on 2 cores, one MPI rank, see the README for the
command).  :func:`list_presets` reads it; the case loader ignores it.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["PresetInfo", "list_presets", "preset_path"]

_DIR = Path(__file__).parent


@dataclass(frozen=True)
class PresetInfo:
    """Name, description, grain count and measured run time of a preset."""

    name: str
    description: str
    n_grains: int
    expected_runtime_s: float | None


def preset_path(name: str) -> Path:
    """Path of the preset ``name``; ValueError listing the presets when unknown."""
    path = _DIR / f"{name}.toml"
    if not path.is_file():
        names = ", ".join(p.stem for p in sorted(_DIR.glob("*.toml")))
        raise ValueError(f"preset: unknown name {name!r}; known presets: {names}")
    return path


def list_presets() -> list[PresetInfo]:
    """All shipped presets, sorted by name."""
    from ..case import Case

    out = []
    for path in sorted(_DIR.glob("*.toml")):
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
        meta = raw.get("preset", {})
        case = Case.from_toml(path)
        out.append(PresetInfo(case.name, case.description, case.n_grains,
                              meta.get("expected_runtime_s")))
    return out
