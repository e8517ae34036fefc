"""TOML run configurations of the band model (``splitbottom band run CONFIG.toml``).

A configuration has three tables; every field is optional except what the model requires::

    [model]          # bandmodel.BandParams fields (H, W, geometry, m_p, sigma_p, ..., R, T)
    H = 30
    [run]
    seed = 0
    [analysis]
    events = "log"               # "all" | "every" | "log": which events get an erf fit
    n_events = 200               # for "log": about this many log-spaced events
    every = 10                   # for "every": every k-th event
    block = 1                    # average each profile over this many consecutive events
    stationary_fraction = 0.25   # last fraction of the run defining the stationary zone
    profile_events = []          # events whose profiles are plotted/saved (default: 4 spread)

Errors are :class:`ConfigError` (a ValueError) naming the table and field.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.band.stationary import STATIONARY_FRACTION

__all__ = ["AnalysisOptions", "BandConfig", "ConfigError", "load_config", "parse_config"]


class ConfigError(ValueError):
    """A band-model configuration field is missing, unknown or out of range."""


@dataclass(frozen=True)
class AnalysisOptions:
    """How a run is analysed (see the module docstring for the fields)."""

    events: str = "log"
    n_events: int = 200
    every: int = 10
    block: int = 1
    stationary_fraction: float = STATIONARY_FRACTION
    profile_events: tuple[int, ...] = ()

    def selection(self) -> dict[str, Any]:
        """Keyword arguments for :meth:`analysis.band.BandRun.wgamma`."""
        if self.events == "log":
            return {"n_log": self.n_events, "block": self.block}
        if self.events == "every":
            return {"every": self.every, "block": self.block}
        return {"block": self.block}

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["profile_events"] = list(self.profile_events)
        return d


@dataclass(frozen=True)
class BandConfig:
    """A validated configuration: model parameters, seed and analysis options."""

    params: Any
    seed: int = 0
    analysis: AnalysisOptions = field(default_factory=AnalysisOptions)

    def to_toml_dict(self) -> dict[str, Any]:
        """A TOML-serialisable dict (``None`` entries dropped, tuples as lists)."""
        model = {
            k: (list(v) if isinstance(v, tuple) else v)
            for k, v in self.params.to_dict().items()
            if v is not None
        }
        return {"model": model, "run": {"seed": self.seed}, "analysis": self.analysis.to_dict()}


_TABLES = {"model", "run", "analysis"}


def _int(table: str, key: str, value, lo: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"[{table}].{key} must be an integer, got {value!r}")
    if lo is not None and value < lo:
        raise ConfigError(f"[{table}].{key} must be >= {lo}, got {value}")
    return value


def parse_config(data: dict[str, Any], source: str = "config") -> BandConfig:
    """Validate a configuration dict (as read from TOML).

    Parameters
    ----------
    data : dict
        Tables ``model``, ``run``, ``analysis``.
    source : str
        Name used in error messages (the file name).

    Returns
    -------
    BandConfig

    Raises
    ------
    ConfigError
        Naming the offending ``[table].field`` and the allowed values.
    """
    import bandmodel

    unknown = set(data) - _TABLES
    if unknown:
        raise ConfigError(
            f"{source}: unknown table(s) {sorted(unknown)}; allowed: {sorted(_TABLES)}"
        )
    for t in _TABLES & set(data):
        if not isinstance(data[t], dict):
            raise ConfigError(f"{source}: [{t}] must be a table")
    run = dict(data.get("run", {}))
    seed = _int("run", "seed", run.pop("seed", 0), 0)
    if run:
        raise ConfigError(f"{source}: unknown field(s) [run].{sorted(run)}; allowed: ['seed']")

    ana = dict(data.get("analysis", {}))
    allowed = set(AnalysisOptions.__dataclass_fields__)
    extra = set(ana) - allowed
    if extra:
        raise ConfigError(
            f"{source}: unknown field(s) [analysis].{sorted(extra)}; allowed: {sorted(allowed)}"
        )
    events = ana.get("events", "log")
    if events not in ("all", "every", "log"):
        raise ConfigError(
            f"{source}: [analysis].events must be 'all', 'every' or 'log', got {events!r}"
        )
    frac = ana.get("stationary_fraction", STATIONARY_FRACTION)
    if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0 < frac <= 1:
        raise ConfigError(
            f"{source}: [analysis].stationary_fraction must be a number in (0, 1], got {frac!r}"
        )
    model = dict(data.get("model", {}))
    if "snapshot_events" in model and isinstance(model["snapshot_events"], list):
        model["snapshot_events"] = tuple(model["snapshot_events"])
    try:
        params = bandmodel.BandParams.from_dict(model)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{source}: [model] {exc}") from exc

    prof = ana.get("profile_events", [])
    if not isinstance(prof, list):
        raise ConfigError(f"{source}: [analysis].profile_events must be a list of events")
    prof = tuple(_int("analysis", "profile_events[]", e, 1) for e in prof)
    if prof and max(prof) > params.T:
        raise ConfigError(
            f"{source}: [analysis].profile_events must lie in 1..T = {params.T}, got {max(prof)}"
        )
    opts = AnalysisOptions(
        events=events,
        n_events=_int("analysis", "n_events", ana.get("n_events", 200), 1),
        every=_int("analysis", "every", ana.get("every", 10), 1),
        block=_int("analysis", "block", ana.get("block", 1), 1),
        stationary_fraction=float(frac),
        profile_events=prof,
    )
    if not params.surface_hist:
        raise ConfigError(f"{source}: [model].surface_hist must be true: w(γ) needs it")
    return BandConfig(params=params, seed=seed, analysis=opts)


def load_config(path: str | Path) -> BandConfig:
    """Read and validate a TOML configuration file (see :func:`parse_config`).

    Raises
    ------
    ConfigError
        For a missing or malformed file and for invalid fields.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError as exc:
        raise ConfigError(f"config file not found: {path}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    return parse_config(data, source=str(path))
