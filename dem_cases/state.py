"""The typed state of a run: :class:`RunState` and its :class:`StageState` per stage.

Both serialise (:meth:`RunState.to_dict`) to the ``run.json`` layout the runner has always
written (same keys, same order), so run directories from before read the same.  Attempts stay
plain dicts (they are a log of what happened, with keys added as an attempt progresses).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["RunState", "StageState"]


@dataclass
class StageState:
    """One stage in ``run.json["stages"]``.

    Attributes
    ----------
    status : str
        ``pending``, ``running``, ``completed``, ``cached`` (settle from the packing cache),
        ``failed`` or ``interrupted``.
    steps, first_step, last_step : int or None
        The stage's step range (``steps`` None for settle).
    wall_s : float
        Wall time of every attempt of the stage (s).
    cpu_s : float
        CPU time (user + system, every MPI rank) of the LIGGGHTS processes of every attempt
        of the stage (s; 0 for a settled packing from the cache).
    attempts : list of dict
        One record per LIGGGHTS run of the stage.
    input : str
        The rendered input file name.
    resumed_from : int or None
        The restart step the latest attempt resumed from.
    atoms : int or None
        Grain count at the end of the stage (written once known).
    rejected_restarts : list of str or None
        Why newer restarts were not usable for a resume (written once a resume was tried).
    """

    status: str
    steps: int | None
    first_step: int
    last_step: int
    wall_s: float = 0.0
    cpu_s: float = 0.0
    attempts: list[dict] = field(default_factory=list)
    input: str = ""
    resumed_from: int | None = None
    atoms: int | None = None
    rejected_restarts: list[str] | None = None
    _known: set[str] = field(default_factory=set, repr=False, compare=False)

    def record(self, **values: Any) -> None:
        """Set fields (``atoms``, ``last_step``, ...); ``atoms`` is written from then on."""
        for key, value in values.items():
            setattr(self, key, value)
            self._known.add(key)

    @classmethod
    def from_dict(cls, d: dict) -> StageState:
        """A stage record read from ``run.json`` (missing keys get their defaults)."""
        st = cls(status=d.get("status", "pending"), steps=d.get("steps"),
                 first_step=d.get("first_step", 0), last_step=d.get("last_step", 0),
                 wall_s=d.get("wall_s", 0.0), cpu_s=d.get("cpu_s", 0.0),
                 attempts=list(d.get("attempts", [])),
                 input=d.get("input", ""), resumed_from=d.get("resumed_from"),
                 rejected_restarts=d.get("rejected_restarts"))
        if "atoms" in d:
            st.record(atoms=d["atoms"])
        return st

    def to_dict(self) -> dict:
        """The ``run.json`` record of the stage."""
        out = {"status": self.status, "steps": self.steps, "first_step": self.first_step,
               "last_step": self.last_step, "wall_s": self.wall_s, "cpu_s": self.cpu_s,
               "attempts": self.attempts,
               "input": self.input, "resumed_from": self.resumed_from}
        if "atoms" in self._known:
            out["atoms"] = self.atoms
        if self.rejected_restarts is not None:
            out["rejected_restarts"] = self.rejected_restarts
        return out


@dataclass
class RunState:
    """The whole ``run.json`` of a run directory (``schema`` and ``updated`` are added on save).

    The attributes are the top-level keys of ``run.json``, in order; ``stages`` maps stage
    names (in run order) to :class:`StageState`.  ``shear_start_step`` is the step at which
    the drive starts (the shear stage's first step): the origin γ = 0 of the analysis.
    """

    status: str
    created: str
    case: dict
    liggghts: dict
    seeds: dict
    timestep: float
    inertial_number: float
    n_grains: int
    geometry: dict
    dump_every: int | None
    restart_every: int
    limits: dict
    packing_cache: dict
    case_summary: dict
    reason: str | None = None
    error: dict | None = None
    dumps: dict = field(default_factory=dict)
    frames: dict = field(default_factory=dict)
    shear_start_step: int | None = None
    stages: dict[str, StageState] = field(default_factory=dict)
    resumes: int = 0
    wall_s: float = 0.0
    #: LIGGGHTS CPU time of every stage and attempt (s): the sum of the stages' ``cpu_s``
    cpu_s: float = 0.0

    @classmethod
    def from_dict(cls, d: dict) -> RunState:
        """A state read from ``run.json`` (``schema`` and ``updated`` are dropped).

        Parameters
        ----------
        d : dict
            The parsed ``run.json`` (:func:`dem_cases.rundir.read_run_json`).

        Returns
        -------
        RunState
            With one :class:`StageState` per stage, in the file's order.
        """
        names = [f.name for f in fields(cls)]
        kw = {k: d.get(k) for k in names if k != "stages" and k in d}
        for k in ("dumps", "frames", "case", "liggghts", "seeds", "geometry", "limits",
                  "packing_cache", "case_summary"):
            kw.setdefault(k, {})
        kw.setdefault("status", "unknown")
        kw.setdefault("created", "")
        for k in ("timestep", "inertial_number", "n_grains", "dump_every", "restart_every"):
            kw.setdefault(k, None)
        state = cls(**kw)
        state.stages = {k: StageState.from_dict(v) for k, v in d.get("stages", {}).items()}
        return state

    def to_dict(self) -> dict:
        """The ``run.json`` content (keys in the order the runner always wrote them)."""
        return {
            "status": self.status, "reason": self.reason, "error": self.error,
            "created": self.created, "case": self.case, "liggghts": self.liggghts,
            "seeds": self.seeds, "timestep": self.timestep,
            "inertial_number": self.inertial_number, "n_grains": self.n_grains,
            "geometry": self.geometry, "dump_every": self.dump_every,
            "restart_every": self.restart_every, "dumps": self.dumps, "frames": self.frames,
            "shear_start_step": self.shear_start_step,
            "limits": self.limits, "packing_cache": self.packing_cache,
            "stages": {k: v.to_dict() for k, v in self.stages.items()},
            "resumes": self.resumes, "case_summary": self.case_summary, "wall_s": self.wall_s,
            "cpu_s": self.cpu_s,
        }
