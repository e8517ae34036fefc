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

Library code: nothing here prints; ``notify`` receives lines to show.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

import dem_cases.presets
from analysis.outputs import open_output
from analysis.regress.baseline import (
    Baseline,
    CaseBaseline,
    RegressError,
    case_diff,
    case_key,
    load_baseline,
    resolve_case,
    write_case_baseline,
    write_index,
)
from analysis.regress.defaults import DEFAULT_REALIZATIONS
from analysis.regress.observables import gamma_points, observable_unit, run_observables
from analysis.regress.stats import Comparison, Summary, compare, summarise
from dem_cases.case import Case
from dem_cases.ensemble import (
    EnsembleDir,
    default_ensemble_dir,
    is_ensemble_dir,
    realization_seed,
    run_ensemble,
)
from splitbase.provenance import describe_input, provenance, utc_now

__all__ = ["DEFAULT_ALPHA", "CheckResult", "CaseCheck", "check", "check_junit_path",
           "check_seed", "observe", "record", "run_realizations"]

#: default family-wise false-alarm rate of a check
DEFAULT_ALPHA = 0.01
#: observables shown in the table of a check (before the moved ones) when verbose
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
        raise ValueError(f"seed offset: expected an integer >= 0, got {offset!r}")
    return realization_seed(case_seed, n_baseline + offset)


def run_realizations(case: Case, n: int, runs_root: str | os.PathLike, *, np: int = 1,
                     executor=None, progress=None, **run_case_kwargs) -> list[Path]:
    """Run (or resume) ``n`` realizations of ``case`` as an ensemble under ``runs_root``;
    returns their run directories.  A failed realization raises RegressError (rerun to
    resume the others' finished work)."""
    ens = default_ensemble_dir(case, runs_root, n)
    res = run_ensemble(case, ens, n=n, np=np, executor=executor, progress=progress,
                       **run_case_kwargs)
    if res.failed:
        i, why = next(iter(res.failed.items()))
        raise RegressError(f"{case.name}: {len(res.failed)} of {n} realizations did not "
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
def record(specs: Sequence[str], out: str | os.PathLike, n: int = DEFAULT_REALIZATIONS, *,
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
    n : int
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
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise RegressError(f"--realizations: a baseline needs at least 2 realizations (their "
                           f"spread is the tolerance), got {n!r}")
    if not specs:
        raise RegressError("give at least one case (a preset name or a case TOML file)")
    cases = []
    for spec in specs:  # every case is validated before anything runs
        case, source = resolve_case(spec)
        if seed is not None:
            case = Case.from_dict(case.to_dict() | {"seed": seed})
        cases.append((case, source))
    names = [c.name for c, _ in cases]
    if len(set(names)) != len(names):
        raise RegressError(f"two cases share a name ({names}): a baseline keys cases by name")
    inputs = [describe_input(_source_path(s), "case", content_hash=case_key(c))
              for c, s in cases]  # keyed by the cases' physics: a rerun needs no --overwrite
    manifest = open_output(out, "regress record", arguments or {"cases": list(specs), "n": n},
                           inputs, overwrite=overwrite, keep=("README.md",),
                           legacy=("README.md",))
    out = Path(out)
    with manifest:
        for case, source in cases:
            t0 = time.monotonic()
            notify(f"{case.name}: {n} realizations (seed {case.seed}, hash {case.hash()}, "
                   f"{case.n_grains} grains) under {runs_root}")
            dirs = run_realizations(case, n, runs_root, np=np, executor=executor,
                                    progress=progress, **run_case_kwargs)
            first = _observe_all(dirs, executor)
            gammas = gamma_points([r.get("gamma_final", math.nan) for r in first])
            rows = _rows(dirs, gammas)
            summ = summarise(rows)
            prov = dict(provenance(), liggghts=_liggghts_version(dirs) or "unknown",
                        recorded=_utc())
            cb = CaseBaseline(name=case.name, source=source, case=case,
                              case_hash=case.hash(), key=case_key(case),
                              seeds=_seeds(dirs), gamma_points=gammas, observables=summ,
                              units={k: observable_unit(k) for k in summ}, provenance=prov)
            table = [{"index": i, "seed": s, "case_hash": Case.from_toml(d / "case.toml").hash(),
                      **r} for i, (s, d, r) in enumerate(zip(cb.seeds, dirs, rows, strict=True))]
            write_case_baseline(out, cb, table)
            notify(f"{case.name}: {len(summ)} observables from {n} realizations "
                   f"({time.monotonic() - t0:.0f} s) -> {out / case.name}")
        write_index(out, names, dict(provenance(), recorded=_utc()))
    return load_baseline(out)


def _source_path(source: str) -> Path:
    """The file of a case source (a preset's TOML file in the package)."""
    if source.startswith("preset:"):
        return Path(dem_cases.presets.__file__).parent / f"{source.removeprefix('preset:')}.toml"
    return Path(source)


def _utc() -> str:
    return utc_now()


# ---- check -------------------------------------------------------------------------------
@dataclass
class CaseCheck:
    """What a check did for one case of the baseline."""

    name: str
    case: Case
    source: str
    seeds: list[int]
    run_dirs: list[Path]
    changed: list[str] = field(default_factory=list)
    liggghts: str | None = None


@dataclass
class CheckResult:
    """The outcome of :func:`check`: the comparisons and what was run."""

    baseline: Baseline
    alpha: float
    rows: list[Comparison]
    cases: dict[str, CaseCheck]
    wall_s: float = 0.0

    @property
    def regressions(self) -> list[Comparison]:
        return [r for r in self.rows if r.verdict == "REGRESSION"]

    @property
    def passed(self) -> bool:
        return not self.regressions

    def notes(self) -> list[str]:
        """Case changes, LIGGGHTS version changes, untested observables."""
        lines = []
        for name, cc in self.cases.items():
            cb = self.baseline.cases[name]
            if cc.changed:
                lines.append(f"{name}: the case differs from the baseline's (key {cb.key} -> "
                             f"{case_key(cc.case)}); changed fields:")
                lines += [f"    {c}" for c in cc.changed]
            old = cb.provenance.get("liggghts")
            if cc.liggghts and old and cc.liggghts != old:
                lines.append(f"{name}: LIGGGHTS {old} (baseline) -> {cc.liggghts} (now)")
        untested = [r for r in self.rows if r.verdict == "untested"]
        if untested:
            lines.append("untested: " + ", ".join(f"{r.case}:{r.observable} ({r.note})"
                                                  for r in untested))
        return lines

    def table_lines(self, only_moved: bool = False) -> list[str]:
        """The table: observable, baseline mean ± std (n), now, difference / error, p (Holm),
        verdict; ``only_moved`` keeps the regressions."""
        rows = self.regressions if only_moved else self.rows
        head = ("case", "observable", "unit", "baseline", "now", "diff/err", "p", "p_holm",
                "verdict")
        body = [(r.case, r.observable, r.unit, _ms(r.baseline), _ms(r.now), _g(r.z, 3),
                 _g(r.p, 2), _g(r.p_holm, 2), r.verdict) for r in rows]
        w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
        return ["  ".join(c.ljust(w[i]) for i, c in enumerate(x)).rstrip()
                for x in [head, *body]]

    def summary_line(self) -> str:
        tested = sum(r.verdict != "untested" for r in self.rows)
        reg = self.regressions
        what = "PASSED" if not reg else f"FAILED: {len(reg)} observable(s) moved"
        return (f"{what} ({tested} observables tested over {len(self.cases)} case(s), "
                f"family-wise false-alarm rate alpha = {self.alpha:g}, Holm)")

    def write_junit(self, path: str | os.PathLike) -> Path:
        """JUnit XML: one testsuite per case, one testcase per observable (regressions are
        failures, untested observables skipped)."""
        root = ET.Element("testsuites", name="splitbottom regress check")
        for name in self.cases:
            rows = [r for r in self.rows if r.case == name]
            suite = ET.SubElement(root, "testsuite", name=f"regress.{name}",
                                  tests=str(len(rows)),
                                  failures=str(sum(r.verdict == "REGRESSION" for r in rows)),
                                  skipped=str(sum(r.verdict == "untested" for r in rows)),
                                  errors="0", time=f"{self.wall_s:.1f}")
            for r in rows:
                tc = ET.SubElement(suite, "testcase", classname=f"regress.{name}",
                                   name=r.observable, time="0")
                msg = (f"baseline {_ms(r.baseline)}, now {_ms(r.now)} {r.unit}, "
                       f"difference {_g(r.z, 3)} errors, p = {_g(r.p, 2)}, Holm p = "
                       f"{_g(r.p_holm, 2)} ({r.test})")
                if r.verdict == "REGRESSION":
                    ET.SubElement(tc, "failure", message=msg, type="regression").text = msg
                elif r.verdict == "untested":
                    ET.SubElement(tc, "skipped", message=r.note)
                else:
                    ET.SubElement(tc, "system-out").text = msg
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        ET.indent(root)
        ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
        return path


def check_junit_path(path: str | os.PathLike) -> Path:
    """Check that a JUnit XML file can be written at ``path`` (before a check runs): not a
    directory, its nearest existing parent a writable directory.  Writes nothing.

    Raises
    ------
    RegressError
        Naming ``--junit`` and the path.
    """
    path = Path(path)
    if path.is_dir():
        raise RegressError(f"--junit {path}: is a directory; expected a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise RegressError(f"--junit {path}: the file is not writable")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise RegressError(f"--junit {path}: cannot create it in {parent} (not a writable "
                           f"directory)")
    return path


def _g(v: float, digits: int) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"


def _ms(s: Summary) -> str:
    if s.n == 0:
        return "-"
    return f"{s.mean:.4g} ± {s.std:.2g} ({s.n})"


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
            raise RegressError(f"--runs {p}: neither a run directory (run.json, case.toml) nor "
                               f"an ensemble directory (ensemble.json)")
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


def check(baseline_dir: str | os.PathLike, m: int = DEFAULT_REALIZATIONS, *,
          runs: Sequence[str] = (),
          cases: Sequence[str] = (), alpha: float = DEFAULT_ALPHA,
          runs_root: str | os.PathLike = "runs", np: int = 1, executor=None,
          seed_offset: int = 0, only: Sequence[str] = (), notify: Notify = _quiet,
          progress=None, **run_case_kwargs) -> CheckResult:
    """Check every case of a baseline: run ``m`` fresh realizations (or use ``runs``),
    compare every observable.

    Parameters
    ----------
    baseline_dir : path-like
        A directory written by :func:`record`.
    m : int
        Realizations per case (``>= 1``); ignored for the cases given by ``runs``.
    runs : sequence of path-like
        Existing run or ensemble directories to use instead of running (matched to the
        baseline's cases by case name; their seeds must not be the baseline's).
    cases : sequence of str
        Cases (presets or files) to run instead of the baseline's sources, matched by name
        (a single one matches a single-case baseline whatever its name).
    alpha : float
        Family-wise false-alarm rate (Holm over every observable of every case).
    runs_root, np, executor, progress, **run_case_kwargs
        As for :func:`record`.
    seed_offset : int
        Which block of fresh seeds (see the module docstring).
    only : sequence of str
        Check only these cases of the baseline (names); the Holm family is then theirs.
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
            raise RegressError(f"{base.path}: no case {missing} (has {', '.join(base.cases)})")
        base = Baseline(base.path, {n: base.cases[n] for n in only}, base.index)
        given = {n: v for n, v in given.items() if n in base.cases}
    if not 0.0 < alpha < 1.0:
        raise RegressError(f"--alpha: expected a family-wise false-alarm rate in (0, 1), got "
                           f"{alpha!r}")
    if isinstance(m, bool) or not isinstance(m, int) or m < 1:
        raise RegressError(f"--realizations: expected an integer >= 1, got {m!r}")
    overrides = _overrides(base, cases)
    plan = {}
    for name, cb in base.cases.items():
        case, source = _current_case(cb, overrides.get(name))
        if name not in given:
            case = Case.from_dict(case.to_dict() | {"seed": check_seed(cb.case.seed, cb.n,
                                                                       seed_offset)})
        plan[name] = (case, source)
    now, checks = {}, {}
    for name, cb in base.cases.items():
        case, source = plan[name]
        if name in given:
            dirs = given[name]
            case = Case.from_toml(Path(dirs[0]) / "case.toml")
            source = "runs"
            notify(f"{name}: {len(dirs)} given run(s)")
        else:
            notify(f"{name}: {m} fresh realization(s) (seed {case.seed}, {case.n_grains} "
                   f"grains) under {runs_root}")
            dirs = run_realizations(case, m, runs_root, np=np, executor=executor,
                                    progress=progress, **run_case_kwargs)
        seeds = _seeds(dirs)
        common = sorted(set(seeds) & set(cb.seeds))
        if common:
            raise RegressError(f"{name}: the check's seeds {common} are the baseline's: a check "
                               f"must use fresh realizations")
        _observe_all(dirs, executor)
        now[name] = summarise(_rows(dirs, cb.gamma_points))
        checks[name] = CaseCheck(name, case, source, seeds, list(dirs),
                                 changed=case_diff(cb.case, case),
                                 liggghts=_liggghts_version(dirs))
    units = {k: u for cb in base.cases.values() for k, u in cb.units.items()}
    rows = compare({n: cb.observables for n, cb in base.cases.items()}, now, alpha, units)
    return CheckResult(base, alpha, rows, checks, time.monotonic() - t0)


def _overrides(base: Baseline, specs: Sequence[str]) -> dict[str, Case]:
    out = {}
    for spec in specs:
        case, _ = resolve_case(spec)
        if case.name in base.cases:
            out[case.name] = case
        elif len(base.cases) == 1 and len(specs) == 1:
            out[next(iter(base.cases))] = case
        else:
            raise RegressError(f"--case {spec}: case {case.name!r} is not in the baseline "
                               f"({', '.join(base.cases)})")
    return out


def _given_runs(base: Baseline, runs: Sequence[str]) -> dict[str, list[Path]]:
    out: dict[str, list[Path]] = {}
    for d in _run_dirs_of(runs):
        name = Case.from_toml(d / "case.toml").name
        if name not in base.cases:
            if len(base.cases) == 1:
                name = next(iter(base.cases))
            else:
                raise RegressError(f"--runs {d}: case {name!r} is not in the baseline "
                                   f"({', '.join(base.cases)})")
        out.setdefault(name, []).append(d)
    return out
