"""What :mod:`analysis.export` writes besides the grains: force chains, the cell's moving and
fixed surfaces, and the units and provenance every file carries as FieldData.

- :func:`force_chains`: one VTK line per contact of a ``compute pair/gran/local pos id
  force`` frame (the dem_cases contact dump), from the centre of grain 1 to that of grain 2
  (its minimum image across a periodic boundary, :func:`analysis.fields.contacts_of_frame`),
  with the force on grain 1 split into its normal part along the centre line
  ``n = (x_1 − x_2)/|x_1 − x_2|`` and the tangential rest.
- :func:`cell_surfaces`: the base halves (the driven one and the fixed one), the side walls
  and the floor as quadrilateral sheets, placed at a time since the shear start from the
  drive: the straight cell's y > 0 half-bottom and its y = +W/2 wall move along +x at the
  drive speed (``fix move linear`` and ``wall/gran ... shear x``), the cylinder's inner disc
  r < R_s turns at Ω about the axis (``fix move rotate``); the rest is fixed.
- :func:`stamp`: the FieldData of every exported file (:data:`UNITS`, provenance, time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.fields.names import FIELDS
from analysis.fields.stress import contacts_of_frame
from splitbase.extras import optional
from splitbase.provenance import provenance

__all__ = ["PARTS_CYLINDER", "PARTS_STRAIGHT", "UNITS", "CellGeometry", "cell_geometry",
           "cell_surfaces", "force_chains", "stamp"]

#: Units of every array the export writes (point, cell and field data): ``1`` for a
#: dimensionless quantity (φ, μ, γ), ``-`` for a label or count (id, part, n_samples).
UNITS = {
    # grains (frames/)
    "id": "-", "type": "-", "radius": "m", "displacement": "m", "velocity": "m/s",
    "body": "-", "axis": "-",
    # fields (fields.vtr): the units of every fields file (analysis.fields.names)
    **{name: unit for name, (unit, _) in FIELDS.items()},
    # γ-resolved fields (fields_series/, analysis.fields.series_files): γ as in the CSVs
    "gamma_lo": "1", "gamma_hi": "1", "n_samples": "-",
    # force chains (forces/)
    "id1": "-", "id2": "-", "periodic": "-", "flowing": "-", "force": "N", "normal_force": "N",
    "tangential_force": "N", "normal_force_magnitude": "N",
    "tangential_force_magnitude": "N", "branch_length": "m",
    # cell surfaces (walls/)
    "part": "-", "moving": "-", "stripe": "-",
    # field data
    "TimeValue": "s", "timestep": "-",
}

#: Parts of the straight cell's surfaces (``part`` cell data = index).
PARTS_STRAIGHT = ("base_moving", "base_fixed", "wall_moving", "wall_fixed", "floor")
#: Parts of the cylinder's surfaces.
PARTS_CYLINDER = ("base_moving", "base_fixed", "wall", "floor")


def stamp(mesh, source: str, case_hash: str | None = None, time: float | None = None,
          timestep: int | None = None, text_as_bytes: bool = False):
    """Add the export's FieldData to ``mesh`` (in place) and return it.

    ``units`` (one string ``"<array> [<unit>]"`` per point, cell and field array of the
    mesh, and ``"coordinates [m]"``), ``splitbottom_version``, ``splitbottom_commit`` (of
    the code that exported), ``case_hash`` (the run's ``run.json`` ``case.hash``,
    ``unknown`` without one), ``source`` (the input file or pattern) and, for a frame,
    ``TimeValue`` (s since the shear start, the name ParaView reads) and ``timestep``.
    With ``text_as_bytes`` the text arrays are UTF-8 bytes (``uint8``; the strings joined
    by newlines): meshio's vtu reader refuses VTK string arrays ("Illegal data type
    'String'").
    """
    if time is not None:
        mesh.field_data["TimeValue"] = np.array([float(time)])
    if timestep is not None:
        mesh.field_data["timestep"] = np.array([int(timestep)], np.int64)
    prov = provenance()
    mesh.field_data["splitbottom_version"] = [str(prov["version"])]
    mesh.field_data["splitbottom_commit"] = [str(prov["git_commit"])]
    mesh.field_data["case_hash"] = [case_hash or "unknown"]
    mesh.field_data["source"] = [str(source)]
    names = [*mesh.point_data.keys(), *mesh.cell_data.keys(), *mesh.field_data.keys()]
    units = ["coordinates [m]"] + [f"{n} [{UNITS[n]}]" for n in names if n in UNITS]
    mesh.field_data["units"] = units
    if text_as_bytes:
        for name in [n for n in mesh.field_data.keys()
                     if np.asarray(mesh.field_data[n]).dtype.kind in "USO"]:
            text = "\n".join(str(v) for v in mesh.field_data[name])
            mesh.field_data[name] = np.frombuffer(text.encode(), np.uint8).copy()
    return mesh


def force_chains(frame, flow_ids=None):
    """The contacts of one contact-dump frame as a ``pyvista.PolyData`` of lines.

    Parameters
    ----------
    frame : analysis.io.Frame
        A ``dump local`` frame of ``compute pair/gran/local pos id force`` (12 columns,
        :data:`analysis.fields.stress.CONTACT_COLUMNS` or ``c_pairs[1..12]``).
    flow_ids : array_like of int, optional
        Ids of the flowing grains (``CellParams.types``): adds the cell data ``flowing``,
        how many of the contact's two grains flow (2 grain–grain, 1 grain–base, 0 between
        two glued grains of the rough base, whose overlaps give large meaningless forces:
        see :func:`analysis.fields.contacts_of_frame`; threshold ``flowing >= 1`` in
        ParaView to hide them).

    Returns
    -------
    pyvista.PolyData
        Points ``x_1`` (rows 0..m-1) and ``x_2`` (rows m..2m-1, the minimum image of grain 2
        across a periodic boundary, so it may lie outside the box); one line per contact,
        in the dump's row order, with cell data ``id1``, ``id2``, ``periodic`` (the dump's
        flag), ``flowing`` (with ``flow_ids``), ``branch_length`` ``|x_1 − x_2|`` [m],
        ``force`` (on grain 1) [N],
        ``normal_force`` ``(f·n) n``, ``tangential_force`` ``f − (f·n) n`` [N] and their
        magnitudes ``normal_force_magnitude`` ``|f·n|`` and ``tangential_force_magnitude``.
    """
    with optional("viz", "the ParaView export"):
        import pyvista as pv

    x1, x2, f = contacts_of_frame(frame)
    m = len(x1)
    names = ("id1", "id2", "periodic") if "id1" in frame.columns else (
        "c_pairs[7]", "c_pairs[8]", "c_pairs[9]")
    lines = np.column_stack([np.full(m, 2), np.arange(m), np.arange(m, 2 * m)]).ravel()
    poly = pv.PolyData(np.vstack([x1, x2]).reshape(-1, 3), lines=lines.astype(np.int64))
    b = x1 - x2
    length = np.linalg.norm(b, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = b / length[:, None]
    fn = np.einsum("ij,ij->i", f, n)[:, None] * n
    ft = f - fn
    for name, col in zip(("id1", "id2", "periodic"), names, strict=True):
        poly.cell_data[name] = np.asarray(frame[col]).astype(np.int64)
    if flow_ids is not None:
        flow = np.asarray(flow_ids, np.int64)
        poly.cell_data["flowing"] = (np.isin(poly.cell_data["id1"], flow).astype(np.int8)
                                     + np.isin(poly.cell_data["id2"], flow))
    poly.cell_data["branch_length"] = length
    poly.cell_data["force"] = f
    poly.cell_data["normal_force"] = fn
    poly.cell_data["tangential_force"] = ft
    poly.cell_data["normal_force_magnitude"] = np.linalg.norm(fn, axis=1)
    poly.cell_data["tangential_force_magnitude"] = np.linalg.norm(ft, axis=1)
    return poly


@dataclass(frozen=True)
class CellGeometry:
    """Where the cell's surfaces are and how the drive moves them.

    Attributes
    ----------
    geometry : {"straight", "cylinder"}
    box : numpy.ndarray, shape (3, 2)
        The simulation box [m] (straight: the walls at its y bounds, its x extent the
        periodic length; both: the walls' height up to its z top).
    z_base : float
        Height of the base halves' sheet [m] (the top of the rough base, run.json's
        ``geometry.z_bottom``).
    speed : float
        Straight: x-speed of the moving half-bottom and the moving wall [m/s].
    fixed_speed : float
        Straight: x-speed of the fixed side [m/s] (0 in dem_cases cells).
    angular_velocity : float
        Cylinder: Ω of the inner disc [rad/s].
    axis : (float, float)
        Cylinder axis [m].
    split_radius, outer_radius : float
        Cylinder: R_s and R_o [m].
    d : float
        Grain diameter [m]: the sheets are cut in stripes about d wide (``stripe``
        alternates 0, 1) so that their motion shows.
    """

    geometry: str
    box: np.ndarray
    z_base: float
    d: float
    speed: float = 0.0
    fixed_speed: float = 0.0
    angular_velocity: float = 0.0
    axis: tuple[float, float] = (0.0, 0.0)
    split_radius: float = 0.0
    outer_radius: float = 0.0

    @property
    def parts(self) -> tuple[str, ...]:
        """The names of the ``part`` indices."""
        return PARTS_STRAIGHT if self.geometry == "straight" else PARTS_CYLINDER


def _sheet(fun, nu: int, nv: int):
    """Points ``fun(u, v)`` on an (nu+1) × (nv+1) grid of the unit square and its quads;
    ``stripe`` alternates along u."""
    u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="ij")
    pts = np.asarray(fun(u.ravel(), v.ravel()), float).T
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    quads = np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(),
                             idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()])
    stripe = np.repeat(np.arange(nu) % 2, nv)
    return pts, quads, stripe


def _straight_parts(g: CellGeometry, t: float):
    (x0, x1), (y0, y1), (_, ztop) = g.box
    n = max(1, round((x1 - x0) / g.d))
    zb = g.z_base
    move, fix = g.speed * t, g.fixed_speed * t
    yield 0, True, _sheet(lambda u, v: (x0 + move + u * (x1 - x0), v * y1, zb + 0 * u), n, 1)
    yield 1, False, _sheet(lambda u, v: (x0 + fix + u * (x1 - x0), y0 * (1 - v), zb + 0 * u),
                           n, 1)
    yield 2, True, _sheet(lambda u, v: (x0 + move + u * (x1 - x0), y1 + 0 * u, v * ztop), n, 1)
    yield 3, False, _sheet(lambda u, v: (x0 + fix + u * (x1 - x0), y0 + 0 * u, v * ztop), n, 1)
    yield 4, False, _sheet(lambda u, v: (x0 + u * (x1 - x0), y0 + v * (y1 - y0), 0 * u), n, 1)


def _cylinder_parts(g: CellGeometry):
    """The parts at t = 0 (:func:`_surface_motion` turns the disc)."""
    ax, ay = g.axis
    rs, ro, zb, ztop = g.split_radius, g.outer_radius, g.z_base, g.box[2, 1]
    n = max(8, 2 * round(math.pi * ro / g.d / 2))  # sectors about d wide at R_o, even

    def polar(r_lo, r_hi, z):
        def fun(u, v):
            th, r = 2 * math.pi * u, r_lo + v * (r_hi - r_lo)
            return ax + r * np.cos(th), ay + r * np.sin(th), z + 0 * u
        return fun

    yield 0, True, _sheet(polar(0.0, rs, zb), n, 1)
    yield 1, False, _sheet(polar(rs, ro, zb), n, 1)
    yield 2, False, _sheet(lambda u, v: (ax + ro * np.cos(2 * math.pi * u),
                                         ay + ro * np.sin(2 * math.pi * u), v * ztop), n, 1)
    yield 3, False, _sheet(polar(0.0, ro, 0.0), n, 1)


def cell_surfaces(g: CellGeometry, t: float):
    """The cell's surfaces at time ``t`` since the shear start, as one ``pyvista.PolyData``.

    Parameters
    ----------
    g : CellGeometry
        The cell and its drive.
    t : float
        Time since the shear start [s].

    Returns
    -------
    pyvista.PolyData
        Quads with cell data ``part`` (index into :attr:`CellGeometry.parts`, also FieldData
        ``parts``), ``moving`` (1 on the driven parts) and ``stripe``; point data
        ``velocity`` (the surface's velocity, 3 components [m/s]: ``(v, 0, 0)`` on the
        straight cell's moving parts, ``Ω e_z × (x − axis)`` on the cylinder's disc) and
        ``displacement`` since the shear start [m] (straight: the drive's unwrapped
        ``v t`` along x; the sheets slide out of the periodic box as the base does across
        its periodic images; cylinder: the rotation's chord).
    """
    with optional("viz", "the ParaView export"):
        import pyvista as pv

    parts = _straight_parts(g, t) if g.geometry == "straight" else _cylinder_parts(g)
    pts, faces, part, moving, stripe, vel, disp = [], [], [], [], [], [], []
    offset = 0
    for k, is_moving, (p, q, s) in parts:
        v, dp = _surface_motion(g, k, is_moving, p, t)
        if g.geometry == "cylinder":
            p = p + dp  # placed at t = 0 above, moved here by the rotation
        pts.append(p)
        faces.append(np.column_stack([np.full(len(q), 4), q + offset]))
        part.append(np.full(len(q), k))
        moving.append(np.full(len(q), int(is_moving)))
        stripe.append(s)
        vel.append(v)
        disp.append(dp)
        offset += len(p)
    poly = pv.PolyData(np.vstack(pts), faces=np.vstack(faces).ravel().astype(np.int64))
    poly.cell_data["part"] = np.concatenate(part).astype(np.int32)
    poly.cell_data["moving"] = np.concatenate(moving).astype(np.uint8)
    poly.cell_data["stripe"] = np.concatenate(stripe).astype(np.uint8)
    poly.point_data["velocity"] = np.vstack(vel)
    poly.point_data["displacement"] = np.vstack(disp)
    poly.field_data["parts"] = list(g.parts)
    return poly


def _surface_motion(g: CellGeometry, k: int, is_moving: bool, p, t: float):
    """(velocity, displacement since t = 0) of the points ``p`` of part ``k`` (for the
    cylinder, ``p`` at t = 0; for the straight cell, ``p`` already at t)."""
    vel, disp = np.zeros_like(p), np.zeros_like(p)
    if g.geometry == "straight":
        speed = g.speed if is_moving else (g.fixed_speed if k in (1, 3) else 0.0)
        vel[:, 0] = speed
        disp[:, 0] = speed * t
        return vel, disp
    if is_moving:
        w, th = g.angular_velocity, g.angular_velocity * t
        rx, ry = p[:, 0] - g.axis[0], p[:, 1] - g.axis[1]
        cx, cy = math.cos(th) * rx - math.sin(th) * ry, math.sin(th) * rx + math.cos(th) * ry
        disp[:, 0], disp[:, 1] = cx - rx, cy - ry
        vel[:, 0], vel[:, 1] = -w * cy, w * cx
    return vel, disp


def cell_geometry(cell, box, geometry: dict | None = None) -> CellGeometry | None:
    """The :class:`CellGeometry` of a run, or None when its record is too thin to place the
    surfaces (a cylinder without ``split_radius``).

    Parameters
    ----------
    cell : analysis.observables.cell.CellParams
        The run's cell (geometry, d, the drive's speed or Ω, fixed_speed, axis, z_bottom).
    box : array_like, shape (3, 2)
        The box of the run's first exported frame [m].
    geometry : dict, optional
        run.json's ``geometry`` record (dem_cases runs): ``z_bottom``, ``split_radius``,
        ``outer_radius``.  Without it the base sheet lies at ``cell.z_bottom`` (or the box
        bottom) and the cylinder's R_o is the box half-width less d/2 (the dem_cases box).
    """
    geometry = geometry or {}
    box = np.asarray(box, float)
    zb = geometry.get("z_bottom", cell.z_bottom)
    zb = float(box[2, 0] if zb is None else zb)
    if cell.geometry == "straight":
        return CellGeometry("straight", box, zb, cell.d, speed=float(cell.speed or 0.0)
                            + cell.fixed_speed, fixed_speed=cell.fixed_speed)
    rs = geometry.get("split_radius")
    if rs is None:
        return None
    ro = geometry.get("outer_radius", 0.5 * (box[0, 1] - box[0, 0]) - 0.5 * cell.d)
    axis = cell.axis if cell.axis is not None else tuple(box[:2].mean(axis=1))
    return CellGeometry("cylinder", box, zb, cell.d,
                        angular_velocity=float(cell.angular_velocity or 0.0),
                        axis=(float(axis[0]), float(axis[1])), split_radius=float(rs),
                        outer_radius=float(ro))
