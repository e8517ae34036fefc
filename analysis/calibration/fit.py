"""The fit: σ_r/m_r (and optionally γ0), the strain scale s, H̃ and a against a measured w(γ).

Following the paper ("Model results"), the *shape* of ``w/w_s`` against γ fixes the refresh
distribution through ``σ_r/m_r`` (``m_r`` fixed, default 0.8) and optionally the
strain-dependent refresh ``γ0``; the lattice length ``a`` (in grain diameters ``d``) then
follows from the stationary width, ``w_s[d] = w̃_s f_tail · a`` (``w_s`` the data's mean
width over the last third of their γ range, ``w̃_s f_tail`` the model's there:
:meth:`~analysis.calibration.objective._Objective.amplitude`), and the reduced height from
the filling height, ``H̃ = H[d] / a``.  Because ``w̃_s`` depends on ``H̃`` (and on σ_r/m_r) the
two conditions are solved together by a profile over H̃
(:mod:`~analysis.calibration.scan`, :mod:`~analysis.calibration.profile`): at each integer
``H̃`` the shape is fitted and tested against ``H̃ = H[d] · w̃_s f_tail / w_s[d]``.

The paper never defines the model's strain.  Here the measured γ is ``s`` times the model's
zone strain at one lattice displacement per event (``δ = 1``): ``s`` is the model's δ, pure
bookkeeping in this model (an event's path and refresh do not depend on δ; with γ0 the model
runs with ``γ0/s``), fitted for free by rescaling every model curve in γ
(:mod:`~analysis.calibration.objective`).  Below the model's first event its width is the first
event's; :mod:`~analysis.calibration.checks` fails a calibration whose curve lies mostly there.

Each model evaluation is a stochastic ensemble; all parameter values use the same seeds
(common random numbers), so the χ² landscape is smooth enough for a coarse grid scan followed
by a bounded refinement (:func:`scipy.optimize.minimize_scalar` in 1-D, Nelder–Mead with
bounds in 2-D).  Evaluations are cached on disk (:class:`~analysis.calibration.model.ModelCache`),
so a rerun or an interrupted calibration resumes without recomputing.  Errors:
:mod:`~analysis.calibration.uncertainty` (curvature, model seeds) and
:mod:`~analysis.calibration.bootstrap` (over the DEM realizations, when the target has them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from analysis.calibration.bootstrap import (
    _candidates,
    boot_std,
    bootstrap,
    draws,
    stationary_error,
)
from analysis.calibration.checks import Verdict, at_bound
from analysis.calibration.config import MIN_H_TILDE, CalibrationConfig
from analysis.calibration.coverage import coverage_note
from analysis.calibration.data import validate_curve
from analysis.calibration.model import ModelCache, ModelCurve
from analysis.calibration.objective import _Objective, _Space, tail_mask
from analysis.calibration.profile import (
    PARAM_DISPLAY,
    at_least,
    at_model_floor,
    describe,
    gaussian_entry,
    half_width,
    interval_entry,
    profile_intervals,
    refit_allowance,
)
from analysis.calibration.result import CalibrationResult
from analysis.calibration.scan import scan_height
from analysis.calibration.target import as_target
from analysis.calibration.uncertainty import errors

__all__ = ["calibrate"]


# ----------------------------------------------------------------------------- inputs
def _check_inputs(curve, height_d, w_stationary_d, H_tilde):
    """The validated curve, the filling height (NaN when only H̃ is given) and w_s [d]."""
    data = validate_curve(curve)
    if H_tilde is not None and (int(H_tilde) != H_tilde or H_tilde < MIN_H_TILDE):
        raise ValueError(f"H_tilde = {H_tilde!r} is invalid: allowed an integer >= "
                         f"{MIN_H_TILDE} (the band model's smallest lattice)")
    if height_d is None and H_tilde is not None:
        height_d = math.nan
    elif height_d is None or not (math.isfinite(float(height_d)) and float(height_d) > 0):
        raise ValueError(f"height_d = {height_d!r} is invalid: allowed a finite filling height "
                         f"> 0 in grain diameters (pass --height-d)")
    height_d = float(height_d)
    if w_stationary_d is None:
        w_stationary_d = float(data["w"][_tail(data)].mean())
    if not (math.isfinite(w_stationary_d) and w_stationary_d > 0):
        raise ValueError(f"w_stationary_d = {w_stationary_d!r} is invalid: allowed > 0 (d)")
    return data, height_d, w_stationary_d


def _fitted(data: pd.DataFrame, gamma_min: float, source: str = "") -> pd.DataFrame:
    """The points at γ >= ``gamma_min`` (all when it is 0); at least 5 are needed."""
    if gamma_min <= 0:
        return data
    out = data[data["gamma"].to_numpy(float) >= gamma_min].reset_index(drop=True)
    if len(out) < 5:
        raise ValueError(f"{source + ': ' if source else ''}gamma_min = {gamma_min:g} leaves "
                         f"{len(out)} of {len(data)} points (γ up to {data['gamma'].max():.3g}):"
                         f" at least 5 are needed; lower --gamma-min")
    return out


def _tail(data: pd.DataFrame) -> np.ndarray:
    """The points in the last third of the γ range (:func:`~.objective.tail_mask`)."""
    return tail_mask(data["gamma"])


def _range_notes(obj, sp, ratio, gamma0, s, notes) -> None:
    """Notes on fitted values at a bound of their range."""
    cfg = obj.cfg
    checks = [("σ_r/m_r", ratio, sp.r_lo, sp.r_hi, False)]
    if cfg.fit_gamma0:
        checks.append(("γ0", gamma0, *cfg.gamma0_bounds, True))
    if cfg.fit_strain_scale:
        checks.append(("the strain scale s", s, *cfg.strain_scale_bounds, True))
    for name, val, lo, hi, log in checks:
        if at_bound(val, lo, hi, log):
            notes.append(f"{name} = {val:.3g} is at a bound of its range [{lo:g}, {hi:g}]: the "
                         f"data do not bracket a minimum there")


# ----------------------------------------------------------------------------- result
def _tables(obj, data, best: ModelCurve, s: float, a: float, chi2_red: float):
    """The data-and-model table on the data's γ, and the best model on its own events."""
    w_s = obj.w_s
    f, fe = obj.shape(best, data["gamma"].to_numpy(float), s)
    curve_df = pd.DataFrame({
        "gamma": data["gamma"], "w": data["w"], "w_err": data["w_err"],
        "gamma_err": data["gamma_err"], "w_model": w_s * f, "w_model_err": w_s * fe,
        "w_over_ws": data["w"] / w_s, "w_model_over_ws": f,
    })
    e = (data["w_err"].to_numpy(float) if obj.weighted
         else np.full(len(data), math.sqrt(max(chi2_red, 1e-12))))
    curve_df["pull"] = (curve_df["w"] - curve_df["w_model"]) / np.sqrt(
        e ** 2 + (curve_df["w_model_err"] if obj.weighted else 0) ** 2)
    curve_df["used"] = data["gamma"].to_numpy(float) >= obj.cfg.gamma_min
    curve_df["below_first_event"] = data["gamma"].to_numpy(float) < s * best.gamma_first
    good = np.isfinite(best.w)
    # normalised as the fitted curve is (curve_df's w_model_over_ws): by w̃_s f_tail
    model_df = pd.DataFrame({"gamma": s * best.gamma[good], "w_d": a * best.w[good],
                             "w_over_ws": best.w[good] / obj.amplitude(best, s)})
    return curve_df, model_df


def _lattice_length(data, w_stationary_d: float, best: ModelCurve,
                    amplitude: float) -> tuple[float, float]:
    """a = w_s / (w̃_s f_tail) [d] (``amplitude`` = w̃_s f_tail, the model's width at the data's
    tail strains: :meth:`~.objective._Objective.amplitude`) and its error (model w̃_s error
    and the data's tail scatter)."""
    a = w_stationary_d / amplitude
    tail = _tail(data)
    ws_err_data = (float(data["w"][tail].std(ddof=1) / math.sqrt(max(int(tail.sum()), 1)))
                   if tail.sum() > 1 else math.nan)
    a_err = a * math.hypot(best.w_s_err / best.w_s,
                           (ws_err_data / w_stationary_d) if math.isfinite(ws_err_data) else 0)
    return a, a_err


def _a_error(obj, data, w_s, best, s, boot, H, ratio, gamma0, ratio_err):
    """(a, σ_a) of a fixed H̃: a = w_s/(w̃_s f_tail) at strain scale ``s`` with the errors of
    w̃_s (model noise), of w_s (bootstrap, else the tail's standard error) and of σ_r/m_r
    through d ln(w̃_s f_tail) / d(σ_r/m_r) over the evaluated curves (each at its best s), in
    quadrature (conservative: the bootstrap's spread of a already holds part of the
    ratio's)."""
    a, a_err = _lattice_length(data, w_s, best, obj.amplitude(best, s))
    a_boot = boot_std(boot, "a_d")
    if math.isfinite(a_boot):  # the data part from the bootstrap, the model's w̃_s error kept
        a_err = math.hypot(a * best.w_s_err / best.w_s, a_boot)
    cfg = obj.cfg
    window = 2.01 * (cfg.ratio_bounds[1] - cfg.ratio_bounds[0]) / (cfg.n_grid - 1)
    c = [(r, obj.amplitude(m, obj.best_scale(m))) for r, g0, m in _candidates(obj, H)
         if math.isclose(g0, gamma0, rel_tol=1e-9, abs_tol=1e-12) and abs(r - ratio) <= window]
    if len({round(r, 9) for r, _ in c}) >= 3 and math.isfinite(ratio_err):
        dln = float(np.polyfit([r for r, _ in c], np.log([w for _, w in c]), 1)[0])
        a_err = math.hypot(a_err, a * abs(dln) * ratio_err)
    return a, a_err


def _quote(curv: float, boot: float, seed: float) -> float:
    """The error to quote: the data part (bootstrap when done, else curvature) and the
    model-seed spread in quadrature (NaN when neither is known)."""
    data = boot if math.isfinite(boot) else curv
    parts = [v for v in (data, seed) if math.isfinite(v)]
    return float(math.hypot(*parts)) if parts else math.nan


def calibrate(
    curve,
    height_d: float,
    *,
    w_stationary_d: float | None = None,
    H_tilde: int | None = None,
    config: CalibrationConfig | None = None,
    cache_dir=None,
    progress: Callable[[int, int], None] | None = None,
) -> CalibrationResult:
    """Fit σ_r/m_r (optionally γ0), the strain scale, H̃ and a of the band model to a w(γ).

    Parameters
    ----------
    curve : pandas.DataFrame or CalibrationTarget
        ``gamma`` [1], ``w`` [d], optional ``w_err`` [d] and ``gamma_err`` [1] (see
        :func:`~analysis.calibration.data.validate_curve`); or a
        :class:`~analysis.calibration.target.CalibrationTarget` (the pooled curve with its
        realizations and pool, for the bootstrap over realizations).
    height_d : float
        Filling height of the cell in grain diameters (> 0).
    w_stationary_d : float, optional
        Stationary width in d; default the mean ``w`` of the points in the last third of the
        γ range.
    H_tilde : int, optional
        Fix H̃ (>= MIN_H_TILDE = 2) instead of solving ``H̃ = H[d] · w̃_s(H̃) / w_s[d]``.
    config : CalibrationConfig, optional
        Settings; the defaults of
        :class:`~analysis.calibration.config.CalibrationConfig` when None.
    cache_dir : path-like, optional
        Directory of the model-evaluation cache (reruns reuse it); None = memory only.
    progress : callable, optional
        ``progress(done, total)`` after each model evaluation: ``done`` evaluations so far,
        ``total`` the expected number (revised as the fit goes, stage by stage;
        ``total == done`` on the last call).

    Returns
    -------
    CalibrationResult
        The best parameters, their errors, the tables, ``reliable`` and ``notes``.

    Raises
    ------
    ValueError
        Invalid curve, height or stationary width.
    CalibrationError
        The calibration is not meaningful (see :mod:`~analysis.calibration.checks`), unless
        ``config.allow_unreliable``.
    """
    cfg = config or CalibrationConfig()
    target = as_target(curve)
    data, height_d, w_s = _check_inputs(target.curve, height_d, w_stationary_d, H_tilde)
    fitted = _fitted(data, cfg.gamma_min)
    cache = ModelCache(cache_dir)
    # normalised where w_s was measured: the tail of the whole curve (before gamma_min)
    obj = _Objective(fitted, w_s, cfg, cache, progress,
                     g_tail=data["gamma"].to_numpy(float)[_tail(data)])
    sp = _Space.of(cfg)
    notes: list[str] = []
    verdict = Verdict(cfg.allow_unreliable, notes)
    clock = {"start": time.perf_counter()}
    resamples, skipped = draws(target, cfg, w_stationary_d)
    for reason, count in skipped.items():
        notes.append(f"bootstrap: {count} of {cfg.n_boot} resamples skipped ({reason})")
    ws_err = stationary_error(data, resamples, w_s, target.n_realizations)
    clock["resamples"] = time.perf_counter()
    n_par = 1 + int(cfg.fit_gamma0) + int(cfg.fit_strain_scale)
    dof = max(obj.g.size - n_par, 1)
    table, points, h_range, scale = scan_height(obj, sp, height_d, H_tilde, ws_err, dof)
    clock["profile"] = time.perf_counter()
    return _assess(obj, sp, target, data, cache,
                   (table, points, h_range, scale, H_tilde is not None),
                   height_d, (w_s, ws_err), w_stationary_d, verdict, (resamples, clock))


def _intervals(obj, table, points, h_range, fixed, height_d, best_row, a, a_err, scale,
               allowance=0.0):
    """The result's intervals (:func:`~analysis.calibration.profile.profile_intervals`);
    with a fixed H̃ (or no height), H̃'s is the value and a's ``± σ_a``."""
    cfg = obj.cfg

    def s_extra(H, thr):  # s at fixed σ_r/m_r: the lattice's best curve, no model run
        row = table[table["H_tilde"] == H].iloc[0]
        m = obj.curve(H, row["ratio"], row["gamma0"])
        xs = math.log(row["strain_scale"]) + np.linspace(-1.0, 1.0, 81)
        q = np.array([obj.chi2_at(m, math.exp(x)) for x in xs]) / scale
        sel = q <= thr
        return ((math.nan, math.nan) if not sel.any()
                else (math.exp(xs[sel].min()), math.exp(xs[sel].max())))

    iv = profile_intervals(points, table, scale, cfg, h_range, height_d, best_row,
                           s_extra if cfg.fit_strain_scale else None, allowance)
    if fixed or not math.isfinite(height_d):
        h = float(best_row["H_tilde"])
        iv["H_tilde"] = interval_entry(h, (h, h), (h, h), (h, h), fixed=True)
        iv["a_d"] = gaussian_entry(a, a_err, (0.0, math.inf))
    return iv


def _interval_notes(iv: dict, notes: list[str]) -> None:
    """A plain-words note per parameter whose interval is one-sided or not identifiable."""
    for k, e in iv.items():
        if e["one_sided"] is not None or (not e["identifiable"] and e["lo95"] != e["hi95"]):
            notes.append(describe(PARAM_DISPLAY[k][0], e, PARAM_DISPLAY[k][1],
                                  model_floor=at_model_floor(k, iv)))


def _assess(obj, sp, target, data, cache, scan, height_d, ws, w_stationary_d,
            verdict, boot_clock) -> CalibrationResult:
    """Errors, bootstrap, the failure rules and the result, at the profile's best lattice."""
    cfg, notes = obj.cfg, verdict.notes
    resamples, clock = boot_clock
    w_s, ws_err = ws
    table, points, h_range, scale, fixed = scan
    k = int(np.argmin(table["chi2_tot"].to_numpy(float)))
    best_row = table.iloc[k].to_dict()
    H, ratio, gamma0 = int(best_row["H_tilde"]), best_row["ratio"], best_row["gamma0"]
    best = obj.curve(H, ratio, gamma0)
    s = obj.best_scale(best)
    n_par = 1 + int(cfg.fit_gamma0) + int(cfg.fit_strain_scale)
    dof = max(obj.g.size - n_par, 1)
    _range_notes(obj, sp, ratio, gamma0, s, notes)
    # seed refits at the best lattice: for a fixed H̃'s a and allowance only (a profile over
    # H̃ holds the model's noise in its seeds at every lattice)
    chi2_best, ratio_err, g0_err, s_err, (seed_std, seed_chi2) = errors(
        obj, sp, H, ratio, gamma0, s, dof, notes, fixed or not math.isfinite(height_d))
    # scanned: the seeds' spread at every lattice (seed_profile); fixed H̃: the refits'
    allowance = (float(table.attrs["model_allowance"]) if "model_allowance" in table.attrs
                 and not fixed else refit_allowance(seed_chi2, scale))
    clock["errors"] = time.perf_counter()
    boot = bootstrap(obj, target, H, w_stationary_d, [], resamples)
    clock["bootstrap"] = time.perf_counter()
    if not best.stationary_ok:
        notes.append("the best model run is not stationary by the band-model test")
    # the amplitude's a, w_s/(w̃_s f_tail): the profile's a_amplitude_d at the best lattice
    a_amp, a_err = _a_error(obj, data, w_s, best, s, boot, H, ratio, gamma0,
                            _quote(ratio_err, boot_std(boot, "ratio"), seed_std))
    iv = _intervals(obj, table, points, h_range, fixed, height_d, best_row, a_amp, a_err,
                    scale, allowance)
    # each at least its curvature error (profile.at_least); not widened by the seed refits'
    # spread: the thresholds hold the model's noise (docs/science/calibration.rst, "Coverage")
    iv["ratio"] = at_least(iv["ratio"], ratio_err, cfg.ratio_bounds)
    if cfg.fit_strain_scale:
        iv["strain_scale"] = at_least(iv["strain_scale"], s_err, cfg.strain_scale_bounds)
    if cfg.fit_gamma0:
        iv["gamma0"] = at_least(iv["gamma0"], g0_err, cfg.gamma0_bounds)
    clock["intervals"] = time.perf_counter()
    obj.finish()
    _interval_notes(iv, notes)
    if len(table) > 1:  # a profile over H̃: what its measured coverage says
        if note := coverage_note("profile", cfg.R):
            notes.append(note)
    a = iv["a_d"]["best"]
    verdict.height(H, best_row["mismatch_lattice"], best_row["sigma_mismatch"],
                   cfg.height_tolerance_sigma, cfg.max_height_mismatch,
                   obj.w_s / height_d if math.isfinite(height_d) else math.nan,
                   _height_reach(obj, table, height_d))
    verdict.below_first_event(obj.n_below(best, s), obj.g.size, s * best.gamma_first, H,
                              cfg.max_below_first_event)
    verdict.chi2(chi2_best, dof, obj.weighted, cfg.max_chi2_red)
    verdict.settle()
    chi2_red = chi2_best / dof
    curve_df, model_df = _tables(obj, data, best, s, a, chi2_red)
    g0 = iv.get("gamma0")
    return CalibrationResult(
        ratio=ratio, ratio_err=float(ratio_err), ratio_seed_std=seed_std,
        ratio_boot_std=boot_std(boot, "ratio"), ratio_err_total=half_width(iv["ratio"]),
        gamma0=float(gamma0), gamma0_err=half_width(g0) if g0 else math.nan,
        fit_gamma0=cfg.fit_gamma0, strain_scale=float(s),
        strain_scale_err=half_width(iv["strain_scale"]) if cfg.fit_strain_scale else math.nan,
        fit_strain_scale=cfg.fit_strain_scale, gamma_first_event=float(s * best.gamma_first),
        n_below_first_event=obj.n_below(best, s),
        H_tilde=int(H), H_tilde_err=half_width(iv["H_tilde"]) if not fixed else math.nan,
        a_d=float(a), a_err_d=half_width(iv["a_d"]),
        w_stationary_d=float(w_s), w_s_model=float(best.w_s),
        height_d=height_d, height_mismatch=float(H * a_amp - height_d),
        chi2=float(chi2_best), dof=int(dof), chi2_red=float(chi2_red), weighted=obj.weighted,
        reliable=verdict.reliable, failures=list(verdict.failures),
        n_realizations=target.n_realizations, n_boot=0 if boot is None else len(boot),
        bootstrap=[] if boot is None else boot.to_dict("records"),
        params=dict(best.params), curve=curve_df, model=model_df,
        landscape=obj.rows_frame(), history=table.to_dict("records"),
        n_eval=obj.n_eval, cache_hits=cache.hits, notes=notes,
        config={k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.model_dump().items()},
        intervals=iv, profile=table, w_stationary_err_d=float(ws_err), chi2_scale=float(scale),
        model_allowance=float(allowance),
        timings=_stages(clock) | ({"profile_survey": round(table.attrs["survey_s"], 3)}
                                  if "survey_s" in table.attrs else {}),
        H_tilde_scanned=[int(v) for v in h_range],
    )


def _stages(clock: dict) -> dict:
    """Wall seconds of each stage: the resamples (pooling), the profile, the errors at the
    best lattice (curvature and seed refits), the bootstrap refits and the intervals."""
    keys = list(clock)
    return {k: round(clock[k] - clock[p], 3) for p, k in zip(keys, keys[1:], strict=False)}


def _height_reach(obj, table, height_d) -> str:
    """What the scanned lattices give for w_s/H (a = H/H̃): their range of w̃_s f_tail/H̃, the
    height condition's (:func:`~.scan._height`; "" without a height)."""
    if not math.isfinite(height_d):
        return ""
    q = table["w_s_model"] * table["f_tail"] / table["H_tilde"]
    return (f"over the scanned H̃ = {int(table['H_tilde'].min())}..{int(table['H_tilde'].max())}"
            f" the model gives w_s/H = w̃_s f_tail/H̃ = {q.min():.3f}–{q.max():.3f}")
