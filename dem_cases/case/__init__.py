"""A split-bottom DEM case: schema, validation, units, timestep, derived quantities, hashes.

A case has five TOML sections (``geometry``, ``grains``, ``material``, ``protocol``,
``output``) plus top-level ``name``, ``description``, ``seed`` and ``realizations`` (see
:mod:`dem_cases.ensemble`).  Every field is validated before anything runs; an invalid or
unknown field raises :class:`CaseError` naming the field and what is allowed.  The fields
are the pydantic models of :mod:`dem_cases.case.schema`
(:func:`~dem_cases.case.schema.reference_rst` writes their reference tables).

Units
-----
SI throughout.  A *length* field accepts a number (metres) or a string ``"<x> <unit>"`` with
unit ``d`` (grain diameters, ``grains.diameter``), ``mm``, ``cm`` or ``m``: ``width = "40 d"``.
Lengths are resolved to metres on load; :meth:`Case.to_dict` gives the resolved values, so
``"40 d"`` and ``0.08`` (with d = 2 mm) are the same case with the same hash.

The subpackage's modules:

``schema``
    The section models, :func:`~dem_cases.case.schema.validate_case`, :class:`CaseError`.
``checks``
    Cross-field checks.
``physics``
    Timestep, Rayleigh/Hertz times, inertial number, stage lengths.
``hashing``
    The case hash and the packing hash.
``core``
    :class:`Case`.
``presets``
    :func:`~dem_cases.case.presets.list_presets`: the shipped presets as cases.
"""

from .core import Case
from .hashing import MODEL_VERSION
from .physics import (
    DT_HERTZ_FRACTION,
    DT_MAX_HERTZ,
    DT_MAX_RAYLEIGH,
    DT_RAYLEIGH_FRACTION,
    GRAVITY,
)
from .presets import PresetInfo, list_presets
from .schema import SCHEMA, CaseError, parse_length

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
    "PresetInfo",
    "list_presets",
    "parse_length",
]
