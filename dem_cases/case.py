"""A split-bottom DEM case: schema, validation, units, timestep and derived quantities.

A case has five TOML sections (``geometry``, ``grains``, ``material``, ``protocol``,
``output``) plus top-level ``name``, ``description`` and ``seed``.  Every field is validated
before anything runs; an invalid or unknown field raises :class:`CaseError` naming the field
and what is allowed.  See :data:`SCHEMA` (and the README) for the fields.

Units
-----
SI throughout.  A *length* field accepts a number (metres) or a string ``"<x> <unit>"`` with
unit ``d`` (grain diameters, ``grains.diameter``), ``mm``, ``cm`` or ``m``: ``width = "40 d"``.
Lengths are resolved to metres on load; :meth:`Case.to_dict` gives the resolved values, so
``"40 d"`` and ``0.08`` (with d = 2 mm) are the same case with the same hash.

Timestep
--------
With ``t_R = π r sqrt(ρ/G) / (0.1631 ν + 0.8766)`` (Rayleigh time of the smallest sphere,
``G = E / 2(1+ν)``) and the Hertz contact time
``t_H = 2.87 (m*² / (r* E*² v))^(1/5)`` for two smallest spheres meeting at ``v`` =
:attr:`Case.characteristic_velocity` (``m* = m/2, r* = r/2, E* = E / 2(1-ν²)``):

* automatic ``dt = min(DT_RAYLEIGH_FRACTION t_R, DT_HERTZ_FRACTION t_H)`` (0.10, 0.04);
* stable limit ``dt_max = min(DT_MAX_RAYLEIGH t_R, DT_MAX_HERTZ t_H)`` (0.30, 0.10); a user
  ``protocol.dt`` above it is refused with the limit in the message.

Inertial number
---------------
``I = γ̇ d / sqrt(P / ρ)`` with the peak strain rate of an erf zone profile
``γ̇ = v / (sqrt(2π) w_est)``, ``w_est = 0.8 d^(1/3) H^(2/3)`` (Fenistein–van Hecke scaling
of the surface width), and the bottom pressure ``P = φ ρ g H``.  ``I < 1e-3`` is the
quasi-static regime of the experiments.

Nominal strain
--------------
A target given as ``protocol.shear_strain`` is converted to slider displacement with the
zone-averaged strain of an erf profile of width ``w_est`` (as in ``analysis.zone_strain``):
``γ = erf(1/√2) s / (2 w_est) ≈ 0.341 s / w_est``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from . import grains as _grains

__all__ = [
    "DT_HERTZ_FRACTION",
    "DT_MAX_HERTZ",
    "DT_MAX_RAYLEIGH",
    "DT_RAYLEIGH_FRACTION",
    "GRAVITY",
    "MODEL_VERSION",
    "SCHEMA",
    "Case",
    "CaseError",
    "parse_length",
]

GRAVITY = 9.81
DT_RAYLEIGH_FRACTION = 0.10
DT_HERTZ_FRACTION = 0.04
DT_MAX_RAYLEIGH = 0.30
DT_MAX_HERTZ = 0.10
#: enters both hashes: bump it when a change of the schema or of the rendered inputs changes
#: what a case simulates, so that stale run directories and cached packings are not reused
MODEL_VERSION = 2
#: erf(1/sqrt(2)): fraction of an erf profile's rise inside [y0 - w, y0 + w]
_ERF1 = math.erf(1.0 / math.sqrt(2.0))


class CaseError(ValueError):
    """An invalid case: the message names the field and what is allowed."""


# --------------------------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Field:
    """One field of a section: kind, default, allowed range / choices, where it applies."""

    kind: str  # "float", "int", "bool", "str", "choice", "length", "length_or_float", "list"
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple = ()
    only: tuple[str, str] | None = None  # (selector field, value) this field applies to
    doc: str = ""

    def expected(self) -> str:
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return "a string"
        if self.kind == "list":
            return "a list with items among " + ", ".join(repr(c) for c in self.choices)
        rng = ""
        if self.lo is not None or self.hi is not None:
            left = "(" if self.lo_open else "["
            rng = f" in {left}{_fmt(self.lo)}, {_fmt(self.hi)}]"
        what = {
            "float": "a number",
            "int": "an integer",
            "length": 'a length (metres, or a string "<x> d|mm|cm|m")',
            "length_or_float": "a number",
        }[self.kind]
        return what + rng + (" (metres)" if self.kind == "length" and rng else "")


def _fmt(x: float | None) -> str:
    return "inf" if x is None else f"{x:g}"


SCHEMA: dict[str, dict[str, Field]] = {
    "": {
        "name": Field("str", None, doc="case name: letters, digits, '_' and '-'"),
        "description": Field("str", "", doc="free text"),
        "seed": Field("int", 12345, 1, 2**31 - 1, doc="master seed of every random choice"),
    },
    "geometry": {
        "kind": Field("choice", None, choices=("straight", "cylinder"),
                      doc="straight cell (periodic in x) or cylindrical cell"),
        "length": Field("length", None, lo=0.0, lo_open=True, only=("kind", "straight"),
                        doc="periodic length along the shear direction x (>= 4 d)"),
        "width": Field("length", None, lo=0.0, lo_open=True, only=("kind", "straight"),
                       doc="distance between the side walls along y (>= 6 d); split at y = 0"),
        "outer_radius": Field("length", None, lo=0.0, lo_open=True, only=("kind", "cylinder"),
                              doc="container radius R_o (>= 5 d)"),
        "split_radius": Field("length", None, lo=0.0, lo_open=True, only=("kind", "cylinder"),
                              doc="radius R_s of the rotating bottom disk, in [2 d, R_o - 2 d]"),
        "fill_height": Field("length", None, lo=0.0, lo_open=True,
                             doc="filling height H above the rough bottom (>= 2 d)"),
        "base_spacing": Field("float", None, 0.5, 1.0,
                              doc="rough bottom: lattice spacing of the glued spheres / d_base "
                                  "(default 1.0 for rods, 0.8 otherwise)"),
        "base_jitter": Field("float", 0.25, 0.0, 0.45,
                             doc="rough bottom: random in-plane shift / lattice spacing"),
        "base_diameter": Field("length", "1 d", lo=0.0, lo_open=True,
                               doc="diameter of the glued bottom spheres"),
    },
    "grains": {
        "shape": Field("choice", "sphere", choices=("sphere", "rod", "clump")),
        "diameter": Field("float", None, 1e-4, 0.05,
                          doc="sphere / rod diameter or clump equivalent diameter d (m)"),
        "polydispersity": Field("float", 0.0, 0.0, 0.25, only=("shape", "sphere"),
                                doc="relative std of the sphere diameter (truncated at ±2σ)"),
        "size_classes": Field("int", 5, 2, 20, only=("shape", "sphere"),
                              doc="number of size classes of a polydisperse distribution"),
        "aspect_ratio": Field("float", None, 1.5, 8.0, only=("shape", "rod"), doc="rod L/d"),
        "sphere_spacing": Field("float", 0.35, 0.1, 0.9, only=("shape", "rod"),
                                doc="largest centre spacing of the rod's spheres / d"),
        "clump_spheres": Field("int", 5, 2, 12, only=("shape", "clump"),
                               doc="spheres per irregular clump"),
        "clump_templates": Field("int", 4, 1, 10, only=("shape", "clump"),
                                 doc="number of distinct random clump shapes"),
        "clump_spread": Field("float", 0.6, 0.1, 1.5, only=("shape", "clump"),
                              doc="irregularity: ball of sphere centres / sphere radius"),
    },
    "material": {
        "youngs_modulus": Field("float", 5e6, 0.0, None, lo_open=True,
                                doc="E (Pa); [5e6, 1e9] unless soft_/hard_particles"),
        "poisson_ratio": Field("float", 0.45, 0.0, 0.5, lo_open=True),
        "restitution": Field("float", 0.5, 0.05, 1.0),
        "friction": Field("float", 0.5, 0.0, 2.0, doc="grain–grain sliding friction"),
        "wall_friction": Field("float", 0.3, 0.0, 2.0, doc="grain–side wall friction"),
        "rolling_friction": Field("float", 0.0, 0.0, 1.0,
                                  doc="rolling friction (model cdt), spheres only; 0 = off"),
        "density": Field("float", 2500.0, 100.0, 20000.0, doc="grain density (kg/m^3)"),
        "soft_particles": Field("bool", False, doc="allow E < 5e6 Pa"),
        "hard_particles": Field("bool", False, doc="allow E > 1e9 Pa"),
    },
    "protocol": {
        "fill_fraction": Field("float", None, 0.3, 0.74, lo_open=False,
                               doc="settled packing fraction assumed to count the grains "
                                   "(default 0.60 spheres, 0.55 rods, 0.58 clumps)"),
        "insert_fraction": Field("float", 0.2, 0.02, 0.35,
                                 doc="packing fraction of the loose random insertion"),
        "settle_ke": Field("float", 1e-4, 1e-9, 1.0,
                           doc="settled when kinetic energy per grain < settle_ke * m g d"),
        "settle_check": Field("float", 0.01, 1e-4, 1.0, doc="time between KE checks (s)"),
        "settle_max_time": Field("float", 3.0, 0.01, 100.0, doc="give up settling after (s)"),
        "speed": Field("float", None, 0.0, 1.0, lo_open=True, only=("kind", "straight"),
                       doc="slider speed v (m/s)"),
        "angular_velocity": Field("float", None, 0.0, 50.0, lo_open=True,
                                  only=("kind", "cylinder"), doc="bottom disk Ω (rad/s)"),
        "shear_displacement": Field("length", None, lo=0.0, lo_open=True,
                                    doc="forward slider displacement (cylinder: arc at R_s)"),
        "shear_strain": Field("float", None, 0.0, 100.0, lo_open=True,
                              doc="forward nominal strain (instead of shear_displacement)"),
        "reverse": Field("bool", False, doc="reverse the drive after the forward stage"),
        "reverse_displacement": Field("length", None, lo=0.0, lo_open=True,
                                      doc="reverse displacement (default: the forward one)"),
        "dt": Field("float", None, 0.0, 1e-2, lo_open=True,
                    doc="timestep (s); default automatic from the Rayleigh/Hertz times"),
    },
    "output": {
        "dumps": Field("list", ["surface"], choices=("surface", "bulk"),
                       doc="per-frame dumps: grains near the surface and/or all grains"),
        "profile_every": Field("length", None, lo=0.0, lo_open=True,
                               doc="slider displacement between frames (default 0.5 d)"),
        "profile_every_strain": Field("float", None, 0.0, 10.0, lo_open=True,
                                      doc="nominal strain between frames (instead)"),
        "surface_depth": Field("length", "3 d", lo=0.0, lo_open=True,
                               doc="surface dump: grains within this depth of the top"),
        "restart_every": Field("int", 20000, 100, 10**9, doc="steps between restart files"),
        "thermo_every": Field("int", 1000, 10, 10**7, doc="steps between thermo lines"),
    },
}

_SECTIONS = ("geometry", "grains", "material", "protocol", "output")
_NAME_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
_LENGTH_RE = re.compile(r"^\s*([-+0-9.eE]+)\s*(d|mm|cm|m)\s*$")
_UNIT = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_DEFAULT_FILL = {"sphere": 0.60, "rod": 0.55, "clump": 0.58}


def parse_length(value: Any, d: float, field: str) -> float:
    """Resolve a length field to metres.

    Parameters
    ----------
    value : float or str
        A number (metres) or ``"<x> d|mm|cm|m"``.
    d : float
        Grain diameter (m) for the unit ``d``.
    field : str
        Dotted field name used in the error message.
    """
    if isinstance(value, bool):
        raise CaseError(f"{field}: expected a length, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        m = _LENGTH_RE.match(value)
        if m:
            try:
                x = float(m.group(1))
            except ValueError:
                x = None
            if x is not None:
                return x * (d if m.group(2) == "d" else _UNIT[m.group(2)])
    raise CaseError(
        f'{field}: expected a length (metres, or a string "<x> d|mm|cm|m" such as "40 d"), '
        f"got {value!r}"
    )


def _check_value(section: str, key: str, f: Field, value: Any, d: float) -> Any:
    name = f"{section}.{key}" if section else key
    bad = CaseError(f"{name}: expected {f.expected()}, got {value!r}")
    if f.kind == "bool":
        if not isinstance(value, bool):
            raise bad
        return value
    if f.kind == "str":
        if not isinstance(value, str):
            raise bad
        return value
    if f.kind == "choice":
        if value not in f.choices:
            raise bad
        return value
    if f.kind == "list":
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list | tuple) or not value or any(
            v not in f.choices for v in value
        ):
            raise CaseError(f"{name}: expected a non-empty {f.expected()}, got {value!r}")
        return sorted(set(value), key=f.choices.index)
    if f.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad
        x = value
    elif f.kind == "length":
        x = parse_length(value, d, name)
    else:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad
        x = float(value)
    if not math.isfinite(x):
        raise bad
    if f.lo is not None and (x < f.lo or (f.lo_open and x == f.lo)):
        raise CaseError(f"{name}: expected {f.expected()}, got {value!r}")
    if f.hi is not None and x > f.hi:
        raise CaseError(f"{name}: expected {f.expected()}, got {value!r}")
    return x


def _validate(raw: dict) -> dict:
    """Check a raw case mapping and return the canonical (resolved, defaults filled) dict."""
    if not isinstance(raw, dict):
        raise CaseError(f"case: expected a mapping of sections, got {type(raw).__name__}")
    allowed_top = set(SCHEMA[""]) | set(_SECTIONS)
    unknown = sorted(set(raw) - allowed_top)
    if unknown:
        raise CaseError(
            f"unknown top-level key(s) {', '.join(unknown)}; allowed: "
            + ", ".join(sorted(allowed_top))
        )
    for sec in _SECTIONS:
        if sec not in raw:
            raise CaseError(f"missing section [{sec}]; a case needs " + ", ".join(_SECTIONS))
        if not isinstance(raw[sec], dict):
            raise CaseError(f"[{sec}]: expected a table of fields, got {raw[sec]!r}")

    # the grain diameter first: every "<x> d" length needs it
    graw = raw["grains"]
    if "diameter" not in graw:
        raise CaseError("grains.diameter: required; expected "
                        + SCHEMA["grains"]["diameter"].expected())
    d = _check_value("grains", "diameter", SCHEMA["grains"]["diameter"], graw["diameter"], 0.0)

    if "kind" not in raw["geometry"]:
        raise CaseError("geometry.kind: required; expected "
                        + SCHEMA["geometry"]["kind"].expected())
    selectors = {
        "kind": raw["geometry"].get("kind"),
        "shape": graw.get("shape", SCHEMA["grains"]["shape"].default),
    }
    out: dict[str, Any] = {}
    top = {k: v for k, v in raw.items() if k in SCHEMA[""]}
    for sec in ("",) + _SECTIONS:
        src = top if sec == "" else raw[sec]
        schema = SCHEMA[sec]
        unknown = sorted(set(src) - set(schema))
        if unknown:
            raise CaseError(
                f"[{sec}]: unknown field(s) {', '.join(unknown)}; allowed: "
                + ", ".join(schema)
            )
        res: dict[str, Any] = {}
        for key, f in schema.items():
            name = f"{sec}.{key}" if sec else key
            applies = f.only is None or selectors.get(f.only[0]) == f.only[1]
            if key in src:
                if not applies:
                    raise CaseError(
                        f"{name}: only for {f.only[0]} = {f.only[1]!r} "
                        f"(this case has {f.only[0]} = {selectors.get(f.only[0])!r})"
                    )
                res[key] = _check_value(sec, key, f, src[key], d)
            elif applies:
                if f.default is None:
                    res[key] = None
                else:
                    res[key] = _check_value(sec, key, f, copy.deepcopy(f.default), d)
        if sec == "":
            out.update(res)
        else:
            out[sec] = res
    _cross_check(out)
    return out


def _require(c: dict, sec: str, key: str) -> None:
    if c[sec].get(key) is None:
        raise CaseError(f"{sec}.{key}: required; expected {SCHEMA[sec][key].expected()}")


def _cross_check(c: dict) -> None:
    if c["name"] is None or not _NAME_RE.match(c["name"]):
        raise CaseError(f"name: expected 1-64 letters, digits, '_' or '-', got {c['name']!r}")
    g, gr, m, p, o = (c[s] for s in _SECTIONS)
    d = gr["diameter"]
    _require(c, "geometry", "kind")
    _require(c, "geometry", "fill_height")
    if g["kind"] == "straight":
        for key in ("length", "width"):
            _require(c, "geometry", key)
        if g["length"] < 4 * d:
            raise CaseError(f"geometry.length: expected >= 4 d = {4 * d:g} m, got {g['length']:g}")
        if g["width"] < 6 * d:
            raise CaseError(f"geometry.width: expected >= 6 d = {6 * d:g} m, got {g['width']:g}")
        _require(c, "protocol", "speed")
    else:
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

    if g["base_spacing"] is None:
        # rods grip a coarser bottom better (deeper pockets); with spacing 1.0 the largest hole
        # (< 0.8 d) still keeps a rod (radius d/2) off the floor.  Spheres and clumps (whose
        # spheres are smaller than d) keep the denser 0.8.
        g["base_spacing"] = 1.0 if gr["shape"] == "rod" else 0.8
    if p["fill_fraction"] is None:
        p["fill_fraction"] = _DEFAULT_FILL[gr["shape"]]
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
    if o["profile_every"] is not None and o["profile_every_strain"] is not None:
        raise CaseError(
            "output.profile_every, output.profile_every_strain: give at most one"
        )
    if o["profile_every"] is None and o["profile_every_strain"] is None:
        o["profile_every"] = 0.5 * d


# --------------------------------------------------------------------------------------------
# the case
# --------------------------------------------------------------------------------------------

class Case:
    """A validated split-bottom case.

    Build with :meth:`from_toml`, :meth:`from_dict` or :meth:`from_preset`; the parameters are
    read-only (``case.geometry["width"]`` etc., SI units).  Derived quantities (timestep,
    grain count, stage lengths, inertial number) are properties.
    """

    def __init__(self, params: dict):
        self._p = _validate(params)
        # derived checks that need the timestep must run now, before any work
        _ = self.timestep
        self._check_bottom_holes()
        if self.n_grains < 10:
            raise CaseError(
                f"geometry.fill_height: the cell holds only {self.n_grains} grains; "
                "expected a cell with at least 10 grains"
            )

    def _check_bottom_holes(self) -> None:
        """Refuse a rough bottom whose holes let the smallest grain spheres reach the floor."""
        g = self._p["geometry"]
        r_b = 0.5 * g["base_diameter"]
        hole = _grains.largest_hole(self.rough_base(), self.kind, length=g.get("length", 0.0),
                                    width=g.get("width", 0.0),
                                    outer_radius=g.get("outer_radius", 0.0), margin=r_b)
        if self.shape == "sphere":
            r_min = min(c.diameter for c in self.size_classes) / 2
        else:
            r_min = min(float(t.radii.min()) for t in self.templates)
        if r_min <= hole**2 / (4 * r_b):
            raise CaseError(
                f"geometry.base_spacing: the rough bottom has holes of radius {hole:.3g} m "
                f"through which grain spheres of radius {r_min:.3g} m reach the floor; expected "
                "a smaller base_spacing or base_jitter, or a smaller base_diameter"
            )

    def rough_base(self):
        """Centres of the glued bottom spheres, shape (n, 3) (m); see grains.rough_base."""
        g = self._p["geometry"]
        return _grains.rough_base(self.kind, g["base_diameter"], g["base_spacing"],
                                  g["base_jitter"], seed=self.seed, length=g.get("length", 0.0),
                                  width=g.get("width", 0.0),
                                  outer_radius=g.get("outer_radius", 0.0))

    # ---- construction ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict) -> Case:
        """A case from a mapping with the TOML structure (see :data:`SCHEMA`)."""
        return cls(copy.deepcopy(d))

    @classmethod
    def from_toml(cls, path: str | Path) -> Case:
        """A case from a TOML file."""
        path = Path(path)
        try:
            with path.open("rb") as fh:
                raw = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"{path}: not valid TOML: {exc}") from exc
        meta = raw.pop("preset", {})  # preset metadata (expected_runtime_s), not a parameter
        if not isinstance(meta, dict) or set(meta) - {"expected_runtime_s"}:
            raise CaseError(f"{path}: [preset] may only hold expected_runtime_s, got {meta!r}")
        return cls(raw)

    @classmethod
    def from_preset(cls, name: str) -> Case:
        """A shipped preset by name (see :func:`dem_cases.presets.list_presets`)."""
        from .presets import preset_path

        return cls.from_toml(preset_path(name))

    def to_dict(self) -> dict:
        """The canonical parameters (defaults filled, lengths in metres); None fields omitted."""
        out: dict[str, Any] = {}
        for k in SCHEMA[""]:
            out[k] = self._p[k]
        for sec in _SECTIONS:
            out[sec] = {k: v for k, v in self._p[sec].items() if v is not None}
        return copy.deepcopy(out)

    def to_toml(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as TOML; ``Case.from_toml`` reads it back to an equal case."""
        import tomli_w

        path = Path(path)
        path.write_text(tomli_w.dumps(self.to_dict()))
        return path

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Case) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self.hash())

    def __repr__(self) -> str:
        return f"Case({self.name!r}, hash={self.hash()})"

    # ---- parameters --------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._p["name"]

    @property
    def description(self) -> str:
        return self._p["description"]

    @property
    def seed(self) -> int:
        return self._p["seed"]

    @property
    def geometry(self) -> _Section:
        """The [geometry] parameters (a copy; item or attribute access)."""
        return _Section(copy.deepcopy(self._p["geometry"]))

    @property
    def grains(self) -> _Section:
        """The [grains] parameters (a copy; item or attribute access)."""
        return _Section(copy.deepcopy(self._p["grains"]))

    @property
    def material(self) -> _Section:
        """The [material] parameters (a copy; item or attribute access)."""
        return _Section(copy.deepcopy(self._p["material"]))

    @property
    def protocol(self) -> _Section:
        """The [protocol] parameters (a copy; item or attribute access)."""
        return _Section(copy.deepcopy(self._p["protocol"]))

    @property
    def output(self) -> _Section:
        """The [output] parameters (a copy; ``case.output.restart_every``)."""
        return _Section(copy.deepcopy(self._p["output"]))

    @property
    def kind(self) -> str:
        return self._p["geometry"]["kind"]

    @property
    def shape(self) -> str:
        return self._p["grains"]["shape"]

    @property
    def d(self) -> float:
        """Grain diameter d (m)."""
        return self._p["grains"]["diameter"]

    @property
    def is_multisphere(self) -> bool:
        return self.shape != "sphere"

    # ---- hashes ------------------------------------------------------------------------------
    @staticmethod
    def _digest(obj: Any) -> str:
        blob = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    def hash(self) -> str:
        """12 hex digits of the canonical parameters (name and description excluded)."""
        d = self.to_dict()
        d.pop("name")
        d.pop("description")
        d["timestep"] = self.timestep
        d["model_version"] = MODEL_VERSION
        return self._digest(d)

    def packing_hash(self) -> str:
        """12 hex digits of what determines the settled packing.

        Geometry (without the split radius: the cylinder's split only matters once it
        rotates), grains, material, fill/settle parameters, seed and the timestep.  The drive,
        shear targets and output do not enter.
        """
        g = dict(self._p["geometry"])
        g.pop("split_radius", None)
        p = self._p["protocol"]
        fill = {k: p[k] for k in ("fill_fraction", "insert_fraction", "settle_ke",
                                  "settle_check", "settle_max_time")}
        return self._digest({
            "geometry": g, "grains": self._p["grains"], "material": self._p["material"],
            "fill": fill, "seed": self.seed, "timestep": self.timestep,
            "model_version": MODEL_VERSION,
        })

    # ---- grains ------------------------------------------------------------------------------
    @cached_property
    def size_classes(self) -> list[_grains.SizeClass]:
        """Sphere size classes (spheres only; one class when monodisperse)."""
        gr = self._p["grains"]
        if self.shape != "sphere":
            return []
        return _grains.sphere_classes(gr["diameter"], gr["polydispersity"], gr["size_classes"])

    @cached_property
    def templates(self) -> list[_grains.MultisphereTemplate]:
        """Multisphere templates (rods: one; clumps: ``clump_templates``; spheres: none)."""
        gr = self._p["grains"]
        if self.shape == "rod":
            return [_grains.rod_template(gr["diameter"], gr["aspect_ratio"],
                                         gr["sphere_spacing"])]
        if self.shape == "clump":
            return _grains.clump_templates(gr["diameter"], gr["clump_spheres"],
                                           gr["clump_templates"], gr["clump_spread"],
                                           seed=self.seed)
        return []

    @property
    def grain_volume(self) -> float:
        """Number-averaged grain volume (m^3)."""
        if self.shape == "sphere":
            return sum(c.number_fraction * math.pi / 6 * c.diameter**3 for c in self.size_classes)
        return sum(t.volume for t in self.templates) / len(self.templates)

    @property
    def grain_mass(self) -> float:
        """Number-averaged grain mass (kg)."""
        return self._p["material"]["density"] * self.grain_volume

    @property
    def min_sphere_radius(self) -> float:
        """Radius of the smallest sphere in the scene (grains, rod/clump spheres, base)."""
        if self.shape == "sphere":
            r = min(c.diameter for c in self.size_classes) / 2
        else:
            r = min(float(t.radii.min()) for t in self.templates)
        return min(r, self._p["geometry"]["base_diameter"] / 2)

    @property
    def max_grain_extent(self) -> float:
        """Diameter of the largest grain's bounding sphere (m)."""
        if self.shape == "sphere":
            return max(c.diameter for c in self.size_classes)
        return 2 * max(t.bounding_radius for t in self.templates)

    @property
    def bottom_area(self) -> float:
        """Area of the cell bottom (m^2)."""
        g = self._p["geometry"]
        if self.kind == "straight":
            return g["length"] * g["width"]
        return math.pi * g["outer_radius"] ** 2

    @property
    def n_grains(self) -> int:
        """Number of grains inserted: ``fill_fraction * area * H / grain volume``."""
        g, p = self._p["geometry"], self._p["protocol"]
        return int(round(p["fill_fraction"] * self.bottom_area * g["fill_height"]
                         / self.grain_volume))

    @property
    def base_height(self) -> float:
        """Top of the rough bottom (glued spheres centred at z <= 0.65 d_base) (m)."""
        return 1.15 * self._p["geometry"]["base_diameter"]

    # ---- drive -------------------------------------------------------------------------------
    @property
    def drive_speed(self) -> float:
        """Slider speed v (m/s); cylinder: rim speed Ω R_s of the bottom disk."""
        p, g = self._p["protocol"], self._p["geometry"]
        if self.kind == "straight":
            return p["speed"]
        return p["angular_velocity"] * g["split_radius"]

    @property
    def zone_width_estimate(self) -> float:
        """Fenistein–van Hecke estimate ``w = 0.8 d^(1/3) H^(2/3)`` (m)."""
        return 0.8 * self.d ** (1 / 3) * self._p["geometry"]["fill_height"] ** (2 / 3)

    def strain_to_displacement(self, strain: float) -> float:
        """Slider displacement (m) giving the nominal zone strain ``strain``."""
        return strain * 2 * self.zone_width_estimate / _ERF1

    @property
    def shear_displacement(self) -> float:
        """Forward slider displacement (m)."""
        p = self._p["protocol"]
        if p["shear_displacement"] is not None:
            return p["shear_displacement"]
        return self.strain_to_displacement(p["shear_strain"])

    @property
    def reverse_displacement(self) -> float:
        """Reverse slider displacement (m); 0 without reversal."""
        p = self._p["protocol"]
        if not p["reverse"]:
            return 0.0
        return p["reverse_displacement"] or self.shear_displacement

    @property
    def characteristic_velocity(self) -> float:
        """Largest expected impact speed (m/s): free fall from the insertion top, or the drive."""
        drop = self.insert_top - self.base_height
        return max(math.sqrt(2 * GRAVITY * drop), self.drive_speed, 0.01)

    @property
    def insert_top(self) -> float:
        """Top of the insertion region (m)."""
        g, p = self._p["geometry"], self._p["protocol"]
        loose = g["fill_height"] * p["fill_fraction"] / p["insert_fraction"]
        return self.base_height + 0.5 * self.max_grain_extent + loose + self.max_grain_extent

    # ---- timestep ----------------------------------------------------------------------------
    @property
    def rayleigh_time(self) -> float:
        """Rayleigh time of the smallest sphere (s)."""
        m = self._p["material"]
        shear_modulus = m["youngs_modulus"] / (2 * (1 + m["poisson_ratio"]))
        r = self.min_sphere_radius
        return (math.pi * r * math.sqrt(m["density"] / shear_modulus)
                / (0.1631 * m["poisson_ratio"] + 0.8766))

    @property
    def hertz_time(self) -> float:
        """Hertz contact time of two smallest spheres at the characteristic velocity (s)."""
        m = self._p["material"]
        r = self.min_sphere_radius
        mass = m["density"] * 4 / 3 * math.pi * r**3
        m_eff, r_eff = mass / 2, r / 2
        e_eff = m["youngs_modulus"] / (2 * (1 - m["poisson_ratio"] ** 2))
        v = self.characteristic_velocity
        return 2.87 * (m_eff**2 / (r_eff * e_eff**2 * v)) ** 0.2

    @property
    def timestep_limit(self) -> float:
        """Largest accepted timestep (s)."""
        return min(DT_MAX_RAYLEIGH * self.rayleigh_time, DT_MAX_HERTZ * self.hertz_time)

    @property
    def timestep(self) -> float:
        """The timestep (s): ``protocol.dt`` if given (checked), else automatic."""
        dt = self._p["protocol"]["dt"]
        limit = self.timestep_limit
        if dt is None:
            auto = min(DT_RAYLEIGH_FRACTION * self.rayleigh_time,
                       DT_HERTZ_FRACTION * self.hertz_time)
            return float(f"{auto:.3g}")
        if dt > limit:
            raise CaseError(
                f"protocol.dt: {dt:g} s is above the stable limit {limit:.4g} s "
                f"(= min({DT_MAX_RAYLEIGH} Rayleigh time {self.rayleigh_time:.4g} s, "
                f"{DT_MAX_HERTZ} Hertz time {self.hertz_time:.4g} s)); expected dt <= {limit:.4g}"
            )
        return dt

    # ---- stages ------------------------------------------------------------------------------
    @property
    def dump_every(self) -> int:
        """Steps between frames, from output.profile_every (displacement) or its strain form."""
        o = self._p["output"]
        every = o["profile_every"]
        if every is None:
            every = self.strain_to_displacement(o["profile_every_strain"])
        return max(1, int(round(every / (self.drive_speed * self.timestep))))

    def _stage_steps(self, displacement: float) -> int:
        steps = math.ceil(displacement / (self.drive_speed * self.timestep))
        n = self.dump_every
        return max(n, math.ceil(steps / n) * n)

    @property
    def shear_steps(self) -> int:
        """Forward stage length in steps (a multiple of :attr:`dump_every`)."""
        return self._stage_steps(self.shear_displacement)

    @property
    def reverse_steps(self) -> int:
        """Reverse stage length in steps (0 without reversal)."""
        if not self._p["protocol"]["reverse"]:
            return 0
        return self._stage_steps(self.reverse_displacement)

    @property
    def settle_check_steps(self) -> int:
        """Steps between two kinetic-energy checks while settling."""
        return max(1, int(round(self._p["protocol"]["settle_check"] / self.timestep)))

    @property
    def settle_min_steps(self) -> int:
        """Settling never ends before 1.5 times the free-fall time from the insertion top."""
        fall = math.sqrt(2 * (self.insert_top - self.base_height) / GRAVITY)
        return self.settle_check_steps * math.ceil(1.5 * fall / self.timestep
                                                   / self.settle_check_steps)

    @property
    def settle_max_steps(self) -> int:
        """Settling stops (and the stage fails) after this many steps."""
        n = self.settle_check_steps
        return max(self.settle_min_steps + n,
                   n * math.ceil(self._p["protocol"]["settle_max_time"] / self.timestep / n))

    @property
    def settle_ke_threshold(self) -> float:
        """Kinetic energy per grain (J) below which the packing counts as settled."""
        return self._p["protocol"]["settle_ke"] * self.grain_mass * GRAVITY * self.d

    # ---- physics summary ---------------------------------------------------------------------
    @property
    def inertial_number(self) -> float:
        """Inertial number of the drive at the cell bottom (see module docstring)."""
        g, m, p = self._p["geometry"], self._p["material"], self._p["protocol"]
        rate = self.drive_speed / (math.sqrt(2 * math.pi) * self.zone_width_estimate)
        pressure = p["fill_fraction"] * m["density"] * GRAVITY * g["fill_height"]
        return rate * self.d / math.sqrt(pressure / m["density"])

    def summary(self) -> dict:
        """Derived quantities of the case (JSON-serialisable)."""
        out = {
            "name": self.name,
            "hash": self.hash(),
            "packing_hash": self.packing_hash(),
            "geometry": self.kind,
            "shape": self.shape,
            "n_grains": self.n_grains,
            "grain_diameter_m": self.d,
            "grain_mass_kg": self.grain_mass,
            "timestep_s": self.timestep,
            "timestep_limit_s": self.timestep_limit,
            "rayleigh_time_s": self.rayleigh_time,
            "hertz_time_s": self.hertz_time,
            "drive_speed_m_s": self.drive_speed,
            "inertial_number": self.inertial_number,
            "zone_width_estimate_d": self.zone_width_estimate / self.d,
            "shear_displacement_d": self.shear_displacement / self.d,
            "reverse_displacement_d": self.reverse_displacement / self.d,
            "dump_every": self.dump_every,
            "shear_steps": self.shear_steps,
            "reverse_steps": self.reverse_steps,
            "settle_max_steps": self.settle_max_steps,
            "settle_ke_threshold_J": self.settle_ke_threshold,
        }
        if self.is_multisphere:
            out["spheres_per_grain"] = [t.n_spheres for t in self.templates]
            out["grain_volume_m3"] = self.grain_volume
        if self.shape == "rod":
            t = self.templates[0]
            spacing = (t.centers[1, 0] - t.centers[0, 0]) / self.d
            out["rod_sphere_spacing_d"] = float(spacing)
            out["rod_surface_ripple_d"] = _grains.rod_ripple(spacing)
        return out


class _Section(dict):
    """A read-only view of a section with attribute access (``case.output.restart_every``)."""

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError as exc:
            raise AttributeError(key) from exc
