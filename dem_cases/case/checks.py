"""Cross-field checks of a validated case (what one field's range alone cannot say).

Each check takes the canonical dict of :func:`dem_cases.case.schema.validate_case` and raises
:class:`~dem_cases.case.schema.CaseError`; :func:`cross_check` runs them in order and fills the
defaults that depend on other fields (``base_spacing``, ``fill_fraction``, ``profile_every``).
"""

from __future__ import annotations

import math
import os
import re

from .schema import SCHEMA, SECTIONS, CaseError, expected

__all__ = ["DEFAULT_FILL", "MAX_PARTICLES", "cross_check", "particle_limit"]

#: default limit on the grains and on the base spheres a case may imply (a LIGGGHTS run of
#: this size takes days; the rough base alone would need ~GBs before LIGGGHTS starts);
#: ``$SPLITBOTTOM_MAX_PARTICLES`` overrides it
MAX_PARTICLES = 2_000_000

_NAME_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
#: settled packing fraction by grain shape when ``protocol.fill_fraction`` is not given
DEFAULT_FILL = {"sphere": 0.60, "rod": 0.55, "clump": 0.58}


def _require(c: dict, sec: str, key: str) -> None:
    if c[sec].get(key) is None:
        raise CaseError(f"{sec}.{key}: required; expected {expected(SCHEMA[sec][key])}")


def _check_straight(c: dict, d: float) -> None:
    g = c["geometry"]
    for key in ("length", "width"):
        _require(c, "geometry", key)
    if g["length"] < 4 * d:
        raise CaseError(f"geometry.length: expected >= 4 d = {4 * d:g} m, got {g['length']:g}")
    if g["width"] < 6 * d:
        raise CaseError(f"geometry.width: expected >= 6 d = {6 * d:g} m, got {g['width']:g}")
    _require(c, "protocol", "speed")


def _check_cylinder(c: dict, d: float) -> None:
    g = c["geometry"]
    for key in ("outer_radius", "split_radius"):
        _require(c, "geometry", key)
    if g["outer_radius"] < 5 * d:
        raise CaseError(
            f"geometry.outer_radius: expected >= 5 d = {5 * d:g} m, got {g['outer_radius']:g}"
        )
    if not 2 * d <= g["split_radius"] <= g["outer_radius"] - 2 * d:
        raise CaseError(
            f"geometry.split_radius: expected in [2 d, outer_radius - 2 d] = "
            f"[{2 * d:g}, {g['outer_radius'] - 2 * d:g}] m, got {g['split_radius']:g}"
        )
    _require(c, "protocol", "angular_velocity")


def _check_geometry(c: dict) -> None:
    g, gr = c["geometry"], c["grains"]
    d = gr["diameter"]
    _require(c, "geometry", "kind")
    _require(c, "geometry", "fill_height")
    if g["kind"] == "straight":
        _check_straight(c, d)
    else:
        _check_cylinder(c, d)
    if g["fill_height"] < 2 * d:
        raise CaseError(
            f"geometry.fill_height: expected >= 2 d = {2 * d:g} m, got {g['fill_height']:g}"
        )
    if not 0.5 * d <= g["base_diameter"] <= 2 * d:
        raise CaseError(
            f"geometry.base_diameter: expected in [0.5 d, 2 d] = [{0.5 * d:g}, {2 * d:g}] m, "
            f"got {g['base_diameter']:g}"
        )
    if gr["shape"] == "rod":
        _require(c, "grains", "aspect_ratio")


def _check_material(c: dict) -> None:
    m, gr = c["material"], c["grains"]
    if m["soft_particles"] and m["hard_particles"]:
        raise CaseError("material.soft_particles, material.hard_particles: at most one may be true")
    lo = 1e3 if m["soft_particles"] else 5e6
    hi = 1e12 if m["hard_particles"] else 1e9
    if not lo <= m["youngs_modulus"] <= hi:
        hint = "" if (m["soft_particles"] or m["hard_particles"]) else (
            " (set material.soft_particles or material.hard_particles to go beyond)")
        raise CaseError(
            f"material.youngs_modulus: expected in [{lo:g}, {hi:g}] Pa{hint}, "
            f"got {m['youngs_modulus']:g}"
        )
    if m["rolling_friction"] > 0 and gr["shape"] != "sphere":
        raise CaseError(
            "material.rolling_friction: expected 0 for non-spherical grains (shape = "
            f"{gr['shape']!r}; multisphere bodies resist rolling by their shape), "
            f"got {m['rolling_friction']:g}"
        )


def _check_protocol(c: dict) -> None:
    g, gr, p = c["geometry"], c["grains"], c["protocol"]
    if g["base_spacing"] is None:
        # rods grip a coarser bottom better (deeper pockets); with spacing 1.0 the largest hole
        # (< 0.8 d) still keeps a rod (radius d/2) off the floor.  Spheres and clumps (whose
        # spheres are smaller than d) keep the denser 0.8.
        g["base_spacing"] = 1.0 if gr["shape"] == "rod" else 0.8
    if p["fill_fraction"] is None:
        p["fill_fraction"] = DEFAULT_FILL[gr["shape"]]
    if (p["shear_displacement"] is None) == (p["shear_strain"] is None):
        raise CaseError(
            "protocol.shear_displacement, protocol.shear_strain: give exactly one "
            "(slider displacement as a length, or nominal strain as a number)"
        )
    if p["reverse_displacement"] is not None and not p["reverse"]:
        raise CaseError("protocol.reverse_displacement: only with protocol.reverse = true")
    if p["insert_fraction"] >= p["fill_fraction"]:
        raise CaseError(
            f"protocol.insert_fraction: expected below protocol.fill_fraction "
            f"({p['fill_fraction']:g}), got {p['insert_fraction']:g}"
        )


def particle_limit() -> int:
    """The limit on grains and base spheres: ``$SPLITBOTTOM_MAX_PARTICLES`` or
    :data:`MAX_PARTICLES`."""
    raw = os.environ.get("SPLITBOTTOM_MAX_PARTICLES")
    if raw is None:
        return MAX_PARTICLES
    try:
        return int(float(raw))
    except ValueError:
        raise CaseError(f"$SPLITBOTTOM_MAX_PARTICLES: expected a number, got {raw!r}") from None


def _check_size(c: dict) -> None:
    """Refuse a cell whose grains or rough-base spheres exceed :func:`particle_limit` (before
    any array is allocated: ``length = "1e9 d"`` would need GBs for the base alone)."""
    g, gr, p = c["geometry"], c["grains"], c["protocol"]
    d = gr["diameter"]
    if g["kind"] == "straight":
        area, extent = g["length"] * g["width"], f"length × width = {g['length']:g} × " \
                                                 f"{g['width']:g} m"
    else:
        area, extent = math.pi * g["outer_radius"] ** 2, f"outer_radius {g['outer_radius']:g} m"
    a = g["base_spacing"] * g["base_diameter"]
    n_base = area / (a * a * math.sqrt(3.0) / 2.0)
    n_grains = p["fill_fraction"] * area * g["fill_height"] / (math.pi / 6.0 * d**3)
    limit = particle_limit()
    for what, n in (("rough-base spheres", n_base), ("grains (spheres of diameter d)",
                                                     n_grains)):
        if n > limit:
            raise CaseError(
                f"geometry: the cell ({extent}, fill_height {g['fill_height']:g} m, d = "
                f"{d:g} m) implies about {n:.3g} {what}, above the limit of {limit:g}; "
                f"expected a smaller cell (lengths are in metres unless given as \"N d\"), "
                f"or raise $SPLITBOTTOM_MAX_PARTICLES")


def _check_output(c: dict) -> None:
    o = c["output"]
    if o["profile_every"] is not None and o["profile_every_strain"] is not None:
        raise CaseError(
            "output.profile_every, output.profile_every_strain: give at most one"
        )
    if o["profile_every"] is None and o["profile_every_strain"] is None:
        o["profile_every"] = 0.5 * c["grains"]["diameter"]


def cross_check(c: dict) -> None:
    """Check the relations between fields of a canonical case dict; fill dependent defaults.

    Parameters
    ----------
    c : dict
        The output of :func:`~dem_cases.case.schema.validate_case`, changed in place.

    Raises
    ------
    CaseError
        Naming the field(s) and what is allowed.
    """
    assert set(SECTIONS) <= set(c)
    if c["name"] is None or not _NAME_RE.match(c["name"]):
        raise CaseError(f"name: expected 1-64 letters, digits, '_' or '-', got {c['name']!r}")
    _check_geometry(c)
    _check_material(c)
    _check_protocol(c)
    _check_size(c)
    _check_output(c)
