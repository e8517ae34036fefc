"""Small band-model sweeps, as the sweep, run-index and command-line tests write them.

A sweep file of band points only (no DEM case): ``[band.model]`` on a small lattice, one seed,
a grid over σ_r and optionally extra ``[[points]]``.  The defaults (H = 6, R = 4, T = 20,
σ_r 0.1 and 0.3, seed 3) run in about a second a point once numba's cache is warm.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from analysis.sweep.runner import SweepResult, run_sweep
from analysis.sweep.spec import load_sweep

__all__ = ["band_sweep_text", "run_band_sweep", "write_band_sweep"]


def band_sweep_text(sigmas: Sequence[float] = (0.1, 0.3), *, seed: int = 3, H: int = 6,
                    R: int = 4, T: int = 20, refresh: str | None = "path+neighbours",
                    shards: int | None = None,
                    points: Sequence[Mapping[str, float]] = ()) -> str:
    """The sweep file's text: a grid over ``model.sigma_r`` = ``sigmas``, then one
    ``[[points]]`` table per mapping in ``points`` (keys as ``model.H``); ``refresh`` None
    leaves the model's default, ``shards`` None the sweep's."""
    model = [f"H = {H}", f"R = {R}", f"T = {T}"]
    if refresh is not None:
        model.append(f'refresh = "{refresh}"')
    lines = ["[sweep]", *([f"shards = {shards}"] if shards is not None else []),
             "[band.model]", *model, "[band.run]", f"seed = {seed}",
             "[grid]", f"model.sigma_r = {list(sigmas)}"]
    for point in points:
        lines += ["[[points]]", *(f"{k} = {v}" for k, v in point.items())]
    return "\n".join(lines) + "\n"


def write_band_sweep(path: Path, sigmas: Sequence[float] = (0.1, 0.3), **kw) -> Path:
    """:func:`band_sweep_text` written to ``path``; ``path``."""
    path.write_text(band_sweep_text(sigmas, **kw))
    return path


def run_band_sweep(root: Path, name: str, seed: int, sigmas: Sequence[float],
                   engine=None) -> SweepResult:
    """The sweep ``root/NAME.toml`` (written here) run into ``root/NAME``: in this process,
    or on ``engine`` (an :class:`analysis.sweep.engine.Engine`)."""
    path = write_band_sweep(root / f"{name}.toml", sigmas, seed=seed)
    return run_sweep(load_sweep(path), root / name, engine)
