"""The shape fit at one lattice and the profile over H̃ (:func:`scan_height`).

At each lattice H̃ the shape fit (σ_r/m_r, and γ0 when fitted; the strain scale s profiled
for free), then, with a filling height, a refinement of ``χ²_shape/c + height term`` over
σ_r/m_r, then ``n_seed_boot`` further model seeds at the lattice's best point (the profile's
model-noise allowance; :func:`~analysis.calibration.profile.seed_profile`).

**The survey.**  Every lattice up to ``floor(H/d)`` is scanned (the profile is not unimodal:
:func:`scan_height`), and a model evaluation's cost grows steeply with H̃ (R = 1024, the demo's
target on a loaded machine: 0.06 s per curve at H̃ = 2, 0.6 s at 10, 3.7 s at 14; the top
three lattices took 60 % of the scan), while a full fit takes about 30 curves per lattice.
So with ``survey`` on (and ``n_seed_boot >= 2``, σ_r/m_r alone fitted), each lattice is
first *surveyed*: the coarse grid of σ_r/m_r only (``n_grid`` curves), its best point by
χ²_shape/c + height term, and the further seeds there (the same R and seeds as the fit, so the
values are the fit's own, only not refined between grid points).  A surveyed lattice is then
fitted in full (the grid's curves come from the cache) unless the survey excludes it:

- its χ²_tot minus twice the refinement's expected gain (the drop from the grid's best point
  to the vertex of the parabola through it and its two neighbours; a neighbour's difference
  at the grid's edge) lies above ``min χ²_tot + t95(A) +`` :data:`SURVEY_MARGIN` ``· A``
  (``A`` the model-noise allowance, ``t95`` the 95 % threshold,
  :func:`~analysis.calibration.profile.thresholds`);
- and it is no neighbour of a lattice admissible after the fits (the H̃ interval interpolates
  χ²_tot between neighbours); repeated until nothing changes.

A lattice left at its survey has ``refined`` False in the profile table: its χ²_tot is an
upper bound of the fitted one and lies beyond the 95 % threshold by the margin, so it is no
admissible lattice either way.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd
from scipy import optimize

from analysis.calibration.bootstrap import _candidates
from analysis.calibration.config import scan_top
from analysis.calibration.model import ModelCurve
from analysis.calibration.objective import _Objective, _Space
from analysis.calibration.profile import seed_profile, thresholds

__all__ = ["SURVEY_MARGIN", "scan_height"]

#: Most evaluations of one bounded 1-D refinement, one 2-D refinement.
_MAXITER_1D, _MAXFEV_2D = 20, 40

#: How many of the survey's model-noise σ (its allowance) a lattice may lie beyond the
#: survey's 95 % threshold and still be fitted again at R: a lattice admissible at R is
#: missed only when the survey's noise pushed it up by more than this many σ.
SURVEY_MARGIN = 3.0


# ----------------------------------------------------------------------------- shape fit
def _fit_ratio(obj: _Objective, sp: _Space, H: int, gamma0: float):
    """Grid scan + bounded refinement of σ_r/m_r at fixed H̃, γ0: (ratio, gamma0, χ²)."""
    cfg = obj.cfg
    grid = sp.ratio_grid(cfg.n_grid)
    vals = [obj.chi2(H, r, gamma0) for r in grid]
    k = int(np.argmin(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    res = optimize.minimize_scalar(lambda r: obj.chi2(H, r, gamma0),
                                   bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-3 * (sp.r_hi - sp.r_lo),
                                            "maxiter": _MAXITER_1D})
    if res.fun <= vals[k]:
        return float(res.x), gamma0, float(res.fun)
    return float(grid[k]), gamma0, float(vals[k])


def _fit_ratio_gamma0(obj: _Objective, sp: _Space, H: int):
    """Grid scan + Nelder–Mead of (σ_r/m_r, log γ0) at fixed H̃: (ratio, gamma0, χ²)."""
    cfg = obj.cfg
    gr = sp.ratio_grid(cfg.n_grid)
    gg = sp.log_gamma0_grid(cfg.n_grid)
    vals = np.array([[obj.chi2(H, r, math.exp(lg)) for lg in gg] for r in gr])
    i, j = np.unravel_index(int(np.argmin(vals)), vals.shape)
    res = optimize.minimize(
        lambda x: obj.chi2(H, x[0], math.exp(x[1])),
        x0=[gr[i], gg[j]], method="Nelder-Mead",
        bounds=[(sp.r_lo, sp.r_hi), (sp.lg_lo, sp.lg_hi)],
        options={"xatol": 1e-3, "fatol": 1e-3, "maxfev": _MAXFEV_2D,
                 "initial_simplex": [[gr[i], gg[j]],
                                     [gr[i] + 0.5 * (gr[1] - gr[0]), gg[j]],
                                     [gr[i], gg[j] + 0.5 * (gg[1] - gg[0])]]})
    if res.fun <= vals[i, j]:
        return float(res.x[0]), float(math.exp(res.x[1])), float(res.fun)
    return float(gr[i]), float(math.exp(gg[j])), float(vals[i, j])


def _fit_at(obj: _Objective, sp: _Space, H: int, ratio: float, gamma0: float):
    """The shape fit at fixed H̃, started at (ratio, gamma0): (ratio, gamma0, χ²)."""
    cfg = obj.cfg
    n_fit = cfg.n_grid ** 2 + _MAXFEV_2D if cfg.fit_gamma0 else cfg.n_grid + _MAXITER_1D
    obj.expect(n_fit + 1)  # + the best curve after
    if cfg.fit_gamma0:
        return _fit_ratio_gamma0(obj, sp, H)
    return _fit_ratio(obj, sp, H, gamma0)


# ----------------------------------------------------------------------------- H̃ profile
#: Most evaluations of the refinement of χ²_tot over σ_r/m_r at one lattice.
_MAXITER_JOINT = 10


def _chi2_scale(shape_min: list[float], dof: int, weighted: bool) -> float:
    """c: the smallest shape χ²/dof of the profile, at least 1 with the curve's errors."""
    red = min(shape_min) / dof
    return max(red, 1.0) if weighted else max(red, 1e-12)


def _height(m: ModelCurve, H: int, height_d: float, obj, ws_err: float, s: float) -> dict:
    """The height condition of model curve ``m`` (strain scale ``s``) at H̃ = ``H``
    (a = H/H̃; see :mod:`~analysis.calibration.profile`).

    Like is compared with like: the data's w_s is the mean w over the last third of its γ
    range, where the model's transient need not be over (at H̃ = 5 its w̃/w̃_s is still
    0.93-0.98 at γ = 2); so the model's amplitude there, ``w̃_s · f_tail`` with ``f_tail`` the
    mean of ``w̃/w̃_s`` at the data's tail strains (:meth:`_Objective.amplitude`), is what
    a·(…) must match, and the amplitude's lattice length is ``w_s / (w̃_s · f_tail)``.
    """
    w_s = obj.w_s
    f_tail = obj.f_tail(m, s)
    ws_model = m.w_s * f_tail
    if not math.isfinite(height_d):
        return {"w_s_model": m.w_s, "w_s_model_err": m.w_s_err, "f_tail": f_tail,
                "mismatch_lattice": math.nan, "sigma_mismatch": math.nan, "height_term": 0.0,
                "a_d": w_s / ws_model, "a_amplitude_d": w_s / ws_model}
    q = height_d * ws_model / w_s  # the root's H̃ if w̃_s stayed put
    mis = H - q
    sig = q * math.hypot(m.w_s_err / m.w_s, ws_err / w_s)
    hterm = (mis / sig) ** 2 if sig > 0 else (0.0 if mis == 0 else math.inf)
    return {"w_s_model": m.w_s, "w_s_model_err": m.w_s_err, "f_tail": f_tail,
            "mismatch_lattice": mis, "sigma_mismatch": sig, "height_term": hterm,
            "a_d": height_d / H, "a_amplitude_d": w_s / ws_model}


def _points(obj, H: int, height_d: float, ws_err: float) -> pd.DataFrame:
    """Every model curve evaluated at H̃ = ``H`` with the fit's seed: its shape χ² (profiled
    over s), s and its height condition; no model run (the curves are in the cache)."""
    rows = {(round(r["ratio"], 12), round(r["gamma0"], 12)): r for r in obj.rows
            if r["H_tilde"] == H and r["seed"] == obj.cfg.seed}
    out = []
    for ratio, g0, m in _candidates(obj, H):
        r = rows[(round(ratio, 12), round(g0, 12))]
        out.append({"H_tilde": int(H), "ratio": ratio, "gamma0": g0,
                    "strain_scale": r["strain_scale"], "chi2": r["chi2"],
                    **_height(m, H, height_d, obj, ws_err, r["strain_scale"]),
                    "n_below_first_event": obj.n_below(m, r["strain_scale"]),
                    "stationary_ok": m.stationary_ok})
    return pd.DataFrame(out)


def _best_point(pts: pd.DataFrame, c: float) -> dict:
    """The evaluated point of one lattice with the lowest χ²_shape/c + height term."""
    q = pts["chi2"].to_numpy(float) / c + pts["height_term"].to_numpy(float)
    return pts.iloc[int(np.argmin(q))].to_dict()


def _refine_joint(obj, sp, H, gamma0, height_d, ws_err, c, pts) -> None:
    """Refine χ²_shape/c + height term over σ_r/m_r at one lattice (1-D fits with a height):
    w̃_s moves with σ_r/m_r, so its minimum need not be the shape's."""
    pts = pts[np.isclose(pts["gamma0"], gamma0, rtol=1e-9, atol=1e-12)].sort_values("ratio")
    r = pts["ratio"].to_numpy(float)
    q = pts["chi2"].to_numpy(float) / c + pts["height_term"].to_numpy(float)
    k = int(np.argmin(q))
    lo, hi = r[max(k - 1, 0)], r[min(k + 1, r.size - 1)]
    if hi <= lo:
        return

    def tot(x):
        c2 = obj.chi2(H, x, gamma0)
        m = obj.last_curve
        return c2 / c + _height(m, H, height_d, obj, ws_err, obj.best_scale(m))["height_term"]

    optimize.minimize_scalar(tot, bounds=(lo, hi), method="bounded",
                             options={"xatol": 1e-3 * (sp.r_hi - sp.r_lo),
                                      "maxiter": _MAXITER_JOINT})


def _seed_values(obj, H: int, point: dict, height_d: float, ws_err: float) -> list:
    """(χ²_shape, height term) of one lattice's best point (its σ_r/m_r, γ0 fixed, s profiled)
    with the model seeds ``seed + 1 .. seed + n_seed_boot``: the same parameters, independent
    model noise (one model run each)."""
    cfg = obj.cfg
    out = []
    for k in range(cfg.seed + 1, cfg.seed + 1 + cfg.n_seed_boot):
        c2 = obj.chi2(H, point["ratio"], point["gamma0"], seed=k)
        m = obj.last_curve
        s = obj.rows[-1]["strain_scale"]
        out.append((c2, _height(m, H, height_d, obj, ws_err, s)["height_term"]))
    return out


# ----------------------------------------------------------------------------- the scan
def _fit_lattice(obj, sp, H: int, start, height_d: float, ws_err: float, dof: int,
                 raw: dict, fixed: bool) -> tuple[float, float]:
    """One lattice of the profile into ``raw`` (its shape minimum, evaluated points and seed
    values); returns the (ratio, γ0) the next lattice starts from."""
    cfg = obj.cfg
    fit = _fit_at(obj, sp, H, *start)
    ratio, gamma0 = fit[0], fit[1]
    obj.curve(H, ratio, gamma0)  # the best curve (cached): w̃_s for the height term
    raw["shape_min"][H] = fit[2]
    c = _chi2_scale(list(raw["shape_min"].values()), dof, obj.weighted)
    pts = _points(obj, H, height_d, ws_err)
    if math.isfinite(height_d) and not cfg.fit_gamma0:
        obj.expect(_MAXITER_JOINT)
        _refine_joint(obj, sp, H, gamma0, height_d, ws_err, c, pts)
        pts = _points(obj, H, height_d, ws_err)
    raw["points"][H] = pts
    if not fixed:
        obj.expect(cfg.n_seed_boot)
        raw["seeds"][H] = _seed_values(obj, H, _best_point(pts, c), height_d, ws_err)
    return ratio, gamma0


def _grid_only(obj, sp, H: int, gamma0: float, height_d: float, ws_err: float, dof: int,
               raw: dict) -> None:
    """The survey of one lattice into ``raw``: the σ_r/m_r grid, its best point, the seeds
    there, and the refinement's expected gain (module docstring)."""
    cfg = obj.cfg
    obj.expect(cfg.n_grid + cfg.n_seed_boot)
    vals = [obj.chi2(H, r, gamma0) for r in sp.ratio_grid(cfg.n_grid)]
    raw["shape_min"][H] = float(min(vals))
    c = _chi2_scale(list(raw["shape_min"].values()), dof, obj.weighted)
    pts = _points(obj, H, height_d, ws_err)
    raw["points"][H] = pts
    raw["seeds"][H] = _seed_values(obj, H, _best_point(pts, c), height_d, ws_err)
    raw["gain"][H] = _expected_gain(pts, c)


def _expected_gain(pts: pd.DataFrame, c: float) -> float:
    """How far refining between grid points may lower the lattice's best χ²_shape/c + height
    term: the drop to the vertex of the parabola through the best grid point and its
    neighbours (at the grid's edge, or where the three are not convex, the difference to the
    neighbour)."""
    t = pts.sort_values("ratio")
    x = t["ratio"].to_numpy(float)
    q = t["chi2"].to_numpy(float) / c + t["height_term"].to_numpy(float)
    k = int(np.argmin(q))
    if x.size < 2:
        return 0.0
    if 0 < k < x.size - 1:
        a, b, _ = np.polyfit(x[k - 1:k + 2], q[k - 1:k + 2], 2)
        if a > 0:
            xv = -b / (2 * a)
            return float(max(q[k] - np.polyval([a, b, _], xv), 0.0))
        return float(min(q[k - 1], q[k + 1]) - q[k])
    return float(abs(q[1] - q[0]) if k == 0 else abs(q[-1] - q[-2]))


def _table(raw: dict, dof: int, weighted: bool, fixed: bool):
    """The profile table of the lattices in ``raw``, its model-noise allowance and c."""
    hs = sorted(raw["points"])
    c = _chi2_scale([raw["shape_min"][h] for h in hs], dof, weighted)
    best = [_best_point(raw["points"][h], c) for h in hs]
    table = pd.DataFrame(best)
    table["chi2_shape_min"] = [raw["shape_min"][h] for h in hs]
    table["chi2_tot_seed0"] = table["chi2"] / c + table["height_term"]
    if not fixed:  # the fit's seed's point may have changed with c: its seeds' values kept
        table["chi2_tot"], allowance = seed_profile(best, [raw["seeds"][h] for h in hs], c)
    else:
        table["chi2_tot"], allowance = table["chi2_tot_seed0"], 0.0
    # the per-lattice offset of the seed mean from the fit's seed's value (the intervals of
    # σ_r/m_r, s on the fit's seed's points are shifted by it)
    table["seed_offset"] = table["chi2_tot"] - table["chi2_tot_seed0"]
    return table, float(allowance), c


def _new_raw() -> dict:
    return {"shape_min": {}, "points": {}, "seeds": {}, "gain": {}}


def _to_fit(raw: dict, table: pd.DataFrame, allowance: float, lattices) -> set[int]:
    """The lattices to fit in full: every surveyed one the survey cannot exclude, and the
    neighbours of every admissible one (module docstring)."""
    h = table["H_tilde"].to_numpy(int)
    q = table["chi2_tot"].to_numpy(float)
    thr = thresholds(allowance)["95"]
    lower = q - 2.0 * np.array([raw["gain"].get(int(k), 0.0) for k in h])
    keep = set(h[lower <= q.min() + thr + SURVEY_MARGIN * allowance])
    ok = h[q <= q.min() + thr]
    return (keep | {k + d for k in ok for d in (-1, 1)}) & set(lattices)


def scan_height(obj, sp, height_d, H_tilde, ws_err, dof):
    """The profile over H̃: every lattice of the range, up to ``floor(H/d)`` when the filling
    height is known (a ≥ d: a coarse-graining cell is at least one grain;
    :func:`~analysis.calibration.config.scan_top`), each lattice surveyed first when
    ``survey`` is on (module docstring).

    The scan no longer stops once the profile has risen past its 95 % threshold: the profile
    is not unimodal.  Measured by injection–recovery (``bench calibration``, R = 1024, the
    demo's γ grid and noise, H̃ from 2): with the early stop, 15 of 25 targets made at H̃ = 4–10
    ended at H̃ = 2 with intervals excluding their truth (68 % coverage of H̃ 0.40); on one of
    them (truth H̃ = 10) the full scan's χ²_tot was 73 / 134 / 116 / 96 / 71 / 66 / 51 / 46 / 50
    at H̃ = 2 … 10, the minimum at 9 and the truth inside the 68 % interval.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame, (int, int), float)
        The profile table (with ``chi2_shape_min``, ``chi2_tot`` and ``refined``: False for a
        lattice left at its survey), every evaluated point of the scanned lattices, the range
        H̃ could take (one-sidedness is judged against it) and c.
    """
    cfg = obj.cfg
    start = (float(np.clip(0.25, sp.r_lo, sp.r_hi)), cfg.gamma0 if not cfg.fit_gamma0 else (
        cfg.gamma0 if cfg.gamma0 > 0 else math.sqrt(cfg.gamma0_bounds[0] * cfg.gamma0_bounds[1])))
    hmin, hmax = (int(v) for v in cfg.H_tilde_range)
    fixed = H_tilde is not None or not math.isfinite(height_d)
    lattices = [int(H_tilde)] if H_tilde is not None else list(
        range(hmin, scan_top(hmin, hmax, height_d) + 1))
    survey = (cfg.survey and not fixed and not cfg.fit_gamma0 and len(lattices) > 2
              and cfg.n_seed_boot >= 2)
    raw = _new_raw()
    if not survey:
        for H in lattices:
            start = _fit_lattice(obj, sp, H, start, height_d, ws_err, dof, raw, fixed)
        table, allowance, c = _table(raw, dof, obj.weighted, fixed)
    else:
        table, allowance, c = _surveyed(obj, sp, lattices, start, height_d, ws_err, dof, raw)
    table["refined"] = [int(h) not in raw["gain"] for h in table["H_tilde"]]
    table.attrs["model_allowance"] = allowance
    rng = (int(H_tilde),) * 2 if H_tilde is not None else (hmin, max(lattices))
    return table, pd.concat(raw["points"].values(), ignore_index=True), rng, c


def _surveyed(obj, sp, lattices, start, height_d, ws_err, dof, raw):
    """The survey of every lattice, then the full fits where it cannot exclude (module
    docstring); ``raw`` ends with the fitted lattices' values and the others' surveys (their
    ``gain`` kept: those are the ones not refined).  Returns (table, allowance, c)."""
    t0 = time.perf_counter()
    for H in lattices:
        _grid_only(obj, sp, H, start[1], height_d, ws_err, dof, raw)
    t_survey = time.perf_counter() - t0
    done: set[int] = set()
    while True:
        table, allowance, c = _table(raw, dof, obj.weighted, False)
        todo = _to_fit(raw, table, allowance, lattices) - done
        if not todo:
            table.attrs["survey_s"] = t_survey  # wall seconds of the survey alone
            return table, allowance, c
        for H in sorted(todo):
            del raw["gain"][H]
            _fit_lattice(obj, sp, H, start, height_d, ws_err, dof, raw, False)
        done |= todo
