"""The baseline directory: small, human-readable, diffable files meant to be committed.

Layout (``BASELINE_DIR``)::

    regress.toml               index: schema, the cases (in order), when and with what recorded
    manifest.json              provenance of the directory (analysis.outputs.open_output)
    <case name>/baseline.toml  the case's identity (hash, key, source, seeds), LIGGGHTS
                               version, package version and commit, the strains of w(γ), and
                               per observable: mean, std, n, unit
    <case name>/case.toml      the case as recorded (the ensemble's base seed)
    <case name>/realizations.csv   one row per realization: index, seed, case hash, every
                               observable (the values the statistics come from)
    <case name>/phi_z.csv      packing fraction against height (last frame): z [d], mean,
                               std, n
    <case name>/exact.toml     what exact mode needs: the LIGGGHTS binary (path, SHA-256),
                               rank count, platform; per realization the seed, the rendered
                               inputs' SHA-256, the dumps' SHA-256 and every observable's
                               exact value (:mod:`analysis.regress.exact`)

The *key* of a case is the digest of its parameters without ``name``, ``description``,
``seed`` and ``realizations`` (:func:`case_key`): a check's realizations have other seeds, so
other case hashes, but the same key.  When the key differs, :func:`case_diff` lists the fields
that changed.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import tomli_w

from analysis.io.tables import read_table
from analysis.regress.exact import EXACT_FILE, ExactCase, read_exact
from analysis.regress.stats import Summary
from dem_cases.case import MODEL_VERSION, Case, CaseError, list_presets
from splitbase.errors import InputError
from splitbase.files import atomic_write_text, canonical_digest

__all__ = ["INDEX", "SCHEMA", "Baseline", "CaseBaseline", "RegressError", "RegressRunError",
           "case_diff",
           "case_key", "load_baseline", "resolve_case", "write_case_baseline", "write_index"]

INDEX = "regress.toml"
CASE_FILE = "baseline.toml"
SCHEMA = 1
#: case fields that do not change what a realization simulates, up to its seed
NOT_IN_KEY = ("name", "description", "seed", "realizations")


class RegressError(InputError):
    """A baseline that cannot be read or used, or a check that cannot be made from what it
    was given (an input error: the ``splitbottom`` command exits 2)."""


class RegressRunError(RuntimeError):
    """Realizations that did not complete (a failed run, not bad input: exit 1)."""


def case_key(case: Case) -> str:
    """12 hex digits of the case without name, description, seed and realizations (and with
    the model version): the same for every realization of an ensemble."""
    d = {k: v for k, v in case.to_dict().items() if k not in NOT_IN_KEY}
    return canonical_digest({"case": d, "timestep": case.timestep,
                             "model_version": MODEL_VERSION})


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def case_diff(old: Case, new: Case) -> list[str]:
    """Lines ``section.field: old -> new`` for every field that differs (name, description,
    seed and realizations left out), and the timestep when it differs."""
    a = {k: v for k, v in _flat(old.to_dict()).items() if k not in NOT_IN_KEY}
    b = {k: v for k, v in _flat(new.to_dict()).items() if k not in NOT_IN_KEY}
    lines = [f"{k}: {a.get(k, '(unset)')!r} -> {b.get(k, '(unset)')!r}"
             for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    if not math.isclose(old.timestep, new.timestep, rel_tol=1e-12):
        lines.append(f"timestep (derived): {old.timestep:.6g} s -> {new.timestep:.6g} s")
    return lines


def resolve_case(spec: str) -> tuple[Case, str]:
    """A case from a preset name or a case TOML file; returns (case, source) where source is
    ``preset:NAME`` or the file's path.

    Raises
    ------
    RegressError
        Neither a readable case file nor a preset (the message lists the presets).
    """
    if spec.startswith("preset:"):
        spec = spec.removeprefix("preset:")
        as_file = False
    else:
        as_file = spec.endswith(".toml") or os.sep in spec or Path(spec).is_file()
    try:
        if as_file:
            if not Path(spec).is_file():
                raise RegressError(f"case file {spec} does not exist")
            return Case.from_toml(spec), str(Path(spec))
        names = [p.name for p in list_presets()]
        if spec not in names:
            raise RegressError(f"{spec!r} is neither a case file nor a preset; presets: "
                               f"{', '.join(names)}")
        return Case.from_preset(spec), f"preset:{spec}"
    except CaseError as exc:
        raise RegressError(f"{spec}: {exc}") from exc


@dataclass
class CaseBaseline:
    """What a baseline holds for one case (``<BASELINE_DIR>/<name>/``)."""

    name: str
    source: str
    case: Case
    case_hash: str
    key: str
    seeds: list[int]
    gamma_points: list[float]
    observables: dict[str, Summary]
    units: dict[str, str]
    provenance: dict = field(default_factory=dict)
    values: pd.DataFrame | None = None
    directory: Path | None = None
    #: what exact mode needs (``exact.toml``; None for a baseline recorded before it)
    exact: ExactCase | None = None

    @property
    def n(self) -> int:
        return len(self.seeds)


@dataclass
class Baseline:
    """A baseline directory: its index and its cases, in order."""

    path: Path
    cases: dict[str, CaseBaseline]
    index: dict


def _num(v) -> float:
    return math.nan if v is None else float(v)


def write_case_baseline(out: Path, cb: CaseBaseline, rows: list[dict]) -> Path:
    """Write ``out/<name>/`` (baseline.toml, case.toml, realizations.csv, phi_z.csv)."""
    d = Path(out) / cb.name
    d.mkdir(parents=True, exist_ok=True)
    atomic_write_text(d / "case.toml", tomli_w.dumps(cb.case.to_dict()))
    obs = {}
    for name, s in cb.observables.items():
        e = {"unit": cb.units.get(name, "?"), "n": s.n}
        if s.n:  # TOML has no NaN-free way to say "not measured": leave mean/std out
            e.update(mean=s.mean, std=s.std)
        obs[name] = e
    doc = {
        "schema": SCHEMA, "kind": "splitbottom-regress-case",
        "case": {"name": cb.name, "source": cb.source, "hash": cb.case_hash, "key": cb.key,
                 "seed": cb.case.seed, "model_version": MODEL_VERSION, "file": "case.toml"},
        "ensemble": {"realizations": cb.n, "seeds": cb.seeds},
        "provenance": cb.provenance,
        "analysis": {"gamma_points": cb.gamma_points},
        "observables": obs,
    }
    atomic_write_text(d / CASE_FILE, tomli_w.dumps(doc))
    df = pd.DataFrame(rows)
    df.to_csv(d / "realizations.csv", index=False, float_format="%.10g")
    prof = [(float(k[len("phi(z="):-2]), s) for k, s in cb.observables.items()
            if k.startswith("phi(z=")]
    pd.DataFrame({"z [d]": [z for z, _ in prof], "phi mean [1]": [s.mean for _, s in prof],
                  "phi std [1]": [s.std for _, s in prof], "n": [s.n for _, s in prof]}) \
        .to_csv(d / "phi_z.csv", index=False, float_format="%.10g")
    return d


def write_index(out: Path, names: list[str], provenance: dict) -> Path:
    """Write ``out/regress.toml``."""
    doc = {"schema": SCHEMA, "kind": "splitbottom-regress-baseline", "cases": names,
           "provenance": provenance}
    atomic_write_text(Path(out) / INDEX, tomli_w.dumps(doc))
    return Path(out) / INDEX


def _read_toml(path: Path) -> dict:
    if not path.is_file():
        raise RegressError(f"{path}: missing (not a regress baseline directory? record one "
                           f"with `splitbottom regress record CASE -o DIR`)")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise RegressError(f"{path}: not valid TOML: {exc}") from exc


def _get(doc: dict, path: Path, dotted: str, kind):
    cur = doc
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            raise RegressError(f"{path}: field {dotted!r} is missing")
        cur = cur[part]
    if kind is float and isinstance(cur, int) and not isinstance(cur, bool):
        cur = float(cur)
    if not isinstance(cur, kind) or isinstance(cur, bool) and kind is not bool:
        raise RegressError(f"{path}: field {dotted!r}: expected {kind.__name__}, got "
                           f"{type(cur).__name__} {cur!r}")
    return cur


def _load_case(d: Path) -> CaseBaseline:
    path = d / CASE_FILE
    doc = _read_toml(path)
    if _get(doc, path, "schema", int) != SCHEMA:
        raise RegressError(f"{path}: field 'schema': expected {SCHEMA}, got {doc['schema']}")
    name = _get(doc, path, "case.name", str)
    seeds = _get(doc, path, "ensemble.seeds", list)
    if not seeds or not all(isinstance(s, int) for s in seeds):
        raise RegressError(f"{path}: field 'ensemble.seeds': expected a list of integers")
    gammas = [float(g) for g in _get(doc, path, "analysis.gamma_points", list)]
    obs_doc = _get(doc, path, "observables", dict)
    obs, units = {}, {}
    for k, e in obs_doc.items():
        n = e.get("n") if isinstance(e, dict) else None
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise RegressError(f"{path}: field 'observables.\"{k}\".n': expected an integer "
                               f">= 0")
        if n:
            for f in ("mean", "std"):
                if not isinstance(e.get(f), int | float) or isinstance(e.get(f), bool):
                    raise RegressError(f"{path}: field 'observables.\"{k}\".{f}': expected a "
                                       f"number, got {e.get(f)!r}")
        obs[k] = Summary(_num(e.get("mean")), _num(e.get("std")), n)
        units[k] = str(e.get("unit", "?"))
    case_file = d / "case.toml"
    if not case_file.is_file():
        raise RegressError(f"{case_file}: missing (the recorded case)")
    try:
        case = Case.from_toml(case_file)
    except CaseError as exc:
        raise RegressError(f"{case_file}: {exc}") from exc
    values = None
    if (d / "realizations.csv").is_file():
        values = read_table(d / "realizations.csv")
    return CaseBaseline(name=name, source=_get(doc, path, "case.source", str), case=case,
                        case_hash=_get(doc, path, "case.hash", str),
                        key=_get(doc, path, "case.key", str), seeds=list(seeds),
                        gamma_points=gammas, observables=obs, units=units,
                        provenance=dict(doc.get("provenance", {})), values=values, directory=d,
                        exact=_read_exact(d / EXACT_FILE))


def _read_exact(path: Path) -> ExactCase | None:
    try:
        return read_exact(path)
    except InputError as exc:
        raise RegressError(str(exc)) from exc


def load_baseline(path: str | os.PathLike) -> Baseline:
    """Read and validate a baseline directory (every file, before any run).

    Raises
    ------
    RegressError
        A missing file, malformed TOML or a missing/wrong field (naming file and field).
    """
    p = Path(path)
    if not p.is_dir():
        raise RegressError(f"{p}: no such baseline directory")
    idx_path = p / INDEX
    idx = _read_toml(idx_path)
    if _get(idx, idx_path, "schema", int) != SCHEMA:
        raise RegressError(f"{idx_path}: field 'schema': expected {SCHEMA}, got "
                           f"{idx['schema']}")
    names = _get(idx, idx_path, "cases", list)
    if not names or not all(isinstance(n, str) for n in names):
        raise RegressError(f"{idx_path}: field 'cases': expected a non-empty list of case "
                           f"names")
    cases = {}
    for n in names:
        cb = _load_case(p / n)
        if cb.name != n:
            raise RegressError(f"{p / n / CASE_FILE}: field 'case.name' is {cb.name!r}, the "
                               f"index lists {n!r}")
        cases[n] = cb
    return Baseline(p, cases, idx)
