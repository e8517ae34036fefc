"""Ensembles of DEM realizations: N independent packings and runs of one case.

A case with ``realizations = N`` (a top-level field, default 1) stands for N runs that differ
only in their seed.  Realization ``i`` is the case with the seed :func:`realization_seed`
``(case.seed, i)`` and ``realizations = 1``; realization 0 keeps the case's own seed, so a
one-realization ensemble is today's single run.  Every derived seed (the case seed and, from
it, the LIGGGHTS primes of :func:`dem_cases.render.liggghts_seed` and the rough bottom's
jitter) changes with the realization, so the packings are independent.  The grains do not:
a clump case's realizations share their case's clump shapes (``grains.clump_seed``), hence
its timestep, steps and frame strains, so their frames can be pooled.

Hashes
------
``realizations`` does not enter :meth:`Case.hash <dem_cases.case.Case.hash>`: one run simulates
the same thing whatever the size of the ensemble it belongs to, so realization 0 of an
ensemble and a plain run of the case share a hash (and a cached packing).  Each realization
has its own seed, hence its own hash and its own content-addressed run directory.  The
ensemble's own key, :func:`ensemble_hash`, is the digest of the case hash and N.

Layout of an ensemble directory (default ``runs/<name>-x<N>-<ensemble hash>/``)::

    ensemble.json                  manifest (EnsembleDir.load): case, N, per-realization
                                   index, seed, hash, run_dir (relative), status, reason
    case.toml                      the ensemble's case (realizations = N)
    realizations/r000-<hash>/      one run directory per realization (dem_cases.runner)
    realizations/r001-<hash>/      ...
    analysis/                      the pooled analysis (written by analysis.ensemble)

:func:`run_ensemble` runs the realizations one after another, or on any
:class:`concurrent.futures.Executor` (a dask ``client.get_executor()``); the submitted task is
the module-level, picklable :func:`run_realization`, which takes the realization's case as TOML
text or a plain dict.  A finished realization is skipped, an interrupted one resumes as
:func:`dem_cases.runner.run_case` resumes, a failed one is recorded with its reason in the
manifest and does not stop the others.  The manifest and the directory are
:class:`EnsembleDir` (module :mod:`dem_cases.ensembledir`, re-exported here).

Library code: nothing here prints; progress goes to callbacks.
"""

from __future__ import annotations

import contextlib
import os
import time
import tomllib
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import filelock

from splitbase.environment import available_cores
from splitbase.files import canonical_digest
from splitbase.provenance import utc_now

from .case import Case, CaseError
from .ensembledir import (
    MANIFEST,
    REALIZATIONS_DIR,
    STATUSES,
    EnsembleDir,
    ensemble_hash,
    is_ensemble_dir,
    overall_status,
    status_lines,
)
from .errors import DEMRunError, RunDirError
from .rundir import LOCK_FILE
from .runner import run_case

__all__ = [
    "MANIFEST",
    "REALIZATIONS_DIR",
    "SEED_MODULUS",
    "STATUSES",
    "EnsembleDir",
    "EnsembleResult",
    "default_ensemble_dir",
    "ensemble_hash",
    "is_ensemble_dir",
    "overall_status",
    "realization_cases",
    "realization_seed",
    "run_ensemble",
    "run_realization",
    "status_lines",
]

#: case seeds live in [1, SEED_MODULUS]; the modulus is prime (2^31 - 1)
SEED_MODULUS = 2**31 - 1


# ---- seeds and cases ---------------------------------------------------------------------------
def realization_seed(seed: int, index: int) -> int:
    """The case seed of realization ``index`` of an ensemble whose case has ``seed``.

    ``seed_i = 1 + (seed - 1 + i * k) mod M`` with ``M = 2^31 - 1`` (prime) and a stride
    ``k in [1, M - 1]`` drawn from ``canonical_digest`` of the seed.  Index 0 gives ``seed``
    itself; since M is prime and k is not a multiple of it, distinct indices below M give
    distinct seeds, all valid case seeds in ``[1, M]`` (the LIGGGHTS seeds, primes > 10000,
    are derived from the case seed by :func:`dem_cases.render.liggghts_seed`).

    Parameters
    ----------
    seed : int
        The case seed, in ``[1, 2^31 - 1]``.
    index : int
        The realization index, ``>= 0``.

    Returns
    -------
    int
        The realization's case seed.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or not 1 <= seed <= SEED_MODULUS:
        raise ValueError(f"seed: expected an integer in [1, {SEED_MODULUS}], got {seed!r}")
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < SEED_MODULUS:
        raise ValueError(f"index: expected an integer in [0, {SEED_MODULUS}), got {index!r}")
    if index == 0:
        return seed
    stride = 1 + int(canonical_digest({"seed": seed, "use": "realization stride"}, 16), 16) \
        % (SEED_MODULUS - 1)
    return 1 + (seed - 1 + index * stride) % SEED_MODULUS


def realization_cases(case: Case, n: int | None = None) -> list[Case]:
    """The cases of the realizations of ``case``: derived seeds, ``realizations = 1``.

    Parameters
    ----------
    case : Case
        The ensemble's case.
    n : int, optional
        Number of realizations (default ``case.realizations``).

    Returns
    -------
    list of Case
        ``n`` validated cases, realization 0 first (it has the case's own seed and hash).

    Raises
    ------
    CaseError
        When a realization's case is invalid (its seed can give a rough bottom with holes).
    """
    n = case.realizations if n is None else n
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise CaseError(f"realizations: expected an integer in [1, 10000], got {n!r}")
    base = case.to_dict()
    out = []
    for i in range(n):
        d = dict(base, seed=realization_seed(case.seed, i), realizations=1)
        if case.shape == "clump" and i > 0:
            # the grains are the case's: only the packing and the run are drawn afresh
            d["grains"] = dict(base["grains"], clump_seed=case.clump_seed)
        try:
            out.append(Case.from_dict(d))
        except CaseError as exc:
            raise CaseError(f"realization {i} (seed {d['seed']}): {exc}") from exc
    return out


def default_ensemble_dir(case: Case, root: str | os.PathLike = "runs",
                         n: int | None = None) -> Path:
    """``<root>/<case.name>-x<N>-<ensemble hash>``."""
    n = case.realizations if n is None else n
    return Path(root) / f"{case.name}-x{n}-{ensemble_hash(case, n)}"


def _case_from_data(data: str | dict) -> Case:
    if isinstance(data, str):
        try:
            raw = tomllib.loads(data)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"realization case: not valid TOML: {exc}") from exc
        return Case.from_dict(raw)
    return Case.from_dict(data)


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """Hold the ensemble directory's lock (one run_ensemble per directory at a time)."""
    lock = filelock.FileLock(path / LOCK_FILE, timeout=0, thread_local=False)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise RunDirError(f"{path} is being run by another process") from None
    try:
        yield
    finally:
        lock.release()


# ---- running -----------------------------------------------------------------------------------
def run_realization(case_data: str | dict, run_dir: str | os.PathLike, *, np: int = 1,
                    **run_case_kwargs: Any) -> dict:
    """Run one realization: the task an executor runs (module-level, picklable arguments).

    Parameters
    ----------
    case_data : str or dict
        The realization's case as TOML text or a plain dict (:meth:`Case.to_dict`).
    run_dir : path-like
        Its run directory.
    np : int
        MPI ranks of the run.
    **run_case_kwargs
        Passed to :func:`dem_cases.runner.run_case` (``binary``, ``cache_dir``, ``resume``,
        ``wall_limit``, ``progress``, ...).

    Returns
    -------
    dict
        ``status`` (``completed``, ``failed`` or ``interrupted``), ``reason`` (None when
        completed), ``error`` (the failure's record), ``wall_s``, ``resumed``, ``frames``.
        A failure of the run is returned, not raised; KeyboardInterrupt is raised.
    """
    t0 = time.monotonic()
    try:
        res = run_case(_case_from_data(case_data), run_dir, np=np, **run_case_kwargs)
    except DEMRunError as exc:
        return {"status": exc.status, "reason": exc.reason, "error": exc.to_dict(),
                "wall_s": time.monotonic() - t0}
    except Exception as exc:  # noqa: BLE001 - one realization's failure must not stop others
        return {"status": "failed", "reason": type(exc).__name__,
                "error": {"type": type(exc).__name__, "message": str(exc)},
                "wall_s": time.monotonic() - t0}
    return {"status": "completed", "reason": None, "error": None, "wall_s": res.wall_s,
            "resumed": res.resumed, "frames": res.frames}


@dataclass
class EnsembleResult:
    """Outcome of :func:`run_ensemble`.

    Attributes
    ----------
    ensemble_dir : Path
        The ensemble directory.
    status : str
        ``completed`` when every realization is, else ``failed`` (see :attr:`failed`).
    manifest : dict
        The final ``ensemble.json``.
    wall_s : float
        Wall time of this call (s).
    ran : list of int
        Indices run by this call (the others were complete already).
    failed : dict
        ``{index: reason}`` of the realizations that did not complete.
    """

    ensemble_dir: Path
    status: str
    manifest: dict
    wall_s: float
    ran: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)

    @property
    def run_dirs(self) -> list[Path]:
        """The realizations' run directories, by index."""
        return [self.ensemble_dir / r["run_dir"] for r in self.manifest["realizations"]]

    @property
    def completed(self) -> list[int]:
        """Indices of the completed realizations."""
        return [r["index"] for r in self.manifest["realizations"] if r["status"] == "completed"]

    def summary_lines(self) -> list[str]:
        """Human-readable summary (the CLI prints it)."""
        recs = self.manifest["realizations"]
        lines = [f"ensemble       {self.ensemble_dir}",
                 f"status         {self.status}  ({len(self.completed)}/{len(recs)} "
                 f"realizations completed, {len(self.ran)} run by this call)"]
        lines += status_lines(recs)
        lines.append(f"wall time      {self.wall_s:.1f} s (this call)")
        return lines


def run_ensemble(case: Case, ensemble_dir: str | os.PathLike | None = None, *, np: int = 1,
                 executor: Executor | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 runs_root: str | os.PathLike = "runs", n: int | None = None,
                 run_progress: Callable | None = None, **run_case_kwargs: Any) -> EnsembleResult:
    """Run (or resume) every realization of ``case`` into an ensemble directory.

    Parameters
    ----------
    case : Case
        The ensemble's case; ``case.realizations`` realizations unless ``n`` is given.
    ensemble_dir : path-like, optional
        Default :func:`default_ensemble_dir` under ``runs_root``.
    np : int
        MPI ranks of each realization's run.
    executor : concurrent.futures.Executor, optional
        Where the realizations run (:func:`run_realization` tasks); None runs them one after
        another in this process.
    progress : callable, optional
        Called with ``(done, total)`` realizations (finished ones count as done at once).
    runs_root : path-like
        Root of the default ensemble directory.
    n : int, optional
        Number of realizations, overriding ``case.realizations``.
    run_progress : callable, optional
        :func:`run_case`'s per-run ``progress`` (only without an executor).
    **run_case_kwargs
        Passed to :func:`dem_cases.runner.run_case`.  ``cache_dir`` defaults to
        ``$SPLITBOTTOM_CACHE`` or ``<ensemble dir parent>/.cache`` (the plain runs' cache).

    Returns
    -------
    EnsembleResult
        A realization's failure is recorded (manifest and :attr:`EnsembleResult.failed`), it
        does not stop the others and is not raised.

    Raises
    ------
    ValueError
        Bad ``np`` (before anything runs).
    CaseError
        A realization's case is invalid (before anything runs).
    RunDirError
        The directory holds another ensemble, or another process runs it.
    """
    if isinstance(np, bool) or not isinstance(np, int) or np < 1:
        raise ValueError(f"np: expected an integer >= 1, got {np!r}")
    if executor is None and np > available_cores():  # here: this machine's cores
        raise ValueError(f"np = {np} MPI ranks per realization, but this machine gives this "
                         f"process {available_cores()} cores: expected np <= "
                         f"{available_cores()}")
    t0 = time.monotonic()
    cases = realization_cases(case, n)
    n = len(cases)
    ed = EnsembleDir(ensemble_dir if ensemble_dir is not None
                     else default_ensemble_dir(case, runs_root, n))
    ed.check_not_a_run(case)  # before the lock file: a refused directory is left unchanged
    ed.path.mkdir(parents=True, exist_ok=True)
    if run_case_kwargs.get("cache_dir") is None:
        run_case_kwargs["cache_dir"] = (os.environ.get("SPLITBOTTOM_CACHE")
                                        or str(ed.path.resolve().parent / ".cache"))
    with _locked(ed.path):
        manifest = ed.prepare(case, cases)
        job = _EnsembleJob(ed, manifest, cases, np, progress, run_case_kwargs)
        todo = [r["index"] for r in manifest["realizations"]
                if r["status"] != "completed" or run_case_kwargs.get("resume") is False]
        job.report()
        if executor is None:
            job.run_sequential(todo, run_progress)
        else:
            job.run_on(executor, todo)
        failed = {r["index"]: r.get("reason") or r["status"]
                  for r in job.manifest["realizations"] if r["status"] != "completed"}
        return EnsembleResult(ed.path, "completed" if not failed else "failed", ed.load(),
                              time.monotonic() - t0, ran=todo, failed=failed)


@dataclass
class _EnsembleJob:
    """The state of one :func:`run_ensemble` call."""

    ed: EnsembleDir
    manifest: dict
    cases: list[Case]
    np: int
    progress: Callable[[int, int], None] | None
    kwargs: dict

    def report(self) -> None:
        if self.progress is not None:
            recs = self.manifest["realizations"]
            done = sum(r["status"] in ("completed", "failed") for r in recs)
            self.progress(done, len(recs))

    def update(self, i: int, **rec: Any) -> None:
        self.manifest["realizations"][i].update(rec)
        self.ed.save(self.manifest)

    def args(self, i: int) -> tuple[dict, str]:
        return self.cases[i].to_dict(), str(self.ed.path / self.manifest["realizations"][i]
                                            ["run_dir"])

    def finish(self, i: int, out: dict) -> None:
        self.update(i, status=out["status"], reason=out.get("reason"),
                    error=out.get("error"), wall_s=out.get("wall_s"))
        self.report()

    def run_sequential(self, todo: list[int], run_progress: Callable | None) -> None:
        for i in todo:
            self.update(i, status="running", reason=None, started=utc_now())
            try:
                out = run_realization(*self.args(i), np=self.np, progress=run_progress,
                                      **self.kwargs)
            except BaseException:
                self.update(i, status="interrupted", reason="interrupted")
                raise
            self.finish(i, out)

    def run_on(self, executor: Executor, todo: list[int]) -> None:
        futures = {}
        for i in todo:
            futures[executor.submit(run_realization, *self.args(i), np=self.np,
                                    **self.kwargs)] = i
            self.manifest["realizations"][i].update(status="submitted", reason=None,
                                                    started=utc_now())
        self.ed.save(self.manifest)
        try:
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    out = fut.result()
                except Exception as exc:  # noqa: BLE001 - the executor lost the task
                    out = {"status": "failed", "reason": "executor-error",
                           "error": {"type": type(exc).__name__, "message": str(exc)}}
                self.finish(i, out)
        except BaseException:
            for fut, i in futures.items():
                fut.cancel()
                if self.manifest["realizations"][i]["status"] in ("submitted", "running"):
                    self.manifest["realizations"][i].update(status="interrupted",
                                                            reason="interrupted")
            self.ed.save(self.manifest)
            raise
