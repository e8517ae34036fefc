"""Recording a baseline and checking against it: the library behind ``splitbottom regress``.

:func:`record` runs every case as an ensemble of N realizations
(:func:`dem_cases.ensemble.run_ensemble`: independent seeds, resumable, on any executor),
measures the observables of each realization (:mod:`analysis.regress.observables`) and writes
the baseline (:mod:`analysis.regress.baseline`).  :func:`check` runs M fresh realizations of
every case (or takes existing run directories), summarises them the same way and compares
(:func:`analysis.regress.stats.compare`).

Seeds
-----
A baseline of a case with seed ``s`` and N realizations holds the seeds of realizations
``0..N-1`` of ``s`` (:func:`~dem_cases.ensemble.realization_seed`).  A check runs the ensemble
whose base seed is ``realization_seed(s, N + offset)`` (``offset`` 0 by default; the false-alarm
benchmark uses 0, 1, 2, ... for independent checks); a check whose seeds meet the baseline's
is refused, as it would not be independent of it.

Modes
-----
A check compares a case *exactly* (:mod:`analysis.regress.exact`: the baseline's own seeds
rerun, every dump and observable equal) when the baseline has an ``exact.toml`` whose
provenance (LIGGGHTS binary and its SHA-256, rank count, platform, machine) is this check's,
and *statistically* otherwise (fresh seeds as above), saying why: ``statistical=True`` asked
for it, runs were given, the baseline predates exact mode, or the provenance field that differs.

Errors name the parameters of these functions (``alpha``, ``n_realizations``, ``runs``,
``cases``, ``junit``): a front end shows them as its own options
(:meth:`splitbase.errors.InputError.message_for`).

Library code: nothing here prints; ``notify`` receives lines to show.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import dem_cases.presets
from analysis.outputs import open_output
from analysis.regress.baseline import (
    Baseline,
    CaseBaseline,
    RegressError,
    RegressRunError,
    case_diff,
    case_key,
    load_baseline,
    resolve_case,
    write_case_baseline,
    write_index,
)
from analysis.regress.defaults import DEFAULT_REALIZATIONS
from analysis.regress.exact import (
    EXACT_FILE,
    ExactCase,
    compare_exact,
    exact_run_dir,
    input_digest,
    provenance_diff,
    provenance_now,
    realization_record,
    write_exact,
)
from analysis.regress.observables import gamma_points, observable_unit, run_observables
from analysis.regress.result import CaseCheck, CheckResult
from analysis.regress.stats import compare, state_power, summarise
from dem_cases.case import Case
from dem_cases.ensemble import (
    EnsembleDir,
    default_ensemble_dir,
    is_ensemble_dir,
    realization_cases,
    realization_seed,
    run_ensemble,
)
from splitbase.provenance import describe_input, provenance, utc_now

__all__ = ["DEFAULT_ALPHA", "DEFAULT_REALIZATIONS", "CheckResult", "CaseCheck", "check",
           "check_junit_path", "check_options", "check_seed", "choose_mode", "observe",
           "record", "run_realizations"]

#: default family-wise false-alarm rate of a check
DEFAULT_ALPHA = 0.01
Notify = Callable[[str], None]


def _quiet(_line: str) -> None:
    """The default notify: show nothing."""


def observe(run_dir: str) -> dict:
    """Analyse a run (if needed) and return its observables without the w(γ) points: the
    task the executor runs (module-level, picklable)."""
    return run_observables(run_dir, None, analyse=True)


def check_seed(case_seed: int, n_baseline: int, offset: int = 0) -> int:
    """The base seed of a check's ensemble (see the module docstring)."""
    if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
        raise RegressError(f"expected an integer >= 0, got {offset!r}", "seed_offset")
    return realization_seed(case_seed, n_baseline + offset)


def run_realizations(case: Case, n: int, runs_root: str | os.PathLike, *, np: int = 1,
                     executor=None, progress=None, **run_case_kwargs) -> list[Path]:
    """Run (or resume) ``n`` realizations of ``case`` as an ensemble under ``runs_root``;
    returns their run directories.  A failed realization raises RegressRunError (rerun to
    resume the others' finished work)."""
    ens = default_ensemble_dir(case, runs_root, n)
    res = run_ensemble(case, ens, n=n, np=np, executor=executor, progress=progress,
                       **run_case_kwargs)
    if res.failed:
        i, why = next(iter(res.failed.items()))
        raise RegressRunError(f"{case.name}: {len(res.failed)} of {n} realizations did not "
                           f"complete (realization {i}: {why}); see `splitbottom dem status "
                           f"{ens}`; run again to resume")
    return res.run_dirs


def _observe_all(run_dirs: Sequence[Path], executor) -> list[dict]:
    if executor is None:
        return [observe(str(d)) for d in run_dirs]
    return list(executor.map(observe, [str(d) for d in run_dirs]))


def _rows(run_dirs: Sequence[Path], gammas: list[float]) -> list[dict]:
    """Observables with the w(γ) points (the analysis is current by now: cheap)."""
    return [run_observables(d, gammas, analyse=False) for d in run_dirs]


def _liggghts_version(run_dirs: Sequence[Path]) -> str | None:
    for d in run_dirs:
        try:
            v = (json.loads((Path(d) / "run.json").read_text()).get("liggghts") or {}) \
                .get("version")
        except (OSError, ValueError):
            continue
        if v:
            return v
    return None


def _seeds(run_dirs: Sequence[Path]) -> list[int]:
    return [Case.from_toml(Path(d) / "case.toml").seed for d in run_dirs]


# ---- record ------------------------------------------------------------------------------
def record(specs: Sequence[str], out: str | os.PathLike,
           n_realizations: int = DEFAULT_REALIZATIONS, *,
           runs_root: str | os.PathLike = "runs", np: int = 1, executor=None,
           seed: int | None = None, overwrite: bool = False, notify: Notify = _quiet,
           progress=None, arguments: dict | None = None, **run_case_kwargs) -> Baseline:
    """Record a baseline of every case into ``out``.

    Parameters
    ----------
    specs : sequence of str
        Preset names or case TOML files.
    out : path-like
        The baseline directory (refused when it holds other results, unless ``overwrite``).
    n_realizations : int
        Realizations per case (``>= 2``: the spread needs two).
    runs_root : path-like
        Where the ensembles run (content-addressed, resumable).
    np : int
        MPI ranks of each run.
    executor : concurrent.futures.Executor, optional
        Runs the realizations and their analyses (None: one after another here).
    seed : int, optional
        Base seed of every case instead of its own.
    overwrite : bool
        Replace other results in ``out``.
    notify : callable
        Receives progress lines.
    progress : callable, optional
        ``(done, total)`` realizations of the case being run.
    arguments : dict, optional
        The command's arguments, for the manifest.
    **run_case_kwargs
        Passed to :func:`dem_cases.runner.run_case` (``cache_dir``, ``binary``, ...).

    Returns
    -------
    Baseline
        As :func:`load_baseline` reads it back.
    """
    n = n_realizations
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise RegressError(f"a baseline needs at least 2 realizations (their spread is the "
                           f"tolerance), got {n!r}", "n_realizations")
    if not specs:
        raise RegressError("give at least one case (a preset name or a case TOML file)",
                           "specs")
    cases = []
    for spec in specs:  # every case is validated before anything runs
        case, source = resolve_case(spec)
        if seed is not None:
            case = Case.from_dict(case.to_dict() | {"seed": seed})
        cases.append((case, source))
    names = [c.name for c, _ in cases]
    if len(set(names)) != len(names):
        raise RegressError(f"two cases share a name ({names}): a baseline keys cases by name",
                           "specs")
    prov_now = provenance_now(run_case_kwargs.get("binary"), np)
    inputs = [describe_input(_source_path(s), "case", content_hash=case_key(c))
              for c, s in cases]  # keyed by the cases' physics: a rerun needs no --overwrite
    manifest = open_output(out, "regress record", arguments or {"cases": list(specs), "n": n},
                           inputs, overwrite=overwrite, keep=("README.md",),
                           legacy=("README.md",))
    out = Path(out)
    with manifest:
        for case, source in cases:
            _record_case(case, source, n, out, prov_now, runs_root=runs_root, np=np,
                         executor=executor, notify=notify, progress=progress,
                         **run_case_kwargs)
        write_index(out, names, dict(provenance(), recorded=_utc()))
    return load_baseline(out)


def completed_realizations(specs: Sequence[str], runs_root: str | os.PathLike, n: int, *,
                            seed: int | None = None) -> int:
    """How many realizations of :func:`record`'s ensembles are complete on disk now (what a
    stopped ``record`` keeps), read from their manifests: the count a progress callback holds
    can lag the manifest by one (the manifest is saved first)."""
    done = 0
    for spec in specs:
        case, _ = resolve_case(spec)
        if seed is not None:
            case = Case.from_dict(case.to_dict() | {"seed": seed})
        try:
            recs = EnsembleDir(default_ensemble_dir(case, runs_root, n)).records()
        except (OSError, ValueError, KeyError):  # not started, or ensemble.json not written
            continue
        done += sum(r["status"] == "completed" for r in recs)
    return done


def _record_case(case: Case, source: str, n: int, out: Path, prov_now: dict, *, runs_root,
                 np: int, executor, notify: Notify, progress, **run_case_kwargs) -> None:
    """Run, measure and write one case of :func:`record` (with its ``exact.toml``)."""
    t0 = time.monotonic()
    notify(f"{case.name}: {n} realizations (seed {case.seed}, hash {case.hash()}, "
           f"{case.n_grains} grains) under {runs_root}")
    dirs = run_realizations(case, n, runs_root, np=np, executor=executor, progress=progress,
                            **run_case_kwargs)
    first = _observe_all(dirs, executor)
    gammas = gamma_points([r.get("gamma_final", math.nan) for r in first])
    rows = _rows(dirs, gammas)
    summ = summarise(rows)
    version = _liggghts_version(dirs) or "unknown"
    prov = dict(provenance(), liggghts=version, recorded=_utc())
    cb = CaseBaseline(name=case.name, source=source, case=case, case_hash=case.hash(),
                      key=case_key(case), seeds=_seeds(dirs), gamma_points=gammas,
                      observables=summ, units={k: observable_unit(k) for k in summ},
                      provenance=prov)
    reals = [Case.from_toml(Path(d) / "case.toml") for d in dirs]
    table = [{"index": i, "seed": s, "case_hash": rc.hash(), **r}
             for i, (s, rc, r) in enumerate(zip(cb.seeds, reals, rows, strict=True))]
    write_case_baseline(out, cb, table)
    recs = [realization_record(i, rc, Path(d), r, np)
            for i, (rc, d, r) in enumerate(zip(reals, dirs, rows, strict=True))]
    stale = [r["index"] for r, rc in zip(recs, reals, strict=True)
             if r["input_sha256"] != input_digest(rc, np)]
    if stale:  # a run directory reused from before a template change: not this code's runs
        notify(f"{case.name}: warning: realization(s) {stale} were run from other inputs than "
               f"the templates render now (reused run directories under {runs_root}); exact "
               f"checks of them will say 'input differs': record into a fresh --runs-root")
    write_exact(out / case.name / EXACT_FILE,
                ExactCase(dict(prov_now, liggghts_version=version), recs))
    notify(f"{case.name}: {len(summ)} observables from {n} realizations "
           f"({time.monotonic() - t0:.0f} s) -> {out / case.name}")


def _source_path(source: str) -> Path:
    """The file of a case source (a preset's TOML file in the package)."""
    if source.startswith("preset:"):
        return Path(dem_cases.presets.__file__).parent / f"{source.removeprefix('preset:')}.toml"
    return Path(source)


def _utc() -> str:
    return utc_now()


# ---- check -------------------------------------------------------------------------------
def check_junit_path(path: str | os.PathLike, param: str = "junit") -> Path:
    """Check that a JUnit XML file can be written at ``path`` (before a check runs): not a
    directory, its nearest existing parent a writable directory.  Writes nothing.

    Raises
    ------
    RegressError
        Naming the parameter (``junit`` unless ``param`` says otherwise) and the path.
    """
    path = Path(path)
    if path.is_dir():
        raise RegressError(f"{path}: is a directory; expected a file name", param)
    if path.exists() and not os.access(path, os.W_OK):
        raise RegressError(f"{path}: the file is not writable", param)
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise RegressError(f"{path}: cannot create it in {parent} (not a writable "
                           f"directory)", param)
    return path


def _run_dirs_of(paths: Sequence[str | os.PathLike]) -> list[Path]:
    """Run directories of the given run or ensemble directories (completed realizations)."""
    out = []
    for p in paths:
        p = Path(p)
        if is_ensemble_dir(p):
            out += [p / r["run_dir"] for r in EnsembleDir(p).records()
                    if r["status"] == "completed"]
        elif (p / "run.json").is_file() and (p / "case.toml").is_file():
            out.append(p)
        else:
            raise RegressError(f"{p}: neither a run directory (run.json, case.toml) nor an "
                               f"ensemble directory (ensemble.json)", "runs")
    return out


def _current_case(cb: CaseBaseline, override: Case | None) -> tuple[Case, str]:
    """The case a check runs: the override, else the baseline's source as it is now (the
    preset or the case file), else the recorded case.toml."""
    if override is not None:
        return override, "given"
    if cb.source.startswith("preset:") or Path(cb.source).is_file():
        try:
            case, source = resolve_case(cb.source)
        except RegressError:
            return cb.case, "recorded"
        return Case.from_dict(case.to_dict() | {"seed": cb.case.seed}), source
    return cb.case, "recorded"


def check(baseline_dir: str | os.PathLike, n_realizations: int = DEFAULT_REALIZATIONS, *,
          runs: Sequence[str] = (), cases: Sequence[str] = (), alpha: float = DEFAULT_ALPHA,
          runs_root: str | os.PathLike = "runs", np: int = 1, executor=None,
          seed_offset: int = 0, only: Sequence[str] = (), statistical: bool = False,
          require_power: float | None = None, notify: Notify = _quiet, progress=None,
          **run_case_kwargs) -> CheckResult:
    """Check every case of a baseline, exactly where it can, else statistically.

    Parameters
    ----------
    baseline_dir : path-like
        A directory written by :func:`record`.
    n_realizations : int
        Realizations per case (``>= 1``): exact mode reruns the first ``n_realizations`` of
        the baseline's seeds (at most all of them), statistical mode runs as many fresh ones;
        ignored for the cases given by ``runs``.
    runs : sequence of path-like
        Existing run or ensemble directories to use instead of running (matched to the
        baseline's cases by case name; their seeds must not be the baseline's; checked
        statistically).
    cases : sequence of str
        Cases (presets or files) to run instead of the baseline's sources, matched by name
        (a single one matches a single-case baseline whatever its name).
    alpha : float
        Family-wise false-alarm rate of the statistical cases (Holm over all their
        observables).
    runs_root, np, executor, progress, **run_case_kwargs
        As for :func:`record`.
    seed_offset : int
        Which block of fresh seeds (see the module docstring).
    only : sequence of str
        Check only these cases of the baseline (names); the Holm family is then theirs.
    statistical : bool
        Check statistically even where the exact mode applies.
    require_power : float, optional
        Fail the check when a key observable of a statistical case has less power than this
        for its stated change (:data:`~analysis.regress.stats.KEY_EFFECTS`); None: a warning
        below :data:`~analysis.regress.stats.POWER_LEVEL`.
    notify : callable
        Receives progress lines.

    Returns
    -------
    CheckResult
    """
    t0 = time.monotonic()
    base = load_baseline(baseline_dir)  # every file is validated before anything runs
    given = _given_runs(base, runs)
    if only:
        missing = [n for n in only if n not in base.cases]
        if missing:
            raise RegressError(f"{base.path}: no case {missing} (has {', '.join(base.cases)})",
                               "only")
        base = Baseline(base.path, {n: base.cases[n] for n in only}, base.index)
        given = {n: v for n, v in given.items() if n in base.cases}
    check_options(alpha, n_realizations, require_power)
    overrides = _overrides(base, cases)
    needs_prov = not statistical and any(n not in given for n in base.cases)
    prov = provenance_now(run_case_kwargs.get("binary"), np) if needs_prov else None
    stat_base, now, checks, exact_rows = {}, {}, {}, []
    kw = dict(runs_root=runs_root, np=np, executor=executor, notify=notify, progress=progress,
              **run_case_kwargs)
    for name, cb in base.cases.items():
        case, source = _current_case(cb, overrides.get(name))
        mode, why = choose_mode(cb, name in given, statistical, prov)
        if mode == "exact":
            checks[name], rows = _check_exact(cb, case, source, n_realizations, prov, **kw)
            exact_rows += rows
            continue
        notify(f"{name}: statistical mode ({why})")
        checks[name], now[name] = _check_statistical(cb, case, source, given.get(name),
                                                     n_realizations, seed_offset, **kw)
        checks[name].why = why
        stat_base[name] = cb.observables
    units = {k: u for cb in base.cases.values() for k, u in cb.units.items()}
    rows = state_power(compare(stat_base, now, alpha, units), alpha) if stat_base else []
    return CheckResult(base, alpha, rows, checks, time.monotonic() - t0, exact_rows,
                       require_power)


def check_options(alpha, n_realizations, require_power=None) -> None:
    """Refuse a bad ``alpha``, ``n_realizations`` or ``require_power`` (RegressError naming
    the parameter): what :func:`check` does first, for a front end to call before it starts
    an engine."""
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not 0.0 < alpha < 1.0:
        raise RegressError(f"expected a family-wise false-alarm rate in (0, 1), got {alpha!r}",
                           "alpha")
    if isinstance(n_realizations, bool) or not isinstance(n_realizations, int) \
            or n_realizations < 1:
        raise RegressError(f"expected an integer >= 1, got {n_realizations!r}",
                           "n_realizations")
    if require_power is not None and not 0.0 < require_power < 1.0:
        raise RegressError(f"expected a power in (0, 1), got {require_power!r}",
                           "require_power")


def choose_mode(cb: CaseBaseline, given: bool, statistical: bool, prov: dict | None
          ) -> tuple[str, str]:
    """``("exact", "")`` or ``("statistical", why)`` for a case of a check."""
    if given:
        return "statistical", "runs were given: their seeds are not the baseline's"
    if statistical:
        return "statistical", "asked for: statistical mode forced"
    if cb.exact is None:
        return "statistical", (f"the baseline has no {EXACT_FILE} (recorded before exact "
                               f"mode): record it again for exact checks")
    diff = provenance_diff(cb.exact.provenance, prov)
    if diff:
        return "statistical", ("provenance differs, so equal bits cannot be expected: "
                               + "; ".join(diff))
    return "exact", ""


def _run_exact(task: tuple) -> str:
    """Run one exact rerun (module-level: the executor's task)."""
    from dem_cases.runner import run_case

    case_dict, run_dir, np, kwargs = task
    run_case(Case.from_dict(case_dict), run_dir, np=np, **kwargs)
    return run_dir


def _check_exact(cb: CaseBaseline, case: Case, source: str, n: int, prov: dict, *,
                 runs_root, np: int, executor, notify: Notify, progress,
                 **run_case_kwargs) -> tuple[CaseCheck, list]:
    """Rerun the first ``n`` of the baseline's seeds and compare exactly."""
    recs = cb.exact.realizations[:n]
    reals = realization_cases(Case.from_dict(case.to_dict() | {"seed": cb.case.seed}),
                              len(recs))
    for rc, rec in zip(reals, recs, strict=True):
        if rc.seed != rec["seed"]:
            raise RegressError(f"{cb.directory / EXACT_FILE}: realization {rec['index']} has "
                               f"seed {rec['seed']}, but realization {rec['index']} of seed "
                               f"{cb.case.seed} is {rc.seed}: the file is not of this baseline")
    dirs = [exact_run_dir(runs_root, rc, input_digest(rc, np), prov, i)
            for i, rc in enumerate(reals)]
    notify(f"{cb.name}: exact mode: rerunning {len(reals)} of the baseline's "
           f"{len(cb.exact.realizations)} seeds ({[rc.seed for rc in reals]}) under "
           f"{Path(runs_root) / 'regress-exact'}")
    kwargs = {k: v for k, v in run_case_kwargs.items() if k not in ("cache_dir", "use_cache")}
    kwargs["use_cache"] = False  # the packing cache's key does not see the templates
    tasks = [(rc.to_dict(), str(d), np, kwargs) for rc, d in zip(reals, dirs, strict=True)]
    if executor is None:
        for i, t in enumerate(tasks):
            _run_exact(t)
            if progress is not None:
                progress(i + 1, len(tasks))
    else:
        list(executor.map(_run_exact, tasks))
    _observe_all(dirs, executor)
    rows = _rows(dirs, cb.gamma_points)
    now = [realization_record(i, rc, d, r, np)
           for i, (rc, d, r) in enumerate(zip(reals, dirs, rows, strict=True))]
    cc = CaseCheck(cb.name, case, source, [rc.seed for rc in reals], dirs,
                   changed=case_diff(cb.case, case), liggghts=_liggghts_version(dirs),
                   mode="exact",
                   input_differs=[i for i, (a, b) in enumerate(zip(recs, now, strict=True))
                                  if a["input_sha256"] != b["input_sha256"]],
                   resumed=[i for i, (a, b) in enumerate(zip(recs, now, strict=True))
                            if a.get("resumes") or b.get("resumes")])
    return cc, compare_exact(cb.name, recs, now, cb.units)


def _check_statistical(cb: CaseBaseline, case: Case, source: str, given: list[Path] | None,
                       n: int, seed_offset: int, *, runs_root, np: int, executor,
                       notify: Notify, progress, **run_case_kwargs) -> tuple[CaseCheck, dict]:
    """Run ``n`` fresh realizations (or take the given runs) and summarise them."""
    if given:
        dirs = given
        case = Case.from_toml(Path(dirs[0]) / "case.toml")
        source = "runs"
        notify(f"{cb.name}: {len(dirs)} given run(s)")
    else:
        case = Case.from_dict(case.to_dict() | {"seed": check_seed(cb.case.seed, cb.n,
                                                                   seed_offset)})
        notify(f"{cb.name}: {n} fresh realization(s) (seed {case.seed}, {case.n_grains} "
               f"grains) under {runs_root}")
        dirs = run_realizations(case, n, runs_root, np=np, executor=executor,
                                progress=progress, **run_case_kwargs)
    seeds = _seeds(dirs)
    common = sorted(set(seeds) & set(cb.seeds))
    if common:
        raise RegressError(f"{cb.name}: the check's seeds {common} are the baseline's: a "
                           f"statistical check must use fresh realizations", "runs")
    _observe_all(dirs, executor)
    summ = summarise(_rows(dirs, cb.gamma_points))
    cc = CaseCheck(cb.name, case, source, seeds, list(dirs), changed=case_diff(cb.case, case),
                   liggghts=_liggghts_version(dirs))
    return cc, summ


def _overrides(base: Baseline, specs: Sequence[str]) -> dict[str, Case]:
    out = {}
    for spec in specs:
        case, _ = resolve_case(spec)
        if case.name in base.cases:
            out[case.name] = case
        elif len(base.cases) == 1 and len(specs) == 1:
            out[next(iter(base.cases))] = case
        else:
            raise RegressError(f"{spec}: case {case.name!r} is not in the baseline "
                               f"({', '.join(base.cases)})", "cases")
    return out


def _given_runs(base: Baseline, runs: Sequence[str]) -> dict[str, list[Path]]:
    out: dict[str, list[Path]] = {}
    for d in _run_dirs_of(runs):
        name = Case.from_toml(d / "case.toml").name
        if name not in base.cases:
            if len(base.cases) == 1:
                name = next(iter(base.cases))
            else:
                raise RegressError(f"{d}: case {name!r} is not in the baseline "
                                   f"({', '.join(base.cases)})", "runs")
        out.setdefault(name, []).append(d)
    return out
