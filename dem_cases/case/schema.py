"""The case schema: one pydantic model per TOML section, and the validation of a raw case.

Every field's type, default, allowed range, unit and description live on the model fields
(:func:`pydantic.Field`; the unit and the selector a field applies to in ``json_schema_extra``).
:func:`validate_case` checks a raw mapping section by section and turns pydantic's errors into
:class:`CaseError` messages naming the field, the value and what is allowed (the text does not
depend on pydantic's wording).  :func:`reference_rst` writes the reference tables of the
documentation from the same models.

Lengths accept a number (metres) or ``"<x> d|mm|cm|m"``; the grain diameter for ``d`` is passed
to the models through the validation context (``context={"d": d}``).
"""

from __future__ import annotations

import copy
import re
from typing import Annotated, Any, Literal

import annotated_types as at
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    ValidationInfo,
)
from pydantic.fields import FieldInfo

from splitbase.validation import errors_by_field

__all__ = [
    "SCHEMA",
    "SECTIONS",
    "SECTION_MODELS",
    "CaseError",
    "Geometry",
    "Grains",
    "Material",
    "Output",
    "Protocol",
    "TopLevel",
    "expected",
    "parse_length",
    "reference_rst",
    "validate_case",
]


class CaseError(ValueError):
    """An invalid case: the message names the field and what is allowed."""


_LENGTH_RE = re.compile(r"^\s*([-+0-9.eE]+)\s*(d|mm|cm|m)\s*$")
_UNIT = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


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

    Returns
    -------
    float
        The length in metres.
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


# ---- field types ------------------------------------------------------------------------------
def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError("expected a number")
    return float(value)


def _length(value: Any, info: ValidationInfo) -> float:
    d = (info.context or {}).get("d", 0.0)
    return parse_length(value, d, info.field_name or "length")


def _dump_list(value: Any) -> Any:
    return [value] if isinstance(value, str) else value


def _unique_dumps(value: list[str]) -> list[str]:
    if not value:
        raise ValueError("expected a non-empty list")
    return sorted(set(value), key=_DUMPS.index)


_DUMPS = ("surface", "bulk", "contacts")
Number = Annotated[float, BeforeValidator(_number)]
Length = Annotated[float, BeforeValidator(_length)]
DumpList = Annotated[list[Literal[_DUMPS]], BeforeValidator(_dump_list),
                     AfterValidator(_unique_dumps)]


def _f(kind: str, default: Any = None, *, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, unit: str = "", only: tuple[str, str] | None = None,
       doc: str = "") -> Any:
    """A model field: ``kind`` (how it is read and described), default, range, unit, doc."""
    bounds: dict[str, float] = {}
    if lo is not None:
        bounds["gt" if lo_open else "ge"] = lo
    if hi is not None:
        bounds["le"] = hi
    extra = {"kind": kind, "unit": unit, "only": list(only) if only else None}
    return Field(default, description=doc, json_schema_extra=extra, **bounds)


class _Section(BaseModel):
    """Common configuration: validate the defaults too (``"1 d"`` → metres), no NaN/inf."""

    model_config = ConfigDict(validate_default=True, allow_inf_nan=False, extra="ignore")


class TopLevel(_Section):
    """Top-level keys of a case."""

    name: StrictStr | None = _f("str", None, doc="case name: letters, digits, '_' and '-'")
    description: StrictStr = _f("str", "", doc="free text")
    seed: StrictInt = _f("int", 12345, lo=1, hi=2**31 - 1,
                         doc="master seed of every random choice")
    realizations: StrictInt = _f("int", 1, lo=1, hi=10_000,
                                 doc="independent realizations (packings and runs) of the "
                                     "case, from seeds derived from seed; not in the case "
                                     "hash (see dem_cases.ensemble)")


class Geometry(_Section):
    """``[geometry]``: the cell."""

    kind: Literal["straight", "cylinder"] | None = _f(
        "choice", None, doc="straight cell (periodic in x) or cylindrical cell")
    length: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                               only=("kind", "straight"),
                               doc="periodic length along the shear direction x (>= 4 d)")
    width: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                              only=("kind", "straight"),
                              doc="distance between the side walls along y (>= 6 d); split at "
                                  "y = 0")
    outer_radius: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                                     only=("kind", "cylinder"),
                                     doc="container radius R_o (>= 5 d)")
    split_radius: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                                     only=("kind", "cylinder"),
                                     doc="radius R_s of the rotating bottom disk, in "
                                         "[2 d, R_o - 2 d]")
    fill_height: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                                    doc="filling height H above the rough bottom (>= 2 d)")
    base_spacing: Number | None = _f("float", None, lo=0.5, hi=1.0, unit="d_base",
                                     doc="rough bottom: lattice spacing of the glued spheres "
                                         "/ d_base (default 1.0 for rods, 0.8 otherwise)")
    base_jitter: Number = _f("float", 0.25, lo=0.0, hi=0.45,
                             doc="rough bottom: random in-plane shift / lattice spacing")
    base_diameter: Length = _f("length", "1 d", lo=0.0, lo_open=True, unit="m",
                               doc="diameter of the glued bottom spheres")


class Grains(_Section):
    """``[grains]``: shape and size of the grains."""

    shape: Literal["sphere", "rod", "clump"] = _f("choice", "sphere")
    diameter: Number | None = _f("float", None, lo=1e-4, hi=0.05, unit="m",
                                 doc="sphere / rod diameter or clump equivalent diameter d (m)")
    polydispersity: Number = _f("float", 0.0, lo=0.0, hi=0.25, only=("shape", "sphere"),
                                doc="relative std of the sphere diameter (truncated at ±2σ)")
    size_classes: StrictInt = _f("int", 5, lo=2, hi=20, only=("shape", "sphere"),
                                 doc="number of size classes of a polydisperse distribution")
    aspect_ratio: Number | None = _f("float", None, lo=1.5, hi=8.0, only=("shape", "rod"),
                                     doc="rod L/d")
    sphere_spacing: Number = _f("float", 0.35, lo=0.1, hi=0.9, unit="d",
                                only=("shape", "rod"),
                                doc="largest centre spacing of the rod's spheres / d")
    clump_spheres: StrictInt = _f("int", 5, lo=2, hi=12, only=("shape", "clump"),
                                  doc="spheres per irregular clump")
    clump_templates: StrictInt = _f("int", 4, lo=1, hi=10, only=("shape", "clump"),
                                    doc="number of distinct random clump shapes")
    clump_spread: Number = _f("float", 0.6, lo=0.1, hi=1.5, only=("shape", "clump"),
                              doc="irregularity: ball of sphere centres / sphere radius")
    clump_seed: StrictInt | None = _f("int", None, lo=1, hi=2**31 - 1, only=("shape", "clump"),
                                      doc="seed of the random clump shapes (default: the case "
                                          "seed); the realizations of an ensemble share their "
                                          "case's shapes")


class Material(_Section):
    """``[material]``: contact model parameters."""

    youngs_modulus: Number = _f("float", 5e6, lo=0.0, lo_open=True, unit="Pa",
                                doc="E (Pa); [5e6, 1e9] unless soft_/hard_particles")
    poisson_ratio: Number = _f("float", 0.45, lo=0.0, hi=0.5, lo_open=True)
    restitution: Number = _f("float", 0.5, lo=0.05, hi=1.0)
    friction: Number = _f("float", 0.5, lo=0.0, hi=2.0, doc="grain–grain sliding friction")
    wall_friction: Number = _f("float", 0.3, lo=0.0, hi=2.0, doc="grain–side wall friction")
    rolling_friction: Number = _f("float", 0.0, lo=0.0, hi=1.0,
                                  doc="rolling friction (model cdt), spheres only; 0 = off")
    density: Number = _f("float", 2500.0, lo=100.0, hi=20000.0, unit="kg/m^3",
                         doc="grain density (kg/m^3)")
    soft_particles: StrictBool = _f("bool", False, doc="allow E < 5e6 Pa")
    hard_particles: StrictBool = _f("bool", False, doc="allow E > 1e9 Pa")


class Protocol(_Section):
    """``[protocol]``: filling, settling and the drive."""

    fill_fraction: Number | None = _f("float", None, lo=0.3, hi=0.74,
                                      doc="settled packing fraction assumed to count the "
                                          "grains (default 0.60 spheres, 0.55 rods, 0.58 "
                                          "clumps)")
    insert_fraction: Number = _f("float", 0.2, lo=0.02, hi=0.35,
                                 doc="packing fraction of the loose random insertion")
    settle_ke: Number = _f("float", 1e-4, lo=1e-9, hi=1.0,
                           doc="settled when kinetic energy per grain < settle_ke * m g d")
    settle_check: Number = _f("float", 0.01, lo=1e-4, hi=1.0, unit="s",
                              doc="time between KE checks (s)")
    settle_max_time: Number = _f("float", 3.0, lo=0.01, hi=100.0, unit="s",
                                 doc="give up settling after (s)")
    speed: Number | None = _f("float", None, lo=0.0, hi=1.0, lo_open=True, unit="m/s",
                              only=("kind", "straight"), doc="slider speed v (m/s)")
    angular_velocity: Number | None = _f("float", None, lo=0.0, hi=50.0, lo_open=True,
                                         unit="rad/s", only=("kind", "cylinder"),
                                         doc="bottom disk Ω (rad/s)")
    shear_displacement: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                                           doc="forward slider displacement (cylinder: arc "
                                               "at R_s)")
    shear_strain: Number | None = _f("float", None, lo=0.0, hi=100.0, lo_open=True,
                                     doc="forward nominal strain (instead of "
                                         "shear_displacement)")
    reverse: StrictBool = _f("bool", False, doc="reverse the drive after the forward stage")
    reverse_displacement: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                                             doc="reverse displacement (default: the forward "
                                                 "one)")
    dt: Number | None = _f("float", None, lo=0.0, hi=1e-2, lo_open=True, unit="s",
                           doc="timestep (s); default automatic from the Rayleigh/Hertz times")


class Output(_Section):
    """``[output]``: dumps, restarts and thermo output."""

    dumps: DumpList = _f("list", ["surface"],
                         doc="per-frame dumps: grains near the surface and/or all grains; "
                         "\"contacts\" adds the pair forces (dump local, off by default)")
    profile_every: Length | None = _f("length", None, lo=0.0, lo_open=True, unit="m",
                                      doc="slider displacement between frames (default 0.5 d)")
    profile_every_strain: Number | None = _f("float", None, lo=0.0, hi=10.0, lo_open=True,
                                             doc="nominal strain between frames (instead)")
    surface_depth: Length = _f("length", "3 d", lo=0.0, lo_open=True, unit="m",
                               doc="surface dump: grains within this depth of the top")
    restart_every: StrictInt = _f("int", 20000, lo=100, hi=10**9, unit="steps",
                                  doc="steps between restart files")
    thermo_every: StrictInt = _f("int", 1000, lo=10, hi=10**7, unit="steps",
                                 doc="steps between thermo lines")


#: the section models by TOML section ("" for the top-level keys), in validation order
SECTION_MODELS: dict[str, type[_Section]] = {
    "": TopLevel, "geometry": Geometry, "grains": Grains, "material": Material,
    "protocol": Protocol, "output": Output,
}
SECTIONS = ("geometry", "grains", "material", "protocol", "output")
#: ``{section: {field: FieldInfo}}`` (the model fields, in order)
SCHEMA: dict[str, dict[str, FieldInfo]] = {s: dict(m.model_fields)
                                           for s, m in SECTION_MODELS.items()}


# ---- describing a field -----------------------------------------------------------------------
def _extra(f: FieldInfo) -> dict:
    return f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}


def _bounds(f: FieldInfo) -> tuple[float | None, float | None, bool]:
    lo = hi = None
    lo_open = False
    for m in f.metadata:
        if isinstance(m, at.Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, at.Ge):
            lo = m.ge
        elif isinstance(m, at.Le):
            hi = m.le
    return lo, hi, lo_open


def _choices(f: FieldInfo) -> tuple:
    if _extra(f)["kind"] == "list":
        return _DUMPS
    args = getattr(f.annotation, "__args__", ())
    lit = next((a for a in args if getattr(a, "__args__", None)), f.annotation)
    return tuple(getattr(lit, "__args__", ()))


def _fmt(x: float | None) -> str:
    return "inf" if x is None else f"{x:g}"


def expected(f: FieldInfo) -> str:
    """What a field accepts, in words: ``"a number in [0, 2]"``, ``"one of 'a', 'b'"``."""
    kind = _extra(f)["kind"]
    if kind == "choice":
        return "one of " + ", ".join(repr(c) for c in _choices(f))
    if kind == "bool":
        return "true or false"
    if kind == "str":
        return "a string"
    if kind == "list":
        return "a list with items among " + ", ".join(repr(c) for c in _choices(f))
    lo, hi, lo_open = _bounds(f)
    rng = ""
    if lo is not None or hi is not None:
        rng = f" in {'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}]"
    what = {"float": "a number", "int": "an integer",
            "length": 'a length (metres, or a string "<x> d|mm|cm|m")'}[kind]
    return what + rng + (" (metres)" if kind == "length" and rng else "")


# ---- validation -------------------------------------------------------------------------------
def _field_error(sec: str, key: str, value: Any, d: float) -> CaseError:
    """The message of an invalid value, as the field's kind and range describe it."""
    f = SCHEMA[sec][key]
    name = f"{sec}.{key}" if sec else key
    kind = _extra(f)["kind"]
    if kind == "length":
        parse_length(value, d, name)  # raises its own message for what is not a length
    if kind == "list":
        return CaseError(f"{name}: expected a non-empty {expected(f)}, got {_dump_list(value)!r}")
    return CaseError(f"{name}: expected {expected(f)}, got {value!r}")


def _applies(f: FieldInfo, selectors: dict) -> bool:
    only = _extra(f)["only"]
    return only is None or selectors.get(only[0]) == only[1]


def _validate_section(sec: str, src: dict, selectors: dict, d: float) -> dict:
    """One section: unknown keys, fields of another kind/shape, values; defaults filled."""
    schema = SCHEMA[sec]
    unknown = sorted(set(src) - set(schema))
    if unknown:
        raise CaseError(f"[{sec}]: unknown field(s) {', '.join(unknown)}; allowed: "
                        + ", ".join(schema))
    applying = {k for k, f in schema.items() if _applies(f, selectors)}
    data = {k: copy.deepcopy(v) for k, v in src.items() if k in applying}
    errors: dict[str, Any] = {}
    model = None
    try:
        model = SECTION_MODELS[sec].model_validate(data, context={"d": d})
    except ValidationError as exc:
        errors = {key: errs[0] for key, errs in errors_by_field(exc).items()}
    for key, f in schema.items():
        name = f"{sec}.{key}" if sec else key
        if key in src and key not in applying:
            sel = _extra(f)["only"][0]
            raise CaseError(f"{name}: only for {sel} = {_extra(f)['only'][1]!r} "
                            f"(this case has {sel} = {selectors.get(sel)!r})")
        if key in errors or (key in src and src[key] is None):
            raise _field_error(sec, key, src.get(key, f.default), d)
    values = model.model_dump()
    return {k: v for k, v in values.items() if k in applying}


def _check_structure(raw: Any) -> None:
    if not isinstance(raw, dict):
        raise CaseError(f"case: expected a mapping of sections, got {type(raw).__name__}")
    allowed_top = set(SCHEMA[""]) | set(SECTIONS)
    unknown = sorted(set(raw) - allowed_top)
    if unknown:
        raise CaseError(f"unknown top-level key(s) {', '.join(unknown)}; allowed: "
                        + ", ".join(sorted(allowed_top)))
    for sec in SECTIONS:
        if sec not in raw:
            raise CaseError(f"missing section [{sec}]; a case needs " + ", ".join(SECTIONS))
        if not isinstance(raw[sec], dict):
            raise CaseError(f"[{sec}]: expected a table of fields, got {raw[sec]!r}")


def _diameter(graw: dict) -> float:
    """``grains.diameter`` first: every ``"<x> d"`` length needs it."""
    f = SCHEMA["grains"]["diameter"]
    if "diameter" not in graw:
        raise CaseError("grains.diameter: required; expected " + expected(f))
    try:
        d = Grains.model_validate({"diameter": graw["diameter"]}).diameter
    except ValidationError:
        d = None
    if d is None:
        raise _field_error("grains", "diameter", graw["diameter"], 0.0)
    return d


def validate_case(raw: dict) -> dict:
    """Check a raw case mapping; return the canonical dict (lengths in metres, defaults filled).

    Parameters
    ----------
    raw : dict
        The TOML structure: top-level ``name``, ``description``, ``seed`` and the sections.

    Returns
    -------
    dict
        Top-level keys plus one dict per section; fields that do not apply to the case's
        ``geometry.kind`` / ``grains.shape`` are absent, optional ones without a value None.
        Cross-field checks (:mod:`dem_cases.case.checks`) are not applied here.

    Raises
    ------
    CaseError
        Naming the first invalid field, its value and what is allowed.
    """
    _check_structure(raw)
    d = _diameter(raw["grains"])
    if "kind" not in raw["geometry"]:
        raise CaseError("geometry.kind: required; expected "
                        + expected(SCHEMA["geometry"]["kind"]))
    selectors = {"kind": raw["geometry"].get("kind"),
                 "shape": raw["grains"].get("shape", SCHEMA["grains"]["shape"].default)}
    out: dict[str, Any] = {}
    top = {k: v for k, v in raw.items() if k in SCHEMA[""]}
    for sec in ("",) + SECTIONS:
        res = _validate_section(sec, top if sec == "" else raw[sec], selectors, d)
        if sec == "":
            out.update(res)
        else:
            out[sec] = res
    return out


# ---- reference documentation ------------------------------------------------------------------
def _type_name(f: FieldInfo) -> str:
    kind = _extra(f)["kind"]
    return {"float": "number", "int": "integer", "bool": "boolean", "str": "string",
            "choice": "choice", "length": "length", "list": "list"}[kind]


def _allowed(f: FieldInfo) -> str:
    kind = _extra(f)["kind"]
    if kind in ("choice", "list"):
        text = ", ".join(f"``{c}``" for c in _choices(f))
    elif kind in ("bool", "str"):
        text = ""
    else:
        lo, hi, lo_open = _bounds(f)
        text = "" if lo is None and hi is None else \
            f"{'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}]"
    only = _extra(f)["only"]
    if only:
        text += ("; " if text else "") + f"only for {only[0]} = ``{only[1]}``"
    return text


def _cell(text: str) -> str:
    return text.replace("_", r"\_").replace("*", r"\*").replace("|", r"\|") if text else ""


def reference_rst() -> str:
    """The case schema's reference tables as reStructuredText, generated from the models.

    Returns
    -------
    str
        A sequence of sections without a document title (one per TOML section, the top-level
        keys first), each a ``list-table`` with the columns field, type, default, allowed,
        unit and description.
    """
    out: list[str] = []
    for sec, model in SECTION_MODELS.items():
        title = "Top-level keys" if sec == "" else f"[{sec}]"
        out += [title, "-" * len(title), "", (model.__doc__ or "").strip(), "",
                ".. list-table::", "   :header-rows: 1", "   :widths: 16 9 9 20 7 39", "",
                "   * - field", "     - type", "     - default", "     - allowed",
                "     - unit", "     - description"]
        for key, f in model.model_fields.items():
            default = "none" if f.default is None else f"``{f.default!r}``"
            cells = [f"``{key}``", _type_name(f), default, _allowed(f),
                     _cell(_extra(f)["unit"]), _cell(f.description or "")]
            out.append(f"   * - {cells[0]}")
            out += [f"     - {c}" if c else "     -" for c in cells[1:]]
        out.append("")
    return "\n".join(out)
