"""Observables of split-bottom shear from particle data: displacement profiles and the strain,
packing fraction, rod order, and relaxation fits.

Every observable follows one pattern: configure it in the constructor, call
``compute(...)`` with plain numpy arrays (or ``compute_frame(s)`` with reader frames), which
returns ``self``, then read result properties (``profile`` DataFrames with units in the column
names, ``fit``, ``S``, ...); reading a result before ``compute`` raises
:class:`NotComputedError`.  Fits are frozen dataclasses that carry ``ok`` and ``reason``.
"""

from analysis.observables._base import NotComputedError
from analysis.observables.bodies import body_volume, chain_volume, group_bodies, sphere_weights
from analysis.observables.orientation import (
    Nematic,
    axes_from_inertia,
    axes_from_local_frame,
    axes_from_spheres,
    cylinder_tangent,
)
from analysis.observables.packing import (
    PackingProfile,
    RadialPackingProfile,
    cap_volume_below,
    slab_overlap,
    sphere_cylinder_volume,
)
from analysis.observables.profiles import (
    CylinderProfile,
    StraightProfile,
    binned_mean,
    cumulative_strain,
    fit_zone,
    match_displacements,
    select_layer,
    surface_height,
)
from analysis.observables.relax import RelaxFit, fit_relaxation, relaxation
from analysis.observables.series import RUN_JSON_KEYS, CellParams, ShearSeries, flatten_run_json

__all__ = [
    "RUN_JSON_KEYS",
    "CellParams",
    "CylinderProfile",
    "Nematic",
    "NotComputedError",
    "PackingProfile",
    "RadialPackingProfile",
    "RelaxFit",
    "ShearSeries",
    "StraightProfile",
    "axes_from_inertia",
    "axes_from_local_frame",
    "axes_from_spheres",
    "binned_mean",
    "body_volume",
    "cap_volume_below",
    "chain_volume",
    "cumulative_strain",
    "cylinder_tangent",
    "fit_relaxation",
    "fit_zone",
    "flatten_run_json",
    "group_bodies",
    "match_displacements",
    "relaxation",
    "select_layer",
    "slab_overlap",
    "sphere_cylinder_volume",
    "sphere_weights",
    "surface_height",
]
