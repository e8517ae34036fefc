"""Derived quantities of a case: grain counts, drive, timestep, stage lengths.

Timestep
--------
With ``t_R = π r sqrt(ρ/G) / (0.1631 ν + 0.8766)`` (Rayleigh time of the smallest sphere,
``G = E / 2(1+ν)``) and the Hertz contact time
``t_H = 2.87 (m*² / (r* E*² v))^(1/5)`` for two smallest spheres meeting at ``v`` =
:attr:`Case.characteristic_velocity` (``m* = m/2, r* = r/2, E* = E / 2(1-ν²)``):

* automatic ``dt = min(DT_RAYLEIGH_FRACTION t_R, DT_HERTZ_FRACTION t_H)`` (0.10, 0.04);
* stable limit ``dt_max = min(DT_MAX_RAYLEIGH t_R, DT_MAX_HERTZ t_H)`` (0.25, 0.12), half the
  first measured failure; a user ``protocol.dt`` above it is refused with the limit in the
  message.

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

:class:`CasePhysics` holds these as properties of :class:`~dem_cases.case.Case` (which
inherits them); the formulas themselves are plain functions.
"""

from __future__ import annotations

import math
from functools import cached_property

from .. import grains
from .schema import CaseError

__all__ = [
    "DT_HERTZ_FRACTION",
    "DT_MAX_HERTZ",
    "DT_MAX_RAYLEIGH",
    "DT_RAYLEIGH_FRACTION",
    "ERF1",
    "GRAVITY",
    "CasePhysics",
    "hertz_time",
    "rayleigh_time",
    "zone_width_estimate",
]

GRAVITY = 9.81
#: the automatic timestep's fractions of the Rayleigh and the Hertz time.  1.5x these (the
#: accuracy study's cheaper point, docs/dem/accuracy.rst) was measured for issue 26: 1.6x less
#: LIGGGHTS CPU per d of shear, w_s unchanged (+0.5 %), but the drive force of
#: calib_glass_beads_straight +8.4 % (4 realizations against 4, Welch p = 0.019;
#: docs/benchmarks.rst, "LIGGGHTS inputs and the timestep margin"), so it is not the default
DT_RAYLEIGH_FRACTION = 0.10
DT_HERTZ_FRACTION = 0.04
#: the refusal threshold: half the smallest timestep at which a run was measured to go wrong.
#: ``splitbottom bench dem --sections 5 --factors 1,2,3.333,4,4.667,5.333,6.667`` (shear
#: segments from one sheared state; docs/benchmarks.rst, "LIGGGHTS inputs and the timestep
#: margin"; failure: grains lost, kinetic energy > 10x, largest overlap > 1.5x, or the mean
#: drive force > 25 % off the automatic dt's): tiny_spheres_straight went wrong first at 4x the
#: automatic dt (0.24 t_H = 0.51 t_R: drive force 61 % off) and blew up at 4.67x (grains
#: lost); calib_glass_beads_straight was clean up to 5.33x and blew up at 6.67x.  Every
#: criterion was clean at 2x on both, and ``bench dem --sections 6 --factors 2,3.333``
#: (``regress check --statistical`` of 4 fresh realizations against tests/data/baselines)
#: moved no observable of tiny_spheres_straight at 2x or 3.33x.  (The factors are of the
#: automatic dt of the study, min(0.15 t_R, 0.06 t_H).)  Half of 0.24 t_H and 0.51 t_R, rounded
#: down: accepted up to 0.12 t_H, 3x the automatic timestep (was 0.30 t_R, 0.10 t_H, a guess)
DT_MAX_RAYLEIGH = 0.25
DT_MAX_HERTZ = 0.12
#: inertial number above which a case gets a warning (outside the quasi-static regime the
#: widths depend on the drive speed).  Measured by ``splitbottom bench accuracy`` (speed axis,
#: calib_glass_beads_straight, docs/dem/accuracy.rst): I = 0.0047, 0.0093 and 0.019 give the
#: same w_s and w(γ) within the seed noise, I = 0.047 a w_s 16 % wider and a w(γ) 2.5× the
#: noise away, I = 0.093 a w_s 2.4× wider; the bound is the geometric mean of 0.019 and 0.047
QUASI_STATIC_MAX_I = 0.03
#: smallest accepted protocol.dt as a fraction of the automatic timestep
DT_MIN_FRACTION = 1e-3
#: erf(1/sqrt(2)): fraction of an erf profile's rise inside [y0 - w, y0 + w]
ERF1 = math.erf(1.0 / math.sqrt(2.0))


def rayleigh_time(r: float, youngs_modulus: float, poisson_ratio: float,
                  density: float) -> float:
    """Rayleigh time (s) of a sphere of radius ``r`` (m).

    Parameters
    ----------
    r : float
        Sphere radius (m).
    youngs_modulus, poisson_ratio, density : float
        E (Pa), ν and ρ (kg/m^3).

    Returns
    -------
    float
        ``π r sqrt(ρ/G) / (0.1631 ν + 0.8766)`` with ``G = E / 2(1+ν)``.
    """
    shear_modulus = youngs_modulus / (2 * (1 + poisson_ratio))
    return (math.pi * r * math.sqrt(density / shear_modulus)
            / (0.1631 * poisson_ratio + 0.8766))


def hertz_time(r: float, youngs_modulus: float, poisson_ratio: float, density: float,
               velocity: float) -> float:
    """Hertz contact time (s) of two spheres of radius ``r`` meeting at ``velocity``.

    Parameters
    ----------
    r : float
        Sphere radius (m).
    youngs_modulus, poisson_ratio, density : float
        E (Pa), ν and ρ (kg/m^3).
    velocity : float
        Impact speed (m/s).

    Returns
    -------
    float
        ``2.87 (m*² / (r* E*² v))^(1/5)``.
    """
    mass = density * 4 / 3 * math.pi * r**3
    m_eff, r_eff = mass / 2, r / 2
    e_eff = youngs_modulus / (2 * (1 - poisson_ratio ** 2))
    return 2.87 * (m_eff**2 / (r_eff * e_eff**2 * velocity)) ** 0.2


def zone_width_estimate(d: float, fill_height: float) -> float:
    """Fenistein–van Hecke estimate ``w = 0.8 d^(1/3) H^(2/3)`` (m) of the zone width.

    Parameters
    ----------
    d, fill_height : float
        Grain diameter and filling height (m).

    Returns
    -------
    float
        The surface width estimate (m).
    """
    return 0.8 * d ** (1 / 3) * fill_height ** (2 / 3)


class CasePhysics:
    """Derived quantities of a validated case (mixin of :class:`~dem_cases.case.Case`).

    Reads the canonical parameters ``self._p`` and the properties ``kind``, ``shape``, ``d``,
    ``seed``, ``is_multisphere`` of the case.
    """

    _p: dict

    # ---- grains ------------------------------------------------------------------------------
    @cached_property
    def size_classes(self) -> list[grains.SizeClass]:
        """Sphere size classes (spheres only; one class when monodisperse)."""
        gr = self._p["grains"]
        if self.shape != "sphere":
            return []
        return grains.sphere_classes(gr["diameter"], gr["polydispersity"], gr["size_classes"])

    @cached_property
    def templates(self) -> list[grains.MultisphereTemplate]:
        """Multisphere templates (rods: one; clumps: ``clump_templates``; spheres: none)."""
        gr = self._p["grains"]
        if self.shape == "rod":
            return [grains.rod_template(gr["diameter"], gr["aspect_ratio"],
                                         gr["sphere_spacing"])]
        if self.shape == "clump":
            return grains.clump_templates(gr["diameter"], gr["clump_spheres"],
                                           gr["clump_templates"], gr["clump_spread"],
                                           seed=self.clump_seed)
        return []

    @property
    def clump_seed(self) -> int:
        """Seed of the clump shapes: ``grains.clump_seed``, else the case seed.

        The realizations of an ensemble set it to their ensemble case's seed
        (:func:`dem_cases.ensemble.realization_cases`): they differ in packing and run, not in
        the grains themselves -- otherwise the automatic timestep (from the smallest clump
        sphere) and hence the frames' strains would differ between realizations.
        """
        seed = self._p["grains"].get("clump_seed")
        return self.seed if seed is None else seed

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
    def cell_lengths(self) -> tuple[float, float]:
        """Horizontal extents of the cell (m): ``(length, width)``, or ``(2 R_o, 2 R_o)``."""
        g = self._p["geometry"]
        if self.kind == "straight":
            return float(g["length"]), float(g["width"])
        r = float(g["outer_radius"])
        return 2 * r, 2 * r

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
        return zone_width_estimate(self.d, self._p["geometry"]["fill_height"])

    def strain_to_displacement(self, strain: float) -> float:
        """Slider displacement (m) giving the nominal zone strain ``strain``."""
        return strain * 2 * self.zone_width_estimate / ERF1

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
        return rayleigh_time(self.min_sphere_radius, m["youngs_modulus"], m["poisson_ratio"],
                             m["density"])

    @property
    def hertz_time(self) -> float:
        """Hertz contact time of two smallest spheres at the characteristic velocity (s)."""
        m = self._p["material"]
        return hertz_time(self.min_sphere_radius, m["youngs_modulus"], m["poisson_ratio"],
                          m["density"], self.characteristic_velocity)

    @property
    def timestep_limit(self) -> float:
        """Largest accepted timestep (s)."""
        return min(DT_MAX_RAYLEIGH * self.rayleigh_time, DT_MAX_HERTZ * self.hertz_time)

    @property
    def timestep(self) -> float:
        """The timestep (s): ``protocol.dt`` if given (checked), else automatic."""
        dt = self._p["protocol"]["dt"]
        limit = self.timestep_limit
        auto = min(DT_RAYLEIGH_FRACTION * self.rayleigh_time,
                   DT_HERTZ_FRACTION * self.hertz_time)
        auto = float(f"{auto:.3g}")
        if dt is None:
            return auto
        if dt < DT_MIN_FRACTION * auto:
            raise CaseError(
                f"protocol.dt: {dt:g} s is below {DT_MIN_FRACTION:g} × the automatic timestep "
                f"{auto:.4g} s (from the Rayleigh time {self.rayleigh_time:.4g} s): the run "
                f"would take over {1 / DT_MIN_FRACTION:g} times as many steps; expected dt in "
                f"[{DT_MIN_FRACTION * auto:.4g}, {limit:.4g}] s (omit it for the automatic one)"
            )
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

    def regime_warnings(self) -> list[str]:
        """Warnings about the physical regime of the case (empty when none), e.g. an inertial
        number above :data:`QUASI_STATIC_MAX_I`."""
        out = []
        i_num = self.inertial_number
        if i_num > QUASI_STATIC_MAX_I:
            out.append(f"inertial number {i_num:.3g} > {QUASI_STATIC_MAX_I:g}: the drive is "
                       f"outside the quasi-static regime, the zone widths depend on the speed "
                       f"(lower protocol.speed / protocol.angular_velocity)")
        return out

    # ---- physics summary ---------------------------------------------------------------------
    @property
    def inertial_number(self) -> float:
        """Inertial number of the drive at the cell bottom (see module docstring)."""
        g, m, p = self._p["geometry"], self._p["material"], self._p["protocol"]
        rate = self.drive_speed / (math.sqrt(2 * math.pi) * self.zone_width_estimate)
        pressure = p["fill_fraction"] * m["density"] * GRAVITY * g["fill_height"]
        return rate * self.d / math.sqrt(pressure / m["density"])

