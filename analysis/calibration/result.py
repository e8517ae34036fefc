"""The result of a calibration: :class:`CalibrationResult`, its JSON summary and its text."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import pandas as pd

from splitbase.files import json_clean

__all__ = ["CalibrationResult"]


@dataclass
class CalibrationResult:
    """Best band-model parameters for a measured w(γ).

    Attributes
    ----------
    ratio, ratio_err : float
        σ_r/m_r and its error (curvature of χ², marginal over the strain scale).
    ratio_seed_std : float
        Spread of the best ratio over further seeds (NaN when ``n_seed_boot = 0``).
    ratio_boot_std : float
        Spread of the best ratio over the bootstrap over DEM realizations (NaN without).
    ratio_err_total : float
        The error to quote: the data part (``ratio_boot_std`` when the bootstrap ran, else
        ``ratio_err``) and ``ratio_seed_std`` in quadrature.
    gamma0, gamma0_err : float
        γ0 of the model (in model strain: multiply by ``strain_scale`` for the measured
        strain); fixed value and NaN error when not fitted.
    strain_scale, strain_scale_err : float
        The strain scale s: measured γ = s × model strain at one lattice displacement per
        event (the model's δ).  Its error: bootstrap when it ran, else curvature.
    fit_strain_scale : bool
    gamma_first_event : float
        Measured strain of the model's first event (``s · γ_1``).
    n_below_first_event : int
        Measured points below it (the model's width is the first event's there).
    H_tilde : int
        Reduced height H̃ = H/a.
    H_tilde_err : float
        σ of H̃ from the choice among the lattices that satisfy the height condition within
        its error, weighted by the shape's χ² (NaN when H̃ was fixed).
    a_d, a_err_d : float
        Lattice length a in grain diameters (``w_s / w̃_s``) and its error (w̃_s's, the
        data's stationary width (bootstrap when it ran) and H̃'s σ propagated).
    w_stationary_d, w_s_model : float
        Stationary width of the data (d) and of the best model (lattice units).
    height_d : float
        Filling height of the cell (d); ``H̃ · a`` differs from it by ``height_mismatch``.
    chi2, dof, chi2_red : float
        χ² with the curve's errors (``weighted``), its degrees of freedom, χ²/dof.
    weighted : bool
        The curve had ``w_err``.
    reliable : bool
        No failure rule fired (``False`` only when forced with ``allow_unreliable``).
    failures : list of str
        The failed rules (empty when reliable).
    n_realizations, n_boot : int
        Realizations behind the curve (1: a single run) and bootstrap refits done.
    bootstrap : list of dict
        One row per bootstrap refit (``ratio, gamma0, strain_scale, a_d, w_stationary_d,
        chi2``).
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
    posterior_intervals : dict
        Name -> 68/95 % interval of the posterior over the cached evaluations
        (:mod:`~analysis.calibration.posterior`; empty when it was not computed).
    """

    ratio: float
    ratio_err: float
    ratio_seed_std: float
    ratio_boot_std: float
    ratio_err_total: float
    gamma0: float
    gamma0_err: float
    fit_gamma0: bool
    strain_scale: float
    strain_scale_err: float
    fit_strain_scale: bool
    gamma_first_event: float
    n_below_first_event: int
    H_tilde: int
    H_tilde_err: float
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
    reliable: bool
    failures: list
    n_realizations: int
    n_boot: int
    bootstrap: list
    params: dict
    curve: pd.DataFrame
    model: pd.DataFrame
    landscape: pd.DataFrame
    history: list = field(default_factory=list)
    n_eval: int = 0
    cache_hits: int = 0
    notes: list = field(default_factory=list)
    config: dict = field(default_factory=dict)
    posterior_intervals: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (no tables)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("curve", "model", "landscape")}
        return json_clean(out)

    def summary_lines(self) -> list[str]:
        """Human-readable lines for the CLI."""
        g0 = (f"γ0 = {self.gamma0:.3g} ± {self.gamma0_err:.2g}" if self.fit_gamma0
              else f"γ0 = {self.gamma0:g} (fixed)")
        if self.gamma0 > 0:
            g0 += f" in model strain (s·γ0 = {self.strain_scale * self.gamma0:.3g} measured)"
        parts = [f"curvature {self.ratio_err:.2g}"]
        if math.isfinite(self.ratio_boot_std):
            parts.append(f"bootstrap over {self.n_realizations} realizations "
                         f"{self.ratio_boot_std:.2g} ({self.n_boot} refits)")
        if math.isfinite(self.ratio_seed_std):
            parts.append(f"seed spread {self.ratio_seed_std:.2g}")
        seed = f" ({', '.join(parts)})" if len(parts) > 1 else ""
        sc = (f"strain scale s = {self.strain_scale:.3g} ± {self.strain_scale_err:.2g}"
              if self.fit_strain_scale else f"strain scale s = {self.strain_scale:g} (fixed)")
        h_err = ("" if not math.isfinite(self.H_tilde_err) else
                 f" (± {self.H_tilde_err:.2g} from the choice among lattices)"
                 if self.H_tilde_err >= 0.01 else " (± < 0.01: the shape rules out the others)")
        flag = [] if self.reliable else [
            "UNRELIABLE (forced): " + "; ".join(self.failures)]
        return flag + [
            f"σ_r/m_r = {self.ratio:.3f} ± {self.ratio_err_total:.3f}{seed};  {g0}",
            f"{sc}: the model's first event is at γ = {self.gamma_first_event:.3g} "
            f"({self.n_below_first_event} point(s) below it)",
            f"H̃ = {self.H_tilde}{h_err},  a = {self.a_d:.3f} ± {self.a_err_d:.3f} d  "
            f"(w_s = {self.w_stationary_d:.3f} d = {self.w_s_model:.3f} a;  H̃·a = "
            f"{self.H_tilde * self.a_d:.2f} d vs H = {self.height_d:.2f} d)",
            f"χ² = {self.chi2:.2f} for {self.dof} dof (χ²/dof = {self.chi2_red:.2f}"
            f"{'' if self.weighted else ', unweighted: errors scaled by residuals'});  "
            f"{self.n_eval} model evaluations, {self.cache_hits} from the cache",
        ] + [f"note: {n}" for n in self.notes if not n.startswith("UNRELIABLE")]
