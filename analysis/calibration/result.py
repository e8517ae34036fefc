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
        σ_r/m_r and the curvature error of the shape's χ² at the best lattice (a diagnostic:
        the interval to quote is ``intervals["ratio"]``).
    ratio_seed_std : float
        Spread of the best ratio over further seeds at the best lattice (NaN when
        ``n_seed_boot = 0``; a diagnostic).
    ratio_boot_std : float
        Spread of the best ratio over the bootstrap over DEM realizations at the best lattice
        (NaN without; a diagnostic).
    ratio_err_total : float
        Half the 68 % profile interval of σ_r/m_r (NaN when the interval is one-sided).
    gamma0, gamma0_err : float
        γ0 of the model (in model strain: multiply by ``strain_scale`` for the measured
        strain); fixed value and NaN error when not fitted; the error is half the 68 %
        interval.
    strain_scale, strain_scale_err : float
        The strain scale s: measured γ = s × model strain at one lattice displacement per
        event (the model's δ).  Its error: half the 68 % profile interval.
    fit_strain_scale : bool
    gamma_first_event : float
        Measured strain of the model's first event (``s · γ_1``).
    n_below_first_event : int
        Measured points below it (the model's width is the first event's there).
    H_tilde : int
        The best lattice (lowest χ²_tot of the profile; the model curves shown are its).
    H_tilde_err : float
        Half the 68 % interval of H̃ (NaN when one-sided or H̃ was fixed).
    a_d, a_err_d : float
        Lattice length a in grain diameters and half its 68 % interval (NaN when one-sided).
        With a filling height and a scanned H̃, ``a = H/H̃`` (the height condition exact; the
        model then predicts w_s = a·w̃_s f_tail, tested by the profile's height term); with H̃
        fixed, ``a = w_s/(w̃_s f_tail)`` (its error: w̃_s's, w_s's and σ_r/m_r's, in
        quadrature).  ``w̃_s f_tail`` is the model's width where w_s was measured (the mean of
        w̃ over the data's last third of γ; the profile's ``f_tail``).
    w_stationary_d, w_s_model : float
        Stationary width of the data (d) and of the best model (lattice units).
    w_stationary_err_d : float
        σ of w_s in the height term (bootstrap over realizations, else the tail's w_err taken
        as fully correlated).
    height_d : float
        Filling height of the cell (d); ``height_mismatch = H̃ · w_s/(w̃_s f_tail) − H`` [d] at
        the best lattice (how far the amplitude's lattice length is from the height's).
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
        Warnings (one-sided intervals, non-stationary model, ...).
    config : dict
        The settings.
    intervals : dict
        Per parameter (``H_tilde``, ``a_d``, ``ratio``, ``strain_scale``, and ``gamma0`` when
        fitted): ``{"best", "lo68", "hi68", "lo95", "hi95", "one_sided", "identifiable"}``
        (:mod:`~analysis.calibration.profile`); flat views ``a_interval``, ``a_interval95``,
        ``H_tilde_interval`` ... and ``one_sided``, ``identifiable`` (per parameter).
    profile : pandas.DataFrame
        One row per scanned lattice: ``H_tilde, ratio, gamma0, strain_scale, chi2, w_s_model,
        w_s_model_err, f_tail, mismatch_lattice, sigma_mismatch, height_term, chi2_tot, a_d,
        a_amplitude_d, n_below_first_event, stationary_ok, chi2_tot_seed0, seed_offset,
        refined`` (``chi2_tot`` the mean over the model seeds, ``chi2_tot_seed0`` the fit's seed's,
        ``refined`` False for a lattice the survey excluded: its values are those of the
        coarse σ_r/m_r grid, :mod:`~analysis.calibration.scan`).
    chi2_scale : float
        c, the divisor of the shape χ² in χ²_tot.
    model_allowance : float
        σ of a difference of two lattices' χ²_tot from the model's finite ensemble (scanned:
        the spread over ``n_seed_boot`` further seeds at every lattice, pooled; fixed H̃: the
        seed refits at it; 0 without ``n_seed_boot``), added to the thresholds.
    posterior_intervals : dict
        Name -> 68/95 % interval of the posterior over the cached evaluations, the same
        shape as ``intervals`` (:mod:`~analysis.calibration.posterior`; empty when it was not
        computed).
    H_tilde_scanned : list
        ``[lo, hi]``: the range of H̃ the profile scanned (one-sidedness is judged against it).
    timings : dict
        Wall seconds per stage (``resamples, profile, errors, bootstrap, intervals``;
        ``profile_survey`` the part of ``profile`` spent surveying; the pipeline adds
        ``posterior`` and ``corner``).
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
    intervals: dict = field(default_factory=dict)
    profile: pd.DataFrame = field(default_factory=pd.DataFrame)
    w_stationary_err_d: float = math.nan
    chi2_scale: float = 1.0
    model_allowance: float = 0.0
    posterior_intervals: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    H_tilde_scanned: list = field(default_factory=list)

    # ---- the flat interval fields (68 % and 95 %) of calibration.json ------------------
    def _iv(self, name: str, level: str) -> list:
        e = self.intervals.get(name)
        return [math.nan, math.nan] if e is None else [e[f"lo{level}"], e[f"hi{level}"]]

    @property
    def a_interval(self) -> list:
        """a's 68 % interval [d]."""
        return self._iv("a_d", "68")

    @property
    def a_interval95(self) -> list:
        """a's 95 % interval [d]."""
        return self._iv("a_d", "95")

    @property
    def H_tilde_interval(self) -> list:
        """H̃'s 68 % interval (continuous: χ²_tot linear between lattices)."""
        return self._iv("H_tilde", "68")

    @property
    def H_tilde_interval95(self) -> list:
        """H̃'s 95 % interval."""
        return self._iv("H_tilde", "95")

    @property
    def ratio_interval(self) -> list:
        """σ_r/m_r's 68 % interval."""
        return self._iv("ratio", "68")

    @property
    def ratio_interval95(self) -> list:
        """σ_r/m_r's 95 % interval."""
        return self._iv("ratio", "95")

    @property
    def strain_scale_interval(self) -> list:
        """s's 68 % interval."""
        return self._iv("strain_scale", "68")

    @property
    def strain_scale_interval95(self) -> list:
        """s's 95 % interval."""
        return self._iv("strain_scale", "95")

    @property
    def one_sided(self) -> dict:
        """Per parameter: None, ``"lower"``, ``"upper"`` or ``"both"`` (the 95 % interval
        reaches that bound of the searched range)."""
        return {k: v["one_sided"] for k, v in self.intervals.items()}

    @property
    def identifiable(self) -> dict:
        """Per parameter: the data constrain it (95 % interval two-sided, within a factor
        :data:`~analysis.calibration.profile.IDENT_FACTOR`)."""
        return {k: v["identifiable"] for k, v in self.intervals.items()}

    _FLAT = ("a_interval", "a_interval95", "H_tilde_interval", "H_tilde_interval95",
             "ratio_interval", "ratio_interval95", "strain_scale_interval",
             "strain_scale_interval95", "one_sided", "identifiable")

    def to_dict(self) -> dict:
        """JSON-ready summary (no tables)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("curve", "model", "landscape", "profile")}
        out.update({k: getattr(self, k) for k in self._FLAT})
        if "gamma0" in self.intervals:
            out["gamma0_interval"] = self._iv("gamma0", "68")
            out["gamma0_interval95"] = self._iv("gamma0", "95")
        out["profile"] = self.profile.to_dict("records")
        return json_clean(out)

    def _amplitude_text(self) -> str:
        """``", w̃_s f_tail = … a"`` at the best lattice ("" when the profile lacks it)."""
        t = self.profile
        if t is None or "f_tail" not in t or not (t["H_tilde"] == self.H_tilde).any():
            return ""
        f = float(t.loc[t["H_tilde"] == self.H_tilde, "f_tail"].iloc[0])
        return f", w̃_s f_tail = {self.w_s_model * f:.3f} a (where w_s is measured)"

    def summary_lines(self) -> list[str]:
        """Human-readable lines for the CLI: the intervals from the profile (one-sided ones
        said as such), then the fit's diagnostics."""
        from analysis.calibration.profile import PARAM_DISPLAY, at_model_floor, describe

        g0 = (f"γ0 = {self.gamma0:.3g}" if self.fit_gamma0 else f"γ0 = {self.gamma0:g} (fixed)")
        if self.gamma0 > 0:
            g0 += f" in model strain (s·γ0 = {self.strain_scale * self.gamma0:.3g} measured)"
        parts = [f"curvature {self.ratio_err:.2g}"]
        if math.isfinite(self.ratio_boot_std):
            parts.append(f"bootstrap over {self.n_realizations} realizations "
                         f"{self.ratio_boot_std:.2g} ({self.n_boot} refits)")
        if math.isfinite(self.ratio_seed_std):
            parts.append(f"seed spread {self.ratio_seed_std:.2g}")
        flag = [] if self.reliable else [
            "UNRELIABLE (forced): " + "; ".join(self.failures)]
        ivs = []
        for k, e in self.intervals.items():
            n, u, f = PARAM_DISPLAY.get(k, (k, "", ".3g"))
            if e["lo95"] == e["hi95"] and not e["identifiable"]:
                ivs.append(f"{n} = {e['best']:{f}}{' ' + u if u else ''} (fixed)")
            else:
                ivs.append(describe(n, e, u, f,
                                    model_floor=at_model_floor(k, self.intervals)))
        prof = ""
        if len(self.profile) > 1:
            t = self.profile
            prof = ("profile χ²_tot over H̃: " + ", ".join(
                f"{int(h)}: {v:.1f}" for h, v in zip(t["H_tilde"], t["chi2_tot"],
                                                    strict=True))
                    + f" (shape χ² / {self.chi2_scale:.2f} + height term)")
            if "refined" in t and not t["refined"].all():
                prof += ("; the survey's grid alone (no admissible lattice) at H̃ = "
                         + ", ".join(str(int(h)) for h in t.loc[~t["refined"], "H_tilde"]))
        return flag + ivs + [p for p in (prof,) if p] + [
            f"best lattice H̃ = {self.H_tilde}: σ_r/m_r = {self.ratio:.3f} (single-lattice "
            f"diagnostics: {', '.join(parts)});  {g0}",
            f"strain scale s = {self.strain_scale:.3g}: the model's first event is at γ = "
            f"{self.gamma_first_event:.3g} ({self.n_below_first_event} point(s) below it)",
            f"w_s = {self.w_stationary_d:.3f} ± {self.w_stationary_err_d:.3f} d; the model's "
            f"w̃_s = {self.w_s_model:.3f} a{self._amplitude_text()} at H̃ = {self.H_tilde};  "
            f"H = {self.height_d:.2f} d",
            f"χ² = {self.chi2:.2f} for {self.dof} dof (χ²/dof = {self.chi2_red:.2f}"
            f"{'' if self.weighted else ', unweighted: errors scaled by residuals'});  "
            f"{self.n_eval} model evaluations, {self.cache_hits} from the cache",
        ] + [f"note: {n}" for n in self.notes if not n.startswith("UNRELIABLE") and n not in ivs]
