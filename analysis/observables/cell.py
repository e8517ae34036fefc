"""What the analysis must know about a run that a dump does not carry: :class:`CellParams`."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from analysis.io.rundir import flatten_run_json
from splitbase.validation import ConfigModel, invalid

__all__ = ["CellParams", "check_diameter"]

#: the grain diameter given and the dump's radii may differ by this factor at most
DIAMETER_FACTOR = 5.0


def check_diameter(d: float, frame) -> None:
    """Refuse a grain diameter ``d`` [m] that the dump's radii contradict by more than
    :data:`DIAMETER_FACTOR` (``--d 2`` meant as mm): a ValueError naming both values, the
    file and the likely unit mix-up.  Frames without a ``radius`` column pass."""
    if "radius" not in frame or frame.n == 0:
        return
    r = np.asarray(frame["radius"], dtype=float)
    r = r[np.isfinite(r) & (r > 0)]
    if r.size == 0:
        return
    d_dump = 2.0 * float(np.median(r))
    ratio = d / d_dump
    if not 1 / DIAMETER_FACTOR <= ratio <= DIAMETER_FACTOR:
        hint = (" — metres given as millimetres?" if 300 < ratio < 3000 else
                " — millimetres given as metres?" if 1 / 3000 < ratio < 1 / 300 else "")
        raise ValueError(
            f"d = {d:g} m, but the grains of {frame.source or 'the dump'} (timestep "
            f"{frame.timestep}) have diameter {d_dump:g} m (2 × median radius), a factor "
            f"{ratio:.3g}{hint}; give --d in metres (e.g. --d {d_dump:g})")

_POSITIVE = {"allowed": "must be a finite number > 0"}


def _allowed(text: str) -> dict:
    return {"allowed": text}


class CellParams(ConfigModel):
    """What the analysis must know about a run that a dump does not carry.

    A validated model: ``geometry``, ``d`` and ``timestep`` may be given positionally, the
    rest by keyword; an invalid value raises :class:`ValueError` naming the field, e.g.
    ``stationary_fraction must lie in (0, 1], got 2``.

    Attributes
    ----------
    geometry : {"straight", "cylinder"}
        The cell.
    d : float
        Grain diameter [m].
    timestep : float
        DEM timestep [s].
    speed : float, optional
        Straight cell: relative slider speed [m/s] (the case file's ``protocol.speed``, and
        run.json's ``speed``; the older name ``slider_speed`` of a run.json is still read).
    angular_velocity : float, optional
        Cylindrical cell: disk angular velocity [rad/s] (the case file's
        ``protocol.angular_velocity``, and run.json's; the older name ``omega`` of a run.json
        is still read).
    fixed_speed : float
        Straight cell: x-speed of the fixed side [m/s].
    axis : (float, float), optional
        Cylindrical cell axis [m]; the box centre when None.
    z_bottom : float, optional
        Cell bottom [m]; the lowest grain bottom of the first frame when None.
    bin_width : float
        Profile bin width [d].
    surface_depth : float
        Surface-layer depth [d].
    slices : list of (float, float)
        Horizontal slices (z_lo, z_hi) above the bottom [d].
    zone_halfwidth : float
        Half width of the zone-centre region for density and rod order [d] (paper: 2).
    density_z : (float, float), optional
        Height window above the bottom for density and rod order [d]; default from 2 d above
        the bottom to 2 d below the median surface height of the first frame.
    stationary_fraction : float
        Fraction of the last pairs averaged for the stationary zone, in (0, 1].
    stationary_zone : (float, float), optional
        (y0_s, w_s) [m] given explicitly instead of fitted.
    every : int
        Use every k-th frame.
    profile : {"increment", "cumulative"}
        The transient observable: ``increment`` (default, the paper's: the profile of the
        displacement between consecutive frames over the drive's displacement between them)
        or ``cumulative`` (the displacement since the first analysed frame over the drive's
        displacement since then).
    shear_start : int, optional
        Timestep at which the drive started (γ = 0); frames before it are not analysed, and
        when the first frame comes later the strain before it is added
        (:func:`~analysis.observables.transient.pre_shear_strain`).  From run.json
        (``shear_start_step``) for dem_cases runs; None: γ = 0 at the first frame.
    types : list of int, optional
        LIGGGHTS atom types of the flowing grains; the others (the rough base, type 2 in the
        dem_cases cells) are removed from every frame before any profile, layer or density.
        Default ``[1]``; None keeps every grain; ignored for dumps without a ``type`` column.
    bin_correction : bool
        Correct each fitted width for the bin width, ``w = sqrt(w_fit² − b²/12)``.
    complete_dump : bool
        Whether every frame holds every flowing grain (default).  False for a surface dump
        (run.json's dumps kind ``surface``/``shear_surface``, set by
        :func:`~analysis.io.rundir.flatten_run_json`), which holds only the grains near the
        top: the packing fraction is then not computed (NaN in ``density.csv``,
        ``density_profiles.csv``, ``density_height.csv``), since the missing grains below
        would make it far too small; φ needs the grains dump (``output.dumps`` with
        ``"bulk"``).
    gamma_accumulation : {"net", "path"}
        How the pairs' strains add up (:func:`~analysis.observables.profiles.cumulative_strain`):
        ``net`` (default), the zone strain of the displacement since the start; ``path``, the
        sum of each pair's ``|zone strain|`` (never decreasing; the reversed branch's,
        :func:`~analysis.io.rundir.branch_inputs`).
    """

    positional: ClassVar[int] = 3

    geometry: Literal["straight", "cylinder"] = Field(
        json_schema_extra=_allowed("must be 'straight' or 'cylinder'"))
    d: float = Field(gt=0, allow_inf_nan=False, json_schema_extra=_POSITIVE)
    timestep: float = Field(gt=0, allow_inf_nan=False, json_schema_extra=_POSITIVE)
    speed: float | None = Field(None, json_schema_extra=_allowed(
        "[m/s] must be a number != 0 (given for the straight cell)"))
    angular_velocity: float | None = Field(None, json_schema_extra=_allowed(
        "[rad/s] must be a number != 0 (given for the cylindrical cell)"))
    fixed_speed: float = Field(0.0, json_schema_extra=_allowed("[m/s] must be a number"))
    axis: tuple[float, float] | None = Field(None, json_schema_extra=_allowed(
        "must be (x, y) [m]"))
    z_bottom: float | None = Field(None, json_schema_extra=_allowed("[m] must be a number"))
    bin_width: float = Field(1.0, gt=0, allow_inf_nan=False, json_schema_extra=_POSITIVE)
    surface_depth: float = Field(1.5, gt=0, allow_inf_nan=False, json_schema_extra=_POSITIVE)
    slices: list[tuple[float, float]] = Field(default_factory=list, json_schema_extra=_allowed(
        "must be a list of (z_lo, z_hi) with z_lo < z_hi"))
    zone_halfwidth: float = Field(2.0, gt=0, allow_inf_nan=False, json_schema_extra=_POSITIVE)
    density_z: tuple[float, float] | None = Field(None, json_schema_extra=_allowed(
        "must be (z_lo, z_hi) with z_lo < z_hi"))
    stationary_fraction: float = Field(1.0 / 3.0, gt=0, le=1,
                                       json_schema_extra=_allowed("must lie in (0, 1]"))
    stationary_zone: tuple[float, float] | None = Field(None, json_schema_extra=_allowed(
        "must be (y0, w) with w > 0"))
    every: int = Field(1, ge=1, json_schema_extra=_allowed("must be an integer >= 1"))
    profile: Literal["increment", "cumulative"] = Field(
        "increment", json_schema_extra=_allowed("must be 'increment' or 'cumulative'"))
    shear_start: int | None = Field(None, ge=0, json_schema_extra=_allowed(
        "must be a timestep >= 0"))
    types: list[int] | None = Field(default_factory=lambda: [1], json_schema_extra=_allowed(
        "must be a non-empty list of atom types"))
    bin_correction: bool = Field(True, json_schema_extra=_allowed("must be true or false"))
    complete_dump: bool = Field(True, json_schema_extra=_allowed("must be true or false"))
    gamma_accumulation: Literal["net", "path"] = Field(
        "net", json_schema_extra=_allowed("must be 'net' or 'path'"))

    @classmethod
    def invalid_message(cls, name: str, value) -> str:
        """``<field> <allowed>, got <value>``."""
        return f"{name} {cls.allowed(name)}, got {value!r}"

    @field_validator("slices", mode="wrap")
    @classmethod
    def _slices(cls, v, handler) -> list:
        out = handler(v)
        for raw, (lo, hi) in zip(v, out, strict=True):
            if not lo < hi:
                raise ValueError(f"slices must be (z_lo, z_hi) with z_lo < z_hi, got "
                                 f"{tuple(raw)}")
        return out

    @field_validator("types")
    @classmethod
    def _types(cls, v):
        if v is not None and not v:
            raise invalid()
        return v

    @field_validator("density_z")
    @classmethod
    def _density_z(cls, v):
        if v is not None and not v[0] < v[1]:
            raise invalid()
        return v

    @field_validator("stationary_zone")
    @classmethod
    def _stationary_zone(cls, v):
        if v is not None and not v[1] > 0:
            raise invalid()
        return v

    @model_validator(mode="after")
    def _drive(self) -> CellParams:
        if self.geometry == "straight":
            if self.speed is None or not self.speed != 0:
                raise ValueError("speed [m/s] must be given and != 0 for the straight cell "
                                 "(--speed, or run.json 'speed')")
        elif self.angular_velocity is None or not self.angular_velocity != 0:
            raise ValueError("angular_velocity [rad/s] must be given and != 0 for the "
                             "cylindrical cell (--angular-velocity, or run.json "
                             "'angular_velocity')")
        return self

    @classmethod
    def from_mapping(cls, data: dict, **overrides) -> CellParams:
        """Build from a ``run.json`` mapping, explicit values in ``overrides`` first.

        Parameters
        ----------
        data : dict
            A run.json mapping (keys :data:`RUN_JSON_KEYS` or the dem_cases layout, see
            :func:`~analysis.io.rundir.flatten_run_json`; unknown keys are ignored).
        **overrides
            Field values that win over ``data`` (None = not given).

        Returns
        -------
        CellParams
        """
        names = set(cls.model_fields)
        flat = flatten_run_json(data)
        merged = {k: v for k, v in data.items() if k in names and not isinstance(v, dict)}
        merged.update({k: v for k, v in flat.items() if k in names})
        merged.update({k: v for k, v in overrides.items() if v is not None})
        missing = [k for k in ("geometry", "d", "timestep") if k not in merged]
        if missing:
            raise ValueError(f"missing run parameters {missing}: give them as options or in "
                             f"run.json")
        return cls(**merged)

    def as_dict(self) -> dict:
        """Plain dict (JSON-serialisable).

        Returns
        -------
        dict
            The fields.
        """
        d = self.model_dump()
        # a field added later enters only when set, so the analyses made before stay current
        if d["gamma_accumulation"] == "net":
            del d["gamma_accumulation"]
        return d
