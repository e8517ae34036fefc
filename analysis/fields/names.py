"""The names and units of the coarse-grained fields in every file: one convention.

A field has one name in ``fields.npz`` (its key), ``fields.csv`` (its column, ``name [unit]``
as every CSV of the suite), ``fields.vtr`` (its point-data array, the unit in the file's
``units`` field data) and the γ-resolved ``fields_series.*``:

============================  =======  ==========================================================
name                          unit     what it is
============================  =======  ==========================================================
``y`` / ``r``, ``z``          m        grid point: across the cell (straight, y) or the radius
                                       (cylinder, r), and the height
``packing``                   1        packing fraction φ (solid volume per volume)
``velocity_x``                m/s      straight cell: coarse-grained flow velocity v_x
``angular_velocity``          rad/s    cylinder: coarse-grained angular velocity ω about the axis
``rate_y`` / ``rate_r``       1/s      ``|∂v_x/∂y|`` (straight) or ``|r ∂ω/∂r|`` (cylinder)
``rate_z``                    1/s      ``|∂v_x/∂z|`` (straight) or ``|r ∂ω/∂z|`` (cylinder)
``shear_rate``                1/s      ``sqrt(rate_y² + rate_z²)`` (``rate_r`` in the cylinder)
``bulk``                      1        1 (true) farther than a kernel radius from the side walls
                                       and the base where φ ≥ 0.3, else 0
``pressure``                  Pa       contact stress ``p = tr σ / 3``
``shear_stress``              Pa       τ on the flow direction (x or θ) of σ's symmetric part
``mu``                        1        ``μ = τ / p`` (NaN where p ≤ 0)
``sigma``                     Pa       the contact stress tensor σ (NPZ (3, 3, ...); .vtr 9
                                       components, row-major ``σ_xx, σ_xy, …``; cylinder r, θ, z)
============================  =======  ==========================================================

``velocity`` is the grains' 3-vector in every file (``frames/*.vtp``), never a field.  Until
2026-12-25 the NPZ and CSV files named the flow velocity ``velocity``, the first rate
``rate_a``, the NPZ grid axis ``a``, the CSV stress columns ``p [Pa]`` and ``tau [Pa]``, and
the CSV columns of the fields carried no unit; :func:`read_fields_file` reads those files as
well, under the names above.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.io.tables import read_table

__all__ = ["COORDINATE_UNIT", "FIELDS", "STRESS_FIELDS", "csv_column", "field_name",
           "read_fields_file", "units_of"]

#: every field a fields file can hold: name -> (unit, what it is)
FIELDS: dict[str, tuple[str, str]] = {
    "packing": ("1", "packing fraction φ"),
    "velocity_x": ("m/s", "straight cell: flow velocity v_x"),
    "angular_velocity": ("rad/s", "cylinder: angular velocity ω about the axis"),
    "rate_y": ("1/s", "straight cell: |∂v_x/∂y|"),
    "rate_r": ("1/s", "cylinder: |r ∂ω/∂r|"),
    "rate_z": ("1/s", "|∂v_x/∂z| (straight) or |r ∂ω/∂z| (cylinder)"),
    "shear_rate": ("1/s", "sqrt(rate_y² + rate_z²) (rate_r in the cylinder)"),
    "bulk": ("1", "1 in the bulk (a kernel radius from the walls and the base, φ ≥ 0.3)"),
    "pressure": ("Pa", "contact stress p = tr σ / 3"),
    "shear_stress": ("Pa", "τ on the flow direction of σ's symmetric part"),
    "mu": ("1", "μ = τ / p"),
    "sigma": ("Pa", "contact stress tensor σ"),
}

#: the scalar stress fields (:class:`analysis.fields.Stress` properties), beside ``sigma``
STRESS_FIELDS = ("pressure", "shear_stress", "mu")

#: unit of the grid coordinates ``y``, ``r`` and ``z``
COORDINATE_UNIT = "m"

#: the files' names before 2026-12-25, per geometry (NPZ keys and CSV columns)
_OLD = {"straight": {"velocity": "velocity_x", "rate_a": "rate_y", "a": "y"},
        "cylinder": {"velocity": "angular_velocity", "rate_a": "rate_r", "a": "r"}}
_OLD_CSV = {"p [Pa]": "pressure", "tau [Pa]": "shear_stress"}

#: the columns of ``fields_series.csv`` before the fields' (window and its γ)
_SERIES_HEAD = ("window", "gamma_lo [1]", "gamma_hi [1]", "gamma [1]")


def field_name(name: str, geometry: str) -> str:
    """The file name of a :attr:`Fields.NAMES <analysis.fields.Fields>` attribute: the scalar
    ``velocity`` is ``velocity_x`` [m/s] (straight) or ``angular_velocity`` [rad/s]
    (cylinder), ``rate_a`` is ``rate_y`` or ``rate_r``; the rest keep their names."""
    if geometry not in _OLD:
        raise ValueError(f"geometry {geometry!r}: expected 'straight' or 'cylinder'")
    return _OLD[geometry].get(name, name)


def csv_column(name: str) -> str:
    """The CSV column of a field or coordinate: ``name [unit]``."""
    unit = COORDINATE_UNIT if name in ("y", "r", "z") else FIELDS[name][0]
    return f"{name} [{unit}]"


def units_of(names) -> dict[str, str]:
    """``{name: unit}`` of the fields and coordinates among ``names`` (``fields.json``'s
    ``units``); other names (``gamma``, ``n_samples``) are left out."""
    return {n: COORDINATE_UNIT if n in ("y", "r", "z") else FIELDS[n][0]
            for n in names if n in FIELDS or n in ("y", "r", "z")}


def _geometry_of_csv(path: Path, columns) -> str:
    if "y [m]" in columns:
        return "straight"
    if "r [m]" in columns:
        return "cylinder"
    raise ValueError(f"{path}: no column 'y [m]' or 'r [m]' (the grid coordinate): not a "
                     f"fields CSV of splitbottom; columns: {list(columns)}")


def _read_csv(path: Path) -> pd.DataFrame:
    df = read_table(path)
    geometry = _geometry_of_csv(path, df.columns)
    known = {csv_column(n) for n in (*FIELDS, "z", "y" if geometry == "straight" else "r")}
    rename = {}
    for col in df.columns:
        if col in known or col in _SERIES_HEAD:
            continue
        new = _OLD_CSV.get(col) or _OLD[geometry].get(col, col)
        if new not in FIELDS:
            raise ValueError(f"{path}: column {col!r} is no field of splitbottom's fields "
                             f"files (expected the columns 'name [unit]' of "
                             f"{', '.join(FIELDS)})")
        rename[col] = csv_column(new)
    return df.rename(columns=rename)


def _npz_geometry(path: Path, keys) -> str:
    """The geometry of a fields NPZ: its grid axis (``y`` / ``r``), else (an older file, axis
    ``a``) the ``fields.json`` beside it."""
    if "y" in keys:
        return "straight"
    if "r" in keys:
        return "cylinder"
    info = path.with_name("fields.json")
    try:
        geometry = json.loads(info.read_text())["geometry"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: field 'a' (the grid axis of a file written before "
                         f"2026-12-25) is y or r by the geometry in {info}, which could not "
                         f"be read ({exc}); expected the axis 'y' or 'r'") from None
    if geometry not in _OLD:
        raise ValueError(f"{info}: field 'geometry' is {geometry!r}: expected 'straight' or "
                         f"'cylinder'")
    return geometry


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    geometry = _npz_geometry(path, arrays)
    old = _OLD[geometry]
    return {old.get(k, k): v for k, v in arrays.items()}


def read_fields_file(path: str | os.PathLike):
    """Read a fields file (``fields.npz``/``.csv``, ``fields_series.npz``/``.csv``) under the
    current names (the module's table), also one written before 2026-12-25.

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    dict of numpy.ndarray (NPZ) or pandas.DataFrame (CSV)

    Raises
    ------
    ValueError
        A file that is no fields file, naming the file and the field (column or key).
    """
    path = Path(path)
    if path.suffix == ".npz":
        return _read_npz(path)
    if path.suffix == ".csv":
        return _read_csv(path)
    raise ValueError(f"{path}: expected a fields file (.npz or .csv)")
