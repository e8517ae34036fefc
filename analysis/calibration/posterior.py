"""A posterior over (σ_r/m_r, s, H̃, a) from a calibration's cached model evaluations.

No new model run: the curves are those the calibration evaluated at its seed (every lattice
the height scan visited, the coarse grid and the refinement points; read back from its
:class:`~analysis.calibration.model.ModelCache`).  On a weighted grid

- σ_r/m_r: ``n_ratio`` points between the evaluated ratios of each lattice, the model curve
  (shape ``f``, its ensemble error and slope) linearly interpolated between the two evaluated
  neighbours;
- log s: ``n_scale`` points over the configured range (s by rescaling γ: free);
- H̃: the scanned lattices, each standing for its cell of ±½ row (cut at the range's bounds):
  H̃ is continuous, as in the profile's interpolation between lattices, so a central interval
  is not widened to whole lattices (measured: the discrete one over-covered);

the likelihood is ``exp(−χ²/(2 c) − ½ (m/σ_m)²)``, the profile's χ²_tot
(:mod:`~analysis.calibration.profile`):

- χ² is the calibration's own (:meth:`_Objective.chi2_at`: the curve's ``w_err``, the model's
  ensemble error ``w_s σ_f`` and the γ error through the slope, in the variance; the model
  normalised at the data's tail strains, :meth:`_Objective.shape`), and
  ``c = max(χ²_min/dof, 1)`` scales the errors by χ²/dof where it exceeds 1, as the profile's
  intervals do;
- the height term: mismatch ``m = H̃ − H·w̃_s f_tail/w_s`` in rows (``f_tail`` the model's
  mean w̃/w̃_s at the data's tail strains, where w_s was measured, at each s), ``σ_m =
  (H·w̃_s f_tail/w_s) · hypot(σ(w̃_s)/w̃_s, σ(w_s)/w_s)`` with the result's
  ``w_stationary_err_d`` (the bootstrap's spread of w_s); none when H̃ was fixed.

Priors: uniform in σ_r/m_r, in log s and over the scanned lattices.  Samples are drawn from the
grid cells by weight (uniform within a cell); ``a = H/H̃`` (as the profile's; without a
height, ``w_s/(w̃_s f_tail)`` with the stationary width's own error).  With a fitted γ0 the
grid has a log γ0 axis and χ² is interpolated linearly over the scattered evaluated
(σ_r/m_r, log γ0) points (:class:`scipy.interpolate.LinearNDInterpolator`).  Intervals:
the samples' central 68/95 % ranges, one-sided and identifiable by the profile's rules
(:func:`~analysis.calibration.profile.interval_entry`).

The model curves of one lattice share the calibration's seed (common random numbers), so their
own noise is one smooth error of the whole curve that the per-point model error ``σ_f`` in
the variance does not describe.  The profile measures it by further model seeds at every
lattice; the posterior takes the same (:func:`_model_noise`): each lattice's log-likelihood is
shifted by half the offset of its seed-mean χ²_tot from the fit's seed's, and the whole
log-likelihood is divided by the profile's 68 % threshold ``t68(allowance)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.interpolate import LinearNDInterpolator

from analysis.calibration.config import CalibrationConfig
from analysis.calibration.coverage import coverage_note
from analysis.calibration.data import validate_curve
from analysis.calibration.model import ModelCache, _band_params, model_curve
from analysis.calibration.objective import _Objective, tail_mask
from analysis.calibration.profile import PARAM_DISPLAY, interval_entry, mirrored, thresholds

__all__ = ["Posterior", "posterior"]

#: Samples drawn from the weighted grid.
N_SAMPLES = 20_000

@dataclass
class Posterior:
    """Weighted samples of the calibration's parameters and their intervals.

    Attributes
    ----------
    samples : pandas.DataFrame
        Columns ``ratio``, ``strain_scale``, ``H_tilde``, ``a_d`` (and ``gamma0`` when fitted).
    intervals : dict
        Name -> ``{"best", "lo68", "hi68", "lo95", "hi95", "one_sided", "identifiable"}``
        (``best`` the posterior median, H̃ continuous in cells of ±½ row; ``one_sided`` ``"lower"`` /
        ``"upper"`` when the 95 % interval reaches that end of the searched range).
    lattice_probability : dict
        H̃ -> posterior probability.
    temperature : float
        The χ² scale T.
    """

    samples: pd.DataFrame
    intervals: dict
    lattice_probability: dict
    temperature: float
    notes: list = field(default_factory=list)

    def corner(self, path, truths: dict | None = None):
        """Write the corner plot of the samples to ``path`` (PNG)."""
        import corner
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        cols = [c for c in ("ratio", "strain_scale", "gamma0", "H_tilde", "a_d")
                if c in self.samples]
        labels = {k: n + (f" [{u}]" if u else "") for k, (n, u, _) in PARAM_DISPLAY.items()}
        x = self.samples[cols].to_numpy(float)
        # a parameter with one value (one lattice: H̃ and a = H/H̃) gets a small range
        rng = [0.999 if x[:, i].min() < x[:, i].max() else
               (x[0, i] - 0.5, x[0, i] + 0.5) if c == "H_tilde" else
               (x[0, i] * 0.99 - 1e-9, x[0, i] * 1.01 + 1e-9) for i, c in enumerate(cols)]
        fig = corner.corner(x, labels=[labels[c] for c in cols], range=rng,
                            quantiles=[0.16, 0.5, 0.84], show_titles=True,
                            truths=None if truths is None else [truths.get(c) for c in cols])
        fig.savefig(path, dpi=90)
        plt.close(fig)
        return Path(path)


def _curves(res, cfg, obj, cache):
    """{H̃: [(ratio, γ0, ModelCurve), ...]} of the calibration's evaluations at its seed."""
    land = res.landscape
    land = land[land["seed"] == cfg.seed]
    out: dict[int, list] = {}
    for (H, r, g0), _ in land.groupby(["H_tilde", "ratio", "gamma0"]):
        p = _band_params(cfg, int(H), float(r), float(g0), obj.cover)
        out.setdefault(int(H), []).append(
            (float(r), float(g0), model_curve(p, cfg.seed, obj.cover, cache)))
    return out


def _amplitudes(obj, m, scales) -> np.ndarray:
    """The model's amplitude ``w̃_s·f_tail`` of curve ``m`` per strain scale
    (:meth:`_Objective.amplitude`: the profile's height term compares the data's tail mean
    with it)."""
    return np.array([obj.amplitude(m, s) for s in scales])


def _chi2_grid_1d(obj, cands, ratios, scales):
    """χ²[ratio, s], the model's tail amplitude ``w̃_s·f_tail`` [ratio, s] and the relative
    error of w̃_s [ratio] of the curves interpolated linearly in σ_r/m_r."""
    cands = sorted(cands, key=lambda c: c[0])
    rr = np.array([c[0] for c in cands])
    keep = np.concatenate([[True], np.diff(rr) > 1e-12])
    cands = [c for c, k in zip(cands, keep, strict=True) if k]
    rr = rr[keep]
    g = obj.g
    F = np.empty((len(cands), scales.size, g.size))
    FE, SL = np.empty_like(F), np.empty_like(F)
    for k, (_, _, m) in enumerate(cands):
        for j, s in enumerate(scales):
            F[k, j], FE[k, j] = obj.shape(m, g, s)
            SL[k, j] = m.slope_at(g, s) * obj.tail_norm(m, s)
    amp = np.array([_amplitudes(obj, c[2], scales) for c in cands])
    rel = np.array([c[2].w_s_err / c[2].w_s for c in cands])
    idx = np.clip(np.searchsorted(rr, ratios, side="right") - 1, 0, rr.size - 2)
    t = np.clip((ratios - rr[idx]) / (rr[idx + 1] - rr[idx]), 0.0, 1.0)[:, None, None]
    f = (1 - t) * F[idx] + t * F[idx + 1]
    fe = (1 - t) * FE[idx] + t * FE[idx + 1]
    sl = (1 - t) * SL[idx] + t * SL[idx + 1]
    if obj.weighted:
        var = obj.e ** 2 + (obj.w_s * fe) ** 2 + (obj.w_s * sl * obj.ge) ** 2
    else:
        var = np.ones_like(f)
    c2 = np.sum((obj.w - obj.w_s * f) ** 2 / var, axis=-1)
    t2, t1 = t[:, :, 0], t[:, 0, 0]
    return (c2, (1 - t2) * amp[idx] + t2 * amp[idx + 1],
            (1 - t1) * rel[idx] + t1 * rel[idx + 1])


def _chi2_grid_2d(obj, cands, ratios, lg0, scales):
    """χ²[ratio, log γ0, s], the tail amplitude [ratio, log γ0, s] and w̃_s's relative error
    [ratio, log γ0], interpolated linearly over the scattered evaluations."""
    pts = np.array([[c[0], math.log(c[1])] for c in cands])
    c2 = np.array([[obj.chi2_at(c[2], s) for s in scales] for c in cands])
    amp = np.array([_amplitudes(obj, c[2], scales) for c in cands])
    rel = np.array([c[2].w_s_err / c[2].w_s for c in cands])
    R, G = np.meshgrid(ratios, lg0, indexing="ij")
    q = np.column_stack([R.ravel(), G.ravel()])
    shape = R.shape + (scales.size,)
    c2i = LinearNDInterpolator(pts, c2, fill_value=np.inf)(q).reshape(shape)
    ampi = LinearNDInterpolator(pts, amp, fill_value=np.nan)(q).reshape(shape)
    reli = LinearNDInterpolator(pts, rel, fill_value=np.nan)(q).reshape(R.shape)
    return c2i, ampi, reli


def _ws_error(res, obj_data) -> float:
    """σ of the data's stationary width: the bootstrap's spread, else the tail's SE."""
    boot = [b["w_stationary_d"] for b in (res.bootstrap or [])]
    if len(boot) >= 2:
        return float(np.std(boot, ddof=1))
    tail = obj_data["w"][tail_mask(obj_data["gamma"])]
    return float(tail.std(ddof=1) / math.sqrt(len(tail))) if len(tail) > 1 else 0.0


def posterior(res, curve, config: CalibrationConfig | None = None, cache_dir=None, *,
              cache: ModelCache | None = None, n_ratio: int = 121, n_scale: int = 161,
              n_gamma0: int = 41, seed: int = 0) -> Posterior:
    """The posterior of a calibration from its cached evaluations.

    Parameters
    ----------
    res : CalibrationResult
    curve : pandas.DataFrame or CalibrationTarget or None
        What was calibrated (the same points: ``gamma_min`` of the config applies); None
        takes the data from ``res.curve``.
    config : CalibrationConfig, optional
        The calibration's settings (default: ``res.config``).
    cache_dir : path-like, optional
        The calibration's model cache (or pass ``cache``).
    n_ratio, n_scale, n_gamma0 : int
        Grid points of σ_r/m_r (per lattice), log s and log γ0.
    seed : int
        Seed of the sampling.

    Returns
    -------
    Posterior

    Raises
    ------
    ValueError
        The result has fewer than 2 evaluated ratios at any lattice.
    """
    cfg = config or CalibrationConfig(**{k: tuple(v) if isinstance(v, list) else v
                                         for k, v in res.config.items()})
    cache = cache or ModelCache(cache_dir)
    if curve is None:  # the result's own table: the data on their γ, as calibrated
        curve = res.curve[[c for c in ("gamma", "w", "w_err", "gamma_err")
                           if c in res.curve]].copy()
        if not res.weighted:
            curve["w_err"] = np.nan
    full = validate_curve(getattr(curve, "curve", curve))
    data = full
    if cfg.gamma_min > 0:
        data = full[full["gamma"].to_numpy(float) >= cfg.gamma_min].reset_index(drop=True)
    g = full["gamma"].to_numpy(float)  # normalised at the whole curve's tail, as calibrated
    obj = _Objective(data, res.w_stationary_d, cfg, cache, None, g_tail=g[tail_mask(g)])
    by_h = _curves(res, cfg, obj, cache)
    lo_s, hi_s = cfg.strain_scale_bounds
    scales = (np.exp(np.linspace(math.log(lo_s), math.log(hi_s), n_scale))
              if cfg.fit_strain_scale else np.array([cfg.strain_scale]))
    sp = {}
    for H, cands in sorted(by_h.items()):
        rr = sorted({c[0] for c in cands})
        if len(rr) < 2:
            raise ValueError(f"posterior: {len(rr)} evaluated σ_r/m_r at H̃ = {H}; at least "
                             f"2 are needed (was the calibration run with this cache?)")
        ratios = np.linspace(min(rr), max(rr), n_ratio)
        if cfg.fit_gamma0:
            lg = np.linspace(*np.log(cfg.gamma0_bounds), n_gamma0)
            sp[H] = (ratios, lg, *_chi2_grid_2d(obj, cands, ratios, lg, scales))
        else:
            c2, amp, rel = _chi2_grid_1d(obj, cands, ratios, scales)
            sp[H] = (ratios, np.array([math.log(cfg.gamma0)]) if cfg.gamma0 > 0 else
                     np.array([-np.inf]), c2[:, None, :], amp[:, None, :], rel[:, None])
    return _sample(res, cfg, obj, data, sp, scales, seed)


def _height_logl(H, hd, amp, rel, ws, ws_err):
    """−½ (mismatch/σ)² of the height condition at H̃ = ``H`` (the profile's height term:
    ``amp`` the model's tail amplitude w̃_s·f_tail, ``rel`` the relative error of w̃_s;
    0 when the height is unknown)."""
    if not math.isfinite(hd):
        return np.zeros_like(amp)
    q = hd * amp / ws
    sig = q * np.hypot(rel, ws_err / ws)
    with np.errstate(divide="ignore", invalid="ignore"):
        term = np.where(sig > 0, ((H - q) / sig) ** 2, np.where(H == q, 0.0, np.inf))
    return -0.5 * term


def _model_noise(res) -> tuple[dict, float]:
    """The profile's model-noise treatment (:mod:`~analysis.calibration.fit`): per lattice the
    offset of its seed-mean χ²_tot from the fit's seed's (the cached curves carry that seed's
    noise), and the tempering ``t68(allowance)``, the profile's 68 % threshold
    (:func:`~analysis.calibration.profile.thresholds`: χ²₁ plus the model's normal noise of a
    difference of two lattices' χ²_tot, σ = allowance), so that the posterior's 68 % region of
    Δχ² is the profile's."""
    prof = getattr(res, "profile", None)
    offset = ({int(h): float(o) for h, o in zip(prof["H_tilde"], prof["seed_offset"],
                                                strict=True)}
              if prof is not None and "seed_offset" in prof else {})
    allowance = float(getattr(res, "model_allowance", 0.0) or 0.0)
    return offset, thresholds(max(allowance, 0.0))["68"]


def _sample(res, cfg, obj, data, sp, scales, seed) -> Posterior:
    """Weights on the grid of every lattice, samples, intervals."""
    n_par = 1 + int(cfg.fit_gamma0) + int(cfg.fit_strain_scale)
    dof = max(obj.g.size - n_par, 1)
    c2min = min(float(np.min(v[2])) for v in sp.values())
    T = max(c2min / dof, 1.0) if obj.weighted else max(c2min / dof, 1e-12)
    ws = obj.w_s
    ws_err = getattr(res, "w_stationary_err_d", math.nan)
    if not math.isfinite(ws_err):
        ws_err = _ws_error(res, data)
    hd = res.height_d
    offset, temper = _model_noise(res)
    blocks, logs = [], []
    for H, (ratios, lg, c2, wsm, wse) in sp.items():
        logl = -(c2 - c2min) / (2.0 * T) + _height_logl(H, hd, wsm, wse[..., None], ws, ws_err)
        logl = (logl - 0.5 * offset.get(int(H), 0.0)) / temper
        blocks.append((H, ratios, lg, logl, wsm))
        logs.append(float(np.max(logl)))
    top = max(logs)
    if not math.isfinite(top):
        raise ValueError("posterior: every grid point has zero weight")
    lat_p = {}
    for k, (H, ratios, lg, logl, wsm) in enumerate(blocks):
        w = np.exp(logl - top)
        w[~np.isfinite(w)] = 0.0
        blocks[k] = (H, ratios, lg, w, wsm)
        lat_p[H] = float(w.sum())
    tot = sum(lat_p.values())
    rng = np.random.default_rng(seed)
    flat = np.concatenate([b[3].ravel() for b in blocks])
    pick = rng.choice(flat.size, size=N_SAMPLES, p=flat / tot)
    cols = {"ratio": [], "gamma0": [], "strain_scale": [], "H_tilde": [], "ws_model": []}
    start = 0
    dls = np.diff(np.log(scales))[0] if scales.size > 1 else 0.0
    for H, ratios, lg, w, wsm in blocks:
        sel = pick[(pick >= start) & (pick < start + w.size)] - start
        start += w.size
        i, j, k = np.unravel_index(sel, w.shape)
        dr = ratios[1] - ratios[0]
        cols["ratio"].append(ratios[i] + rng.uniform(-0.5, 0.5, i.size) * dr)
        cols["gamma0"].append(np.exp(lg[j]) if np.all(np.isfinite(lg)) else np.zeros(i.size))
        cols["strain_scale"].append(scales[k] * np.exp(rng.uniform(-0.5, 0.5, i.size) * dls))
        # H̃ continuous, as the profile's (linear between lattices): a lattice stands for the
        # cell of H̃ within half a row of it, cut at the range's bounds
        cell = (max(H - 0.5, cfg.H_tilde_range[0]), min(H + 0.5, cfg.H_tilde_range[1]))
        cols["H_tilde"].append(rng.uniform(*cell, i.size))
        cols["ws_model"].append(wsm[i, j, k])
    smp = pd.DataFrame({k: np.concatenate(v) for k, v in cols.items()})
    wsm = smp.pop("ws_model")
    # a = H/H̃ when the height is known (the profile's), else the amplitude's
    # w_s/(w̃_s f_tail) with the stationary width's own error
    smp["a_d"] = (hd / smp["H_tilde"] if math.isfinite(hd)
                  else (ws + ws_err * rng.standard_normal(len(smp))) / wsm)
    smp["ratio"] = smp["ratio"].clip(*cfg.ratio_bounds)
    if not cfg.fit_gamma0:
        smp = smp.drop(columns="gamma0")
    lp = {h: lat_p[h] / tot for h in sorted(lat_p)}
    # one-sidedness against what the profile scanned (a survey leaves lattices out here)
    scanned = getattr(res, "H_tilde_scanned", None) or (min(lat_p), max(lat_p))
    iv = _intervals(smp, cfg, hd, tuple(scanned))
    note = coverage_note("posterior", cfg.R)
    return Posterior(samples=smp, intervals=iv, lattice_probability=lp, temperature=float(T),
                     notes=[note] if note else [])


def _quantiles(x) -> dict:
    return {p: float(np.quantile(x, p)) for p in (0.025, 0.16, 0.5, 0.84, 0.975)}


def _one_sided_cells(e: dict, scanned) -> dict:
    """H̃'s entry made one-sided when a 95 % end lies in the cell of the lowest or the highest
    scanned lattice (within half a row of it: the data do not exclude the range's end, as
    the profile's rule says of an interval that reaches a bound); that end is then the bound
    (the lowest lattice, or the top of the highest lattice's cell)."""
    lo, hi = scanned
    at_lo, at_hi = e["lo95"] < lo + 0.5, e["hi95"] > hi - 0.5
    if not (at_lo or at_hi):
        return e
    out = dict(e, one_sided="both" if at_lo and at_hi else "lower" if at_lo else "upper",
               identifiable=False)
    for lev in ("68", "95"):
        if at_lo and e[f"lo{lev}"] < lo + 0.5:
            out[f"lo{lev}"] = float(lo)
    return out


def _intervals(smp: pd.DataFrame, cfg: CalibrationConfig, hd: float, scanned) -> dict:
    """The samples' central 68/95 % intervals in the profile's entry shape
    (:func:`~analysis.calibration.profile.interval_entry`: its one-sidedness and
    identifiability rules; H̃'s one-sided by :func:`_one_sided_cells`); a's ``H/H̃`` of
    H̃'s."""

    def entry(col, bounds, best=None, log=False):
        x = smp[col].to_numpy(float)
        q = _quantiles(np.log(x) if log else x)
        if log:
            q = {k: float(np.exp(v)) for k, v in q.items()}
        return interval_entry(q[0.5] if best is None else best, (q[0.16], q[0.84]),
                              (q[0.025], q[0.975]), bounds)

    h_lo, h_hi = cfg.H_tilde_range
    iv = {"ratio": entry("ratio", cfg.ratio_bounds),
          "strain_scale": entry("strain_scale", cfg.strain_scale_bounds, log=True)}
    if not cfg.fit_strain_scale:
        v = float(cfg.strain_scale)
        iv["strain_scale"] = interval_entry(v, (v, v), (v, v), (v, v), fixed=True)
    # continuous (cells of ±½ row): the median; one-sided by the end cells
    iv["H_tilde"] = _one_sided_cells(entry("H_tilde", (h_lo, h_hi)), scanned)
    if math.isfinite(hd):
        iv["a_d"] = mirrored(iv["H_tilde"], lambda h: hd / h, (hd / h_hi, hd / h_lo))
    else:
        iv["a_d"] = entry("a_d", (0.0, math.inf))
    if cfg.fit_gamma0:
        iv["gamma0"] = entry("gamma0", cfg.gamma0_bounds, log=True)
    return iv
