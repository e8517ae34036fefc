"""Run a split-bottom case in LIGGGHTS stage by stage: the orchestration.

:func:`run_case` renders a :class:`dem_cases.case.Case` stage by stage
(:func:`dem_cases.render.stages`) into a run directory, reuses cached settled packings, resumes
interrupted runs from the last complete restart, and records everything in ``run.json``
(a :class:`dem_cases.state.RunState`).  The pieces it drives live in
:mod:`dem_cases.liggghts` (log parsing, processes and MPI, restart checks, dump checks) and
:mod:`dem_cases.rundir` (the run directory and the packing cache); their public names are
re-exported here.

Library code: nothing here prints; progress goes to the ``progress`` callback, messages to
``logging``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import filelock

from splitbase.provenance import utc_now

from . import render as _render
from .errors import DEMRunError, RestartError, RunDirError
from .liggghts.checks import check_dump_frame
from .liggghts.log import DOUBLE_INTEGRATION, Limits, LogMonitor, ThermoBlock, parse_log
from .liggghts.process import (
    INSTALL_HINT,
    Progress,
    StageRun,
    _tail,
    ensure_thermo_flush,
    find_liggghts,
    liggghts_command,
    processor_grid,
    processors_line,
    run_input,
    set_processors,
)
from .liggghts.restart import RestartInfo, last_good_restart, verify_restart
from .rundir import LOCK_FILE, PackingCache, RunDir, default_run_dir
from .state import RunState, StageState

__all__ = [
    "DOUBLE_INTEGRATION",
    "INSTALL_HINT",
    "Limits",
    "LogMonitor",
    "Progress",
    "RestartInfo",
    "RunResult",
    "RunState",
    "StageRun",
    "StageState",
    "ThermoBlock",
    "check_dump_frame",
    "render_case",
    "ensure_thermo_flush",
    "find_liggghts",
    "last_good_restart",
    "liggghts_command",
    "parse_log",
    "processor_grid",
    "processors_line",
    "run_case",
    "runner_alive",
    "run_input",
    "set_processors",
    "verify_restart",
]

log = logging.getLogger(__name__)

#: thermo columns of the rendered inputs (dem_cases.render): grains, KE per grain, max speed
# (LIGGGHTS prints v_name columns as "name" in the thermo header; both spellings are checked)
CASE_KE_COLUMNS = ("kegrain", "v_kegrain")
CASE_V_COLUMNS = ("vmax", "v_vmax")
#: blow-up limit: speeds beyond this multiple of the case's characteristic velocity
V_LIMIT_FACTOR = 10.0
V_LIMIT_FLOOR = 1.0  # m/s


@dataclass
class RunResult:
    """Outcome of :func:`run_case`.

    Attributes
    ----------
    run_dir : Path
        The run directory.
    status : str
        ``"completed"`` (the only status a returned result has; failures raise).
    state : dict
        The final ``run.json`` content.
    wall_s : float
        Wall time of this call (s).
    resumed : bool
        Whether this call resumed an interrupted run.
    packing_cache_hit : bool
        Whether the settled packing came from the cache.
    frames : dict
        ``{kind: number of frames}``.
    """

    run_dir: Path
    status: str
    state: dict
    wall_s: float
    resumed: bool
    packing_cache_hit: bool
    frames: dict[str, int]

    def summary_lines(self) -> list[str]:
        """Human-readable summary (the CLI prints it)."""
        st = self.state
        lines = [f"run directory  {self.run_dir}",
                 f"status         {self.status}" + ("  (resumed)" if self.resumed else "")]
        for name, s in st.get("stages", {}).items():
            extra = ""
            if s.get("status") == "cached":
                extra = "  (settled packing from the cache)"
            elif s.get("resumed_from") is not None:
                extra = f"  (resumed from step {s['resumed_from']})"
            steps = s.get("last_step")
            lines.append(f"  {name:<8} {s.get('status', '?'):<10} {s.get('wall_s', 0.0):8.1f} s"
                         + (f"  to step {steps}" if steps is not None else "") + extra)
        for kind, n in self.frames.items():
            lines.append(f"  frames {kind}: {n}  ({st.get('dumps', {}).get(kind, '')})")
        lines.append(f"grains         {st.get('n_grains')}   timestep {st.get('timestep')} s   "
                     f"inertial number {st.get('inertial_number', float('nan')):.3g}")
        lines.append(f"wall time      {self.wall_s:.1f} s (this call)")
        if st.get("cpu_s"):
            lines.append(f"CPU time       {st['cpu_s']:.1f} s (LIGGGHTS, every stage and "
                         f"attempt)")
        return lines


def _case_limits(case) -> Limits:
    """Blow-up limits of a case: speeds above ``V_LIMIT_FACTOR`` times the characteristic
    velocity (free fall from the insertion top, or the drive), at least ``V_LIMIT_FLOOR``."""
    v_max = max(V_LIMIT_FACTOR * float(case.characteristic_velocity), V_LIMIT_FLOOR)
    return Limits(ke_max=0.5 * float(case.grain_mass) * v_max**2, v_max=v_max,
                  ke_columns=CASE_KE_COLUMNS, v_columns=CASE_V_COLUMNS)


def _geometry_record(case) -> dict:
    g, p = case.geometry, case.protocol
    rec = {"kind": case.kind, "d": case.d, "fill_height": g["fill_height"],
           "drive_speed": case.drive_speed, "z_bottom": case.base_height}
    if case.kind == "straight":
        rec.update(length=g["length"], width=g["width"], speed=p["speed"],
                   split="y = 0, the y > 0 half-bottom moves along +x")
    else:
        rec.update(outer_radius=g["outer_radius"], split_radius=g["split_radius"],
                   angular_velocity=p["angular_velocity"], axis=[0.0, 0.0],
                   split="the bottom disk r < split_radius rotates about z at the origin")
    rec["cell_size"] = list(case.cell_lengths) + [float(g["fill_height"])]
    return rec


def _seeds(case) -> dict:
    """The case seed and the LIGGGHTS seeds (primes) the rendered inputs derive from it."""
    liggghts_seed = _render.liggghts_seed
    out = {"seed": case.seed, "insert": liggghts_seed(case.seed, "insert"),
           "distribution": liggghts_seed(case.seed, "distribution")}
    n_templates = len(case.templates) if case.is_multisphere else len(case.size_classes)
    out["templates"] = [liggghts_seed(case.seed, f"template{i}") for i in range(n_templates)]
    return out


def _lock_holder(path: Path) -> str:
    try:
        return path.read_text().strip()
    except OSError:
        return ""


def runner_alive(run_dir: str | os.PathLike) -> bool:
    """True when a runner holds the run directory's lock now.

    The lock is an OS file lock, released when its process dies however it ends (SIGKILL
    included), so a run.json that says ``running`` without a live holder is stale.
    """
    path = Path(run_dir) / LOCK_FILE
    if not path.exists():
        return False
    lock = filelock.FileLock(path, timeout=0, thread_local=False)
    try:
        lock.acquire()
    except filelock.Timeout:
        return True
    lock.release()
    return False


@contextlib.contextmanager
def _locked(run_dir: Path) -> Iterator[None]:
    """Hold the run directory's lock (an OS file lock, released when the process dies).

    The lock file keeps the PID of its holder for the message a second runner gets.
    """
    path = run_dir / LOCK_FILE
    lock = filelock.FileLock(path, timeout=0, thread_local=False)
    holder = _lock_holder(path)  # read first: a contender may not find it written later
    try:
        lock.acquire()
    except filelock.Timeout:
        holder = _lock_holder(path) or holder or "?"
        raise RunDirError(f"{run_dir} is being run by process {holder}") from None
    try:
        with open(path, "w") as fh:  # the lock is on the open file, not its content
            fh.write(str(os.getpid()))
        yield
    finally:
        lock.release()


def run_case(case, run_dir: str | os.PathLike | None = None, *, np: int = 1,
             progress: Callable[[Progress], None] | None = None,
             wall_limit: float | None = None, resume: bool = True,
             cache_dir: str | os.PathLike | None = None, use_cache: bool = True,
             runs_root: str | os.PathLike = "runs", binary: str | None = None,
             poll_interval: float = 0.25,
             on_start: Callable[[subprocess.Popen], None] | None = None) -> RunResult:
    """Render and run every stage of a case, resuming where an earlier run stopped.

    Parameters
    ----------
    case : dem_cases.case.Case
        The validated case.
    run_dir : path-like, optional
        Run directory; default ``<runs_root>/<case.name>-<case.hash()>``.
    np : int
        MPI ranks (``>= 1``); ``np > 1`` runs the shear/reverse stages as ``mpirun -np N``
        with a ``processors px py 1`` line chosen from the cell's horizontal extents
        (:func:`processor_grid`).  The settle stage always runs on one rank
        (:data:`dem_cases.render.SETTLE_NP`), so the packing is the serial one whatever ``np``.
    progress : callable, optional
        Receives :class:`Progress` reports (the CLI draws a tqdm bar from them).
    wall_limit : float, optional
        Wall-clock budget of this call in seconds; when it runs out LIGGGHTS is stopped,
        run.json says ``"interrupted"`` and :class:`WallLimitExceeded` is raised.  Calling
        again resumes.
    resume : bool
        True: continue an interrupted run from its last complete restart (or return at once
        if it is complete).  False: delete the outputs and start afresh.
    cache_dir : path-like, optional
        Packing cache; default ``$SPLITBOTTOM_CACHE`` or ``<run_dir parent>/.cache``.
    use_cache : bool
        Reuse / store the settled packing by ``case.packing_hash()``.
    binary : str, optional
        LIGGGHTS executable (default ``$LIGGGHTS`` or ``liggghts``).
    on_start : callable, optional
        Called with each LIGGGHTS ``Popen`` (tests use it to kill a run).

    Returns
    -------
    RunResult

    Raises
    ------
    ValueError
        Bad ``np``/``wall_limit`` (before anything runs).
    DEMRunError
        A subclass naming the failure; run.json records status and reason.
    """
    if not isinstance(np, int) or np < 1:
        raise ValueError(f"np: expected an integer >= 1, got {np!r}")
    if wall_limit is not None and not wall_limit > 0:
        raise ValueError(f"wall_limit: expected a positive number of seconds, got {wall_limit!r}")
    case.summary()  # derived quantities (timestep limit, ...): a CaseError before any file
    exe = find_liggghts(binary)
    if np > 1:
        liggghts_command("x", "x", "x", np=np, binary=exe)  # fails early without mpirun
    t0 = time.monotonic()
    deadline = t0 + wall_limit if wall_limit is not None else None
    rd = RunDir(run_dir if run_dir is not None else default_run_dir(case, runs_root))
    rd.path.mkdir(parents=True, exist_ok=True)
    job = _Job(case, rd, np=np, exe=exe, progress=progress, deadline=deadline, resume=resume,
               use_cache=use_cache, poll_interval=poll_interval, on_start=on_start, t0=t0)
    with _locked(rd.path):
        return _run_locked(job, cache_dir)


@dataclass
class _Job:
    """What every step of one :func:`run_case` call needs."""

    case: object
    rd: RunDir
    np: int
    exe: str
    progress: Callable[[Progress], None] | None
    deadline: float | None
    resume: bool
    use_cache: bool
    poll_interval: float
    on_start: Callable[[subprocess.Popen], None] | None
    t0: float
    grid: tuple[int, int, int] = (1, 1, 1)
    limits: Limits = field(default_factory=Limits)
    cache: PackingCache | None = None
    state: RunState | None = None
    #: grain count at the end of the latest stage (a lower count later is a loss)
    atoms: int | None = None
    cache_hit: bool = False


def _initial_state(job: _Job, old: dict, cache_root: Path) -> RunState:
    """The state of this call: the case's record, and the stages' history from ``old``."""
    case = job.case
    summary = case.summary()
    resumed = bool(old)
    state = RunState(
        status="running", created=old.get("created", utc_now()),
        case={"name": case.name, "hash": case.hash(), "packing_hash": case.packing_hash(),
              "file": "case.toml"},
        liggghts={"binary": job.exe, "version": old.get("liggghts", {}).get("version"),
                  "np": job.np, "mpirun": job.np > 1,
                  "processors": processors_line(job.grid).removeprefix("processors ")
                  if job.np > 1 else None},
        seeds=_seeds(case), timestep=case.timestep, inertial_number=case.inertial_number,
        n_grains=case.n_grains, geometry=_geometry_record(case),
        dump_every=summary.get("dump_every"), restart_every=case.output.restart_every,
        limits={"v_max_m_s": job.limits.v_max, "ke_max_J": job.limits.ke_max},
        packing_cache={"dir": str(cache_root), "hash": case.packing_hash(), "hit": False,
                       "stored": False},
        case_summary=summary, resumes=old.get("resumes", 0) + (1 if resumed else 0),
        wall_s=old.get("wall_s", 0.0))
    old_stages = old.get("stages", {})
    for spec in _render.stages(case):
        if spec.name == "shear":
            state.shear_start_step = spec.first_step  # the drive starts here: γ = 0
        prev = old_stages.get(spec.name, {})
        state.stages[spec.name] = StageState(
            status=prev.get("status", "pending"), steps=spec.steps,
            first_step=spec.first_step, last_step=spec.last_step,
            wall_s=prev.get("wall_s", 0.0), cpu_s=prev.get("cpu_s", 0.0),
            attempts=prev.get("attempts", []),
            input=f"in.{spec.name}.liggghts")
    if "packing_cache" in old:
        state.packing_cache.update({k: old["packing_cache"][k] for k in ("hit", "stored",
                                    "source") if k in old["packing_cache"]})
    return state


def _check_old(case, rd: RunDir, old: dict, resume: bool = True) -> None:
    """Refuse another case's run directory and unresumable outputs (before any change)."""
    rd.check_owner(case, fresh=not resume)


def render_case(case, run_dir: str | os.PathLike) -> list[Path]:
    """Write ``case.toml`` and every stage's input into ``run_dir`` (``splitbottom dem render``).

    The directory is locked while it is written and checked first
    (:meth:`~dem_cases.rundir.RunDir.check_owner`): a run directory of another case, one being
    run, or one with outputs but no run.json is refused untouched.

    Returns
    -------
    list of pathlib.Path
        ``case.toml`` and the inputs, in run order.
    """
    case.summary()  # derived quantities (timestep bounds, ...): a CaseError before any file
    rd = RunDir(run_dir)
    rd.check_owner(case)
    rd.create()
    with _locked(rd.path):
        rd.check_owner(case)
        case.to_toml(rd.case_toml)
        return [rd.case_toml, *_render.render_all(case, rd.path)]


def _run_locked(job: _Job, cache_dir) -> RunResult:
    """:func:`run_case` once the run directory is locked."""
    case, rd = job.case, job.rd
    _check_old(case, rd, {}, job.resume)  # refuses a damaged run.json unless fresh
    old = rd.load() if job.resume else {}
    if old and job.resume and old.get("status") == "completed":
        missing = rd.missing_frames()
        if missing:
            raise RunDirError(f"{rd.path} completed, but frames it wrote are gone ({missing}): "
                              f"nothing was changed; restore them, or rerun with `splitbottom "
                              f"dem run --fresh` (its analysis is then redone)")
        return RunResult(rd.path, "completed", old, time.monotonic() - job.t0, resumed=False,
                         packing_cache_hit=bool(old.get("packing_cache", {}).get("hit")),
                         frames={k: len(v) for k, v in rd.frames().items()})
    if not job.resume and (rd.exists() or rd.outputs()):
        rd.clean_outputs()
        old = {}
    rd.create()
    case.to_toml(rd.case_toml)
    job.grid = processor_grid(job.np, case.cell_lengths) if job.np > 1 else (1, 1, 1)
    cache_root = Path(cache_dir or os.environ.get("SPLITBOTTOM_CACHE")
                      or rd.path.parent / ".cache")
    job.cache = PackingCache(cache_root)
    job.limits = _case_limits(case)
    job.state = state = _initial_state(job, old, cache_root)
    rd.save(state)
    current = None
    try:
        for spec in _render.stages(case):
            current = spec.name
            if spec.steps is None:
                _settle(job, spec)
            else:
                _drive_stage(job, spec)
        current = None
    except BaseException as exc:
        _record_failure(job, exc, current)
        raise
    state.status, state.reason, state.error = "completed", None, None
    _finish_state(rd, state, job.t0)
    return RunResult(rd.path, "completed", state.to_dict(), time.monotonic() - job.t0,
                     resumed=bool(old), packing_cache_hit=job.cache_hit,
                     frames={k: v["count"] for k, v in state.frames.items()})


def _record_failure(job: _Job, exc: BaseException, current: str | None) -> None:
    """Write the failure (status, reason, error) into run.json."""
    state = job.state
    err = exc if isinstance(exc, DEMRunError) else None
    status = err.status if err is not None else (
        "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed")
    state.status = status
    state.reason = err.reason if err is not None else type(exc).__name__
    state.error = err.to_dict() if err is not None else {"type": type(exc).__name__,
                                                         "message": str(exc)}
    if current is not None:
        state.stages[current].status = status
    try:
        _finish_state(job.rd, state, job.t0)
    except OSError:  # e.g. the disk is full: run.json must still say failed, and why
        job.rd.save_failure_in_place(state)


def _settle(job: _Job, spec) -> None:
    """The settle stage: already done, from the packing cache, or run (resumed if it can)."""
    case, rd, st = job.case, job.rd, job.state.stages[spec.name]
    settled = rd.settled_restart
    if st.status in ("completed", "cached") and settled.is_file():
        info = verify_restart(settled, binary=job.exe)
        job.atoms = info.atoms
        st.record(atoms=info.atoms, last_step=info.step)
        job.cache_hit = st.status == "cached"
        return
    if job.use_cache and _settle_from_cache(job, st, settled):
        return
    settled.unlink(missing_ok=True)
    # an interrupted settle continues from its newest readable periodic restart
    read_restart, start = None, 0
    if st.attempts and job.resume:
        began = min(a.get("started_epoch", 0.0) for a in st.attempts)
        cands = [(s, f) for s, f in rd.periodic_restarts("settle")
                 if 0 < s < case.settle_max_steps and f.stat().st_mtime >= began - 1.0]
        info, rejected = last_good_restart(cands, binary=job.exe)
        st.rejected_restarts = rejected
        if info is not None:
            read_restart, start = f"restart/{info.path.name}", info.step
            st.resumed_from = start
    if read_restart is None:
        rd.remove_frames(after=-1, prefix=f"{spec.name}_")
        rd.remove_restarts(after=-1, prefix="settle")
    else:
        rd.remove_restarts(after=start, prefix="settle")
    res = _attempt(job, spec, read_restart=read_restart, start_step=start, steps=None,
                   atoms_expected=None)
    if not settled.is_file():
        raise DEMRunError("settle stage ended without writing restart/settled.restart",
                          log_lines=_tail(res.log, 15), stage=spec.name, step=res.step)
    # its periodic restarts are only for a resume of the stage
    rd.remove_restarts(after=-1, prefix="settle")
    # LIGGGHTS wrote it and exited cleanly: complete (no extra read_restart pass, which would
    # cost ~0.3 s per run); grain count from the last thermo line
    job.atoms = res.atoms
    st.record(status="completed", atoms=res.atoms, last_step=res.step)
    if job.use_cache:
        job.cache.put(case.packing_hash(), settled,
                      {"case": case.name, "case_hash": case.hash(),
                       "run_dir": str(rd.path.resolve()), "atoms": res.atoms,
                       "step": res.step, "liggghts": job.state.liggghts["version"]},
                      extra_files=[res.log])
        job.state.packing_cache.update(stored=True)
    rd.save(job.state)


def _settle_from_cache(job: _Job, st: StageState, settled: Path) -> bool:
    """Copy a readable cached packing into the run directory; False when there is none."""
    key = job.case.packing_hash()
    hit = job.cache.get(key)
    if hit is None:
        return False
    try:
        info = verify_restart(hit, binary=job.exe)
    except RestartError:
        return False
    job.cache.copy_to(key, settled)
    job.atoms = info.atoms
    job.cache_hit = True
    st.record(status="cached", atoms=info.atoms, last_step=info.step)
    job.state.packing_cache.update(hit=True, source=str(hit), meta=job.cache.meta(key))
    job.rd.save(job.state)
    return True


def _resume_point(job: _Job, spec, st: StageState) -> tuple[str | None, int]:
    """The restart (and its step) a shear/reverse stage starts from: its start, or the newest
    good periodic restart of an interrupted attempt."""
    read_restart, start = spec.read_restart, spec.first_step
    if st.attempts and job.resume:
        began = min(a.get("started_epoch", 0.0) for a in st.attempts)
        cands = [(s, f) for s, f in job.rd.periodic_restarts()
                 if spec.first_step < s <= spec.last_step and f.stat().st_mtime >= began - 1.0]
        info, rejected = last_good_restart(cands, binary=job.exe, atoms=job.atoms)
        st.rejected_restarts = rejected
        if info is not None:
            read_restart = f"restart/{info.path.name}"
            start = info.step
            st.resumed_from = start
    return read_restart, start


def _drive_stage(job: _Job, spec) -> None:
    """A shear/reverse stage: already done, or run from its start or its last restart."""
    rd, name, st = job.rd, spec.name, job.state.stages[spec.name]
    end = rd.end_restart(name)
    last = spec.last_step
    if st.status == "completed" and end.is_file():
        job.atoms = verify_restart(end, binary=job.exe).atoms
        return
    read_restart, start = _resume_point(job, spec, st)
    if read_restart is None:
        raise RestartError(f"stage {name} has no restart to start from")
    # frames after the restart step are written again by the resumed run
    removed = rd.remove_frames(after=start, prefix=f"{name}_")
    rd.remove_restarts(after=start, before=last + 1)
    end.unlink(missing_ok=True)
    if removed:
        log.info("stage %s: removed %d frames after step %d", name, len(removed), start)
    res = _attempt(job, spec, read_restart=read_restart, start_step=start,
                   steps=last - start, atoms_expected=job.atoms)
    if not end.is_file():
        raise DEMRunError(f"stage {name} ended without writing restart/{end.name}",
                          log_lines=_tail(res.log, 15), stage=name, step=res.step)
    if res.step is not None and res.step != last:
        raise DEMRunError(f"stage {name} ended at step {res.step}, expected {last}",
                          log_lines=_tail(res.log, 15), stage=name, step=res.step)
    st.record(status="completed", atoms=res.atoms)
    job.atoms = res.atoms if res.atoms is not None else job.atoms
    rd.save(job.state)


def _finish_state(rd: RunDir, state: RunState, t0: float) -> None:
    frames = rd.frames()
    state.frames = {k: {"count": len(v), "first_step": v[0], "last_step": v[-1]}
                    for k, v in frames.items() if v}
    state.dumps = {k: f"dumps/{k}.*.txt" for k in frames}
    state.wall_s = state.wall_s + (time.monotonic() - t0)
    state.cpu_s = sum(st.cpu_s for st in state.stages.values())
    rd.save(state)


def _attempt(job: _Job, spec, *, read_restart, start_step, steps, atoms_expected) -> StageRun:
    """Render and run one attempt of a stage; record it in the state (saved to run.json)."""
    name, rd, state = spec.name, job.rd, job.state
    st = state.stages[name]
    suffix = "" if read_restart is None or start_step == spec.first_step else f".r{start_step}"
    log_name, screen_name, stdout_name = (f"{x}.{name}{suffix}"
                                          for x in ("log", "screen", "stdout"))
    np_ = _render.SETTLE_NP if spec.steps is None else job.np
    input_path = _render.render_stage(job.case, name, rd.path, read_restart=read_restart,
                                      start_step=start_step, steps=steps, np=np_)
    ensure_thermo_flush(input_path)
    attempt = {"started": utc_now(), "started_epoch": time.time(), "start_step": start_step,
               "read_restart": read_restart, "log": log_name, "screen": screen_name,
               "stdout": stdout_name, "status": "running"}
    st.attempts.append(attempt)
    st.status = "running"
    rd.save(state)
    try:
        res = run_input(input_path, cwd=rd.path, stage=name, log_name=log_name,
                        screen_name=screen_name, stdout_name=stdout_name, np=np_,
                        first_step=start_step, last_step=spec.last_step, limits=job.limits,
                        atoms_expected=atoms_expected, progress=job.progress,
                        deadline=job.deadline, poll_interval=job.poll_interval,
                        binary=job.exe, on_start=job.on_start, frame_prefix=f"{name}_")
    except BaseException as exc:
        attempt.update(status=getattr(exc, "status", "failed"), ended=utc_now(),
                       wall_s=time.time() - attempt["started_epoch"],
                       cpu_s=getattr(exc, "cpu_s", None))
        st.wall_s += attempt["wall_s"]
        st.cpu_s += attempt["cpu_s"] or 0.0
        raise
    attempt.update(status="completed", ended=utc_now(), wall_s=res.wall_s, cpu_s=res.cpu_s,
                   end_step=res.step, command=res.command, warnings=res.warnings[-20:],
                   frames_checked=res.frames_checked)
    st.wall_s += res.wall_s
    st.cpu_s += res.cpu_s or 0.0
    if res.version:
        state.liggghts["version"] = res.version
    return res
