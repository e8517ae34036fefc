"""Joint calibration of several depths of one material: one a, one σ_r/m_r.

The band model says the lattice length a and the refresh distribution are properties of the
material, not of the cell: cells of depths H_i share them, with ``H̃_i = H_i/a``.
:func:`calibrate_joint` profiles over a::

    χ²_tot(a, r) = Σ_i  χ²_i(H_i/a, r) / c_i + ((H̃_i − H_i w̃_s f_tail(H̃_i, r)/w_s,i) / σ_i)²

with, per target, the shape's χ² (profiled over its own strain scale s_i: s is the model's
displacement per event and absorbs how each run's strain is counted, so it is not shared),
``c_i = max(1, min χ²_i/dof_i)`` and the height term of :mod:`~analysis.calibration.profile`.
H̃_i is not an integer: χ²_i, w̃_s f_tail and s_i are interpolated linearly in H̃ between the two
lattices around it (the model runs on integer lattices only).  σ_r/m_r runs over a grid of
``2 n_grid − 1`` points shared by every lattice; the profile in σ_r/m_r at each a is the grid's
minimum.  γ0 is fixed (not fitted) here.

Intervals (Δχ² = 1, 3.84) of a and σ_r/m_r from the profile; H̃_i's are ``H_i``/a's.  Whether
one a fits all depths: ``Δχ² = χ²_tot,joint − Σ_i χ²_tot,i`` (each target's own best on the
same tables) against χ² with ``2 (n − 1)`` degrees of freedom (a and σ_r/m_r shared instead of
per target).

Model noise as in the single calibration (:func:`~analysis.calibration.profile.seed_profile`,
the same code): with ``n_seed_boot`` > 0 each depth's best point of every lattice is refitted
with the further model seeds; the lattice's χ²_tot is their mean (its offset from the fit's
seed's value is interpolated in H̃ like the tables and added to the depth's χ²_tot), and the
depth's model-noise allowance is the σ of a difference of two lattices' means.  The joint
χ²_tot is a sum over the depths, so its allowance is ``sqrt(Σ allowance_i²)`` and the
intervals' thresholds are :func:`~analysis.calibration.profile.thresholds` of it.  σ(w_s)
is the bootstrap's spread times ``√(N/(N − 1))`` for N realizations
(:func:`~analysis.calibration.bootstrap.stationary_error`), as in the single calibration.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from analysis.calibration.bootstrap import draws, stationary_error
from analysis.calibration.config import CalibrationConfig, scan_top
from analysis.calibration.coverage import joint_note, joint_null_p
from analysis.calibration.data import validate_curve
from analysis.calibration.model import ModelCache
from analysis.calibration.objective import _Objective, _Space, tail_mask
from analysis.calibration.profile import interval_entry, noisy_chi2_sf, seed_profile, thresholds
from analysis.calibration.target import as_target
from splitbase.files import json_clean

__all__ = ["JointResult", "JointTarget", "calibrate_joint"]

#: Points of the a grid per lattice step of the shallowest target (the profile in a).
_A_PER_ROW = 20


@dataclass
class JointTarget:
    """One depth of a joint calibration.

    Parameters
    ----------
    curve : pandas.DataFrame or CalibrationTarget
        The measured w(γ) (as for :func:`~analysis.calibration.calibrate`).
    height_d : float
        Its filling height H_i [d] (> 0).
    w_stationary_d : float, optional
        Its stationary width [d] (default: the mean w of the last third of the γ range).
    name : str
        A label.
    """

    curve: object
    height_d: float
    w_stationary_d: float | None = None
    name: str = ""


@dataclass
class JointResult:
    """The joint calibration of several depths.

    Attributes
    ----------
    a_d, ratio : float
        The shared lattice length [d] and σ_r/m_r at the minimum of χ²_tot.
    intervals : dict
        ``a_d``, ``ratio``, ``H_tilde[NAME]`` and ``strain_scale[NAME]`` per target, each as in
        :attr:`CalibrationResult.intervals <analysis.calibration.CalibrationResult>`.
    targets : pandas.DataFrame
        Per target at the joint best: ``name, height_d, H_tilde, strain_scale, chi2_shape,
        dof, c, height_term, mismatch_rows, w_stationary_d, w_stationary_err_d,
        chi2_tot_separate, a_separate_d, ratio_separate``, and ``seed_lattice_lo, _hi``: the
        lattices whose further seeds make its allowance (those its ``H/a`` reaches; −1
        without seeds).
    profile : pandas.DataFrame
        Over the a grid: ``a_d, chi2_tot, ratio`` and per target ``chi2_tot:NAME``.
    curves : pandas.DataFrame
        Data and the joint model on each target's γ: ``name, gamma, w, w_err, w_model``.
    chi2_tot, chi2_separate, delta_chi2, delta_dof, p_value : float
        The joint minimum, the sum of the separate minima, their difference, its degrees of
        freedom and p-value (of Δχ² against χ² with ``delta_dof`` dof plus the model's noise,
        normal with σ = ``model_allowance``: :func:`~analysis.calibration.profile.noisy_chi2_sf`).
    one_a_fits : bool
        ``p_value_null >= 0.05`` where the null is measured
        (:func:`~analysis.calibration.coverage.joint_null_p`: two depths at a measured R),
        else ``p_value >= 0.05``.
    p_value_null : float
        The p-value of Δχ² against the one-a test's measured null (NaN where there is
        none): the nominal ``p_value`` is not calibrated
        (:func:`~analysis.calibration.coverage.joint_note`).
    model_allowance : float
        The model-noise allowance of the joint χ²_tot (0 without seed refits).
    lattices : list of int
        The lattices evaluated.
    n_eval : int
    notes : list of str
    """

    a_d: float
    ratio: float
    intervals: dict
    targets: pd.DataFrame
    profile: pd.DataFrame
    curves: pd.DataFrame
    chi2_tot: float
    chi2_separate: float
    delta_chi2: float
    delta_dof: int
    p_value: float
    one_a_fits: bool
    lattices: list
    n_eval: int = 0
    notes: list = field(default_factory=list)
    config: dict = field(default_factory=dict)
    model_allowance: float = 0.0
    p_value_null: float = math.nan

    def to_dict(self) -> dict:
        """JSON-ready summary (the tables as records)."""
        out = {k: getattr(self, k) for k in ("a_d", "ratio", "intervals", "chi2_tot",
                                             "chi2_separate", "delta_chi2", "delta_dof",
                                             "p_value", "p_value_null", "one_a_fits",
                                             "lattices", "n_eval",
                                             "notes", "config", "model_allowance")}
        out["a_interval"] = [self.intervals["a_d"]["lo68"], self.intervals["a_d"]["hi68"]]
        out["a_interval95"] = [self.intervals["a_d"]["lo95"], self.intervals["a_d"]["hi95"]]
        out["ratio_interval"] = [self.intervals["ratio"]["lo68"],
                                 self.intervals["ratio"]["hi68"]]
        out["ratio_interval95"] = [self.intervals["ratio"]["lo95"],
                                   self.intervals["ratio"]["hi95"]]
        out["targets"] = self.targets.to_dict("records")
        return json_clean(out)

    def summary_lines(self) -> list[str]:
        """Human-readable lines for the CLI."""
        from analysis.calibration.profile import describe

        lines = [describe("a (shared)", self.intervals["a_d"], "d"),
                 describe("σ_r/m_r (shared)", self.intervals["ratio"], "", ".3f")]
        for t in self.targets.itertuples():
            lines.append(f"{t.name}: H = {t.height_d:.3g} d, H̃ = {t.H_tilde:.2f}, s = "
                         f"{t.strain_scale:.3g}, shape χ² = {t.chi2_shape:.1f} / {t.dof} dof, "
                         f"height term {t.height_term:.2f}; alone: a = {t.a_separate_d:.3g} d, "
                         f"σ_r/m_r = {t.ratio_separate:.3f}")
        verdict = "one a fits all depths" if self.one_a_fits else (
            "one a does NOT fit all depths")
        lines.append(f"{verdict}: χ²_tot = {self.chi2_tot:.2f} joint vs {self.chi2_separate:.2f}"
                     f" separate, Δχ² = {self.delta_chi2:.2f} for {self.delta_dof} dof, "
                     f"p = {self.p_value:.3g} (nominal), p_null = {self.p_value_null:.3g} "
                     f"(against the measured null); model-noise allowance "
                     f"{self.model_allowance:.2f};  {self.n_eval} model evaluations")
        return lines + [f"note: {n}" for n in self.notes]


class _Depth:
    """One target's data, objective and tables ``{H̃: arrays over the ratio grid}``."""

    def __init__(self, jt: JointTarget, cfg, cache, cover, progress, k):
        target = as_target(jt.curve)
        h = float(jt.height_d)
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"target {k} ({jt.name or 'unnamed'}): height_d = {jt.height_d!r} "
                             f"is invalid: allowed a finite filling height > 0 in d")
        self.name = jt.name or f"target{k}"
        data = validate_curve(target.curve, self.name)
        g = data["gamma"]
        tail = data[tail_mask(g)]
        self.w_s = float(jt.w_stationary_d) if jt.w_stationary_d else float(tail["w"].mean())
        res, _ = draws(target, cfg, jt.w_stationary_d)
        self.ws_err = stationary_error(data, res, self.w_s, target.n_realizations)
        self.g_tail = tail["gamma"].to_numpy(float)  # where w_s was measured
        self.data = data[g.to_numpy(float) >= cfg.gamma_min].reset_index(drop=True)
        if len(self.data) < 5:
            raise ValueError(f"{self.name}: fewer than 5 points at gamma >= {cfg.gamma_min:g}")
        self.H = h
        self.obj = _Objective(self.data, self.w_s, cfg, cache, progress, cover=cover,
                              g_tail=self.g_tail)
        n_par = 1 + int(cfg.fit_strain_scale)
        self.dof = max(len(self.data) - n_par, 1)
        self.tab: dict[int, dict] = {}
        self.offset: dict[int, float] = {}  # seed mean − fit's seed's χ²_tot per lattice
        self.allowance = 0.0
        self.seeded: list[int] = []  # the lattices refitted with the further seeds

    def add(self, H: int, curves) -> None:
        """The shape χ² (min over s), s and w̃_s of the lattice's curves on the ratio grid."""
        prof = [self.obj.profile(m) for m in curves]  # (each curve's χ² is cheap: no run)
        # the model's amplitude at the data's tail strains (as in the single calibration)
        self.tab[H] = {"chi2": np.array([p[0] for p in prof]),
                       "s": np.array([p[1] for p in prof]),
                       "ws": np.array([self.obj.amplitude(m, p[1]) for m, p in zip(
                           curves, prof, strict=True)]),
                       "ws_err": np.array([m.w_s_err for m in curves])}

    def scale(self) -> float:
        red = min(float(t["chi2"].min()) for t in self.tab.values()) / self.dof
        return max(red, 1.0) if self.obj.weighted else max(red, 1e-12)

    def at(self, Ht: float, c: float) -> dict:
        """χ²_tot terms over the ratio grid at continuous H̃ (linear between lattices)."""
        lo = int(math.floor(Ht))
        hi = lo + 1 if lo + 1 in self.tab else lo
        f = Ht - lo if hi != lo else 0.0
        A, B = self.tab[lo], self.tab[hi]
        mix = {k: (1 - f) * A[k] + f * B[k] for k in A}
        hterm, mis = self.height(Ht, mix["ws"], mix["ws_err"])
        off = (1 - f) * self.offset.get(lo, 0.0) + f * self.offset.get(hi, 0.0)
        return {"shape": mix["chi2"] / c, "height": hterm, "tot": mix["chi2"] / c + hterm + off,
                "s": mix["s"], "chi2": mix["chi2"], "mis": mis}

    def height(self, Ht, ws, ws_err):
        """The height term and the mismatch in rows of model amplitude(s) ``ws`` at H̃."""
        q = self.H * ws / self.w_s
        sig = q * np.hypot(ws_err / ws, self.ws_err / self.w_s)
        return ((Ht - q) / sig) ** 2, Ht - q

    def seed_average(self, r: np.ndarray, cfg, lattices) -> None:
        """The best point of every lattice this depth reaches (``lattices``: floor and ceil of
        ``H/a`` over the a grid) refitted with the further model seeds: :attr:`offset` and
        :attr:`allowance` (:func:`seed_profile`); nothing without them.

        Only the reached ones: the tables hold every depth's lattices, and a lattice the depth
        never reaches has a large height term whose seed spread is large too.  Pooled into the
        allowance it inflated it (measured on the glass beads at 15.6 and 24 d, R = 256: the
        shallow depth's 21.9 with its unreached H̃ = 16–24, against 5.3 in its own
        calibration), and its seed runs are the costliest."""
        if cfg.n_seed_boot <= 0:
            return
        c = self.scale()
        lattices = sorted(int(h) for h in lattices)
        self.seeded = lattices
        best, seeds = [], []
        self.obj.expect(cfg.n_seed_boot * len(lattices))
        for H in lattices:
            t = self.at(H, c)
            k = int(np.argmin(t["tot"]))
            best.append({"chi2": float(t["chi2"][k]), "height_term": float(t["height"][k])})
            vals = []
            for seed in range(cfg.seed + 1, cfg.seed + 1 + cfg.n_seed_boot):
                c2 = self.obj.chi2(H, float(r[k]), cfg.gamma0, seed=seed)
                m, s = self.obj.last_curve, self.obj.rows[-1]["strain_scale"]
                ws = self.obj.amplitude(m, s)
                vals.append((c2, float(self.height(H, ws, m.w_s_err)[0])))
            seeds.append(vals)
        mean, self.allowance = seed_profile(best, seeds, c)
        tot0 = [b["chi2"] / c + b["height_term"] for b in best]
        self.offset = {H: float(v - v0) for H, v, v0 in zip(lattices, mean, tot0, strict=True)}


def _vertex(r: np.ndarray, q: np.ndarray) -> tuple[float, float, int]:
    """Minimum of ``q`` over the grid ``r`` (the grid point: a parabola through a noisy
    model χ² with a steep side can dip far below every evaluated value)."""
    k = int(np.argmin(q))
    return float(r[k]), float(q[k]), k


def _needed(depths, a_grid) -> set[int]:
    """The lattices the a grid needs (floor and ceil of every H_i/a)."""
    out = set()
    for d in depths:
        for a in a_grid:
            h = d.H / a
            out |= {int(math.floor(h)), int(math.ceil(h))}
    return out


def _profile(depths, a_grid, r) -> pd.DataFrame:
    """χ²_tot's profile over the a grid (min over the ratio grid) of ``depths``."""
    cs = [d.scale() for d in depths]
    rows = []
    for a in a_grid:
        per = [d.at(d.H / a, c)["tot"] for d, c in zip(depths, cs, strict=False)]
        x, v, _ = _vertex(r, np.sum(per, axis=0))
        row = {"a_d": float(a), "chi2_tot": v, "ratio": x}
        for d, t in zip(depths, per, strict=False):
            row[f"chi2_tot:{d.name}"] = float(np.interp(x, r, t))
        rows.append(row)
    return pd.DataFrame(rows)


def _allowance(depths) -> float:
    """The joint χ²_tot's model-noise allowance: the depths' in quadrature."""
    return math.sqrt(sum(d.allowance ** 2 for d in depths))


def _ratio_interval(depths, a_grid, r, tot_min) -> dict:
    """σ_r/m_r's intervals: the ratio grid's profile (min over a) below min + Δ."""
    from analysis.calibration.profile import _crossings

    cs = [d.scale() for d in depths]
    q = np.full_like(r, np.inf)
    for a in a_grid:
        tot = sum(d.at(d.H / a, c)["tot"] for d, c in zip(depths, cs, strict=False))
        q = np.minimum(q, tot)
    return {lev: _crossings(r, q, tot_min + dv)
            for lev, dv in thresholds(_allowance(depths)).items()}


def calibrate_joint(targets: Sequence[JointTarget], *, config: CalibrationConfig | None = None,
                    cache_dir=None, progress: Callable[[int, int], None] | None = None
                    ) -> JointResult:
    """Calibrate one a and one σ_r/m_r against several depths of one material.

    Parameters
    ----------
    targets : sequence of JointTarget
        At least two depths (curves with their filling heights).
    config : CalibrationConfig, optional
        Settings (``fit_gamma0`` must be False; γ0 is held at ``gamma0``).  The lattices are
        scanned upward from ``H_tilde_range[0]`` for the shallowest target until the profile
        over a has clearly risen past its 95 % threshold or the range's bound is reached.
    cache_dir : path-like, optional
        Model-evaluation cache (shared by the depths: the model curves do not depend on the
        data).
    progress : callable, optional
        ``progress(done, total)`` after each model evaluation.

    Returns
    -------
    JointResult

    Raises
    ------
    ValueError
        Fewer than two targets, a bad height or curve, or ``fit_gamma0``.
    """
    cfg = config or CalibrationConfig()
    if len(targets) < 2:
        raise ValueError(f"calibrate_joint: {len(targets)} target(s); a joint calibration "
                         f"needs at least two depths")
    if cfg.fit_gamma0:
        raise ValueError("calibrate_joint: fit_gamma0 is not supported (γ0 is held fixed)")
    cache = ModelCache(cache_dir)
    cover = max(float(validate_curve(as_target(t.curve).curve)["gamma"].max()) for t in targets)
    depths = [_Depth(t, cfg, cache, cover, progress, k) for k, t in enumerate(targets)]
    names = [d.name for d in depths]
    if len(set(names)) < len(names):
        raise ValueError(f"calibrate_joint: target names repeat: {names}")
    sp = _Space.of(cfg)
    r = sp.ratio_grid(2 * cfg.n_grid - 1)
    ref = min(d.H for d in depths)
    hmin, hmax = (int(v) for v in cfg.H_tilde_range)
    runner = depths[0].obj  # evaluations counted on one objective: one progress count
    notes: list[str] = []
    # every lattice of the shallowest depth up to floor(H/d) (a >= d) or the range's end, no
    # early stop: the profile is not unimodal (as the single calibration's scan, config.scan_top)
    top = scan_top(hmin + 1, hmax, ref)
    a_grid = np.linspace(ref / top, ref / hmin, _A_PER_ROW * (top - hmin) + 1)
    _evaluate(depths, runner, sorted(_needed(depths, a_grid)), r, cfg)
    prof = _profile(depths, a_grid, r)
    if top == hmax:
        notes.append(f"the profile over a reaches the scanned range's bound H̃ = {hmax} for "
                     f"the shallowest depth")
    else:
        notes.append(f"the profile over a ends at a = {ref / top:.3g} d (H̃ = {top} = floor(H/d) "
                     f"of the shallowest depth: a coarse-graining cell is at least one grain)")
    # a finer σ_r/m_r grid around the best: n_grid points within one coarse step each side
    step = r[1] - r[0]
    x0 = float(prof["ratio"][int(np.argmin(prof["chi2_tot"]))])
    fine = np.linspace(max(x0 - step, sp.r_lo), min(x0 + step, sp.r_hi), 2 * cfg.n_grid + 1)
    r = np.unique(np.round(np.concatenate([r, fine]), 12))
    _evaluate(depths, runner, sorted(depths[0].tab), r, cfg)
    for d in depths:
        d.seed_average(r, cfg, _needed([d], a_grid))
    prof = _profile(depths, a_grid, r)
    runner.finish()
    return _result(depths, prof, a_grid, r, cfg, (ref, hmin, hmax), runner.n_eval, notes)


def _evaluate(depths, runner, lattices, r, cfg) -> None:
    """Model curves of ``lattices`` on the ratio grid ``r`` (cached), and every depth's
    tables of them."""
    for H in lattices:
        if H > 4 * cfg.H_tilde_range[1]:
            raise ValueError(f"calibrate_joint: lattice H̃ = {H} needed (the depths' ratio is "
                             f"too large for H_tilde_range {tuple(cfg.H_tilde_range)})")
        runner.expect(len(r))
        curves = [runner.curve(H, x, cfg.gamma0) for x in r]
        for d in depths:
            d.add(H, curves)


def _depth_row(d, i, cs, prof, a_grid, r, tmin, best, ivs, bounds_a, cfg, depths_all):
    """One target's row at the joint best, its own best alone, its H̃ and s intervals."""
    a = prof["a_d"].to_numpy(float)
    tot = prof["chi2_tot"].to_numpy(float)
    best_a, best_r = best
    ht = d.H / best_a
    t = d.at(ht, cs[i])

    def on_grid(v, x=best_r):
        return float(np.interp(x, r, v))

    alone = _profile([d], a_grid, r)
    ka = int(np.argmin(alone["chi2_tot"]))
    ent = ivs["a_d"]
    ivs[f"H_tilde[{d.name}]"] = interval_entry(
        ht, (d.H / ent["hi68"], d.H / ent["lo68"]), (d.H / ent["hi95"], d.H / ent["lo95"]),
        (d.H / bounds_a[1], d.H / bounds_a[0]))
    s_best = on_grid(t["s"])
    s_at = [on_grid(d.at(d.H / a[m], cs[i])["s"], prof["ratio"][m]) for m in range(len(a))]
    lev = {v: [s for s, q in zip(s_at, tot, strict=False) if q <= tmin + dv] + [s_best]
           for v, dv in thresholds(_allowance(depths_all)).items()}
    ivs[f"strain_scale[{d.name}]"] = interval_entry(
        s_best, (min(lev["68"]), max(lev["68"])), (min(lev["95"]), max(lev["95"])),
        cfg.strain_scale_bounds)
    row = {"name": d.name, "height_d": d.H, "H_tilde": ht, "strain_scale": s_best,
           "chi2_shape": on_grid(t["chi2"]), "dof": d.dof, "c": cs[i],
           "height_term": on_grid(t["height"]), "mismatch_rows": on_grid(t["mis"]),
           "w_stationary_d": d.w_s, "w_stationary_err_d": d.ws_err,
           "model_allowance": d.allowance,
           "seed_lattice_lo": min(d.seeded, default=-1),
           "seed_lattice_hi": max(d.seeded, default=-1),
           "chi2_tot_separate": float(alone["chi2_tot"][ka]),
           "a_separate_d": float(alone["a_d"][ka]),
           "ratio_separate": float(alone["ratio"][ka])}
    return row, _model_on_data(d, ht, best_r, s_best, cfg, r)


def _result(depths, prof, a_grid, r, cfg, rng, n_eval, notes) -> JointResult:
    """Intervals, per-target tables, the separate fits and the goodness-of-fit test."""
    from analysis.calibration.profile import _crossings

    ref, hmin, hmax = rng
    a = prof["a_d"].to_numpy(float)
    tot = prof["chi2_tot"].to_numpy(float)
    k = int(np.argmin(tot))
    best_a, best_r, tmin = float(a[k]), float(prof["ratio"][k]), float(tot[k])
    order = np.argsort(a)
    allowance = _allowance(depths)
    iv_a = {lev: _crossings(a[order], tot[order], tmin + dv)
            for lev, dv in thresholds(allowance).items()}
    # the a grid spans [ref/top, ref/hmin]: a one-sided end is the scan's, or the range's
    bounds_a = (float(a.min()), ref / hmin)
    iv_r = _ratio_interval(depths, a_grid, r, tmin)
    ivs = {"a_d": interval_entry(best_a, iv_a["68"], iv_a["95"], bounds_a),
           "ratio": interval_entry(best_r, iv_r["68"], iv_r["95"], cfg.ratio_bounds)}
    cs = [d.scale() for d in depths]
    rows, curves = [], []
    for i, d in enumerate(depths):
        row, curve = _depth_row(d, i, cs, prof, a_grid, r, tmin, (best_a, best_r), ivs,
                                bounds_a, cfg, depths)
        rows.append(row)
        curves.append(curve)
    sep_total = float(sum(row["chi2_tot_separate"] for row in rows))
    delta = max(tmin - sep_total, 0.0)
    ddof = 2 * (len(depths) - 1)
    # the model's noise of the difference is the joint allowance's, as in the thresholds
    p = noisy_chi2_sf(delta, ddof, allowance)
    p_null = joint_null_p(delta, cfg.R, len(depths))
    for key, e in ivs.items():
        if e["one_sided"] is not None:
            notes.append(f"{key}: the 95 % interval reaches the {e['one_sided']} bound of "
                         f"what was scanned (one-sided)")
    notes.append(joint_note(cfg.R))
    return JointResult(a_d=best_a, ratio=best_r, intervals=ivs, targets=pd.DataFrame(rows),
                       profile=prof, curves=pd.concat(curves, ignore_index=True),
                       chi2_tot=tmin, chi2_separate=sep_total, delta_chi2=delta,
                       delta_dof=ddof, p_value=p, p_value_null=p_null,
                       one_a_fits=bool((p_null if math.isfinite(p_null) else p) >= 0.05),
                       lattices=sorted(depths[0].tab), n_eval=n_eval, notes=notes,
                       model_allowance=allowance,
                       config={k: (list(v) if isinstance(v, tuple) else v)
                               for k, v in cfg.model_dump().items()})


def _model_on_data(d: _Depth, ht: float, ratio: float, s: float, cfg, r) -> pd.DataFrame:
    """The joint model's w on a depth's γ: the two lattices around H̃ at the ratio grid points
    around ``ratio``, interpolated linearly in H̃ and σ_r/m_r, times w_s."""
    from analysis.calibration.model import _band_params, model_curve

    lo = int(math.floor(ht))
    hs = [lo, lo + 1] if lo + 1 in d.tab else [lo]
    fh = ht - lo if len(hs) == 2 else 0.0
    j = int(np.clip(np.searchsorted(r, ratio) - 1, 0, len(r) - 2))
    fr = float(np.clip((ratio - r[j]) / (r[j + 1] - r[j]), 0, 1))
    f = np.zeros(len(d.data))
    for H, wh in zip(hs, [1 - fh, fh] if len(hs) == 2 else [1.0], strict=False):
        for x, wr in ((r[j], 1 - fr), (r[j + 1], fr)):
            m = model_curve(_band_params(cfg, H, x, cfg.gamma0, d.obj.cover), cfg.seed,
                            d.obj.cover, d.obj.cache)
            f += wh * wr * d.obj.shape(m, d.data["gamma"].to_numpy(float), s)[0]
    return pd.DataFrame({"name": d.name, "gamma": d.data["gamma"], "w": d.data["w"],
                         "w_err": d.data["w_err"], "w_model": d.w_s * f})
