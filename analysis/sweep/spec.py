"""The sweep file (``SWEEP.toml``) and its points, validated before anything runs.

A sweep file::

    [sweep]
    case = "tiny_spheres_straight"   # a preset, or a case TOML (path relative to this file)
    band = "band.toml"               # and/or a band-model configuration (or a [band] table)
    np = 1                           # MPI ranks (cores) of each DEM point
    analyze = true                   # analyse each DEM point on its worker
    shards = 2                       # shards of realizations of each band-model point

    [grid]                           # cartesian product of the lists
    material.friction = [0.3, 0.5]
    protocol.speed = [0.01, 0.02]

    [[points]]                       # and/or explicit points (after the grid's)
    material.friction = 0.4
    model.sigma_r = 0.3

A key names a case field (``geometry.*``, ``grains.*``, ``material.*``, ``protocol.*``,
``output.*`` or a top-level field such as ``seed``) or a band-model field (``model.*``,
``run.*``, ``analysis.*``).  Every point's case goes through the case validation
(:class:`dem_cases.case.Case`) and its band configuration through
:func:`analysis.band.config.parse_config`, so a bad value gets the case's message, prefixed
with the sweep file and the point.  Errors of the file itself raise :class:`SweepError` at
once; invalid points are collected (:attr:`Sweep.invalid`).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import Field, StrictBool, StrictInt, StrictStr

from analysis.band.config import ConfigError, check_time, parse_config
from dem_cases.case import SCHEMA, Case, CaseError
from dem_cases.case.schema import SECTIONS
from dem_cases.ensemble import EnsembleDir, default_ensemble_dir, realization_cases
from dem_cases.presets import preset_path
from splitbase.files import canonical_digest, read_toml
from splitbase.validation import ConfigModel

__all__ = ["BAND_TABLES", "Point", "Sweep", "SweepError", "SweepOptions", "load_sweep"]

#: First components of band-model keys.
BAND_TABLES = ("model", "run", "analysis")
_TOP = ("sweep", "grid", "points", "band")


class SweepError(ValueError):
    """An invalid sweep file or point; the message names the file, the point and the key."""


def _allowed(text: str) -> dict:
    return {"allowed": text}


class SweepOptions(ConfigModel):
    """The ``[sweep]`` table (see the module docstring): a :class:`ConfigModel`, so a bad
    value raises one :class:`ValueError` naming the key, the value and what is allowed, and an
    unknown key a :class:`TypeError`; :func:`load_sweep` reports either as a
    :class:`SweepError` naming the file."""

    name: StrictStr | None = Field(None, json_schema_extra=_allowed("a string"))
    case: StrictStr | None = Field(None, json_schema_extra=_allowed(
        "a preset name or a case TOML path"))
    band: StrictStr | None = Field(None, json_schema_extra=_allowed(
        "a band-model TOML path"))
    np: StrictInt = Field(1, ge=1, json_schema_extra=_allowed("an integer >= 1"))
    analyze: StrictBool = Field(True, json_schema_extra=_allowed("true or false"))
    shards: StrictInt = Field(2, ge=1, json_schema_extra=_allowed("an integer >= 1"))

    @classmethod
    def invalid_message(cls, name: str, value: Any) -> str:
        """``<key> = <value> is invalid: allowed ...`` (the key as the sweep file names it)."""
        return f"{name} = {value!r} is invalid: allowed {cls.allowed(name)}"


@dataclass
class Point:
    """One point of a sweep: its overrides, case and/or band configuration, and key.

    Attributes
    ----------
    index : int
        Position in the sweep (0-based).
    overrides : dict
        ``{dotted key: value}``.
    case : dem_cases.case.Case or None
        The validated case (None without a base case or when invalid).
    case_raw : dict or None
        The raw case mapping the task rebuilds it from.
    band : dict or None
        The band configuration (tables), validated.
    error : str or None
        The validation message of an invalid point.
    """

    index: int
    overrides: dict[str, Any]
    case: Case | None = None
    case_raw: dict | None = None
    band: dict | None = None
    error: str | None = None

    @property
    def label(self) -> str:
        """``key=value, ...`` (or ``base``)."""
        return ", ".join(f"{k}={v!r}" for k, v in self.overrides.items()) or "base"

    @property
    def key(self) -> str:
        """The point's content key: the case hash and/or the band configuration digest."""
        parts = []
        if self.case is not None:
            parts.append(self.case.hash())
        if self.band is not None:
            parts.append(canonical_digest(self.band))
        return "-".join(parts) or canonical_digest(self.overrides)

    @property
    def realizations(self) -> int:
        """DEM realizations of the point (the case's ``realizations``, default 1)."""
        return int(getattr(self.case, "realizations", 1) or 1)

    def run_dir(self, root: Path) -> Path | None:
        """The content-addressed run directory ``<root>/runs/<case name>-<case hash>``, or
        for ``realizations > 1`` the ensemble directory (``dem_cases.ensemble``)."""
        if self.case is None:
            return None
        if self.realizations > 1:
            return default_ensemble_dir(self.case, Path(root) / "runs")
        return Path(root) / "runs" / f"{self.case.name}-{self.case.hash()}"

    def dem_runs(self, root: Path, prepare: bool = False) -> list[tuple[dict, Path]]:
        """``(case mapping, run directory)`` of each DEM run of the point.

        One run, or each realization of an ensemble in its ensemble directory (``prepare``
        writes the ensemble's manifest; without it an ensemble not yet prepared has none).
        """
        rd = self.run_dir(root)
        if rd is None:
            return []
        if self.realizations == 1:
            return [(self.case_raw, rd)]
        cases = realization_cases(self.case)
        ed = EnsembleDir(rd)
        if prepare:
            ed.prepare(self.case, cases)
        elif not ed.exists():
            return []
        return list(zip((c.to_dict() for c in cases), ed.run_dirs(), strict=True))

    def band_dir(self, root: Path) -> Path | None:
        """``<root>/band/<digest of the configuration>``."""
        if self.band is None:
            return None
        return Path(root) / "band" / canonical_digest(self.band)


@dataclass
class Sweep:
    """A parsed sweep file: options, base case / band configuration, points.

    Attributes
    ----------
    path : Path
    options : SweepOptions
    digest : str
        Digest of the file's content (as parsed).
    points : list of Point
    """

    path: Path
    options: SweepOptions
    digest: str
    points: list[Point] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.options.name or self.path.stem

    @property
    def invalid(self) -> list[Point]:
        """The points whose validation failed."""
        return [p for p in self.points if p.error is not None]

    def check(self) -> None:
        """Raise :class:`SweepError` listing every invalid point (none: return)."""
        bad = self.invalid
        if bad:
            raise SweepError(f"{self.path}: {len(bad)} of {len(self.points)} points are "
                             "invalid:\n" + "\n".join(f"  {p.error}" for p in bad))


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _kind(key: str, src: Path) -> str:
    head = key.split(".", 1)[0]
    if head in BAND_TABLES:
        return "band"
    if head in SECTIONS or head in SCHEMA[""]:
        return "case"
    raise SweepError(
        f"{src}: unknown key {key!r}; expected a case field ({', '.join(s + '.' for s in SECTIONS)}"
        f" or one of {sorted(SCHEMA[''])}) or a band-model field "
        f"({', '.join(t + '.' for t in BAND_TABLES)})")


def _set(d: dict, key: str, value: Any) -> None:
    *path, last = key.split(".")
    node = d
    for i, part in enumerate(path):
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ValueError(f"{'.'.join(path[:i + 1])}: is not a table")
    node[last] = copy.deepcopy(value)


def _overrides(raw: dict, src: Path) -> list[dict[str, Any]]:
    """The points' overrides: the grid's cartesian product, then the explicit points."""
    grid = raw.get("grid", {})
    listed = raw.get("points", [])
    if not isinstance(grid, dict):
        raise SweepError(f"{src}: [grid] must be a table of lists")
    if not isinstance(listed, list) or not all(isinstance(p, dict) for p in listed):
        raise SweepError(f"{src}: points must be an array of tables ([[points]])")
    flat = _flatten(grid)
    for k, v in flat.items():
        if not isinstance(v, list) or not v:
            raise SweepError(f"{src}: [grid] {k} = {v!r}: expected a non-empty list of values")
    out = [dict(zip(flat, combo, strict=True)) for combo in itertools.product(*flat.values())]
    if not flat:
        out = [] if listed else [{}]
    out += [_flatten(p) for p in listed]
    for ov in out:
        for k in ov:
            _kind(k, src)
    return out


def _base_case(opts: SweepOptions, src: Path) -> dict | None:
    if opts.case is None:
        return None
    path = src.parent / opts.case
    if not (opts.case.endswith(".toml") or path.is_file()):
        try:
            path = preset_path(opts.case)
        except ValueError as exc:
            raise SweepError(f"{src}: [sweep] case: {exc}") from None
    if not path.is_file():
        raise SweepError(f"{src}: [sweep] case = {opts.case!r}: no such file {path}")
    raw = read_toml(path, SweepError)
    raw.pop("preset", None)
    return raw


def _base_band(raw: dict, opts: SweepOptions, src: Path) -> dict | None:
    if opts.band is not None and "band" in raw:
        raise SweepError(f"{src}: give [sweep] band = FILE or a [band] table, not both")
    if "band" in raw:
        if not isinstance(raw["band"], dict):
            raise SweepError(f"{src}: [band] must be a table")
        return copy.deepcopy(raw["band"])
    if opts.band is None:
        return None
    path = src.parent / opts.band
    try:
        return read_toml(path, SweepError)
    except OSError as exc:
        raise SweepError(f"{src}: [sweep] band = {opts.band!r}: {exc}") from None


def _point(i: int, ov: dict, case0: dict | None, band0: dict | None, src: Path,
           shards: int = 1) -> Point:
    """Apply the overrides and validate; a failure becomes the point's ``error``."""
    pt = Point(i, ov)
    where = f"{src}: point {i} ({pt.label})"
    case_ov = {k: v for k, v in ov.items() if _kind(k, src) == "case"}
    band_ov = {k: v for k, v in ov.items() if _kind(k, src) == "band"}
    if case_ov and case0 is None:
        pt.error = f"{where}: {sorted(case_ov)} override a case, but [sweep] names no case"
        return pt
    if band_ov and band0 is None:
        pt.error = f"{where}: {sorted(band_ov)} override a band model, but the sweep has none"
        return pt
    try:
        if case0 is not None:
            raw = copy.deepcopy(case0)
            for k, v in case_ov.items():
                _set(raw, k, v)
            pt.case, pt.case_raw = Case.from_dict(raw), raw
        if band0 is not None:
            band = copy.deepcopy(band0)
            for k, v in band_ov.items():
                _set(band, k, v)
            params = parse_config(band, source=where).params
            # each shard runs on a worker of its own: its share of the realizations
            check_time(dataclasses.replace(params, R=-(-params.R // shards)), where, flag=None)
            pt.band = band
    except (CaseError, ConfigError, ValueError, TypeError) as exc:
        msg = str(exc)
        pt.error = msg if msg.startswith(where) else f"{where}: {msg}"
        pt.case = pt.case_raw = pt.band = None
    return pt


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file and all its points.

    Parameters
    ----------
    path : path-like
        The sweep TOML.

    Returns
    -------
    Sweep
        Invalid points carry their message in ``error`` (:meth:`Sweep.check` raises them).

    Raises
    ------
    SweepError
        The file itself is invalid (not TOML, unknown table or key, bad ``[sweep]`` option,
        unknown base case).
    """
    src = Path(path)
    try:
        raw = read_toml(src, SweepError)
    except OSError as exc:
        raise SweepError(f"{src}: cannot read the sweep file: {exc}") from None
    unknown = sorted(set(raw) - set(_TOP))
    if unknown:
        raise SweepError(f"{src}: unknown table(s) {unknown}; allowed: {list(_TOP)}")
    table = raw.get("sweep", {})
    if not isinstance(table, dict):
        raise SweepError(f"{src}: [sweep] must be a table, got {table!r}")
    unknown = sorted(set(table) - set(SweepOptions.model_fields))
    if unknown:
        raise SweepError(f"{src}: [sweep] unknown key(s) {unknown}; allowed: "
                         f"{list(SweepOptions.model_fields)}")
    try:
        opts = SweepOptions(**table)
    except ValueError as exc:
        raise SweepError(f"{src}: [sweep] {exc}") from None
    case0, band0 = _base_case(opts, src), _base_band(raw, opts, src)
    if case0 is None and band0 is None:
        raise SweepError(f"{src}: [sweep] names no case and no band model: give case = PRESET "
                         "or FILE, and/or band = FILE (or a [band] table)")
    points = [_point(i, ov, case0, band0, src, opts.shards)
              for i, ov in enumerate(_overrides(raw, src))]
    return Sweep(src, opts, canonical_digest(raw), points)
