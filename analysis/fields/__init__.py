"""Coarse-grained continuum fields (packing fraction, velocity, strain rate) of DEM runs.

>>> from analysis.fields import FieldOptions, compute_fields            # doctest: +SKIP
>>> f = compute_fields(analysis.read(dumps), cell, FieldOptions(width=1.0))  # doctest: +SKIP
>>> f.packing, f.velocity, f.shear_rate                                  # doctest: +SKIP
>>> s = field_series(run_dir, FieldOptions(), windows="pairs")           # doctest: +SKIP
>>> s.zone                     # zone-centre φ, shear rate, μ per γ window  # doctest: +SKIP

See :doc:`/analysis/fields` for the definitions.
"""

from analysis.fields.compute import FieldOptions, Fields, compute_fields, fields_from_samples
from analysis.fields.kernels import Grid, Kernel, deposit
from analysis.fields.run import (
    RunFields,
    check_run_fields,
    contact_dumps,
    field_maps,
    run_fields,
    write_fields,
)
from analysis.fields.stress import Stress, contact_stress, contacts_of_frame
from analysis.fields.windows import FieldSeries, field_series, gamma_windows
from analysis.fields.zone import BulkZone, bed_height, bulk_zone, zone_width_profile

__all__ = ["BulkZone", "FieldOptions", "FieldSeries", "Fields", "Grid", "Kernel", "RunFields",
           "Stress", "bed_height", "bulk_zone", "check_run_fields", "compute_fields",
           "contact_dumps", "contact_stress", "contacts_of_frame", "deposit", "field_maps",
           "field_series", "fields_from_samples", "gamma_windows", "run_fields", "write_fields",
           "zone_width_profile"]
