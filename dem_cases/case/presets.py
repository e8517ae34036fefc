"""The shipped presets as cases: :func:`list_presets` (the files: :mod:`dem_cases.presets`)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass

from ..presets import preset_names, preset_path
from .core import Case

__all__ = ["PresetInfo", "list_presets"]


@dataclass(frozen=True)
class PresetInfo:
    """Name, description, grain count and measured run time of a preset."""

    name: str
    description: str
    n_grains: int
    expected_runtime_s: float | None


def list_presets() -> list[PresetInfo]:
    """All shipped presets, sorted by name."""
    out = []
    for path in sorted(preset_path(n) for n in preset_names()):
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
        meta = raw.get("preset", {})
        case = Case.from_toml(path)
        out.append(PresetInfo(case.name, case.description, case.n_grains,
                              meta.get("expected_runtime_s")))
    return out
