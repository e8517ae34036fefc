"""Exact mode of a regression check: rerun the baseline's own seeds and compare bit for bit.

LIGGGHTS is deterministic for one rendered input, seed, binary and rank count: two runs of
``tiny_spheres_straight`` into two directories wrote 18 dump files each, byte for byte
identical, and every observable :func:`~analysis.regress.observables.run_observables` takes
from them (and from the thermo output of the logs) was equal as a float (measured: the
command is in ``docs/dem/regress.rst``); 16 of the 18 dumps differ between 1 and 2 ranks.  So
when a check runs on what the baseline was recorded with — the same LIGGGHTS binary (path
and SHA-256), rank count, platform and machine (:func:`provenance_now`) — it reruns the
baseline's seeds and its tolerance is zero: every dump's SHA-256 and every observable's
value must be the baseline's.  A changed friction or modulus, a template edited by one
character, an analysis that computes an observable otherwise: each makes the results differ,
and the check fails at one realization.

The rendered inputs of each realization (:func:`input_digest`) are recorded too.  When they
differ from the baseline's, the check says so plainly ("input differs") and still compares
the results exactly: an edit that changes no result (a comment, the case's name) passes with
that note, one that changes results fails.  It is not a reason to fall back to the
statistical mode (which would pass a one-character template edit unnoticed).  A check whose
provenance differs (another binary, rank count or machine) cannot expect equal bits and
falls back to the statistical mode, naming the field that differs.

Exact reruns run with neither the packing cache (its key does not see the templates) nor the
content-addressed run directories of ``record`` (whose key does not see them either): each
runs into ``RUNS_ROOT/regress-exact/<case>-<input digest>-<binary digest>-np<N>/r<i>``, so a
check never takes a run made from other inputs, and an interrupted check resumes.  LIGGGHTS
restarts are not bit-exact: a realization resumed from a restart (``resumes`` in its
run.json) may differ in its last bits; the check says so when it does.

The baseline's ``<case>/exact.toml`` holds what this mode needs: the provenance fields, and per
realization the seed, the input digest, the dumps' SHA-256 and every observable's value
(written with Python's ``repr``: TOML floats round-trip exactly).
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import tempfile
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from dem_cases.case import Case
from splitbase.errors import InputError
from splitbase.files import atomic_write_text, canonical_digest

__all__ = ["EXACT_FILE", "PROVENANCE_FIELDS", "ExactCase", "ExactRow", "binary_sha256",
           "compare_exact", "dump_digests", "exact_run_dir", "input_digest",
           "provenance_diff", "provenance_now", "read_exact", "realization_record",
           "run_input_digest", "write_exact"]

EXACT_FILE = "exact.toml"
EXACT_SCHEMA = 1
#: what must match for bitwise-equal results (the check falls back to statistics otherwise)
PROVENANCE_FIELDS = ("liggghts_binary", "liggghts_sha256", "np", "platform", "machine")


def binary_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file (the LIGGGHTS binary, after symbolic links)."""
    h = hashlib.sha256()
    with open(Path(path).resolve(), "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def provenance_now(binary: str | None = None, np: int = 1) -> dict:
    """The provenance fields of a run made here now with ``binary`` (default ``$LIGGGHTS``
    or ``liggghts`` on PATH) on ``np`` ranks."""
    from dem_cases.liggghts.process import find_liggghts

    exe = find_liggghts(binary)
    return {"liggghts_binary": str(Path(exe).resolve()), "liggghts_sha256": binary_sha256(exe),
            "np": int(np), "platform": platform.platform(), "machine": platform.machine()}


def provenance_diff(recorded: Mapping, now: Mapping) -> list[str]:
    """``field: recorded -> now`` for every provenance field that differs."""
    return [f"{k}: {recorded.get(k)!r} -> {now.get(k)!r}" for k in PROVENANCE_FIELDS
            if recorded.get(k) != now.get(k)]


def input_digest(case: Case, np: int = 1) -> str:
    """SHA-256 of the LIGGGHTS inputs of a fresh run of ``case`` on ``np`` ranks (every
    stage rendered from its start, by name, into a scratch directory)."""
    from dem_cases.render import render_all

    h = hashlib.sha256()
    with tempfile.TemporaryDirectory(prefix="splitbottom-render-") as tmp:
        for p in render_all(case, tmp, np=np):
            h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def run_input_digest(run_dir: str | os.PathLike, case: Case) -> str | None:
    """The digest :func:`input_digest` gives, of the inputs a run directory holds (what ran,
    for a run not resumed: a resume renders the stage again from its restart); None when one
    is missing."""
    from dem_cases.render import stages

    h = hashlib.sha256()
    for spec in stages(case):
        p = Path(run_dir) / f"in.{spec.name}.liggghts"
        if not p.is_file():
            return None
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def dump_digests(run_dir: str | os.PathLike) -> dict[str, str]:
    """``{dump file name: SHA-256}`` of a run's ``dumps/`` directory."""
    d = Path(run_dir) / "dumps"
    return {p.name: binary_sha256(p) for p in sorted(d.iterdir()) if p.is_file()} \
        if d.is_dir() else {}


def exact_run_dir(runs_root: str | os.PathLike, case: Case, inputs: str, prov: Mapping,
                  index: int) -> Path:
    """Where an exact rerun of realization ``index`` runs (see the module docstring)."""
    key = canonical_digest({"inputs": inputs, "binary": prov["liggghts_sha256"],
                            "np": prov["np"]})
    return Path(runs_root) / "regress-exact" / f"{case.name}-{key}" / f"r{index}"


@dataclass
class ExactCase:
    """A case's ``exact.toml``: the provenance and, per realization, what a rerun must give."""

    provenance: dict
    realizations: list[dict] = field(default_factory=list)

    def to_doc(self) -> dict:
        return {"schema": EXACT_SCHEMA, "kind": "splitbottom-regress-exact",
                "provenance": self.provenance, "realizations": self.realizations}


def realization_record(index: int, case: Case, run_dir: Path, values: Mapping[str, float],
                       np: int) -> dict:
    """One realization of ``exact.toml``."""
    from dem_cases.rundir import read_run_json

    meta = read_run_json(run_dir)
    resumes = int(meta.get("resumes", 0) or 0)
    ran = run_input_digest(run_dir, case) if not resumes else None
    return {"index": index, "seed": case.seed, "input_sha256": ran or input_digest(case, np),
            "resumes": resumes,
            "liggghts_version": (meta.get("liggghts") or {}).get("version") or "unknown",
            "values": {k: float(v) for k, v in sorted(values.items())},
            "dumps": dump_digests(run_dir)}


def write_exact(path: str | os.PathLike, ec: ExactCase) -> Path:
    """Write ``exact.toml`` (floats by ``repr``: exact)."""
    atomic_write_text(path, tomli_w.dumps(ec.to_doc()))
    return Path(path)


def read_exact(path: str | os.PathLike) -> ExactCase | None:
    """Read ``exact.toml`` (None when the baseline has none: recorded before exact mode).

    Raises
    ------
    InputError
        Malformed file, naming the file and the field.
    """
    path = Path(path)
    if not path.is_file():
        return None
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from exc
    if doc.get("schema") != EXACT_SCHEMA:
        raise InputError(f"{path}: field 'schema': expected {EXACT_SCHEMA}, got "
                         f"{doc.get('schema')!r}")
    prov = doc.get("provenance")
    if not isinstance(prov, dict) or any(k not in prov for k in PROVENANCE_FIELDS):
        raise InputError(f"{path}: field 'provenance': expected a table with "
                         f"{', '.join(PROVENANCE_FIELDS)}")
    reals = doc.get("realizations")
    if not isinstance(reals, list) or not reals:
        raise InputError(f"{path}: field 'realizations': expected a non-empty array of tables")
    for i, r in enumerate(reals):
        for k, kind in (("seed", int), ("input_sha256", str), ("values", dict),
                        ("dumps", dict)):
            if not isinstance(r.get(k), kind):
                raise InputError(f"{path}: field 'realizations[{i}].{k}': expected "
                                 f"{kind.__name__}, got {r.get(k)!r}")
    return ExactCase(prov, reals)


@dataclass
class ExactRow:
    """One line of an exact comparison: an observable (or ``dumps``) over the rerun
    realizations; ``verdict`` ``identical``, ``DIFFERS`` or ``untested``."""

    case: str
    observable: str
    unit: str
    baseline: list
    now: list
    verdict: str
    note: str = ""

    def to_dict(self) -> dict:
        return {"case": self.case, "observable": self.observable, "unit": self.unit,
                "baseline": self.baseline, "now": self.now, "verdict": self.verdict,
                "note": self.note, "test": "exact"}


def _same(a: float, b: float) -> bool:
    """Equal floats (the tolerance is zero: measured bitwise determinism); NaN equals NaN."""
    return a == b or (math.isnan(a) and math.isnan(b))


def compare_exact(case: str, recorded: Sequence[dict], now: Sequence[dict],
                  units: Mapping[str, str]) -> list[ExactRow]:
    """Compare reruns with their baseline realizations (same order): every dump digest and
    every observable of the baseline, exactly.

    Parameters
    ----------
    recorded : sequence of dict
        Realizations of ``exact.toml``.
    now : sequence of dict
        :func:`realization_record` of the reruns, in the same order.
    """
    rows = []
    dumps_b = [r["dumps"] for r in recorded]
    dumps_c = [r["dumps"] for r in now]
    n_files = sum(len(d) for d in dumps_b)
    differ = [f"r{i}:{name}" for i, (b, c) in enumerate(zip(dumps_b, dumps_c, strict=True))
              for name in sorted(set(b) | set(c)) if b.get(name) != c.get(name)]
    rows.append(ExactRow(case, "dumps (SHA-256)", "-", [len(d) for d in dumps_b],
                         [len(d) for d in dumps_c], "DIFFERS" if differ else "identical",
                         f"{len(differ)} of {n_files} files differ: "
                         f"{', '.join(differ[:3])}{' ...' if len(differ) > 3 else ''}"
                         if differ else f"{n_files} files identical"))
    names = sorted({k for r in recorded for k in r["values"]})
    for name in names:
        b = [float(r["values"].get(name, math.nan)) for r in recorded]
        c = [float(r["values"].get(name, math.nan)) for r in now]
        same = all(_same(x, y) for x, y in zip(b, c, strict=True))
        rows.append(ExactRow(case, name, units.get(name, "?"), b, c,
                             "identical" if same else "DIFFERS"))
    return rows
