"""The :class:`Case`: a validated split-bottom case with its derived quantities and hashes."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import tomli_w

from splitbase.files import read_toml

from .. import grains
from ..presets import preset_path
from . import hashing
from .checks import cross_check
from .physics import CasePhysics
from .schema import SCHEMA, SECTIONS, CaseError, validate_case

__all__ = ["Case", "MAX_FRAMES", "MAX_RUN_STEPS"]

#: Most steps of one ``run N`` command in LIGGGHTS: N is checked against MAXSMALLINT
#: (``ERROR: Invalid run command N value (./src/run.cpp:150)`` for ``run 2147483648``; the
#: shear stage is ``run N upto``, limited the same way from the settled step).
MAX_RUN_STEPS = 2**31 - 1
#: Most frames of one stage (every frame is one dump file per dump kind); a stated limit,
#: 40 times the default (shear_displacement / profile_every = 500 d / 0.5 d).
MAX_FRAMES = 20_000


class Case(CasePhysics):
    """A validated split-bottom case.

    Build with :meth:`from_toml`, :meth:`from_dict` or :meth:`from_preset`; the parameters are
    read-only (``case.geometry["width"]`` etc., SI units).  Derived quantities (timestep,
    grain count, stage lengths, inertial number) are properties.
    """

    def __init__(self, params: dict):
        self._p = validate_case(params)
        cross_check(self._p)
        # derived checks that need the timestep must run now, before any work
        _ = self.timestep
        self._check_stage_limits()
        self._check_bottom_holes()
        if self.n_grains < 10:
            raise CaseError(
                f"geometry.fill_height: the cell holds only {self.n_grains} grains; "
                "expected a cell with at least 10 grains"
            )

    def _given(self, section: str, *names: str) -> str:
        """The field of ``names`` the case gives (``section.name``): its error names it."""
        sec = self._p[section]
        return f"{section}." + next((n for n in names if sec.get(n) is not None), names[0])

    def _check_stage_limits(self) -> None:
        """Refuse what LIGGGHTS would refuse after settling, and frames below one step or in
        their tens of thousands: before any run, naming the field."""
        step_d = self.drive_speed * self.timestep / self.d  # slider displacement of a step, d
        o = self._p["output"]
        every_d = (o["profile_every"] if o["profile_every"] is not None else
                   self.strain_to_displacement(o["profile_every_strain"])) / self.d
        every = self._given("output", "profile_every", "profile_every_strain")
        if every_d < 0.5 * step_d:
            raise CaseError(
                f"{every}: {every_d:.3g} d is below one timestep's slider displacement "
                f"{step_d:.3g} d (protocol.speed × dt); expected profile_every >= {step_d:.3g} d")
        stages = [("shear", self.shear_displacement, self.shear_steps,
                   self._given("protocol", "shear_displacement", "shear_strain"))]
        if self._p["protocol"]["reverse"]:
            stages.append(("reverse", self.reverse_displacement, self.reverse_steps,
                           self._given("protocol", "reverse_displacement", "shear_displacement",
                                       "shear_strain")))
        for stage, disp, steps, name in stages:
            if steps > MAX_RUN_STEPS:
                raise CaseError(
                    f"{name}: the {stage} stage of {disp / self.d:.4g} d is {steps:.4g} steps "
                    f"(dt {self.timestep:.3g} s at {self.drive_speed:.3g} m/s); LIGGGHTS runs "
                    f"at most {MAX_RUN_STEPS} steps in one stage (run N is a 32-bit integer); "
                    f"expected at most {MAX_RUN_STEPS * step_d:.4g} d")
            frames = steps // self.dump_every
            if frames > MAX_FRAMES:
                raise CaseError(
                    f"{every}: {every_d:.3g} d gives {frames} frames in the {stage} stage "
                    f"({name} {disp / self.d:.4g} d), above the limit of {MAX_FRAMES} (one file "
                    f"per frame and dump kind); expected profile_every >= "
                    f"{disp / self.d / MAX_FRAMES:.3g} d")

    def _check_bottom_holes(self) -> None:
        """Refuse a rough bottom whose holes let the smallest grain spheres reach the floor."""
        g = self._p["geometry"]
        r_b = 0.5 * g["base_diameter"]
        hole = grains.largest_hole(self.rough_base(), self.kind, length=g.get("length", 0.0),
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
        return grains.rough_base(self.kind, g["base_diameter"], g["base_spacing"],
                                  g["base_jitter"], seed=self.seed, length=g.get("length", 0.0),
                                  width=g.get("width", 0.0),
                                  outer_radius=g.get("outer_radius", 0.0))

    # ---- construction ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict) -> Case:
        """A case from a mapping with the TOML structure (see :mod:`dem_cases.case.schema`)."""
        return cls(copy.deepcopy(d))

    @classmethod
    def from_toml(cls, path: str | Path) -> Case:
        """A case from a TOML file; a :class:`CaseError` names the file."""
        path = Path(path)
        raw = read_toml(path, CaseError)
        meta = raw.pop("preset", {})  # preset metadata (expected_runtime_s), not a parameter
        if not isinstance(meta, dict) or set(meta) - {"expected_runtime_s"}:
            raise CaseError(f"{path}: [preset] may only hold expected_runtime_s, got {meta!r}")
        try:
            return cls(raw)
        except CaseError as exc:
            raise CaseError(f"{path}: {exc}") from None

    @classmethod
    def from_preset(cls, name: str) -> Case:
        """A shipped preset by name (see :func:`dem_cases.case.list_presets`)."""
        return cls.from_toml(preset_path(name))

    def to_dict(self) -> dict:
        """The canonical parameters (defaults filled, lengths in metres); None fields omitted."""
        out: dict[str, Any] = {}
        for k in SCHEMA[""]:
            out[k] = self._p[k]
        for sec in SECTIONS:
            out[sec] = {k: v for k, v in self._p[sec].items() if v is not None}
        return copy.deepcopy(out)

    def to_toml(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as TOML; ``Case.from_toml`` reads it back to an equal case."""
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
    def realizations(self) -> int:
        """Number of independent realizations asked for (see :mod:`dem_cases.ensemble`)."""
        return self._p["realizations"]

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
    def hash(self) -> str:
        """12 hex digits of the canonical parameters (name, description and realizations
        excluded: one run simulates the same thing whatever the ensemble's size)."""
        return hashing.case_hash(self.to_dict(), self.timestep)

    def packing_hash(self) -> str:
        """12 hex digits of what determines the settled packing (see
        :func:`dem_cases.case.hashing.packing_hash`)."""
        return hashing.packing_hash(self._p, self.timestep)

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
            out["rod_surface_ripple_d"] = grains.rod_ripple(spacing)
        return out


class _Section(dict):
    """A read-only view of a section with attribute access (``case.output.restart_every``)."""

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError as exc:
            raise AttributeError(key) from exc
