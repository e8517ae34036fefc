"""Render the LIGGGHTS inputs of a case, one input file per stage.

Stages
------
``settle``
    Creates the box and the rough bottom, inserts the grains at random positions (random
    orientations for multisphere grains), integrates until the kinetic energy per grain is below
    :attr:`Case.settle_ke_threshold` and writes ``restart/settled.restart``.  Its step count is
    not fixed (``StageSpec.steps is None``); it gives up after :attr:`Case.settle_max_steps`
    with a line starting ``ERROR: settle:`` and writes no restart.
``shear`` (and ``reverse`` with ``protocol.reverse``)
    Reads a restart, re-declares everything not stored in restarts (materials, pair style,
    walls, multisphere templates and integrator, the driven/fixed bottom groups), drives the
    bottom and runs to the stage end.  Steps are counted globally from the start of ``shear``
    (step 0): ``shear`` is ``[0, shear_steps]``, ``reverse`` is
    ``[shear_steps, shear_steps + reverse_steps]``, so restart and dump names never collide.

Files written by the LIGGGHTS run (paths relative to the run directory)
-------------------------------------------------------------------------
* ``restart/settled.restart`` — end of settle;
* ``restart/settle.<step>.bin`` — every :func:`settle_restart_every` steps of settle (for a
  resume of an interrupted settle; removed by the runner once settle is complete);
* ``restart/restart.<step>.bin`` — every ``output.restart_every`` steps (global step);
* ``restart/<stage>.end.restart`` — end of ``shear`` / ``reverse``;
* ``dumps/<stage>_surface.<step>.txt`` — one file per frame, grains within
  ``output.surface_depth`` of the top (``dump_modify thresh``), when ``"surface"`` in
  ``output.dumps``;
* ``dumps/<stage>_grains.<step>.txt`` — one file per frame, all flowing grains, when
  ``"bulk"`` in ``output.dumps``;
* ``dumps/<stage>_contacts.<step>.txt`` — one ``dump local`` file per frame of the
  grain–grain contacts (``compute pair/gran/local pos id force``: both centres, both ids,
  the periodic flag and the force on the first grain), when ``"contacts"`` in
  ``output.dumps`` (off by default; read by :mod:`analysis.fields.stress`);
* ``dumps/settle_insert.<step>.txt`` — multisphere only: one frame right after insertion.

Dump files are LIGGGHTS ``dump custom`` text with the columns of :func:`dump_columns`
(sorted by id; ``mol`` is the body id of multisphere grains; ``ix`` the periodic image
along x, so the unwrapped x is ``x + ix * length``).  Frames are written on steps that are
multiples of :attr:`Case.dump_every`; a resumed run rewrites the same file names, so the
frames continue without gaps or duplicates.

Thermo
------
Every ``output.thermo_every`` steps (and at the end of every ``run``) LIGGGHTS prints the
columns :data:`THERMO_COLUMNS`.  LIGGGHTS drops the ``v_`` prefix in the header, so the header
line reads ``Step Atoms ngrain kegrain vmax`` (settle) and ``Step Atoms ngrain kegrain vmax
disp fdrive`` (shear/reverse); ``thermo_modify ... flush yes`` makes the log grow line by line.
``thermo_modify lost warn``: grains leaving the box show as a drop of ``Atoms``/``v_ngrain``
and a ``WARNING: Lost atoms`` line, not a stop.  Marker lines: ``SETTLED: ...`` (settle
converged), ``ERROR: settle: ...`` (did not), ``STAGE DONE: ...`` (shear/reverse finished).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import jinja2

from .case import DT_MAX_HERTZ, DT_MAX_RAYLEIGH, Case
from .liggghts.process import processor_grid, processors_line

#: neighbour skin in grain diameters.  Measured by ``splitbottom bench dem --sections 4``
#: (calib_glass_beads_straight, 1 d segments from one sheared state, docs/benchmarks.rst):
#: 0.25 d costs 12 % less LIGGGHTS CPU per step than 0.5 d (25 instead of 12 list builds per
#: 3228 steps), 0.1 d and 0.05 d no less than 0.25 d, 1 d 41 % more; no dangerous builds.
#: 0.5 d is kept: at 0.25 d the tiny claims presets lost a realization's reversed zone (1 of 6
#: against 0 of 6, not resolved) and the regression baseline's w_s spread over 6 seeds was
#: 0.50 d against 0.14 d at 0.5 d, also not understood (docs/benchmarks.rst, "Neighbour skin")
NEIGHBOR_SKIN_D = 0.5

#: MPI ranks of the settle stage, whatever ``run_case(np=...)``: LIGGGHTS' ``fix insert/pack``
#: never puts a grain centre within the grain's radius of a sub-domain face
#: (``check_dist_from_subdomain_border``, on by default; off, grains inserted by two ranks
#: overlap), so a fill on 2 ranks of a straight cell (grid 1 2 1) leaves an empty 1 d slab at
#: y = 0, the shear zone's centre.  Measured (docs/benchmarks.rst, "Two MPI ranks"): the
#: settled packing then stays looser there, and the zone-centre packing fraction after the
#: shear came out 0.514 on 2 ranks against 0.548 serial (4 and 5 realizations of
#: tiny_spheres_straight).  Settled on one rank the packing is the serial one (as the packing
#: cache, keyed by ``case.packing_hash()`` without ``np``, already assumed)
SETTLE_NP = 1

__all__ = ["NEIGHBOR_SKIN_D", "SETTLED_RESTART", "SETTLE_NP", "THERMO_COLUMNS", "StageSpec",
           "dump_columns", "liggghts_seed", "render_all", "render_stage", "settle_restart_every",
           "stages"]

#: thermo header names and their meaning, in print order
THERMO_COLUMNS: dict[str, str] = {
    "Step": "global timestep",
    "Atoms": "number of spheres in the box (grains, their multisphere spheres, bottom spheres)",
    "ngrain": "number of flowing grains (bodies for multisphere); variable v_ngrain",
    "kegrain": "translational kinetic energy per flowing grain (J), compute ke or "
               "ke/multisphere; variable v_kegrain",
    "vmax": "largest speed of a flowing sphere (m/s); variable v_vmax",
    "disp": "signed slider displacement of the stage so far (m; cylinder: arc at R_s); "
            "shear/reverse only; variable v_disp",
    "fdrive": "load of the drive: the grains' force along x on the moving half-bottom (N, "
              "straight) or their torque about the axis on the rotating disk (N m, cylinder); "
              "shear/reverse only; variable v_fdrive",
}

_TEMPLATES = Path(__file__).with_name("templates")


SETTLED_RESTART = "restart/settled.restart"


@dataclass(frozen=True)
class StageSpec:
    """One stage of a case, and how it chains to the stage before it.

    Attributes
    ----------
    name : str
        ``"settle"``, ``"shear"`` or ``"reverse"``.
    steps : int or None
        Number of steps of the stage (None for settle, which ends on its energy criterion).
    first_step : int
        Global step at which the stage starts (0 for settle and shear).
    read_restart : str or None
        Restart the stage starts from, relative to the run directory (the previous stage's
        :attr:`end_restart`; None for settle, which creates the packing).
    end_restart : str
        Restart the stage writes when it ends, relative to the run directory.
    max_steps : int or None
        Settle only: the step after which settling gives up (:attr:`Case.settle_max_steps`).
    """

    name: str
    steps: int | None
    first_step: int = 0
    read_restart: str | None = None
    end_restart: str = ""
    max_steps: int | None = None

    @property
    def end_step(self) -> int | None:
        """Global step at which the stage ends (None for settle)."""
        return None if self.steps is None else self.first_step + self.steps

    @property
    def last_step(self) -> int:
        """Last step the stage can reach: :attr:`end_step`, or ``max_steps`` for settle."""
        return self.max_steps if self.steps is None else self.end_step


def stages(case: Case) -> list[StageSpec]:
    """The stages of ``case`` in run order, each starting from the restart of the one before.

    This is the one definition of the stage chain: :func:`render_all`, the runner and the
    ``run.json`` record use it.
    """
    out = [StageSpec("settle", None, 0, None, SETTLED_RESTART,
                     max_steps=int(case.settle_max_steps))]
    names = ["shear"] + (["reverse"] if case.protocol["reverse"] else [])
    step = 0
    for name in names:
        n = int(case.shear_steps if name == "shear" else case.reverse_steps)
        out.append(StageSpec(name, n, step, out[-1].end_restart,
                             f"restart/{name}.end.restart"))
        step += n
    return out


@lru_cache(maxsize=1)
def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=False,
        autoescape=False,
    )


def _is_prime(n: int) -> bool:
    if n < 2:
        return False
    if n % 2 == 0:
        return n == 2
    f = 3
    while f * f <= n:
        if n % f == 0:
            return False
        f += 2
    return True


def liggghts_seed(seed: int, label: str) -> int:
    """A prime > 10000 (what LIGGGHTS requires) derived from the case seed and a label."""
    h = int.from_bytes(hashlib.sha256(f"{seed}:{label}".encode()).digest()[:8], "big")
    n = 10_007 + h % 900_000_000
    while not _is_prime(n):
        n += 1
    return n


def dump_columns(case: Case) -> list[str]:
    """Columns of the per-frame dumps (``mol`` only for multisphere grains)."""
    cols = ["id", "type"]
    if case.is_multisphere:
        cols.append("mol")
    return cols + ["x", "y", "z", "ix", "iy", "iz", "vx", "vy", "vz", "radius"]


def _g(x: float) -> str:
    return f"{x:.10g}"


def _matrix(diag: float, wall: float) -> str:
    # types: 1 grains, 2 glued bottom spheres, 3 walls; row-major 3x3
    m = [[diag, diag, wall], [diag, diag, wall], [wall, wall, wall]]
    return " ".join(_g(v) for row in m for v in row)


def _box_context(case: Case) -> dict:
    """Simulation box, boundary and insertion region."""
    g, d = case.geometry, case.d
    ztop = case.insert_top + 2 * case.max_grain_extent
    lo = case.base_height + 0.05 * d
    if case.kind == "straight":
        half = 0.5 * g["width"]
        return {
            "box": f"0.0 {_g(g['length'])} {_g(-half)} {_g(half)} 0.0 {_g(ztop)}",
            "boundary": "p f m",
            "insert_region": (
                f"region          insreg block 0.0 {_g(g['length'])} {_g(-half + 0.02 * d)} "
                f"{_g(half - 0.02 * d)} {_g(lo)} {_g(case.insert_top)} units box"),
        }
    ro = g["outer_radius"]
    pad = 0.5 * d
    return {
        "box": f"{_g(-ro - pad)} {_g(ro + pad)} {_g(-ro - pad)} {_g(ro + pad)} 0.0 {_g(ztop)}",
        "boundary": "f f m",
        "insert_region": (
            f"region          insreg cylinder z 0.0 0.0 {_g(ro - 0.02 * d)} {_g(lo)} "
            f"{_g(case.insert_top)} units box"),
    }


def _template_context(case: Case) -> dict:
    """Grain templates (multisphere bodies or sphere size classes) and their seeds."""
    if case.is_multisphere:
        templates = [
            {"seed": liggghts_seed(case.seed, f"template{i}"), "n": t.n_spheres,
             "spheres": t.liggghts_spheres(), "weight": _g(1.0 / len(case.templates))}
            for i, t in enumerate(case.templates)
        ]
        spheres_per_grain = case.templates[0].n_spheres
        if any(t.n_spheres != spheres_per_grain for t in case.templates):
            raise AssertionError("all multisphere templates must have the same sphere count")
    else:
        templates = [
            {"seed": liggghts_seed(case.seed, f"template{i}"), "radius": _g(0.5 * c.diameter),
             "weight": _g(c.mass_fraction)}
            for i, c in enumerate(case.size_classes)
        ]
        spheres_per_grain = 1
    return {"multisphere": case.is_multisphere, "templates": templates,
            "spheres_per_grain": spheres_per_grain}


def _material_context(case: Case) -> dict:
    """Contact model: moduli, coefficient matrices, rolling friction."""
    m = case.material
    rolling = m["rolling_friction"] > 0
    return {
        "soft_particles": m["soft_particles"], "hard_particles": m["hard_particles"],
        "skin": _g(NEIGHBOR_SKIN_D * case.d), "E": _g(m["youngs_modulus"]),
        "nu": _g(m["poisson_ratio"]),
        "restitution_matrix": _matrix(m["restitution"], m["restitution"]),
        "friction_matrix": _matrix(m["friction"], m["wall_friction"]),
        "rolling": rolling,
        "rolling_matrix": _matrix(m["rolling_friction"], m["rolling_friction"]),
        "rolling_model": " rolling_friction cdt" if rolling else "",
        "density": _g(m["density"]),
    }


def _settle_context(case: Case) -> dict:
    """What only the settle stage needs: the rough bottom and the settling loop."""
    n = case.settle_check_steps
    return {
        "base": [[_g(v) for v in row] for row in case.rough_base()],
        "check_steps": n, "min_checks": case.settle_min_steps // n,
        "max_checks": case.settle_max_steps // n, "min_steps": case.settle_min_steps,
        "max_steps": case.settle_max_steps, "ke_threshold": _g(case.settle_ke_threshold),
        "insert_dump": "settle_insert" if case.is_multisphere else "",
        "settle_restart_every": settle_restart_every(case), "read_restart": "",
    }


def _drive_context(case: Case, stage: str, split_radius: str) -> dict:
    """What only shear/reverse need: the drive, frames and restarts."""
    o, p = case.output, case.protocol
    sign = -1.0 if stage == "reverse" else 1.0
    v = sign * case.drive_speed
    c = {
        "velocity": _g(v), "dump_every": case.dump_every, "restart_every": o["restart_every"],
        "dumps": list(o["dumps"]), "surface_depth": _g(o["surface_depth"]),
        "dump_columns": " ".join(dump_columns(case)),
        "displacement_per_step": _g(v * case.timestep),
        "frame_displacement_d": _g(case.dump_every * case.drive_speed * case.timestep / case.d),
    }
    if case.kind == "cylinder":
        c["rotation_period"] = _g(2 * math.pi / p["angular_velocity"])
        c["rotation_axis_z"] = "1.0" if sign > 0 else "-1.0"
        c["drive_text"] = f"bottom disk R_s = {split_radius} m at Ω = " \
            f"{_g(sign * p['angular_velocity'])} rad/s"
    else:
        c["drive_text"] = f"slider (y > 0 half-bottom and side wall) at v = {c['velocity']} m/s"
    return c


def _context(case: Case, stage: str, np: int = 1) -> dict:
    """The template variables ``c`` of one stage (``np``: MPI ranks, for ``processors``)."""
    g = case.geometry
    c = {
        "name": case.name, "hash": case.hash(), "packing_hash": case.packing_hash(),
        "stage": stage, "kind": case.kind, "shape": case.shape, "d": _g(case.d),
        "dt": _g(case.timestep),
        "processors": processors_line(processor_grid(np, case.cell_lengths)) if np > 1 else "",
        "vchar": _g(case.characteristic_velocity),
        "thermo_every": case.output["thermo_every"],
        "dt_max_rayleigh": DT_MAX_RAYLEIGH, "dt_max_hertz": DT_MAX_HERTZ,
        "dist_seed": liggghts_seed(case.seed, "distribution"),
        "insert_seed": liggghts_seed(case.seed, "insert"),
        "n_grains": case.n_grains,
        "base_diameter": _g(g["base_diameter"]),
        "y_fixed_wall": _g(-0.5 * g["width"]) if case.kind == "straight" else "",
        "y_moving_wall": _g(0.5 * g["width"]) if case.kind == "straight" else "",
        "outer_radius": _g(g.get("outer_radius", 0.0)),
        "split_radius": _g(g.get("split_radius", 0.0)),
        **_box_context(case), **_material_context(case), **_template_context(case),
    }
    if stage == "settle":
        c.update(_settle_context(case))
    else:
        c.update(_drive_context(case, stage, c["split_radius"]))
    return c


def settle_restart_every(case: Case) -> int:
    """Steps between the settle stage's restarts: ``output.restart_every`` rounded to a
    multiple of the kinetic-energy check interval (at least one check)."""
    n = case.settle_check_steps
    return n * max(1, round(case.output["restart_every"] / n))


def _relative(path, run_dir: Path) -> str:
    """``path`` relative to ``run_dir`` when it lies inside it (LIGGGHTS runs there)."""
    p = Path(path)
    if p.is_absolute():
        try:
            p = p.relative_to(run_dir.resolve())
        except ValueError:
            pass
    return p.as_posix()


def _settle_resume(case: Case, ctx: dict, run_dir: Path, read_restart, start_step) -> None:
    """Context of a settle resumed from one of its own periodic restarts."""
    start = int(start_step) if start_step is not None else -1
    every = ctx["settle_restart_every"]
    if start <= 0 or start % every or start >= case.settle_max_steps:
        raise ValueError(
            f"render_stage: start_step of a resumed settle must be a positive multiple "
            f"of {every} (its restart interval) below {case.settle_max_steps}, "
            f"got {start_step}"
        )
    done = (start - 1) // ctx["check_steps"]
    ctx.update(read_restart=_relative(read_restart, run_dir), start_step=start,
               done_checks=done, next_check=min(done + 2, ctx["max_checks"]))


def _drive_range(spec: StageSpec, ctx: dict, run_dir: Path, read_restart, start_step,
                 steps) -> None:
    """Context of the step range of a shear/reverse run (possibly resumed)."""
    name = spec.name
    if read_restart is None:
        raise ValueError(f"render_stage: stage {name!r} needs read_restart (a restart file)")
    start = spec.first_step if start_step is None else int(start_step)
    if not spec.first_step <= start <= spec.end_step:
        raise ValueError(
            f"render_stage: start_step must be in [{spec.first_step}, {spec.end_step}] "
            f"for stage {name!r}, got {start}"
        )
    n = spec.end_step - start if steps is None else int(steps)
    if start + n != spec.end_step:
        raise ValueError(
            f"render_stage: start_step + steps must be the stage end {spec.end_step} "
            f"for stage {name!r}, got {start} + {n}"
        )
    ctx.update(read_restart=_relative(read_restart, run_dir), start_step=start,
               end_step=spec.end_step, first_step=spec.first_step)


def render_stage(case: Case, name: str, run_dir: str | Path, *, read_restart: Path | None = None,
                 start_step: int | None = None, steps: int | None = None,
                 np: int = 1) -> Path:
    """Write the LIGGGHTS input of one stage into ``run_dir`` and return its path.

    Parameters
    ----------
    case : Case
        The validated case.
    name : str
        A stage name from :func:`stages`.
    run_dir : path
        Run directory; ``dumps/`` and ``restart/`` are created in it.  LIGGGHTS must run with
        ``run_dir`` as working directory (all paths in the input are relative).
    read_restart : path, optional
        Restart to start from (required for shear/reverse; for settle only when it resumes from
        one of its own ``restart/settle.<step>.bin``).  Relative paths are relative to
        ``run_dir``.
    start_step : int, optional
        Global step of ``read_restart`` (default: the stage's first step).  For a resume, the
        step of the latest ``restart/restart.<step>.bin`` (settle: ``settle.<step>.bin``).
    steps : int, optional
        Steps to run from ``start_step`` (default: to the stage end).  ``start_step + steps``
        must equal the stage end.
    np : int
        MPI ranks the input is for: ``np > 1`` adds a ``processors px py 1`` line (see
        :func:`dem_cases.liggghts.process.processor_grid`); ``np = 1`` renders none.  The
        settle stage is always rendered for :data:`SETTLE_NP` ranks.

    Returns
    -------
    pathlib.Path
        ``run_dir/in.<name>.liggghts``.
    """
    specs = {s.name: s for s in stages(case)}
    if name not in specs:
        raise ValueError(f"render_stage: name must be one of {', '.join(specs)}, got {name!r}")
    run_dir = Path(run_dir)
    (run_dir / "dumps").mkdir(parents=True, exist_ok=True)
    (run_dir / "restart").mkdir(parents=True, exist_ok=True)
    ctx = _context(case, name, SETTLE_NP if name == "settle" else np)
    if name == "settle":
        template = "settle.liggghts.j2"
        if read_restart is not None:
            _settle_resume(case, ctx, run_dir, read_restart, start_step)
    else:
        template = "shear.liggghts.j2"
        _drive_range(specs[name], ctx, run_dir, read_restart, start_step, steps)
    ctx["template"] = template
    text = _env().get_template(template).render(c=ctx)
    out = run_dir / f"in.{name}.liggghts"
    out.write_text(text)
    return out


def render_all(case: Case, run_dir: str | Path, *, np: int = 1) -> list[Path]:
    """Render every stage's input of ``case`` into ``run_dir``, each from its stage's start.

    Parameters
    ----------
    case : Case
        The validated case.
    run_dir : path
        Run directory (created with ``dumps/`` and ``restart/``).
    np : int
        MPI ranks the inputs are for (see :func:`render_stage`).

    Returns
    -------
    list of pathlib.Path
        ``run_dir/in.<stage>.liggghts`` in run order (:func:`stages`).
    """
    return [render_stage(case, spec.name, run_dir, read_restart=spec.read_restart,
                         start_step=spec.first_step, steps=spec.steps, np=np)
            for spec in stages(case)]
