"""The fields of a run directory: the grains' fields and, with a contact dump, σ and μ = τ/p.

:func:`run_fields` reads a dem_cases run directory (its ``run.json`` gives the cell), computes
:func:`~analysis.fields.compute_fields` over the chosen frames and, when the run wrote a
contact dump (``"contacts"`` in the case's ``[output] dumps``: ``run.json`` lists it as
``dumps.shear_contacts``), the contact stress of :func:`~analysis.fields.contact_stress` on
the same grid from the contact frames between the first and the last chosen frame.
:func:`field_maps` draws the maps, :func:`write_fields` writes them with the grids
(``splitbottom fields RUN -o DIR``).  Given an ensemble directory, :func:`run_fields` pools
the samples (and contact frames) of all its completed realizations into one average on one
grid (``splitbottom fields ENSEMBLE -o DIR``).

The stress misses the contacts with mesh walls (see :mod:`analysis.fields.stress`), and every
field is diluted where the kernel reaches past the grains: :meth:`RunFields.bulk` marks the
grid points farther than a kernel radius from the side walls (the grid's a-edges) and the base
(its lower z-edge) where φ ≥ :data:`BULK_PHI` (below the free surface); μ is drawn only
there.
"""

from __future__ import annotations

import glob
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from analysis.fields.compute import (
    FieldOptions,
    Fields,
    one_realization_meta,
    pooled_fields,
    prepare_pooled,
)
from analysis.fields.names import STRESS_FIELDS, csv_column, units_of
from analysis.fields.stress import Stress, contact_stress, contacts_of_frame
from analysis.io import read
from analysis.io.rundir import find_inputs, is_run_dir, read_run_json
from analysis.observables.cell import CellParams
from analysis.observables.transient import keep_types
from dem_cases.ensembledir import EnsembleDir, is_ensemble_dir
from splitbase.files import atomic_write_text

__all__ = ["BULK_PHI", "RunFields", "check_run_fields", "contact_dumps", "field_maps",
           "run_fields", "write_fields"]

#: Packing fraction below which a grid point counts as outside the bed (free surface).
BULK_PHI = 0.3


def contact_dumps(run_dir) -> str | None:
    """The glob pattern of a run directory's contact dump, or None when it has none.

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory; its ``run.json`` ``dumps`` mapping names the contact dump
        (``shear_contacts``, or another key ending in ``contacts``).

    Returns
    -------
    str or None
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir() or not is_run_dir(run_dir):
        return None
    dumps = read_run_json(run_dir).get("dumps")
    if not isinstance(dumps, dict):
        return None
    keys = sorted((k for k in dumps if k.endswith("contacts")),
                  key=lambda k: k != "shear_contacts")
    for key in keys:
        pattern = str(run_dir / dumps[key])
        if glob.glob(pattern):
            return pattern
    return None


@dataclass
class RunFields:
    """Fields of one run.

    Attributes
    ----------
    fields : Fields
        Packing fraction, velocity, strain rates.
    stress : Stress or None
        Contact stress on the same grid (None without a contact dump).
    cell : analysis.observables.cell.CellParams
        The run's cell.
    source : dict
        ``dumps`` (the grain dump pattern), ``contacts`` (the contact dump pattern or None),
        ``contact_frames`` (timesteps of the contact frames averaged).
    """

    fields: Fields
    stress: Stress | None
    cell: object
    source: dict

    def bulk(self) -> np.ndarray:
        """Boolean (na, nz): farther than a kernel radius from the side walls and the base,
        and φ ≥ :data:`BULK_PHI`."""
        f = self.fields
        r = f.kernel.radius
        grid = f.grid
        a_lo, a_hi = grid.a0, grid.a0 + grid.na * grid.da
        if f.geometry == "cylinder":
            a_lo = -np.inf  # the axis is no wall
        ok_a = (f.a > a_lo + r) & (f.a < a_hi - r)
        ok_z = f.z > grid.z0 + r
        with np.errstate(invalid="ignore"):
            dense = np.nan_to_num(f.packing) >= BULK_PHI
        return ok_a[:, None] & ok_z[None, :] & dense

    def summary(self) -> dict:
        """``n_samples``, ``grid`` (na, nz), ``contact_frames`` (count), ``mu_median`` (the
        median of :meth:`mu_bulk`, NaN without a stress) and ``n_bulk`` (its grid points)."""
        mu = self.mu_bulk()
        n = int(np.isfinite(mu).sum())
        return {"n_samples": self.fields.n_samples, "grid": self.fields.packing.shape,
                "contact_frames": len(self.source["contact_frames"]),
                "mu_median": float(np.nanmedian(mu)) if n else float("nan"), "n_bulk": n}

    def mu_bulk(self) -> np.ndarray:
        """μ = τ/p inside :meth:`bulk`, NaN elsewhere (and everywhere without a stress)."""
        if self.stress is None:
            return np.full(self.fields.packing.shape, np.nan)
        return np.where(self.bulk(), self.stress.mu, np.nan)


def _load_runs(target):
    """``(ensemble?, run directories, dump patterns, cells, trajectories)`` of a run or an
    ensemble directory (its completed realizations); the trajectories are read lazily."""
    ensemble = is_ensemble_dir(target)
    if ensemble:
        ed = EnsembleDir(target)
        runs = [ed.path / r["run_dir"] for r in ed.records() if r["status"] == "completed"]
        if not runs:
            raise ValueError(f"{ed.path}: no completed realization to coarse-grain (run "
                             f"`splitbottom dem run {ed.path}`)")
    else:
        runs = [Path(target)]
    dumps, cells, trajs = [], [], []
    for run in runs:
        pattern, meta, _ = find_inputs(run)
        if not meta:
            raise ValueError(f"{run}: the fields need a run directory with run.json "
                             "(geometry, d, timestep); a bare dump has none")
        dumps.append(pattern)
        cells.append(CellParams.from_mapping(meta))
        trajs.append(read(pattern))
    return ensemble, runs, dumps, cells, trajs


def check_run_fields(target, options: FieldOptions | None = None, stress: bool = True) -> None:
    """Check a field computation of ``target`` before any work: its inputs, frames and grid
    (:func:`~analysis.fields.compute.prepare_pooled`: memory and time of the grid).  Reads
    only the first chosen frame of each realization.

    Raises
    ------
    ValueError
        What :func:`run_fields` would raise before its first sample, ``--spacing`` named for
        a grid beyond the memory limit or the time budget.
    """
    _, runs, _, cells, trajs = _load_runs(target)
    stress = stress and all(contact_dumps(run) is not None for run in runs)
    prepare_pooled(trajs, cells, options or FieldOptions(), stress=stress)


def run_fields(target, options: FieldOptions | None = None, stress: bool = True,
               n_quad: int = 5, progress: Callable[[int, int], None] | None = None
               ) -> RunFields:
    """Coarse-grained fields of a run directory, with the contact stress when it has one;
    of an ensemble directory, pooled over its completed realizations.

    Parameters
    ----------
    target : path-like
        A dem_cases run directory (``run.json``; the geometry, d and timestep come from it),
        or an ensemble directory (``ensemble.json``): the samples of all its completed
        realizations are pooled (:func:`~analysis.fields.compute.pooled_fields`), and so
        are their contact frames (the stress is used only when every realization has a
        contact dump).
    options : FieldOptions, optional
        Kernel, width, grid and frames.
    stress : bool
        Coarse-grain the contact dump too, when the run has one.
    n_quad : int
        Gauss–Legendre points of the branch-vector integral.
    progress : callable, optional
        Called with cumulative ``(done, total)`` samples: those of the grain fields, then
        (``total`` grows by them) the contact frames of the stress.

    Returns
    -------
    RunFields
        For an ensemble, ``source`` also has ``realizations`` (the run directories) and
        ``dumps``/``contacts`` are lists, one per realization.
    """
    options = options or FieldOptions()
    ensemble, runs, dumps, cells, trajs = _load_runs(target)
    done = [0]

    def track(n: int, total: int) -> None:
        done[0] = n
        if progress is not None:
            progress(n, total)

    f = pooled_fields(trajs, cells, options, track)
    patterns = [contact_dumps(run) if stress else None for run in runs]
    st, frames = None, []
    if all(p is not None for p in patterns):
        samples = []
        for k, pattern in enumerate(patterns):
            samples.append(_contact_samples(pattern, trajs[k], cells[k], f.meta, k))
            frames.append(samples[-1][1])
        cell, first = cells[0], trajs[0][f.meta["frames"][0][0]]
        box = np.asarray(first.box, float)
        axis = (cell.axis if cell.axis is not None else tuple(box[:2].mean(axis=1)))
        st = contact_stress(_counted(samples, done[0], progress), f.grid, f.kernel,
                            cell.geometry, length=float(box[0, 1] - box[0, 0]),
                            theta_extent=options.theta_extent, axis=axis, n_quad=n_quad)
    if not ensemble:
        f.meta = one_realization_meta(f.meta)
        source = {"dumps": dumps[0], "contacts": patterns[0] if st is not None else None,
                  "contact_frames": frames[0] if frames else []}
    else:
        source = {"dumps": dumps, "contacts": patterns if st is not None else None,
                  "contact_frames": [t for fr in frames for t in fr],
                  "realizations": [str(r) for r in runs]}
    return RunFields(f, st, cells[0], source)


def _counted(samples, offset: int, progress):
    """The contact samples of every realization in turn, ``progress(offset + k, offset +
    frames)`` after each (the samples' bar goes on over the contact frames)."""
    total = offset + sum(len(t) for _, t in samples)
    k = offset
    for gen, _ in samples:
        for c in gen:
            yield c
            k += 1
            if progress is not None:
                progress(k, total)


def _contact_samples(pattern: str, traj, cell, meta: dict, k: int):
    """(generator of contact samples, their timesteps) of realization ``k``: its contact
    frames between its first and last chosen grain frames."""
    local = read(pattern, format="local")
    lo, hi = meta["timesteps"][k]
    sel = [i for i, t in enumerate(local.timesteps) if lo <= int(t) <= hi]
    if not sel:
        raise ValueError(f"{pattern}: no contact frame between the chosen grain frames' "
                         f"timesteps {lo} and {hi} (contact frames at "
                         f"{list(map(int, local.timesteps))})")
    first = traj[meta["frames"][k][0]]
    ids = None if cell.types is None else keep_types(first, cell.types)["id"]
    return ((contacts_of_frame(local[i], ids=ids) for i in sel),
            [int(local.timesteps[i]) for i in sel])


def _panel(fig, ax, f: Fields, d: float, values, label, title, **kw):
    """One map on the a–z plane, its axes in grain diameters ``d`` (m)."""
    mesh = ax.pcolormesh(f.a / d, f.z / d, np.asarray(values, float).T, shading="nearest",
                         **kw)
    fig.colorbar(mesh, ax=ax, label=label)
    ax.set_xlabel(f"{f.a_name} [d]")
    ax.set_ylabel("z [d]")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)


def field_maps(rf: RunFields) -> Figure:
    """Maps of u, φ, the shear rate and (with a contact dump) μ = τ/p in the bulk; lengths
    (the axes, the kernel width) in grain diameters d of the run's cell.

    Parameters
    ----------
    rf : RunFields
        The fields of a run.

    Returns
    -------
    matplotlib.figure.Figure
    """
    f = rf.fields
    unit = "m/s" if f.geometry == "straight" else "rad/s"
    width = 2.2 * max(2.0, 3.2 * (f.a[-1] - f.a[0]) / max(f.z[-1] - f.z[0], 1e-12))
    fig = Figure(figsize=(min(width, 16.0), 7.2))
    axes = fig.subplots(2, 2)
    d = float(rf.cell.d)
    kern = f"{f.kernel.name} c = {f.kernel.width / d:.2g} d, {f.n_samples} samples"
    _panel(fig, axes[0, 0], f, d, f.velocity, f"u [{unit}]", f"velocity ({kern})")
    _panel(fig, axes[0, 1], f, d, f.packing, "φ", "packing fraction", vmin=0)
    _panel(fig, axes[1, 0], f, d, f.shear_rate, "|γ̇| [1/s]", "shear-rate magnitude", vmin=0)
    ax = axes[1, 1]
    if rf.stress is None:
        ax.set_axis_off()
        ax.text(0.5, 0.5, "μ = τ/p: no contact dump in this run\n(add \"contacts\" to the "
                "case's [output] dumps)", ha="center", va="center", transform=ax.transAxes,
                fontsize=9)
    else:
        _panel(fig, ax, f, d, rf.mu_bulk(), "μ = τ/p", f"friction μ = τ/p in the bulk "
               f"({len(rf.source['contact_frames'])} contact frames)", vmin=0,
               vmax=max(0.6, float(np.nanpercentile(rf.mu_bulk(), 98)) if
                        np.isfinite(rf.mu_bulk()).any() else 0.6))
    fig.tight_layout()
    return fig


def write_fields(rf: RunFields, out_dir) -> list[Path]:
    """Write ``fields.csv``, ``fields.npz``, ``fields.png`` and ``fields.json`` into ``out_dir``.

    Every field has one name in both files (:mod:`analysis.fields.names`): ``fields.csv`` has
    one row per grid point, the columns ``y [m]`` or ``r [m]``, ``z [m]``, the fields of
    :attr:`Fields.NAMES` under their file names and, with a stress, ``pressure [Pa]``,
    ``shear_stress [Pa]``, ``mu [1]``, then ``bulk [1]``; ``fields.npz`` the grid axes ``y``
    (or ``r``), ``z`` and every field as (na, nz) arrays (with a stress also ``sigma``,
    (3, 3, na, nz)); ``fields.json`` the options, frames, sources and the unit of every
    array (``units``).

    Parameters
    ----------
    rf : RunFields
        The fields of a run.
    out_dir : path-like
        Created if missing.

    Returns
    -------
    list of pathlib.Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f = rf.fields
    df = f.to_frame()
    arrays = f.arrays()
    if rf.stress is not None:
        st = rf.stress
        for name in STRESS_FIELDS:
            df[csv_column(name)] = getattr(st, name).ravel()
            arrays[name] = getattr(st, name)
        arrays["sigma"] = st.sigma
    df[csv_column("bulk")] = rf.bulk().ravel()
    arrays["bulk"] = rf.bulk()
    paths = [out / "fields.csv", out / "fields.npz", out / "fields.png", out / "fields.json"]
    atomic_write_text(paths[0], df.to_csv(index=False))
    np.savez_compressed(paths[1], **arrays)
    field_maps(rf).savefig(paths[2], dpi=110)
    info = {"geometry": f.geometry, "a": f.a_name, "units": units_of(arrays),
            "n_samples": f.n_samples,
            "kernel": {"name": f.kernel.name, "width_m": f.kernel.width,
                       "cutoff": f.kernel.cutoff}, **f.meta, **rf.source}
    atomic_write_text(paths[3], json.dumps(info, indent=2, default=str) + "\n")
    return paths
