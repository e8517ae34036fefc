"""ParaView output of a run or an ensemble: grains as point data, force chains as lines, the
cell's surfaces moving with the drive, coarse-grained fields as a rectilinear grid, and
``.pvd`` files grouping them (``splitbottom export``; the files and arrays with their units:
:doc:`/analysis/export`).

For a run directory, :func:`export_run` writes into ``OUT`` (``<step>`` the timestep
zero-padded to the digits of the largest one, :func:`step_width`, so that names sort as
times):

- ``frames/frame_<step>.vtp`` (or ``.vtu``): one file per frame, the grain centres as
  points with the arrays ``id``, ``type``, ``radius``, ``displacement`` (3 components, since
  the first exported frame at or after the shear start, unwrapped), ``velocity`` (the ``vx vy
  vz`` columns, or the displacement since the previous frame over the time between them)
  and, for multisphere bodies (a ``mol`` / ``id_multisphere`` column), ``body`` (the body
  id) and ``axis`` (the unit rod axis of the sphere's body, the principal axis of the
  body's sphere centres from :func:`analysis.observables.axes_from_spheres`; head-tail
  symmetric, so its sign is arbitrary);
- ``forces/forces_<step>.vtp`` (with a contact dump): the contacts of that timestep as lines
  with the normal and tangential force (:func:`analysis.export_parts.force_chains`);
- ``walls/walls_<step>.vtp``: the base halves, walls and floor at that time
  (:func:`analysis.export_parts.cell_surfaces`);
- ``grains.pvd``, ``forces.pvd``, ``walls.pvd``: their time series (``timestep`` attribute =
  simulated time since the shear start, in s);
- ``fields.vtr``: the coarse-grained fields of :func:`analysis.fields.compute_fields`
  averaged over the exported frames, as point data of a rectilinear grid whose points are
  ``(x, y, z) = (0, a, z)`` (straight cell, a = y) or ``(a, 0, z)`` (cylinder, a = r), the
  fields named as in every file of them (:mod:`analysis.fields.names`: ``velocity_x`` or
  ``angular_velocity``, ``rate_y`` or ``rate_r``, ...); with a contact dump also the stress
  (``pressure``, ``shear_stress``, ``mu``, ``sigma``) of :func:`analysis.fields.run_fields`;
- ``run.pvd``: all of them as the parts (:data:`PARTS`) of one dataset.

An ensemble directory gets one such folder per realization, ``OUT/<realization>/``, the
fields pooled over the realizations in ``OUT/fields.vtr`` and ``OUT/ensemble.pvd`` grouping
everything.  Every VTK file carries the FieldData of :func:`analysis.export_parts.stamp`
(units, provenance, time).  Everything goes through pyvista (VTK's own writers), so the files
open in ParaView.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.export_parts import cell_geometry, cell_surfaces, force_chains, stamp
from analysis.fields import FieldOptions, contact_dumps, run_fields
from analysis.fields.names import STRESS_FIELDS, field_name
from analysis.io import read, unwrap
from analysis.io.rundir import find_inputs, read_run_json
from analysis.observables import axes_from_spheres
from analysis.observables.cell import CellParams
from analysis.observables.transient import keep_types
from dem_cases.ensemble import is_ensemble_dir
from dem_cases.ensembledir import EnsembleDir
from splitbase.extras import optional
from splitbase.files import atomic_save, atomic_write_text
from splitbase.provenance import provenance

__all__ = ["FORMATS", "PARTS", "STRESS_NAMES", "GrainFrame", "RunExport", "export",
           "export_run", "field_name", "fields_grid", "frame_points", "grain_frames",
           "rod_axes", "step_width", "write_pvd"]

FORMATS = ("vtp", "vtu")


#: Columns that carry the multisphere body id of a sphere, in order of preference.
BODY_COLUMNS = ("mol", "id_multisphere")


def rod_axes(frame, body_column: str) -> np.ndarray:
    """The unit axis of every sphere's multisphere body, shape (n, 3), in row order.

    The axis of a body is the principal axis of its sphere centres (bodies straddling a
    periodic boundary made whole first), :func:`analysis.observables.axes_from_spheres`;
    NaN for single-sphere bodies.

    Parameters
    ----------
    frame : analysis.io.Frame
        A frame with the column ``body_column``.
    body_column : str
        ``"mol"`` or ``"id_multisphere"``.

    Returns
    -------
    numpy.ndarray
    """
    if body_column not in frame.columns:
        raise ValueError(f"rod axes: no body-id column {body_column!r} in the frame; columns: "
                         f"{', '.join(frame.columns)}")
    mol = np.asarray(frame[body_column], np.int64)
    bodies, _, axes = axes_from_spheres(mol, frame.positions(unwrapped=False), frame.box,
                                        frame.periodic)
    return axes[np.searchsorted(bodies, mol)]


def frame_points(frame, displacement, velocity, body_column=None, axes=None):
    """A ``pyvista.PolyData`` of one frame's grains with their point data.

    Parameters
    ----------
    frame : analysis.io.Frame
        The frame (rows sorted by id).
    displacement, velocity : numpy.ndarray, shape (n, 3)
        Per grain, in the frame's row order.
    body_column : str, optional
        Name of the body-id column (multisphere): written as ``body``.
    axes : numpy.ndarray, shape (n, 3), optional
        Rod axis of each sphere's body (:func:`rod_axes`): written as ``axis``.

    Returns
    -------
    pyvista.PolyData
    """
    with optional("viz", "the ParaView export"):
        import pyvista as pv

    poly = pv.PolyData(np.asarray(frame.positions(unwrapped=False), float))
    poly.point_data["id"] = np.asarray(frame["id"], np.int64)
    for name in ("type", "radius"):
        if name in frame.columns:
            poly.point_data[name] = np.asarray(frame[name])
    poly.point_data["displacement"] = np.asarray(displacement, float)
    poly.point_data["velocity"] = np.asarray(velocity, float)
    if body_column is not None:
        poly.point_data["body"] = np.asarray(frame[body_column], np.int64)
    if axes is not None:
        poly.point_data["axis"] = np.asarray(axes, float)
    return poly


#: Stress arrays of ``fields.vtr`` when the run has a contact dump (:class:`Stress` properties).
STRESS_NAMES = STRESS_FIELDS


def fields_grid(fields, stress=None):
    """A ``pyvista.RectilinearGrid`` holding a :class:`~analysis.fields.Fields` as point data.

    Parameters
    ----------
    fields : analysis.fields.Fields
        The fields.
    stress : analysis.fields.Stress, optional
        The contact stress on the same grid: adds ``pressure``, ``shear_stress``, ``mu`` and
        ``sigma`` (9 components, row-major ``σ_xx, σ_xy, …``; in the cylinder ``r, θ, z``).

    Returns
    -------
    pyvista.RectilinearGrid
    """
    with optional("viz", "the ParaView export"):
        import pyvista as pv

    zero = np.zeros(1)
    if fields.geometry == "straight":
        grid = pv.RectilinearGrid(zero, fields.a, fields.z)
    else:
        grid = pv.RectilinearGrid(fields.a, zero, fields.z)

    def flat(values):  # VTK orders points x fastest: (a, z) arrays flattened with a fastest
        return np.asarray(values, float).ravel(order="F")

    for name in fields.NAMES:
        grid.point_data[fields.file_name(name)] = flat(getattr(fields, name))
    if stress is not None:
        if stress.sigma.shape[2:] != fields.packing.shape:
            raise ValueError(f"fields_grid: stress grid {stress.sigma.shape[2:]} differs from "
                             f"the fields' {fields.packing.shape}")
        for name in STRESS_NAMES:
            grid.point_data[name] = flat(getattr(stress, name))
        grid.point_data["sigma"] = np.column_stack(
            [flat(stress.sigma[i, j]) for i in range(3) for j in range(3)])
    return grid


def write_pvd(path, entries) -> Path:
    """Write a ParaView collection file (a comment names the splitbottom version and commit).

    Parameters
    ----------
    path : path-like
        The ``.pvd`` file.
    entries : iterable of (float, str) or (float, str, int, str, str)
        ``(time, file name relative to the .pvd)``, or with ``part`` (an integer: ParaView
        makes one block of each), ``group`` and ``name`` (the block's name).

    Returns
    -------
    pathlib.Path
    """
    root = ET.Element("VTKFile", type="Collection", version="0.1")
    prov = provenance()
    root.append(ET.Comment(f" written by splitbottom {prov['version']} "
                           f"(commit {prov['git_commit']}) "))
    coll = ET.SubElement(root, "Collection")
    for entry in entries:
        time, name, part, group, block = (*entry, 0, "", "")[:5] if len(entry) == 2 else entry
        attrs = {"timestep": repr(float(time)), "group": str(group), "part": str(int(part))}
        if block:
            attrs["name"] = str(block)
        ET.SubElement(coll, "DataSet", **attrs, file=str(name))
    ET.indent(root)
    path = Path(path)
    atomic_write_text(path, ET.tostring(root, encoding="unicode") + "\n")
    return path


def _velocities(frame, prev, prev_pos, pos, dt):
    cols = [c for c in ("vx", "vy", "vz") if c in frame.columns]
    if len(cols) == 3:
        return np.column_stack([np.asarray(frame[c], float) for c in cols])
    v = np.zeros((frame.n, 3))
    if prev is not None and dt > 0:
        ids, pids = np.asarray(frame["id"]), np.asarray(prev["id"])
        common, i, j = np.intersect1d(ids, pids, return_indices=True)
        v[i] = (pos[i] - prev_pos[j]) / dt
    return v


@dataclass
class GrainFrame:
    """One exported frame: the grains and what :func:`frame_points` writes of them.

    Attributes
    ----------
    frame : analysis.io.Frame
        The frame as read (rows sorted by id).
    time : float
        Simulated time since the first exported frame [s] (timesteps when the run has no
        ``run.json`` timestep).
    displacement : numpy.ndarray, shape (n, 3)
        Unwrapped displacement since the first exported frame [m] (zero for grains not in it).
    velocity : numpy.ndarray, shape (n, 3)
        The ``vx vy vz`` columns, or the displacement since the previous frame over the time
        between them (zero in the first frame).
    body_column : str or None
        The multisphere body-id column, if any.
    axes : numpy.ndarray, shape (n, 3), or None
        Rod axis of each sphere's body (:func:`rod_axes`), for multisphere dumps.
    cell : analysis.observables.cell.CellParams or None
        The run's cell, when it has a ``run.json``.
    """

    frame: object
    time: float
    displacement: np.ndarray
    velocity: np.ndarray
    body_column: str | None
    axes: np.ndarray | None
    cell: object


def grain_frames(run_dir, every: int = 1, progress: Callable[[int, int], None] | None = None
                 ) -> Iterator[GrainFrame]:
    """Iterate over the frames of a run from the shear start, with displacements and axes.

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory (or anything :func:`analysis.io.rundir.find_inputs` takes).
    every : int
        Every k-th frame (displacements are unwrapped across the frames taken).
    progress : callable, optional
        Called with cumulative ``(done, total)`` frames.

    Yields
    ------
    GrainFrame
    """
    if int(every) < 1:
        raise ValueError(f"every = {every!r} is invalid: allowed an integer >= 1")
    dumps, meta, _ = find_inputs(run_dir)
    cell = CellParams.from_mapping(meta) if meta else None
    traj = read(dumps)
    start = cell.shear_start if cell is not None and cell.shear_start is not None else None
    steps = traj.timesteps
    idx = [i for i in range(0, len(traj), int(every)) if start is None or steps[i] >= start]
    if not idx:
        raise ValueError(f"{run_dir}: no frame at or after the shear start (step {start})")
    first = traj[idx[0]]
    body = next((c for c in BODY_COLUMNS if c in first.columns), None)
    method = "minimum_image" if body else "auto"
    dt_step = cell.timestep if cell is not None else 1.0
    ref = {}
    prev = prev_pos = None
    frames = (traj[i] for i in idx)
    for k, (frame, pos) in enumerate(unwrap(frames, method=method)):
        ids = np.asarray(frame["id"])
        if k == 0:
            ref = dict(zip(ids.tolist(), pos, strict=True))
        disp = np.array([pos[r] - ref[i] if i in ref else np.zeros(3)
                         for r, i in enumerate(ids.tolist())]).reshape(-1, 3)
        dt = 0.0 if prev is None else (frame.timestep - prev.timestep) * dt_step
        vel = _velocities(frame, prev, prev_pos, pos, dt)
        axes = rod_axes(frame, body) if body is not None else None
        yield GrainFrame(frame, (frame.timestep - first.timestep) * dt_step, disp, vel, body,
                         axes, cell)
        prev, prev_pos = frame, pos
        if progress is not None:
            progress(k + 1, len(idx))


#: The parts of a run in ``run.pvd`` (their ``part`` index), and of each realization in
#: ``ensemble.pvd`` (index ``4 k + part`` for realization ``k``; the pooled fields last).
PARTS = ("grains", "forces", "walls", "fields")


@dataclass
class RunExport:
    """The files :func:`export_run` wrote.

    Attributes
    ----------
    grains_pvd : pathlib.Path
        The grains' series.
    entries : list of (float, str, str)
        ``(time since the shear start [s], file relative to the run's folder, part)`` of
        every frame file, ``part`` one of :data:`PARTS` but ``"fields"``.
    fields : pathlib.Path or None
        ``fields.vtr``, when written.
    """

    grains_pvd: Path
    entries: list
    fields: Path | None


def _run_record(run_dir) -> tuple[str | None, dict | None]:
    """``(case hash, geometry record)`` of a dem_cases run.json (None, None otherwise)."""
    try:
        meta = read_run_json(run_dir)
    except (FileNotFoundError, NotADirectoryError, ValueError):
        return None, None
    case = meta.get("case")
    geo = meta.get("geometry")
    return (case.get("hash") if isinstance(case, dict) else None,
            geo if isinstance(geo, dict) else None)


def step_width(run_dirs) -> int:
    """Digits of the largest timestep in the grain dumps of ``run_dirs``: the frame files'
    zero padding, so that their names sort as their times."""
    top = max(max(int(t) for t in read(find_inputs(r)[0]).timesteps) for r in run_dirs)
    return len(str(top))


def _contact_frames(run_dir):
    """``{timestep: frame}`` accessor of the run's contact dump, or None without one."""
    pattern = contact_dumps(run_dir)
    if pattern is None:
        return None
    local = read(pattern, format="local")
    return local, {int(t): i for i, t in enumerate(local.timesteps)}


def export_run(run_dir, out_dir, fmt: str = "vtp", every: int = 1, with_fields: bool = True,
               field_options=None, progress: Callable[[int, int], None] | None = None,
               width: int | None = None) -> Path:
    """Write one run's frames, force chains, cell surfaces, their ``.pvd`` series,
    ``fields.vtr`` and ``run.pvd`` (all of them as one dataset) into ``out_dir``.

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory (or anything :func:`analysis.io.rundir.find_inputs` takes).
    out_dir : path-like
        Created if missing.
    fmt : {"vtp", "vtu"}
        PolyData or UnstructuredGrid for the grains (vertex cells), force chains (lines)
        and cell surfaces (quads); ``vtu`` is the one meshio reads.
    every : int
        Export every k-th frame.
    with_fields : bool
        Also write ``fields.vtr``.
    field_options : analysis.fields.FieldOptions, optional
        Options of the coarse graining (its ``every`` is replaced by ``every``).
    progress : callable, optional
        Called with cumulative ``(done, total)`` frames.
    width : int, optional
        Digits of the timestep in the file names (default :func:`step_width` of the run).

    Returns
    -------
    pathlib.Path
        The ``grains.pvd`` file.
    """
    return _export_run(run_dir, out_dir, fmt, every, with_fields, field_options, progress,
                       width).grains_pvd


def _export_run(run_dir, out_dir, fmt, every, with_fields, field_options, progress, width
                ) -> RunExport:
    if fmt not in FORMATS:
        raise ValueError(f"export format = {fmt!r} is invalid: allowed {', '.join(FORMATS)}")
    out = Path(out_dir)
    width = step_width([run_dir]) if width is None else int(width)
    case_hash, geo_record = _run_record(run_dir)
    contacts = _contact_frames(run_dir)
    entries, cell, geometry, start = [], None, None, None
    for g in grain_frames(run_dir, every, progress):
        cell, step = g.cell, int(g.frame.timestep)
        if start is None:
            start = cell.shear_start if cell is not None and cell.shear_start is not None \
                else step
        if cell is not None:
            geometry = geometry or cell_geometry(cell, g.frame.box, geo_record)
        t = (step - start) * (cell.timestep if cell is not None else 1.0)
        entries += _write_frame(out, g, t, f"{step:0{width}d}", fmt, contacts, geometry,
                                (case_hash, str(Path(run_dir) / "run.json")))
    pvd = write_pvd(out / "grains.pvd", [(t, n) for t, n, k in entries if k == "grains"])
    for kind in ("forces", "walls"):
        if any(k == kind for _, _, k in entries):
            write_pvd(out / f"{kind}.pvd", [(t, n) for t, n, k in entries if k == kind])
    fields = None
    if with_fields and cell is not None and sum(k == "grains" for *_, k in entries) >= 2:
        opts = (field_options or FieldOptions()).model_copy(update={"every": every})
        rf = run_fields(run_dir, opts)
        fields = out / "fields.vtr"
        _save(stamp(fields_grid(rf.fields, rf.stress), rf.source["dumps"], case_hash), fields)
    write_pvd(out / "run.pvd", _grouped(entries, fields.name if fields else None))
    return RunExport(pvd, entries, fields)


def _write_frame(out: Path, g: GrainFrame, t: float, tag: str, fmt: str, contacts, geometry,
                 record) -> list:
    """Write one frame's grains, force chains (when the contact dump has its timestep) and
    cell surfaces (when the geometry is known); their ``(t, file, part)`` entries."""
    case_hash, run_json = record
    step, vtu = int(g.frame.timestep), fmt == "vtu"  # vtu: text FieldData as bytes (meshio)
    poly = frame_points(g.frame, g.displacement, g.velocity, g.body_column, g.axes)
    written = [(f"frames/frame_{tag}.{fmt}", "grains", poly, g.frame.source or run_json)]
    if contacts is not None and step in contacts[1]:
        cf = contacts[0][contacts[1][step]]
        cell = g.cell
        flow = (keep_types(g.frame, cell.types)["id"] if cell is not None
                and cell.types is not None and "type" in g.frame.columns else None)
        written.append((f"forces/forces_{tag}.{fmt}", "forces", force_chains(cf, flow),
                        cf.source or ""))
    if geometry is not None:
        written.append((f"walls/walls_{tag}.{fmt}", "walls", cell_surfaces(geometry, t),
                        run_json))
    for name, _, mesh, source in written:
        mesh = stamp(mesh, source, case_hash, t, step, vtu)
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        _save(mesh if fmt == "vtp" else mesh.cast_to_unstructured_grid(), out / name)
    return [(t, name, part) for name, part, _, _ in written]


def _grouped(entries, fields: str | None, prefix: str = "", group: str = "", base: int = 0):
    """``write_pvd`` entries of one run: its files as the parts of :data:`PARTS` (index
    ``base + part``), a static ``fields`` file at every frame time."""
    rows = [(t, prefix + n, base + PARTS.index(k), group, f"{group}/{k}" if group else k)
            for t, n, k in entries]
    if fields is not None:
        times = sorted({t for t, _, k in entries if k == "grains"})
        rows += [(t, prefix + fields, base + PARTS.index("fields"), group,
                  f"{group}/fields" if group else "fields") for t in times]
    return sorted(rows, key=lambda r: (r[0], r[2]))


def _save(mesh, path: Path) -> None:
    """``mesh.save(path)`` atomically (:func:`splitbase.files.atomic_save`)."""
    atomic_save(path, mesh.save)


def export(target, out_dir, fmt: str = "vtp", every: int = 1, with_fields: bool = True,
           field_options=None, progress=None) -> list[Path]:
    """Export a run directory or every completed realization of an ensemble directory (the
    others are left out, as the pooled fields leave them out; `export` warns of them).

    Parameters
    ----------
    target : path-like
        A run directory (``run.json``) or an ensemble directory (``ensemble.json``).
    out_dir : path-like
        Output folder; an ensemble's realizations go to ``out_dir/<realization>/``.
    fmt, every, with_fields, field_options, progress
        As for :func:`export_run`.

    Returns
    -------
    list of pathlib.Path
        The ``grains.pvd`` files written.

    Raises
    ------
    splitbase.extras.MissingExtra
        When pyvista is not installed (the ``viz`` extra).
    """
    with optional("viz", "the ParaView export"):  # before any dump is read or file written
        import pyvista  # noqa: F401
    target, out_dir = Path(target), Path(out_dir)
    if is_ensemble_dir(target):
        try:
            recs = EnsembleDir(target).records()
        except (KeyError, TypeError, ValueError):  # a hand-built ensemble.json without records
            recs = None
        if recs is None:  # every realization directory with a run.json
            runs = sorted(p for p in (target / "realizations").iterdir()
                          if (p / "run.json").exists())
        else:
            runs = [target / r["run_dir"] for r in recs if r["status"] == "completed"]
        if not runs:
            raise FileNotFoundError(f"{target}: no completed realization to export (run "
                                    f"`splitbottom dem run {target}`)")
        for r in runs:  # every input found before the first file is written
            find_inputs(r)
        width = step_width(runs)
        done = [_export_run(r, out_dir / r.name, fmt, every, with_fields, field_options,
                            progress, width) for r in runs]
        _ensemble_pvd(target, out_dir, runs, done, with_fields and recs is not None,
                      field_options, every)
        return [d.grains_pvd for d in done]
    if not (target / "run.json").exists():
        raise FileNotFoundError(f"{target}: neither a run directory (run.json) nor an "
                                "ensemble directory (ensemble.json)")
    return [export_run(target, out_dir, fmt, every, with_fields, field_options, progress)]


def _ensemble_pvd(target: Path, out_dir: Path, runs, done, pooled: bool, field_options,
                  every: int) -> Path:
    """``out_dir/ensemble.pvd``: every realization's parts (``group`` = its name) and, when
    ``pooled``, the fields pooled over the realizations (``out_dir/fields.vtr``, the samples
    of all of them averaged together: :func:`analysis.fields.run_fields` of the ensemble)."""
    rows = []
    for k, (run, d) in enumerate(zip(runs, done, strict=True)):
        rows += _grouped(d.entries, None, f"{run.name}/", run.name, len(PARTS) * k)
    if pooled:
        opts = (field_options or FieldOptions()).model_copy(update={"every": every})
        rf = run_fields(target, opts)
        case_hash = _run_record(runs[0])[0]
        _save(stamp(fields_grid(rf.fields, rf.stress), ";".join(rf.source["dumps"]),
                    case_hash), out_dir / "fields.vtr")
        times = sorted({t for t, _, _, _, blk in rows if blk.endswith("/grains")})
        rows += [(t, "fields.vtr", len(PARTS) * len(runs), "pooled", "pooled/fields")
                 for t in times]
    return write_pvd(out_dir / "ensemble.pvd", sorted(rows, key=lambda r: (r[0], r[2])))
