"""Coarse-grained continuum fields (packing fraction, velocity, strain rate) of DEM runs.

>>> from analysis.fields import FieldOptions, compute_fields            # doctest: +SKIP
>>> f = compute_fields(analysis.read(dumps), cell, FieldOptions(width=1.0))  # doctest: +SKIP
>>> f.packing, f.velocity, f.shear_rate                                  # doctest: +SKIP

See :doc:`/analysis/fields` for the definitions.
"""

from analysis.fields.compute import FieldOptions, Fields, compute_fields, fields_from_samples
from analysis.fields.kernels import Grid, Kernel, deposit
from analysis.fields.stress import Stress, contact_stress, contacts_of_frame
from analysis.fields.zone import zone_width_profile

__all__ = ["FieldOptions", "Fields", "Grid", "Kernel", "Stress", "compute_fields", "contact_stress",
           "contacts_of_frame", "deposit",
           "fields_from_samples", "zone_width_profile"]
