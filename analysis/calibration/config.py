"""Settings of a calibration (:class:`CalibrationConfig`, a validated pydantic model)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import ConfigDict, Field, field_validator, model_validator

from splitbase.validation import ConfigModel, invalid

__all__ = ["MIN_H_TILDE", "CalibrationConfig", "scan_top"]

#: The smallest H̃ a calibration scans or accepts: the band model's own smallest lattice (two
#: rows; ``bandmodel`` accepts H >= 2), so that no bound of the scan decides a result.  It was
#: 3, set from the model alone (at H̃ = 2 the first event is at model strain γ ≈ 0.9); the data
#: decide otherwise, since the fitted strain scale rescales that transient: the demo's 4 bead
#: realizations and the 4 corundum ones at H = 15.6 d both fit best at H̃ = 2 (χ²_shape 60.6 and
#: 56.8 for 55 and 52 dof, against 78.7 and 66.2 at H̃ = 3; measured 2026-12-24 by
#: ``splitbottom calibrate ENSEMBLE -o OUT``, profile.csv), where σ_r/m_r has no effect (χ²
#: identical at 0 and 0.05).  A result at H̃ = 2 is one-sided: the model has no smaller lattice.
MIN_H_TILDE = 2


def scan_top(hmin: int, hmax: int, height_d: float) -> int:
    """The last lattice scanned: ``hmax``, or ``floor(H/d)`` when smaller (a < d would be a
    coarse-graining cell smaller than a grain); ``hmax`` when even ``hmin`` has a < d (the
    height condition then fails and says so)."""
    top = int(math.floor(height_d + 1e-9)) if math.isfinite(height_d) else hmax
    return min(hmax, top) if top >= hmin else hmax


def _allowed(text: str) -> dict:
    return {"allowed": text}


class CalibrationConfig(ConfigModel):
    """Settings of a calibration.

    Parameters
    ----------
    fit_gamma0 : bool
        Also fit γ0 (strain-dependent refresh); otherwise ``gamma0`` is kept fixed.
    gamma0 : float
        γ0 when not fitted (0 = off), start value otherwise.
    ratio_bounds : (float, float)
        Search range of ``σ_r/m_r`` (``0 <= lo < hi``).
    gamma0_bounds : (float, float)
        Search range of γ0 (``0 < lo < hi``; scanned logarithmically).
    n_grid : int
        Grid points per fitted parameter of the coarse scan (``>= 3``).
    m_r, m_p, sigma_p : float
        Refresh mean and preparation distribution (lattice μ_eff units).
    refresh, geometry : str
        Band-model options (see :class:`bandmodel.BandParams`).
    split_radius_over_height : float or None
        Cylinder only: R_s/H of the cell, so that ``R̃ = R_s/a = H̃ · R_s/H`` at every H̃;
        the lattice width is then ``W = min(4 H̃, 2⌈R̃⌉ − 1)`` (the model needs ``R̃ > W//2``).
    R : int
        Realizations per model evaluation (1024: at 256 the model's own noise, σ_r/m_r spread
        over seeds 0.056, exceeded the error of an 8-realization DEM ensemble, 0.021, and sent
        its fit to a corner; docs/science/calibration.rst).
    survey : bool
        Survey every lattice on the coarse σ_r/m_r grid first and fit in full only the
        lattices the survey cannot exclude (:mod:`~analysis.calibration.scan`); with
        ``n_seed_boot >= 2`` and σ_r/m_r alone fitted, else every lattice is fitted in full.
    seed : int
        Seed of every evaluation (common random numbers).
    n_seed_boot : int
        Further seeds ``seed + 1 ..``: every scanned lattice's χ²_tot is their mean at the
        lattice's best point and their spread is the profile's model-noise allowance
        (:func:`~analysis.calibration.profile.seed_profile`); their refits at the best lattice
        give the model-noise spread of σ_r/m_r (0 = off).  8: with 2 the model's noise made
        the profile over H̃ so jagged that the H̃ interval, which spans every admissible
        lattice, covered its truth in 0.83 of 54 injections at 68 % (R = 128); with 8 the
        allowance halves and the coverage lies in the band (docs/science/calibration.rst,
        "Coverage").
    H_tilde_range : (int, int)
        Integers the profile over ``H̃`` may scan (``2 <= lo <= hi``, :data:`MIN_H_TILDE`); it
        is scanned whole, up to ``floor(H/d)`` when the filling height is known (a ≥ d).
    gamma_target : float
        Minimum strain a model run reaches (its last 25 % define w̃_s).
    fit_strain_scale : bool
        Also fit the strain scale ``s`` (the model's displacement per event δ, in lattice
        units: measured γ = s × model strain at δ = 1).  Free of model runs: every model
        curve is rescaled in γ (see the docs, "strain per event").
    strain_scale : float
        ``s`` when not fitted (1 = the model's strain per event at δ = 1), start otherwise.
    strain_scale_bounds : (float, float)
        Search range of ``s`` (``0 < lo < hi``; scanned logarithmically).
    n_boot : int
        Bootstrap refits over the DEM realizations (resample realizations with replacement,
        re-pool, re-fit on the cached model curves); used when the target has >= 2
        realizations; 0 = off.
    boot_seed : int
        Seed of the bootstrap resampling.
    gamma_min : float
        Points at strains below it are shown but not fitted (0 = fit every point).  The band
        model has no elastic response: its first event is already plastic flow, while a DEM
        or experimental curve starts with the loading of the packing, where the profile of
        an increment spans much of the cell.  The paper: the decrease "starts when the strain
        reached about γ ≈ 0.1", and "these numbers are approximately a factor of 2 smaller
        for the case of spherical beads" (≈ 0.05).
    max_below_first_event : float
        Largest fraction of the measured points allowed at strains below the model's first
        event (the model is constant there); more is a failure.
    max_chi2_red : float
        Largest χ²/dof (weighted by the curve's errors) of a meaningful fit; more is a failure.
    height_tolerance_sigma : float
        The height condition's mismatch ``H̃ − H·w̃_s f_tail/w_s`` at the best lattice may
        exceed half a row by this many of its σ before the calibration fails.
    max_height_mismatch : float
        Largest ``|mismatch| / H̃`` whatever its σ (0.5: a lattice 1.5× or 0.5× the cell's
        depth is no model of it, however uncertain w_s is); more is a failure.
    allow_unreliable : bool
        Return the numbers of a failed calibration anyway, flagged (``reliable = False``, the
        reasons in ``failures`` and ``notes``), instead of raising ``CalibrationError``.

    Raises
    ------
    ValueError
        A field is out of range: the message names the field, its value and what is allowed,
        e.g. ``CalibrationConfig.R = 2 is invalid: allowed an integer >= 8``.
    """

    model_config = ConfigDict(frozen=True)

    fit_gamma0: bool = False
    gamma0: float = Field(0.0, ge=0, allow_inf_nan=False,
                          json_schema_extra=_allowed("a finite number >= 0"))
    ratio_bounds: tuple[float, float] = Field(
        (0.05, 1.0), json_schema_extra=_allowed("two finite numbers 0 <= lo < hi"))
    gamma0_bounds: tuple[float, float] = Field(
        (0.1, 10.0), json_schema_extra=_allowed("two finite numbers 0 < lo < hi"))
    n_grid: int = Field(9, ge=3, json_schema_extra=_allowed("an integer >= 3"))
    m_r: float = Field(0.8, gt=0, allow_inf_nan=False,
                       json_schema_extra=_allowed("a finite number > 0"))
    m_p: float = Field(1.5, json_schema_extra=_allowed("a number"))
    sigma_p: float = Field(0.85, json_schema_extra=_allowed("a number"))
    refresh: str = Field("path+neighbours", json_schema_extra=_allowed("a band-model refresh "
                                                                       "mode"))
    geometry: Literal["straight", "cylinder"] = Field(
        "straight", json_schema_extra=_allowed("'straight' or 'cylinder'"))
    split_radius_over_height: float | None = Field(
        None, json_schema_extra=_allowed("a finite R_s/H > 0.5 for the cylinder "
                                         "(--split-radius-d)"))
    R: int = Field(1024, ge=8, json_schema_extra=_allowed("an integer >= 8"))
    survey: bool = True
    seed: int = Field(0, json_schema_extra=_allowed("an integer"))
    n_seed_boot: int = Field(8, ge=0, json_schema_extra=_allowed("an integer >= 0"))
    H_tilde_range: tuple[int, int] = Field(
        (MIN_H_TILDE, 40), json_schema_extra=_allowed(
            f"two integers {MIN_H_TILDE} <= lo <= hi (the band model's smallest lattice has "
            f"{MIN_H_TILDE} rows)"))
    gamma_target: float = Field(20.0, gt=0, allow_inf_nan=False,
                                json_schema_extra=_allowed("a finite number > 0"))
    fit_strain_scale: bool = True
    strain_scale: float = Field(1.0, gt=0, allow_inf_nan=False,
                                json_schema_extra=_allowed("a finite number > 0"))
    strain_scale_bounds: tuple[float, float] = Field(
        (0.03, 3.0), json_schema_extra=_allowed("two finite numbers 0 < lo < hi"))
    n_boot: int = Field(20, ge=0, json_schema_extra=_allowed("an integer >= 0"))
    boot_seed: int = Field(0, json_schema_extra=_allowed("an integer"))
    gamma_min: float = Field(0.0, ge=0, allow_inf_nan=False,
                             json_schema_extra=_allowed("a finite strain >= 0"))
    max_below_first_event: float = Field(
        1.0 / 3.0, ge=0, le=1, json_schema_extra=_allowed("a fraction in [0, 1]"))
    max_chi2_red: float = Field(3.0, gt=0, json_schema_extra=_allowed("a number > 0"))
    height_tolerance_sigma: float = Field(2.0, ge=0,
                                          json_schema_extra=_allowed("a number >= 0"))
    max_height_mismatch: float = Field(0.5, gt=0,
                                       json_schema_extra=_allowed("a fraction of H > 0"))
    allow_unreliable: bool = False

    @field_validator("ratio_bounds")
    @classmethod
    def _ratio_bounds(cls, v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise invalid()
        return v

    @field_validator("gamma0_bounds", "strain_scale_bounds")
    @classmethod
    def _gamma0_bounds(cls, v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise invalid()
        return v

    @field_validator("H_tilde_range")
    @classmethod
    def _h_tilde_range(cls, v: tuple[int, int]) -> tuple[int, int]:
        if not MIN_H_TILDE <= v[0] <= v[1]:
            raise invalid()
        return v

    @model_validator(mode="after")
    def _cylinder_needs_the_split_radius(self) -> CalibrationConfig:
        q = self.split_radius_over_height
        if self.geometry == "cylinder" and (q is None or not (math.isfinite(q) and q > 0.5)):
            raise ValueError(self.invalid_message("split_radius_over_height", q))
        return self

    @classmethod
    def quick(cls, **kw) -> CalibrationConfig:
        """Coarse settings for smoke runs (5-point grid, R = 96, 10 bootstrap refits).

        Parameters
        ----------
        **kw
            Fields that override the quick settings.

        Returns
        -------
        CalibrationConfig
        """
        base = {"n_grid": 5, "R": 96, "H_tilde_range": (MIN_H_TILDE, 16),
                "n_seed_boot": 0, "n_boot": 10}
        base.update(kw)
        return cls(**base)
