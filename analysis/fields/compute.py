"""Coarse-grained continuum fields of a run: packing fraction, velocity and strain rate.

:func:`compute_fields` walks chosen frames of a trajectory and deposits every flowing grain
(``CellParams.types``) with the kernel of :mod:`analysis.fields.kernels` onto a grid in
``(y, z)`` (straight cell) or ``(r, z)`` (cylinder), averaged over x (θ) and over the frames.
With ``S_V = Σ V_i ψ_i`` and ``S_p = Σ V_i u_i ψ_i`` (``V_i`` the grain volume) averaged over
the samples:

* packing fraction ``φ = S_V / L_x`` (straight, ``L_x`` the box length along x) or
  ``φ = S_V / (Δθ r)`` (cylinder, ``Δθ`` the angular extent of the cell, 2π by default);
* velocity ``u = S_p / S_V`` (volume-weighted: the momentum density over the mass density for
  grains of one material): ``v_x`` [m/s] in the straight cell, the angular velocity ``ω``
  [rad/s] in the cylinder;
* strain rates from the analytic kernel gradients, ``∂u/∂a = (∂S_p S_V − S_p ∂S_V) / S_V²``:
  ``|∂u/∂y|``, ``|∂u/∂z|`` (straight) or ``|r ∂ω/∂r|``, ``|r ∂ω/∂z|`` (cylinder), and the
  shear-rate magnitude ``sqrt(γ̇_a² + γ̇_z²)``.

A sample is a pair of consecutive chosen frames (``velocity = "positions"``: the grains at the
midpoint of their displacement, ``u`` the displacement over the time between the frames) or
one frame (``velocity = "columns"``: positions and the ``vx vy`` columns of the dump).
:func:`pooled_fields` pools the samples of several realizations of one case into one average
(the fields of an ensemble, as its profiles are pooled before their fit).
Definitions, the kernels and their smoothing: :doc:`/analysis/fields`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np
import pandas as pd
from pydantic import Field

from analysis.fields.kernels import Grid, Kernel, deposit
from analysis.fields.names import csv_column, field_name
from analysis.observables.bodies import sphere_weights
from analysis.observables.cell import CellParams
from analysis.observables.profiles import _frame_args, frame_column, match_displacements
from analysis.observables.transient import keep_types
from splitbase import environment
from splitbase.errors import OverBudget
from splitbase.validation import ConfigModel

__all__ = ["FieldOptions", "Fields", "check_grid", "compute_fields", "fields_from_samples",
           "pooled_fields", "prepare_pooled"]


def _allowed(text: str) -> dict:
    return {"allowed": text}


#: Bytes per grid point of a field computation: the accumulator's 6 sums, the fields and
#: the temporaries of their ratios, stress fields beside them (an upper estimate; the issue's
#: 0.005 d grid of a tiny case: 1.6 GB for 3.4e6 points, 470 B per point with stress).
GRID_BYTES_PER_POINT = 500
#: Seconds per kernel point deposited (one grain, one grid point in its support, two weights):
#: ``splitbottom bench fields`` measured 7.4 µs per grain and frame for 452 points (spacing
#: 0.25 d, c = 1 d, cutoff 3 c) on this machine, 16 ns; rounded up.
DEPOSIT_SECONDS_PER_POINT = 20e-9
#: The contact stress costs this many grain deposits per grain: tests/data/contacts_run
#: (481 grains, 1557 contacts, n_quad = 5, spacing 0.02 d) took 1.8 s for the grain fields of
#: 4 samples and 125 s for their contact stress on this machine (45 times), rounded up.
STRESS_COST_PER_GRAIN = 50


def check_grid(grid: Grid, kernel: Kernel, spacing: float, grains: int, samples: int,
               stress: bool = False) -> None:
    """Refuse a grid whose memory or deposit time is beyond the limits, before any sample.

    Parameters
    ----------
    grid, kernel : Grid, Kernel
    spacing : float
        The grid spacing [d] (named in the message: ``--spacing``).
    grains, samples : int
        Grains per sample (frame) and samples to deposit.
    stress : bool
        The contact stress is computed too (:data:`STRESS_COST_PER_GRAIN`).

    Raises
    ------
    splitbase.errors.OverBudget
        A ValueError naming ``spacing``, the grid's size, the estimate and the limit
        (``$SPLITBOTTOM_MEMORY_LIMIT_GB``, ``$SPLITBOTTOM_TIME_BUDGET_H``).
    """
    points = float(grid.na) * float(grid.nz)
    need, limit = points * GRID_BYTES_PER_POINT, environment.memory_limit()
    support = math.pi * (kernel.radius / min(grid.da, grid.dz) + 1) ** 2
    est = (DEPOSIT_SECONDS_PER_POINT * support * grains * samples
           * (1 + (STRESS_COST_PER_GRAIN if stress else 0)))
    budget = environment.time_budget()
    size = f"spacing = {spacing:g} d gives a grid of {grid.na} x {grid.nz} points"
    if need > limit:
        ok = spacing * math.sqrt(need / limit)
        raise OverBudget(f"fields: {size}, about {need / 2**30:.3g} GiB, above the limit of "
                         f"{limit / 2**30:.3g} GiB ($SPLITBOTTOM_MEMORY_LIMIT_GB); expected "
                         f"--spacing >= {ok:.2g} d")
    if est > budget:
        ok = spacing * math.sqrt(est / budget)
        raise OverBudget(f"fields: {size} and {support:.3g} kernel points per grain; "
                         f"{samples} sample(s) of {grains} grains"
                         f"{' with their contact stress' if stress else ''} would take about "
                         f"{environment.duration(est)} (estimated), above the budget of "
                         f"{environment.duration(budget)} ($SPLITBOTTOM_TIME_BUDGET_H); expected "
                         f"--spacing >= {ok:.2g} d, or fewer frames (--every)")


class FieldOptions(ConfigModel):
    """Choices of the coarse graining (lengths in grain diameters d).

    Attributes
    ----------
    kernel : {"gaussian", "lucy"}
        The kernel (:class:`~analysis.fields.kernels.Kernel`).
    width : float
        Kernel width c [d] (Gaussian standard deviation, Lucy support radius).
    cutoff : float
        Gaussian cutoff in units of c (MercuryCG's 3).
    spacing : float
        Grid spacing [d].
    velocity : {"positions", "columns"}
        Velocities from the displacement between consecutive chosen frames, or from the
        dump's ``vx vy`` columns.
    every : int
        Use every k-th frame.
    frames : list of int, optional
        Explicit frame indices (after ``every`` would pick); default every frame from the
        shear start (``CellParams.shear_start``).
    theta_extent : float
        Cylinder: angular extent of the cell [rad].
    """

    positional: ClassVar[int] = 0

    kernel: Literal["gaussian", "lucy"] = Field(
        "gaussian", json_schema_extra=_allowed("must be 'gaussian' or 'lucy'"))
    width: float = Field(1.0, gt=0, allow_inf_nan=False,
                         json_schema_extra=_allowed("[d] must be a finite number > 0"))
    cutoff: float = Field(3.0, gt=0, allow_inf_nan=False,
                          json_schema_extra=_allowed("[c] must be a finite number > 0"))
    spacing: float = Field(0.25, gt=0, allow_inf_nan=False,
                           json_schema_extra=_allowed("[d] must be a finite number > 0"))
    velocity: Literal["positions", "columns"] = Field(
        "positions", json_schema_extra=_allowed("must be 'positions' or 'columns'"))
    every: int = Field(1, ge=1, json_schema_extra=_allowed("must be an integer >= 1"))
    frames: list[int] | None = Field(None, json_schema_extra=_allowed(
        "must be a list of frame indices"))
    theta_extent: float = Field(2 * math.pi, gt=0, le=2 * math.pi, json_schema_extra=_allowed(
        "[rad] must lie in (0, 2π]"))


@dataclass
class Fields:
    """Coarse-grained fields on a grid (arrays of shape (na, nz); NaN where no grain reaches).

    Attributes
    ----------
    geometry : str
        ``"straight"`` (a = y) or ``"cylinder"`` (a = r).
    a, z : numpy.ndarray
        Grid centres [m].
    packing : numpy.ndarray
        Packing fraction φ.
    velocity : numpy.ndarray
        ``v_x`` [m/s] (straight) or ``ω`` [rad/s] (cylinder).
    rate_a, rate_z : numpy.ndarray
        ``|∂u/∂y|``, ``|∂u/∂z|`` (straight) or ``|r ∂ω/∂r|``, ``|r ∂ω/∂z|`` [1/s].
    shear_rate : numpy.ndarray
        ``sqrt(rate_a² + rate_z²)`` [1/s].
    n_samples : int
        Frame pairs (or frames) averaged.
    kernel : Kernel
        The kernel used (width in m).
    meta : dict
        Frames, timesteps and options of :func:`compute_fields`.
    grid : Grid or None
        The grid of ``a`` and ``z`` (e.g. to coarse-grain the contact stress on the same
        points).
    """

    geometry: str
    a: np.ndarray
    z: np.ndarray
    packing: np.ndarray
    velocity: np.ndarray
    rate_a: np.ndarray
    rate_z: np.ndarray
    shear_rate: np.ndarray
    n_samples: int
    kernel: Kernel
    meta: dict = field(default_factory=dict)
    grid: Grid | None = None

    NAMES: ClassVar[tuple[str, ...]] = ("packing", "velocity", "rate_a", "rate_z",
                                        "shear_rate")

    @property
    def a_name(self) -> str:
        """``"y"`` or ``"r"``."""
        return "y" if self.geometry == "straight" else "r"

    def file_name(self, name: str) -> str:
        """The name in the files of the field ``name`` of :attr:`NAMES` (``velocity`` is
        ``velocity_x`` or ``angular_velocity``: :func:`analysis.fields.names.field_name`)."""
        return field_name(name, self.geometry)

    def arrays(self) -> dict[str, np.ndarray]:
        """The grid axes and every field under their file names (``fields.npz``'s keys)."""
        return {self.a_name: self.a, "z": self.z,
                **{self.file_name(n): getattr(self, n) for n in self.NAMES}}

    def to_frame(self) -> pd.DataFrame:
        """One row per grid point: ``y [m]`` (or ``r [m]``), ``z [m]`` and every field as
        ``name [unit]`` (long format; :mod:`analysis.fields.names`)."""
        A, Z = np.meshgrid(self.a, self.z, indexing="ij")
        data = {csv_column(self.a_name): A.ravel(), csv_column("z"): Z.ravel()}
        for name in self.NAMES:
            data[csv_column(self.file_name(name))] = getattr(self, name).ravel()
        return pd.DataFrame(data)


class _Accumulator:
    """Sums ``S_V``, ``S_p`` and their gradients over samples."""

    def __init__(self, grid: Grid, kernel: Kernel):
        self.grid, self.kernel = grid, kernel
        self.sums = tuple(np.zeros((2, grid.na, grid.nz)) for _ in range(3))
        self.n = 0

    def add(self, a, z, volume, u) -> None:
        deposit(a, z, np.vstack([volume, volume * u]), self.grid, self.kernel, out=self.sums)
        self.n += 1

    def fields(self, geometry: str, line_measure) -> Fields:
        (sv, sp), (gva, gpa), (gvz, gpz) = (s / max(self.n, 1) for s in self.sums)
        a = self.grid.a
        with np.errstate(invalid="ignore", divide="ignore"):
            reached = sv > 1e-12 * max(float(sv.max()), 1e-300)
            u = np.where(reached, sp / sv, np.nan)
            du_da = np.where(reached, (gpa * sv - sp * gva) / sv**2, np.nan)
            du_dz = np.where(reached, (gpz * sv - sp * gvz) / sv**2, np.nan)
            packing = sv / line_measure(a)[:, None]
        if geometry == "cylinder":
            du_da, du_dz = a[:, None] * du_da, a[:, None] * du_dz
        ra, rz = np.abs(du_da), np.abs(du_dz)
        return Fields(geometry, a, self.grid.z, packing, u, ra, rz, np.hypot(ra, rz),
                      self.n, self.kernel, grid=self.grid)


def fields_from_samples(samples, grid: Grid, kernel: Kernel, geometry: str = "straight",
                        length: float = 1.0, theta_extent: float = 2 * math.pi) -> Fields:
    """Fields from explicit samples (the core of :func:`compute_fields`).

    Parameters
    ----------
    samples : iterable of (a, z, volume, u)
        Per sample, arrays of shape (n,): grain coordinates [m], volumes [m³] and velocities.
    grid : Grid
        The grid.
    kernel : Kernel
        The kernel (width in m).
    geometry : {"straight", "cylinder"}
        Straight: ``φ = S_V / length``; cylinder: ``φ = S_V / (theta_extent r)`` and the
        strain rates carry the factor r.
    length : float
        Straight cell: length of the cell along x [m].
    theta_extent : float
        Cylinder: angular extent [rad].

    Returns
    -------
    Fields
    """
    acc = _Accumulator(grid, kernel)
    for a, z, vol, u in samples:
        acc.add(a, z, vol, u)
    if geometry == "straight":
        def measure(a):
            return np.full(a.shape, float(length))
    else:
        def measure(a):
            return theta_extent * a
    return acc.fields(geometry, measure)


def _chosen_frames(trajectory, cell: CellParams, options: FieldOptions) -> list[int]:
    n = len(trajectory)
    if options.frames is not None:
        bad = [i for i in options.frames if not -n <= i < n]
        if bad:
            raise ValueError(f"fields: frames {bad} outside the trajectory's {n} frames")
        return [i % n for i in options.frames]
    idx = list(range(0, n, options.every))
    if cell.shear_start is not None:
        steps = trajectory.timesteps if hasattr(trajectory, "timesteps") else [
            f.timestep for f in trajectory]
        idx = [i for i in idx if steps[i] >= cell.shear_start]
    return idx


def _volume(frame) -> np.ndarray:
    """Grain volumes in the frame's row order; a multisphere sphere (``mol`` /
    ``id_multisphere`` column) carries its share of its body's true volume
    (:func:`analysis.observables.sphere_weights`), so that overlapping spheres count once."""
    rad = frame_column(frame, "radius")
    if rad is None:
        raise ValueError(f"fields: the dump needs a 'radius' column; columns: {frame.columns}")
    rad = np.asarray(rad, float)
    vol = 4.0 / 3.0 * np.pi * rad**3
    body = next((c for c in ("mol", "id_multisphere") if c in frame.columns), None)
    if body is not None:
        vol = vol * sphere_weights(np.asarray(frame[body]), frame.positions(unwrapped=False),
                                   rad, frame.box, frame.periodic)
    return vol


def _plane(pos, geometry, axis):
    if geometry == "straight":
        return pos[:, 1], pos[:, 2]
    return np.hypot(pos[:, 0] - axis[0], pos[:, 1] - axis[1]), pos[:, 2]


def _pair_sample(f0, f1, cell: CellParams, axis):
    args = _frame_args(f0, f1)
    args.pop("radius")
    ids, start, disp = match_displacements(**args)
    vol = _volume(f0)[_index_of(np.asarray(f0["id"]), ids)]
    dt = (int(f1.timestep) - int(f0.timestep)) * cell.timestep
    if dt <= 0:
        raise ValueError(f"fields: frames at timesteps {f0.timestep}, {f1.timestep} are not "
                         "in increasing order")
    mid = start + 0.5 * disp
    a, z = _plane(mid, cell.geometry, axis)
    if cell.geometry == "straight":
        u = disp[:, 0] / dt
    else:
        p0 = start[:, :2] - axis
        p1 = p0 + disp[:, :2]
        dth = np.arctan2(p0[:, 0] * p1[:, 1] - p0[:, 1] * p1[:, 0],
                         np.einsum("ij,ij->i", p0, p1))
        u = dth / dt
    return a, z, vol, u


def _index_of(ids_all, ids):
    order = np.argsort(ids_all)
    return order[np.searchsorted(ids_all, ids, sorter=order)]


def _column_sample(f, cell: CellParams, axis):
    pos = f.positions(unwrapped=False)
    vx, vy = frame_column(f, "vx"), frame_column(f, "vy")
    if vx is None or vy is None:
        raise ValueError(f"fields: velocity = 'columns' needs vx, vy columns; the dump has "
                         f"{f.columns}")
    a, z = _plane(pos, cell.geometry, axis)
    if cell.geometry == "straight":
        u = np.asarray(vx, float)
    else:
        x, y = pos[:, 0] - axis[0], pos[:, 1] - axis[1]
        u = (x * np.asarray(vy, float) - y * np.asarray(vx, float)) / (x * x + y * y)
    return a, z, _volume(f), u


def _setup(frame, cell: CellParams, options: FieldOptions):
    box = np.asarray(frame.box, float)
    pos = frame.positions(unwrapped=False)
    rad = np.asarray(frame["radius"], float)
    zlo = cell.z_bottom if cell.z_bottom is not None else float(np.min(pos[:, 2] - rad))
    zhi = float(np.max(pos[:, 2] + rad))
    if cell.geometry == "straight":
        axis = None
        a_range = (box[1, 0], box[1, 1])
    else:
        axis = np.asarray(cell.axis if cell.axis is not None else box[:2].mean(axis=1))
        reach = float(np.max(np.hypot(pos[:, 0] - axis[0], pos[:, 1] - axis[1]) + rad))
        a_range = (0.0, reach)
    grid = Grid.spanning(a_range, (zlo, zhi), options.spacing * cell.d)
    kernel = Kernel(options.kernel, options.width * cell.d, options.cutoff)
    return grid, kernel, axis, float(box[0, 1] - box[0, 0])


def compute_fields(trajectory, cell: CellParams, options: FieldOptions | None = None,
                   progress: Callable[[int, int], None] | None = None) -> Fields:
    """Coarse-grained fields of a trajectory, averaged over its chosen frames.

    Parameters
    ----------
    trajectory : sequence of frames
        ``analysis.read(...)``; frames need ``id``, positions, ``radius`` (and ``vx vy`` for
        ``velocity = "columns"``).
    cell : CellParams
        Geometry, d, timestep, axis, grain types, shear start.
    options : FieldOptions, optional
        Kernel, width, grid and frame choices.
    progress : callable, optional
        Called with cumulative ``(done, total)`` samples.

    Returns
    -------
    Fields
    """
    out = pooled_fields([trajectory], [cell], options, progress)
    out.meta = one_realization_meta(out.meta)
    return out


def one_realization_meta(meta: dict) -> dict:
    """The ``meta`` of :func:`pooled_fields` over one trajectory as :func:`compute_fields`
    gives it: ``frames`` and ``timesteps`` of that trajectory, not lists of one."""
    return {k: v[0] if k in ("frames", "timesteps") else v for k, v in meta.items()}


def prepare_pooled(trajectories, cells, options: FieldOptions, grid: Grid | None = None,
                   stress: bool = False):
    """Everything :func:`pooled_fields` decides before it deposits a sample: the chosen frames
    and first frame of every realization, the grid, the kernel, the samples per realization
    and the cell length; the grid's memory and time are checked (:func:`check_grid`, with
    the contact stress's time when ``stress``).

    Reads only the first chosen frame of each trajectory, so a caller can check a field
    computation before it claims an output directory.

    Returns
    -------
    tuple
        ``(preps, grid, kernel, totals, length)``.
    """
    if not trajectories or len(trajectories) != len(cells):
        raise ValueError(f"fields: need one cell per trajectory, got {len(trajectories)} "
                         f"trajectories and {len(cells)} cells")
    pairs = options.velocity == "positions"
    preps = []
    for k, (traj, cell) in enumerate(zip(trajectories, cells, strict=True)):
        idx = _chosen_frames(traj, cell, options)
        if len(idx) < (2 if pairs else 1):
            which = f"realization {k}: " if len(trajectories) > 1 else ""
            raise ValueError(f"fields: {which}{len(idx)} frame(s) chosen; velocity = "
                             f"{options.velocity!r} needs at least {2 if pairs else 1}")
        first = keep_types(traj[idx[0]], cell.types)
        preps.append((idx, first, _setup(first, cell, options)))
    c0 = cells[0]
    length = preps[0][2][3]
    for k, (cell, (_, _, setup)) in enumerate(zip(cells, preps, strict=True)):
        if (cell.geometry, cell.d) != (c0.geometry, c0.d) or not math.isclose(
                setup[3], length, rel_tol=1e-9):
            raise ValueError(f"fields: realization {k} has another cell ({cell.geometry}, "
                             f"d = {cell.d:g} m, length {setup[3]:g} m) than realization 0 "
                             f"({c0.geometry}, d = {c0.d:g} m, length {length:g} m)")
    if grid is None:
        grids = [setup[0] for _, _, setup in preps]
        grid = Grid.spanning(
            (min(g.a0 for g in grids), max(g.a0 + g.na * g.da for g in grids)),
            (min(g.z0 for g in grids), max(g.z0 + g.nz * g.dz for g in grids)),
            options.spacing * c0.d)
    kernel = preps[0][2][1]
    totals = [len(idx) - 1 if pairs else len(idx) for idx, _, _ in preps]
    check_grid(grid, kernel, options.spacing, max(len(first["radius"]) for _, first, _ in preps),
               sum(totals), stress)
    return preps, grid, kernel, totals, length


def pooled_fields(trajectories, cells, options: FieldOptions | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  grid: Grid | None = None) -> Fields:
    """Coarse-grained fields of several realizations of one case, their samples pooled.

    Every chosen sample of every trajectory is deposited on one grid (spanning all of their
    first chosen frames) and the sums are averaged over all samples together, so the packing
    fraction is the sample-weighted mean of the realizations' and the velocity the ratio of
    the pooled momentum and volume densities (not a mean of the realizations' velocities).

    Parameters
    ----------
    trajectories : sequence of trajectories
        One per realization (see :func:`compute_fields`).
    cells : sequence of CellParams
        The realizations' cells: one geometry, d and box length along x.
    options : FieldOptions, optional
    progress : callable, optional
        Called with cumulative ``(done, total)`` samples over all realizations.
    grid : Grid, optional
        The grid (default: the one spanning every realization's first chosen frame).

    Returns
    -------
    Fields
        ``meta["frames"]`` and ``meta["timesteps"]`` are lists with one entry per realization.

    Raises
    ------
    ValueError
        Too few frames in a realization, or realizations of different cells.
    """
    options = options or FieldOptions()
    trajectories, cells = list(trajectories), list(cells)
    pairs = options.velocity == "positions"
    preps, grid, kernel, totals, length = prepare_pooled(trajectories, cells, options, grid)
    def all_samples():
        done = 0
        for traj, cell, (idx, first, setup), total in zip(trajectories, cells, preps, totals,
                                                          strict=True):
            def step(k, _total, offset=done):
                if progress is not None:
                    progress(offset + k, sum(totals))
            yield from _samples(traj, idx, cell, setup[2], pairs, step, first)
            done += total

    out = fields_from_samples(all_samples(), grid, kernel, cells[0].geometry, length,
                              options.theta_extent)
    out.meta = {"frames": [[int(i) for i in idx] for idx, _, _ in preps],
                "timesteps": [[int(traj[idx[0]].timestep), int(traj[idx[-1]].timestep)]
                              for traj, (idx, _, _) in zip(trajectories, preps, strict=True)],
                "options": options.model_dump()}
    if len(trajectories) > 1:
        out.meta["realizations"] = len(trajectories)
    return out


def _samples(trajectory, idx: Sequence[int], cell, axis, pairs, progress, first):
    total = len(idx) - 1 if pairs else len(idx)
    prev = first
    for k in range(total):
        if pairs:
            cur = keep_types(trajectory[idx[k + 1]], cell.types)
            yield _pair_sample(prev, cur, cell, axis)
            prev = cur
        else:
            f = prev if k == 0 else keep_types(trajectory[idx[k]], cell.types)
            yield _column_sample(f, cell, axis)
        if progress is not None:
            progress(k + 1, total)
