"""Shipped case presets: ``<name>.toml`` files in this package directory.

Each preset may carry a ``[preset]`` table that is not part of the case: ``expected_runtime_s``
(measured wall time of settle + all stages on 2 cores, one MPI rank, see the README for the
command).  :func:`dem_cases.case.list_presets` reads it; the case loader ignores it.

This package knows files only (it imports nothing of :mod:`dem_cases`), so that
:meth:`dem_cases.case.Case.from_preset` can find a preset without an import cycle.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DEMO_PRESET", "preset_names", "preset_path"]

#: The preset of ``make demo`` (``splitbottom demo``): 4 realizations of 3198 spheres in the
#: calibration preset's straight cell (5 × 36 d, H = 15.6 d), sheared 30 d (γ ≈ 2.5); the
#: former 4 × 30 d cell did not calibrate at R = 1024 (docs/science/calibration.rst, "The demo").
DEMO_PRESET = "demo_glass_beads_straight"

_DIR = Path(__file__).parent


def preset_path(name: str) -> Path:
    """Path of the preset ``name``; ValueError listing the presets when unknown."""
    path = _DIR / f"{name}.toml"
    if not path.is_file():
        names = ", ".join(preset_names())
        raise ValueError(f"preset: unknown name {name!r}; known presets: {names}")
    return path


def preset_names() -> list[str]:
    """The names of the shipped presets, sorted."""
    return sorted(p.stem for p in _DIR.glob("*.toml"))
