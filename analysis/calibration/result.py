"""The result of a calibration: :class:`CalibrationResult`, its JSON summary and its text."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import pandas as pd

from dem_cases.files import json_clean

__all__ = ["CalibrationResult"]


@dataclass
class CalibrationResult:
    """Best band-model parameters for a measured w(γ).

    Attributes
    ----------
    ratio, ratio_err : float
        σ_r/m_r and its error (curvature of χ²).
    ratio_seed_std : float
        Spread of the best ratio over further seeds (NaN when ``n_seed_boot = 0``).
    ratio_err_total : float
        ``hypot(ratio_err, ratio_seed_std)`` of the finite ones (the error to quote).
    gamma0, gamma0_err : float
        γ0 (fixed value and NaN error when not fitted).
    H_tilde : int
        Reduced height H̃ = H/a.
    a_d, a_err_d : float
        Lattice length a in grain diameters (``w_s / w̃_s``) and its error.
    w_stationary_d, w_s_model : float
        Stationary width of the data (d) and of the best model (lattice units).
    height_d : float
        Filling height of the cell (d); ``H̃ · a`` differs from it by ``height_mismatch``.
    chi2, dof, chi2_red : float
    params : dict
        Best :class:`bandmodel.BandParams` fields.
    curve : pandas.DataFrame
        On the data's γ grid: ``gamma, w, w_err, w_model, w_model_err, w_over_ws,
        w_model_over_ws, pull, used`` (``used``: in χ²; strains below the model's first
        event are not).
    model : pandas.DataFrame
        The best model curve on its own events: ``gamma, w_d, w_over_ws``.
    landscape : pandas.DataFrame
        Every evaluation: ``H_tilde, ratio, gamma0, seed, chi2``.
    history : list of dict
        ``H̃`` iterations.
    n_eval, cache_hits : int
    notes : list of str
        Warnings (H̃ at the edge of its range, non-stationary model, ...).
    """

    ratio: float
    ratio_err: float
    ratio_seed_std: float
    ratio_err_total: float
    gamma0: float
    gamma0_err: float
    fit_gamma0: bool
    H_tilde: int
    a_d: float
    a_err_d: float
    w_stationary_d: float
    w_s_model: float
    height_d: float
    height_mismatch: float
    chi2: float
    dof: int
    chi2_red: float
    weighted: bool
    params: dict
    curve: pd.DataFrame
    model: pd.DataFrame
    landscape: pd.DataFrame
    history: list = field(default_factory=list)
    n_eval: int = 0
    cache_hits: int = 0
    notes: list = field(default_factory=list)
    config: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (no tables)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("curve", "model", "landscape")}
        return json_clean(out)

    def summary_lines(self) -> list[str]:
        """Human-readable lines for the CLI."""
        g0 = (f"γ0 = {self.gamma0:.3g} ± {self.gamma0_err:.2g}" if self.fit_gamma0
              else f"γ0 = {self.gamma0:g} (fixed)")
        seed = ("" if not math.isfinite(self.ratio_seed_std)
                else f" (curvature {self.ratio_err:.2g}, seed spread "
                     f"{self.ratio_seed_std:.2g})")
        return [
            f"σ_r/m_r = {self.ratio:.3f} ± {self.ratio_err_total:.3f}{seed};  {g0}",
            f"H̃ = {self.H_tilde},  a = {self.a_d:.3f} ± {self.a_err_d:.3f} d  "
            f"(w_s = {self.w_stationary_d:.3f} d = {self.w_s_model:.3f} a;  H̃·a = "
            f"{self.H_tilde * self.a_d:.2f} d vs H = {self.height_d:.2f} d)",
            f"χ² = {self.chi2:.2f} for {self.dof} dof (χ²/dof = {self.chi2_red:.2f}"
            f"{'' if self.weighted else ', unweighted: errors scaled by residuals'});  "
            f"{self.n_eval} model evaluations, {self.cache_hits} from the cache",
        ] + [f"note: {n}" for n in self.notes]
