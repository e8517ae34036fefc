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

import dataclasses
from pathlib import Path
from typing import Annotated, Any, Literal

from numba import config as numba_config
from pydantic import ConfigDict, Field, StrictInt, TypeAdapter, ValidationError, field_validator
from pydantic.dataclasses import dataclass

import bandmodel
from analysis.band.stationary import STATIONARY_FRACTION
from bandmodel.model import BATCH, BATCH_MEMORY
from splitbase import environment
from splitbase.errors import OverBudget
from splitbase.files import read_toml
from splitbase.validation import errors_by_field

__all__ = ["AnalysisOptions", "BandConfig", "BudgetExceeded", "ConfigError", "TIME_BUDGET_H",
           "check_time", "estimate_bytes", "estimate_seconds", "load_config", "memory_limit",
           "parse_config", "time_budget"]


class ConfigError(ValueError):
    """A band-model configuration field is missing, unknown or out of range."""


class BudgetExceeded(OverBudget, ConfigError):
    """A run whose estimated time exceeds the budget (:func:`check_time`; ``force`` runs it
    anyway) or whose estimated memory exceeds the limit (only a larger
    ``$SPLITBOTTOM_MEMORY_LIMIT_GB`` lets it run)."""


_Count = Annotated[StrictInt, Field(ge=1)]
_FORBID = ConfigDict(extra="forbid")


@dataclass(frozen=True, config=_FORBID)
class AnalysisOptions:
    """How a run is analysed (see the module docstring for the fields).

    A pydantic dataclass: the fields are validated on construction (integers strictly, no
    bools), :class:`pydantic.ValidationError` on bad values; :func:`parse_config` turns that
    into a :class:`ConfigError` naming the field.
    """

    events: Literal["all", "every", "log"] = "log"
    n_events: _Count = 200
    every: _Count = 10
    block: _Count = 1
    stationary_fraction: Annotated[float, Field(gt=0, le=1, strict=True)] = STATIONARY_FRACTION
    profile_events: tuple[_Count, ...] = ()

    @field_validator("profile_events", mode="before")
    @classmethod
    def _list_from_table(cls, value, info):
        # a configuration table gives a list; anything else there is not a list of events
        if (info.context or {}).get("table") and not isinstance(value, list):
            raise ValueError("not a list")
        return value

    def selection(self) -> dict[str, Any]:
        """Keyword arguments for :meth:`analysis.band.BandRun.wgamma`.

        Returns
        -------
        dict
            ``n_log`` or ``every`` (by :attr:`events`) and ``block``.
        """
        if self.events == "log":
            return {"n_log": self.n_events, "block": self.block}
        if self.events == "every":
            return {"every": self.every, "block": self.block}
        return {"block": self.block}

    def to_dict(self) -> dict[str, Any]:
        """The options as a TOML-serialisable dict (``profile_events`` as a list).

        Returns
        -------
        dict
        """
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["profile_events"] = list(self.profile_events)
        return d


@dataclass(frozen=True, config=ConfigDict(extra="forbid", arbitrary_types_allowed=True))
class BandConfig:
    """A validated configuration: model parameters, seed and analysis options.

    Attributes
    ----------
    params : bandmodel.BandParams
        The model parameters.
    seed : int
        Ensemble seed (>= 0).
    analysis : AnalysisOptions
    """

    params: Any
    seed: Annotated[StrictInt, Field(ge=0)] = 0
    analysis: AnalysisOptions = dataclasses.field(default_factory=AnalysisOptions)

    def to_toml_dict(self) -> dict[str, Any]:
        """A TOML-serialisable dict (``None`` entries dropped, tuples as lists).

        Returns
        -------
        dict
            Tables ``model``, ``run`` and ``analysis``.
        """
        model = {
            k: (list(v) if isinstance(v, tuple) else v)
            for k, v in self.params.to_dict().items()
            if v is not None
        }
        return {"model": model, "run": {"seed": self.seed}, "analysis": self.analysis.to_dict()}


_TABLES = {"model", "run", "analysis"}
_Table = Annotated[dict, Field(strict=True, default_factory=dict)]


@dataclass(frozen=True, config=_FORBID)
class _Tables:
    """The top level of a configuration: three optional tables."""

    model: _Table
    run: _Table
    analysis: _Table


@dataclass(frozen=True, config=_FORBID)
class _RunTable:
    """The ``[run]`` table."""

    seed: Annotated[StrictInt, Field(ge=0)] = 0


def _errors(cls, data: dict, **context) -> tuple[Any, dict[str, list[dict]]]:
    """Validate ``data`` as ``cls``; (instance or None, errors grouped by top-level field).

    Unknown fields are grouped under ``"__extra__"``.
    """
    try:
        return TypeAdapter(cls).validate_python(data, context=context), {}
    except ValidationError as exc:
        return None, errors_by_field(exc, extra="__extra__")


def _int_message(table: str, key: str, err: dict) -> str:
    """Today's message of an integer field: type first, then the lower bound."""
    if err["type"] == "greater_than_equal":
        return f"[{table}].{key} must be >= {err['ctx']['ge']}, got {err['input']}"
    return f"[{table}].{key} must be an integer, got {err['input']!r}"


def _check_tables(data: dict, source: str) -> None:
    _, errs = _errors(_Tables, data)
    if "__extra__" in errs:
        unknown = sorted(str(e["loc"][0]) for e in errs["__extra__"])
        raise ConfigError(f"{source}: unknown table(s) {unknown}; allowed: {sorted(_TABLES)}")
    for t in ("model", "run", "analysis"):
        if t in errs:
            raise ConfigError(f"{source}: [{t}] must be a table")


def _parse_run(run: dict, source: str) -> int:
    parsed, errs = _errors(_RunTable, run)
    if "seed" in errs:
        raise ConfigError(_int_message("run", "seed", errs["seed"][0]))
    if "__extra__" in errs:
        unknown = sorted(str(e["loc"][0]) for e in errs["__extra__"])
        raise ConfigError(f"{source}: unknown field(s) [run].{unknown}; allowed: ['seed']")
    return parsed.seed


def _analysis_error(errs: dict, keys, source: str) -> None:
    """Raise today's message for the first of ``keys`` with an error."""
    for key in keys:
        if key not in errs:
            continue
        err = errs[key][0]
        if key == "__extra__":
            extra = sorted(str(e["loc"][0]) for e in errs[key])
            allowed = sorted(AnalysisOptions.__dataclass_fields__)
            raise ConfigError(
                f"{source}: unknown field(s) [analysis].{extra}; allowed: {allowed}"
            )
        if key == "events":
            raise ConfigError(
                f"{source}: [analysis].events must be 'all', 'every' or 'log', "
                f"got {err['input']!r}"
            )
        if key == "stationary_fraction":
            raise ConfigError(
                f"{source}: [analysis].stationary_fraction must be a number in (0, 1], "
                f"got {err['input']!r}"
            )
        if key == "profile_events":
            if len(err["loc"]) < 2:
                raise ConfigError(
                    f"{source}: [analysis].profile_events must be a list of events"
                )
            raise ConfigError(_int_message("analysis", "profile_events[]", err))
        raise ConfigError(_int_message("analysis", key, err))


def _parse_model(model: dict, source: str):
    model = dict(model)
    if "snapshot_events" in model and isinstance(model["snapshot_events"], list):
        model["snapshot_events"] = tuple(model["snapshot_events"])
    try:
        return bandmodel.BandParams.from_dict(model)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{source}: [model] {exc}") from exc


def parse_config(data: dict[str, Any], source: str = "config") -> BandConfig:
    """Validate a configuration dict (as read from TOML).

    The checks (and so the first error reported) run in a fixed order: tables, ``[run]``,
    unknown ``[analysis]`` fields, ``events``, ``stationary_fraction``, ``[model]``
    (:meth:`bandmodel.BandParams.from_dict`), ``profile_events``, the integer options,
    ``surface_hist``.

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
    _check_tables(data, source)
    seed = _parse_run(data.get("run", {}), source)
    opts, errs = _errors(AnalysisOptions, dict(data.get("analysis", {})), table=True)
    _analysis_error(errs, ("__extra__", "events", "stationary_fraction"), source)
    params = _parse_model(data.get("model", {}), source)
    _analysis_error(errs, ("profile_events",), source)
    prof = opts.profile_events if opts is not None else ()
    if opts is None:  # only integer options are left failing; the range check comes first
        prof = tuple(data["analysis"].get("profile_events", ()))
    if prof and max(prof) > params.T:
        raise ConfigError(
            f"{source}: [analysis].profile_events must lie in 1..T = {params.T}, got {max(prof)}"
        )
    _analysis_error(errs, ("n_events", "every", "block"), source)
    if not params.surface_hist:
        raise ConfigError(f"{source}: [model].surface_hist must be true: w(γ) needs it")
    _check_memory(params, source)
    return BandConfig(params=params, seed=seed, analysis=opts)


#: bytes per lattice site of one solver thread's work arrays and of one realization's state
#: (bandmodel.model); H = 1500, R = 2 measured 1.06 GB peak RSS against 1.44 GB estimated
_SOLVER_BYTES_PER_SITE, _STATE_BYTES_PER_SITE = 16, 64


def estimate_bytes(params) -> int:
    """Memory a band-model run of ``params`` needs (bytes, an upper estimate).

    The batch's realization states (batch size as :func:`bandmodel.run` picks it), each
    solver thread's work arrays and the recorded histograms.
    """
    H, W, T = int(params.H), int(params.W), int(params.T)
    site = H * (W + 2)
    batch = max(1, min(BATCH, int(params.R), BATCH_MEMORY // (_STATE_BYTES_PER_SITE * site)))
    threads = int(numba_config.NUMBA_NUM_THREADS)
    R = int(params.R)
    out = 8 * T * W + 8 * R * T  # surface histogram, path costs
    if params.bulk_every:
        out += 8 * len(params.bulk_events) * H * W
    if params.zone_stats:
        out += 2 * 4 * R * H * W
    return batch * _STATE_BYTES_PER_SITE * site + threads * _SOLVER_BYTES_PER_SITE * site + out


def memory_limit() -> int:
    """Bytes a band-model run may use (:func:`splitbase.environment.memory_limit`:
    ``$SPLITBOTTOM_MEMORY_LIMIT_GB`` GiB, else half of this machine's memory)."""
    try:
        return environment.memory_limit()
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _check_memory(params, source: str) -> None:
    need, limit = estimate_bytes(params), memory_limit()
    if need > limit:
        R, T = int(params.R), int(params.T)
        per_r = 8 * T + (8 * int(params.H) * int(params.W) if params.zone_stats else 0)
        big_r = R * per_r > need / 2  # the per-realization outputs dominate
        fix = (f"fewer realizations R (each keeps {per_r / 2**20:.3g} MiB of results)" if big_r
               else "a smaller lattice H, W or fewer events T")
        raise BudgetExceeded(
            f"{source}: [model] H = {params.H}, W = {params.W}, R = {params.R}, T = "
            f"{params.T} would need about {need / 2**30:.3g} GiB, above the limit of "
            f"{limit / 2**30:.3g} GiB (half of this machine's memory, or "
            f"$SPLITBOTTOM_MEMORY_LIMIT_GB); expected {fix}")


#: Default time budget of one band-model run, hours ($SPLITBOTTOM_TIME_BUDGET_H overrides it).
TIME_BUDGET_H = environment.TIME_BUDGET_H


def estimate_seconds(params) -> float:
    """Wall time a band-model run of ``params`` may take (seconds, a generous estimate).

    ``R * T`` events at :func:`bandmodel.model.event_seconds` each, the realizations of a
    batch spread over numba's threads (``splitbottom bench band_chunks`` compares the
    estimate with measured events).
    """
    H, W, R, T = int(params.H), int(params.W), int(params.R), int(params.T)
    site = H * (W + 2)
    batch = max(1, min(BATCH, R, BATCH_MEMORY // (_STATE_BYTES_PER_SITE * site)))
    par = max(1, min(batch, int(numba_config.NUMBA_NUM_THREADS)))
    return R * T * bandmodel.model.event_seconds(H, W) / par


def time_budget() -> float:
    """Seconds a band-model run may be estimated to take without ``--force``
    (:func:`splitbase.environment.time_budget`)."""
    try:
        return environment.time_budget()
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def check_time(params, source: str = "config", force: bool = False,
               flag: str | None = "--force") -> float:
    """Refuse a run whose :func:`estimate_seconds` exceeds :func:`time_budget` (unless
    ``force``); the estimate, seconds.  ``flag``: the option that forces it, named in the
    message (None: there is none, only $SPLITBOTTOM_TIME_BUDGET_H).

    Raises
    ------
    BudgetExceeded
        A :class:`ConfigError` naming ``H``, ``W``, ``R``, ``T``, the estimate and the budget.
    """
    est, budget = estimate_seconds(params), time_budget()
    if est > budget and not force:
        raise BudgetExceeded(
            f"{source}: [model] H = {params.H}, W = {params.W}, R = {params.R}, T = "
            f"{params.T} would take about {environment.duration(est)} (estimated), above the "
            f"budget of {environment.duration(budget)} ($SPLITBOTTOM_TIME_BUDGET_H); expected a "
            f"smaller lattice, fewer realizations R or events T"
            + (f", or {flag} to run it anyway" if flag else ""))
    return est


def load_config(path: str | Path) -> BandConfig:
    """Read and validate a TOML configuration file (see :func:`parse_config`).

    Raises
    ------
    ConfigError
        For a missing or malformed file and for invalid fields.
    """
    path = Path(path)
    try:
        data = read_toml(path, ConfigError)
    except FileNotFoundError as exc:
        raise ConfigError(f"config file not found: {path}") from exc
    if not data.get("model"):
        raise ConfigError(f"{path}: no [model] table, or an empty one: a configuration names "
                          f"at least the lattice and distributions it runs, e.g. [model] H, "
                          f"m_p, sigma_p, m_r, sigma_r, R, T (see examples/band.toml); tables "
                          f"allowed: {sorted(_TABLES)}")
    return parse_config(data, source=str(path))
