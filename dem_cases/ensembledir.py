"""The ensemble directory: its manifest ``ensemble.json``, case and realization run directories.

Split from :mod:`dem_cases.ensemble` (which re-exports every public name here); see there for
the layout.  The manifest is written atomically (:func:`splitbase.files.write_json`).
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

import tomli_w

from splitbase.files import atomic_write_text, canonical_digest, write_json
from splitbase.provenance import utc_now

from .case import Case
from .errors import RunDirError
from .rundir import RUN_JSON, read_run_json

__all__ = ["MANIFEST", "REALIZATIONS_DIR", "STATUSES", "EnsembleDir", "ensemble_hash",
           "is_ensemble_dir", "overall_status", "status_lines"]

MANIFEST = "ensemble.json"
REALIZATIONS_DIR = "realizations"
MANIFEST_SCHEMA = 1
#: statuses of a realization in the manifest; "completed" is the only finished one
STATUSES = ("pending", "submitted", "running", "completed", "failed", "interrupted")


def ensemble_hash(case: Case, n: int | None = None) -> str:
    """12 hex digits of the case hash and the number of realizations."""
    n = case.realizations if n is None else n
    return canonical_digest({"case": case.hash(), "realizations": n})


def is_ensemble_dir(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an ensemble directory (holds ``ensemble.json``), not a run."""
    return (Path(path) / MANIFEST).is_file()


class EnsembleDir:
    """One ensemble directory: its manifest, case and realization run directories.

    Parameters
    ----------
    path : path-like
        The directory.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    @property
    def manifest(self) -> Path:
        return self.path / MANIFEST

    @property
    def case_toml(self) -> Path:
        return self.path / "case.toml"

    @property
    def analysis(self) -> Path:
        """Default folder of the pooled analysis."""
        return self.path / "analysis"

    def exists(self) -> bool:
        return self.manifest.is_file()

    def load(self) -> dict:
        """The manifest as a dict.

        Raises
        ------
        RunDirError
            When there is no manifest or it is not valid JSON.
        """
        if not self.exists():
            raise RunDirError(f"{self.path}: not an ensemble directory (no {MANIFEST})")
        try:
            return _read_json(self.manifest)
        except ValueError as exc:
            raise RunDirError(str(exc)) from exc

    def save(self, manifest: dict) -> None:
        """Write the manifest atomically, with ``updated`` and the overall ``status``."""
        manifest = dict(manifest, updated=utc_now())
        manifest["status"] = overall_status(manifest["realizations"])
        write_json(self.manifest, manifest)

    def case(self) -> Case:
        """The ensemble's case, from ``case.toml``."""
        return Case.from_toml(self.case_toml)

    def run_dirs(self) -> list[Path]:
        """The realizations' run directories (absolute), by index."""
        return [self.path / r["run_dir"] for r in self.load()["realizations"]]

    def records(self, refresh: bool = True) -> list[dict]:
        """The per-realization records of the manifest.

        Parameters
        ----------
        refresh : bool
            Take the status of a realization from its ``run.json`` when that says more (a run
            in progress, or finished by another process).

        Returns
        -------
        list of dict
            ``index, seed, hash, run_dir, status, reason`` (and ``wall_s``, ``error``).
        """
        recs = [dict(r) for r in self.load()["realizations"]]
        if refresh:
            for r in recs:
                run_json = self.path / r["run_dir"] / RUN_JSON
                if r["status"] != "completed" and run_json.is_file():
                    with contextlib.suppress(ValueError, OSError):
                        st = read_run_json(run_json.parent)
                        r["status"] = st.get("status", r["status"])
                        r["reason"] = st.get("reason", r.get("reason"))
        return recs

    def check_not_a_run(self, case: Case) -> None:
        """Refuse the run directory of a single run (its run.json, no ensemble manifest)."""
        if not self.exists() and (self.path / RUN_JSON).is_file():
            raise RunDirError(
                f"{self.path} is the run directory of a single run ({RUN_JSON}), not an "
                f"ensemble directory: nothing was changed; give the ensemble of "
                f"{case.name!r} another -o directory")

    def prepare(self, case: Case, cases: list[Case]) -> dict:
        """Create the directory (or check it holds this ensemble) and return its manifest.

        Records of an earlier call are kept (statuses, reasons); a realization whose run.json
        says completed is marked completed.
        """
        eh = ensemble_hash(case, len(cases))
        self.check_not_a_run(case)
        old = self.load() if self.exists() else None
        if old is not None and old.get("case", {}).get("ensemble_hash") != eh:
            raise RunDirError(
                f"{self.path} holds ensemble {old.get('case', {}).get('name')!r} (ensemble "
                f"hash {old.get('case', {}).get('ensemble_hash')}), not {case.name!r} with "
                f"{len(cases)} realizations (hash {eh}): choose another -o directory")
        self.path.mkdir(parents=True, exist_ok=True)
        (self.path / REALIZATIONS_DIR).mkdir(exist_ok=True)
        d = dict(case.to_dict(), realizations=len(cases))
        atomic_write_text(self.case_toml, tomli_w.dumps(d))
        old_recs = {r["index"]: r for r in (old or {}).get("realizations", [])}
        recs = []
        for i, c in enumerate(cases):
            rec = {"index": i, "seed": c.seed, "hash": c.hash(),
                   "run_dir": f"{REALIZATIONS_DIR}/r{i:03d}-{c.hash()}", "status": "pending",
                   "reason": None}
            rec.update({k: v for k, v in old_recs.get(i, {}).items() if k not in rec
                        or k in ("status", "reason")})
            if _run_completed(self.path / rec["run_dir"]):
                rec.update(status="completed", reason=None)
            elif rec["status"] in ("running", "submitted"):  # left by a process that died
                rec.update(status="interrupted", reason="interrupted")
            recs.append(rec)
        manifest = {
            "schema": MANIFEST_SCHEMA, "kind": "splitbottom-ensemble",
            "created": (old or {}).get("created", utc_now()),
            "case": {"name": case.name, "hash": case.hash(), "ensemble_hash": eh,
                     "seed": case.seed, "file": "case.toml"},
            "n_realizations": len(cases), "realizations": recs,
        }
        self.save(manifest)
        return self.load()


def _read_json(path: Path) -> dict:
    """A JSON file as a dict (ValueError naming the file when it is not valid JSON)."""
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from exc


def overall_status(records: list[dict]) -> str:
    """``completed`` when every realization is, ``failed`` when one failed and none is left to
    run, ``running`` while some run, else ``pending`` / ``interrupted``."""
    st = {r["status"] for r in records}
    if st == {"completed"}:
        return "completed"
    if st & {"running", "submitted"}:
        return "running"
    if st <= {"completed", "failed"}:
        return "failed"
    return "interrupted" if "interrupted" in st else "pending"


def _run_completed(run_dir: Path) -> bool:
    try:
        return read_run_json(run_dir).get("status") == "completed"
    except (FileNotFoundError, ValueError, OSError):
        return False


def status_lines(records: list[dict]) -> list[str]:
    """One line per realization: index, seed, status, wall time, reason, run directory."""
    out = []
    for r in records:
        wall = r.get("wall_s")
        out.append(f"  r{r['index']:03d}  seed {r['seed']:<10} {r['status']:<11} "
                   + (f"{wall:8.1f} s" if wall is not None else " " * 10)
                   + f"  {r['run_dir']}" + (f"  ({r['reason']})" if r.get("reason") else ""))
    return out
