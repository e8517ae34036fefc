"""The zone-width estimator: bias and spread of candidates on DEM-like synthetic profiles.

Run with ``splitbottom bench estimator [--n 300] [--quick] [--seed 0]`` (the table),
``splitbottom bench estimator --cylinder [--n 300]`` (the default with and without its cut of
noisy ends on a cylinder's noisy axis side, :func:`noisy_axis_profile`),
``splitbottom bench estimator --straight-cut ENSEMBLE`` (what that cut would do to a
straight DEM ensemble's full and leave-one-out pools: why the straight cell keeps the whole
window), ``splitbottom bench estimator --noise RUN_DIR ...`` (the noise structure of real DEM
runs) and
``splitbottom bench estimator --coverage ANALYSIS_DIR ... [--pooled WIDTHS_CSV]`` (how often a
single realization's ``w ± w_err`` contains the ensemble's w).

Synthetic profiles (:func:`synthetic_pairs`) copy the noise structure measured on this
project's DEM dumps (``--noise``, documented in :doc:`/science/definitions`): a straight cell
36 d wide in bins of 1 d; per frame pair ``Binomial(8, 0.8)`` grains per bin (mean 6.4,
variance/mean 0.2, as measured); each grain's normalised displacement is the expected profile
plus Gaussian noise of standard deviation ``s_floor + s_zone·sqrt(D(1 − D))`` (measured:
``s_zone ≈ 0.28``, ``s_floor ≈ 0.004``); the expected profile is a generalised-normal CDF
of shape ``β`` (``β = 2`` is the erf; the demo's pooled profiles give ``β = 1.6–2.0``) scaled
so that the standard deviation of ``dD/dy`` is ``w``.  With ``--wander`` each pair's zone also
fluctuates coherently (its own ``w`` and ``y0``, as the measured single-pair scatter demands).

The estimand ("true w"): the standard deviation of ``dD/dy`` of the expected profile (the
second moment of the strain-rate profile, shape-free; for an erf profile it is the ``w`` of
:func:`analysis.erffit.erf_profile`).  For a pooled profile with zone fluctuations the
estimand is that of the expected pooled profile, ``sqrt(<w_k²> + var(y0_k))``.

Regimes: one frame pair; ``pairs`` pooled (a run's stationary profile: 20 pairs; a pooled
ensemble's γ point: 4 realizations).  Candidates: see :data:`ESTIMATORS`.  The JSON goes
through ``benchmarks/_results.py``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.special import gamma as gamma_fn
from scipy.special import ndtr
from scipy.stats import gennorm

from analysis.erffit import EDGE_NOISE, fit_erf, fit_width
from analysis.observables.profiles import binned_mean

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

HALF, BIN = 18.0, 1.0  # cell half-width and bin, in d
OCC_N, OCC_P = 8, 0.8  # grains per bin per pair ~ Binomial(8, 0.8)
S_FLOOR, S_ZONE = 0.004, 0.28


def expected_profile(y, y0, w, beta):
    """Generalised-normal CDF of shape ``beta`` whose derivative has standard deviation w."""
    s = w * np.sqrt(gamma_fn(1.0 / beta) / gamma_fn(3.0 / beta))
    return gennorm.cdf((np.asarray(y, float) - y0) / s, beta)


def synthetic_pairs(rng, n_pairs, w, beta, s_zone=S_ZONE, s_floor=S_FLOOR, wander=(0.0, 0.0)):
    """Per-grain (y, D) of ``n_pairs`` frame pairs pooled, and the estimand.

    ``wander = (s_w, s_y0)``: relative sd of each pair's width and sd of its centre (d).
    """
    edges = np.arange(-HALF, HALF + BIN / 2, BIN)
    ys, ds, w2, y0s = [], [], [], []
    for _ in range(n_pairs):
        wk = w * (1.0 + wander[0] * rng.standard_normal()) if wander[0] else w
        wk = max(wk, 0.3 * w)
        y0k = wander[1] * rng.standard_normal() if wander[1] else 0.0
        counts = rng.binomial(OCC_N, OCC_P, edges.size - 1)
        y = np.repeat(edges[:-1], counts) + BIN * rng.random(counts.sum())
        mean = expected_profile(y, y0k, wk, beta)
        sd = s_floor + s_zone * np.sqrt(mean * (1.0 - mean))
        ys.append(y)
        ds.append(mean + sd * rng.standard_normal(y.size))
        w2.append(wk * wk)
        y0s.append(y0k)
    true = float(np.sqrt(np.mean(w2) + np.var(y0s)))
    return np.concatenate(ys), np.concatenate(ds), edges, true


# ---------------------------------------------------------------- candidate estimators
def _erf_weighted(x, m, sem, b):
    f = fit_erf(x, m, sem, bin_width=b)
    return f.w if f.ok else np.nan


def _erf_unweighted(x, m, sem, b):
    f = fit_erf(x, m, None, bin_width=b)
    return f.w if f.ok else np.nan


def _erf_window(x, m, sem, b, k=3.0):
    f = fit_erf(x, m, None, bin_width=b)
    if not f.ok:
        return np.nan
    near = np.abs(x - f.y0) <= k * f.w
    g = fit_erf(x[near], m[near], None, bin_width=b)
    return g.w if g.ok else np.nan


def _erf_plateaus(x, m, sem, b):
    from scipy.optimize import curve_fit

    from analysis.erffit import erf_profile
    f = fit_erf(x, m, None)
    good = np.isfinite(m)
    if not f.ok:
        return np.nan
    try:
        p, _ = curve_fit(lambda y, y0, w, lo, hi: lo + (hi - lo) * erf_profile(y, y0, w),
                         x[good], m[good], p0=[f.y0, f.w, 0.0, 1.0])
    except RuntimeError:
        return np.nan
    w2 = p[1] ** 2 - b * b / 12.0
    return float(np.sqrt(w2)) if w2 > 0 else np.nan


def _moment(x, m, sem, b, window=None):
    good = np.isfinite(m)
    x, m = x[good], m[good]
    dd = np.diff(m)
    mid = 0.5 * (x[1:] + x[:-1])
    if window is not None:
        f = fit_erf(x, m, None)
        if not f.ok:
            return np.nan
        keep = np.abs(mid - f.y0) <= window * f.w
        dd, mid = dd[keep], mid[keep]
    tot = dd.sum()
    mu = np.sum(dd * mid) / tot
    var = np.sum(dd * (mid - mu) ** 2) / tot - np.mean(np.diff(x)) ** 2 / 12.0 - b * b / 12.0
    return float(np.sqrt(var)) if var > 0 else np.nan


def _default(x, m, sem, b):
    f = fit_width(x, m, sem, bin_width=b)
    return f.w if f.ok else np.nan


def _end_cut(x, m, sem, b):
    f = fit_width(x, m, sem, bin_width=b, edge_noise=EDGE_NOISE)
    return f.w if f.ok else np.nan


#: the candidates; "moment, |y-y0|<6w" is :func:`analysis.erffit.fit_width`, the default
ESTIMATORS = {
    "erf weighted": _erf_weighted,
    "erf unweighted": _erf_unweighted,
    "erf unweighted, |y-y0|<3w": _erf_window,
    "erf free plateaus": _erf_plateaus,
    "moment, whole cell": _moment,
    "moment, with the cylinder's cut of noisy ends": _end_cut,
    "moment, |y-y0|<6w (default)": _default,
}
DEFAULT = "moment, |y-y0|<6w (default)"


def run_case(rng, n, w, beta, pairs, estimators, s_zone=S_ZONE, wander=(0.0, 0.0),
             s_floor=S_FLOOR):
    """Relative bias, its standard error, relative spread and failures per estimator."""
    vals = {k: [] for k in estimators}
    for _ in range(n):
        y, d, edges, true = synthetic_pairs(rng, pairs, w, beta, s_zone, s_floor, wander)
        mean, sem, _ = binned_mean(y, d, edges)
        x = 0.5 * (edges[1:] + edges[:-1])
        for key, est in estimators.items():
            vals[key].append(est(x, mean, sem, BIN) / true - 1.0)
    out = {}
    for key, v in vals.items():
        v = np.asarray(v)
        ok = np.isfinite(v)
        k = int(ok.sum())
        out[key] = {"bias": float(np.mean(v[ok])) if k else np.nan,
                    "bias_se": float(np.std(v[ok], ddof=1) / np.sqrt(k)) if k > 1 else np.nan,
                    "spread": float(np.std(v[ok], ddof=1)) if k > 1 else np.nan,
                    "failed": int(n - k)}
    return out


#: (w [d], β, pairs pooled, s_zone, s_floor): one pair, a pooled 4-realization γ point, a
#: run's stationary profile (20 pairs); the last row is uniform noise (not DEM-like)
CASES = [(w, beta, pairs, S_ZONE, S_FLOOR) for pairs in (1, 4, 20) for w in (2.0, 3.5, 5.0)
         for beta in (2.0, 1.6)] + [(3.5, 1.6, 4, 0.0, 0.1)]
QUICK = [(3.5, 2.0, 1, S_ZONE, S_FLOOR), (3.5, 1.6, 4, S_ZONE, S_FLOOR)]


def table(n, seed, cases):
    """Rows of the bias/spread table (one per case and estimator)."""
    rng = np.random.default_rng(seed)
    rows = []
    for w, beta, pairs, s_zone, s_floor in cases:
        res = run_case(rng, n, w, beta, pairs, ESTIMATORS, s_zone, s_floor=s_floor)
        for key, v in res.items():
            rows.append({"w [d]": w, "beta": beta, "pairs": pairs, "s_zone": s_zone,
                         "s_floor": s_floor, "estimator": key, "n": n} | v)
    return rows


# ---------------------------------------------------------------- a cylinder's noisy axis side
def noisy_axis_profile(rng, w, r0=12.0, grains=1368, r_max=20.0, jitter=0.8):
    """A cylinder's surface profile ``(r, 1 − D, D_err)`` in bins of 1 d, as binned from the
    grains of one frame pair of the synthetic cylinder of
    ``tests/analysis/observables/test_analyze.py``: grains uniform over the disk of radius
    ``r_max`` (d), D(r) = 1 − Φ((r − r0)/w) plus an angular jitter that is ``jitter / r`` in
    D; the few grains of the inner bins (3.4 expected in r < 1 d) carry errors of D up to
    ~0.5, the zone's bins ~0.01."""
    r = r_max * np.sqrt(rng.uniform(0.0, 1.0, grains))
    d = 1.0 - ndtr((r - r0) / w) + jitter / r * rng.standard_normal(grains)
    edges = np.arange(0.0, r_max + 0.5, 1.0)
    mean, sem, _ = binned_mean(r, d, edges)
    good = np.isfinite(mean) & np.isfinite(sem)
    return 0.5 * (edges[1:] + edges[:-1])[good], 1.0 - mean[good], sem[good]


#: zone widths (d) of the cylinder table: the late and the early zones of the test's cell
CYLINDER_WIDTHS = (2.0, 3.0, 3.86)


def cylinder_table(n, seed, widths=CYLINDER_WIDTHS):
    """Rows (one per width and variant): relative bias, its se, spread, coverage of
    ``w ± w_err`` and failures of :func:`fit_width` on :func:`noisy_axis_profile`."""
    rows = []
    for w in widths:
        for key, edge in (("default", EDGE_NOISE), ("no cut of noisy ends", np.inf)):
            rng = np.random.default_rng(seed)  # the same profiles for both variants
            rel, z, cpu = [], [], 0.0
            for _ in range(n):
                r, d, s = noisy_axis_profile(rng, w)
                t = time.process_time()
                f = fit_width(r, d, s, edge_noise=edge)
                cpu += time.process_time() - t
                if f.ok:
                    rel.append(f.w / w - 1.0)
                    z.append((f.w - w) / f.w_err)
            rel, z = np.asarray(rel), np.asarray(z)
            k = rel.size
            rows.append({"w [d]": w, "estimator": key, "n": n,
                         "bias": float(np.mean(rel)) if k else np.nan,
                         "bias_se": float(np.std(rel, ddof=1) / np.sqrt(k)) if k > 1 else np.nan,
                         "spread": float(np.std(rel, ddof=1)) if k > 1 else np.nan,
                         "coverage": float(np.mean(np.abs(z) < 1.0)) if k else np.nan,
                         "failed": int(n - k), "cpu_us_per_fit": 1e6 * cpu / n})
    return rows


def cut_cost(n, seed):
    """CPU per :func:`fit_width` call with and without the cut of noisy ends, side by side,
    on profiles whose ends are quiet (the screen ``analysis.erffit._may_cut`` skips the erf
    fit behind the cut there) and on the noisy-axis ones: rows of profile kind, variant,
    µs per fit and the ratio to no cut."""
    from analysis.band.profiles import profile_covariance
    from analysis.erffit import erf_profile

    rng = np.random.default_rng(seed)
    kinds = {}
    for pairs in (1, 4):
        profs = []
        for _ in range(n):
            y, d, edges, _ = synthetic_pairs(rng, pairs, 3.5, 1.6)
            mean, sem, _ = binned_mean(y, d, edges)
            profs.append(((0.5 * (edges[1:] + edges[:-1]), mean, sem), {"bin_width": BIN}))
        kinds[f"straight, DEM-like, {pairs} pair(s)"] = profs
    yb = np.arange(48.0)
    band = []
    for _ in range(n):  # a band-model surface profile: one event of R = 256 paths
        db = erf_profile(yb, 24.0 + rng.uniform(-2, 2), rng.uniform(2.0, 5.0))
        p = np.gradient(db)
        band.append(((yb, db), {"cov": profile_covariance(db, p / p.sum(), 256)}))
    kinds["band model, exact covariance, R = 256"] = band
    kinds["cylinder, noisy axis side"] = [(noisy_axis_profile(rng, 3.0), {}) for _ in range(n)]
    rows = []
    for kind, profs in kinds.items():
        cpu = {}
        for key, edge in (("no cut of noisy ends", np.inf), ("cut of noisy ends", EDGE_NOISE)):
            t = time.process_time()
            for args, kw in profs:
                fit_width(*args, edge_noise=edge, **kw)
            cpu[key] = 1e6 * (time.process_time() - t) / n
        for key, v in cpu.items():
            rows.append({"profiles": kind, "estimator": key, "n": n, "cpu_us_per_fit": v,
                         "ratio_to_no_cut": v / cpu["no cut of noisy ends"]})
    return rows


# ---------------------------------------------------------------- the cut in a straight DEM cell
def straight_cut(ensemble_dir):
    """What the cylinder's cut of noisy ends would do to a straight DEM ensemble: for the full
    pool and every leave-one-out pool (the jackknife's), per frame pair of the surface layer,
    the width with and without the cut.  Returns the pools' rows where the cut acts (pool,
    pair, γ, both widths in d, the relative change) and the counts."""
    from analysis.ensemble.pool import EnsembleProfiles, fit_bin_width, read_realization

    ens_dir = Path(ensemble_dir)
    dirs = sorted(p for p in (ens_dir / "realizations").glob("*/analysis") if p.is_dir())
    if len(dirs) < 2:
        raise SystemExit(f"{ens_dir}: needs >= 2 analysed realizations under realizations/*/"
                         f"analysis (run `splitbottom analyze {ens_dir}` first)")
    ens = EnsembleProfiles.from_tables([read_realization(d) for d in dirs])
    if ens.geometry != "straight":
        raise SystemExit(f"{ens_dir}: geometry {ens.geometry!r}; --straight-cut takes a "
                         "straight cell")
    b = fit_bin_width(ens)
    pools = {"all": list(range(len(dirs)))} | {
        f"without {k}": [i for i in range(len(dirs)) if i != k] for k in range(len(dirs))}
    rows, fits = [], 0
    for name, members in pools.items():
        surf = ens.pool(members)["surface"]
        for k in range(len(surf["D"])):
            args = (ens.x / ens.d, surf["D"][k], surf["D_err"][k])
            cut = fit_width(*args, bin_width=b / ens.d if b else None, edge_noise=EDGE_NOISE)
            whole = fit_width(*args, bin_width=b / ens.d if b else None)
            fits += 1
            if cut.ok != whole.ok or (cut.ok and cut.w != whole.w):
                rows.append({"pool": name, "pair": k, "w cut [d]": cut.w,
                             "w whole [d]": whole.w,
                             "change": cut.w / whole.w - 1.0 if cut.ok and whole.ok else np.nan})
    return {"ensemble": str(ens_dir), "pools": len(pools), "fits": fits,
            "cut": len(rows), "rows": rows}


# ---------------------------------------------------------------- noise of real dumps
def run_grains(run_dir):
    """Per pair: (y − y0_s in d, per-grain D) of the surface layer of a run directory, and
    the run's stationary zone (y0_s, w_s in d) from its ``analysis/summary.json``."""
    import json

    from analysis.io import read
    from analysis.io.rundir import find_inputs
    from analysis.observables.cell import CellParams
    from analysis.observables.profiles import (
        StraightProfile,
        _frame_args,
        _matched_radius,
        match_displacements,
        select_layer,
    )
    from analysis.observables.transient import keep_types

    dumps, meta, _ = find_inputs(run_dir)
    p = CellParams.from_mapping(meta)
    summ = json.loads((Path(run_dir) / "analysis" / "summary.json").read_text())
    y0_s = summ["stationary_zone"]["y0 [m]"] / p.d
    w_s = summ["stationary_zone"]["w [m]"] / p.d
    pairs, prev = [], None
    for f in read(dumps):
        f = keep_types(f, p.types)
        if prev is not None:
            a = _frame_args(prev, f)
            ids, start, disp = match_displacements(a["ids0"], a["pos0"], a["ids1"], a["pos1"],
                                                   a["box"], a["periodic"], a["image0"],
                                                   a["image1"])
            rad = _matched_radius(a["radius"], a["ids0"], ids)
            coord, z, along = StraightProfile.grain_coordinates(start, disp)
            lo, hi = f.box[1]
            edges = np.linspace(lo, hi, int(round((hi - lo) / (p.bin_width * p.d))) + 1)
            m = select_layer(coord, z, rad, edges, "surface", p.surface_depth * p.d)
            drive = p.speed * (f.timestep - prev.timestep) * p.timestep
            pairs.append((coord[m] / p.d - y0_s, along[m] / drive))
        prev = f
    return pairs, (y0_s, w_s)


def noise_structure(run_dirs, first_pair=20):
    """Per-grain spread against y − y0, bin occupancy, correlations and the mean shape."""
    out = {"spread": [], "runs": []}
    edges = np.arange(-18.0, 18.01, 1.0)
    x = 0.5 * (edges[1:] + edges[:-1])
    ys, ds = [], []
    for run in run_dirs:
        pairs, (y0_s, w_s) = run_grains(run)
        prof = []
        counts = []
        for y, d in pairs:
            mean, _, n = binned_mean(y, d, edges)
            prof.append(mean)
            counts.append(n)
        prof, counts = np.array(prof), np.array(counts)
        filled = counts.min(axis=0) > 0  # bins inside the cell in every pair
        prof = prof[:, filled]
        late = prof[first_pair:]
        resid = late - np.nanmean(late, axis=0)
        xs = x[filled]
        zone = np.abs(xs) < 6
        a, b = resid[:, zone][:, :-1].ravel(), resid[:, zone][:, 1:].ravel()
        ok = np.isfinite(a) & np.isfinite(b)
        c_bins = float(np.corrcoef(a[ok], b[ok])[0, 1])
        a, b = resid[:-1][:, zone].ravel(), resid[1:][:, zone].ravel()
        ok = np.isfinite(a) & np.isfinite(b)
        c_pairs = float(np.corrcoef(a[ok], b[ok])[0, 1])
        beta, w_gn = _shape(xs, np.nanmean(late, axis=0))
        single = [fit_width(xs, m, bin_width=BIN) for m in late]
        ws = np.array([f.w for f in single if f.ok])
        out["runs"].append({"run": Path(run).name, "y0_s [d]": y0_s, "w_s [d]": w_s,
                            "grains per bin": float(counts.mean()),
                            "count var/mean": float(np.mean(
                                counts.var(axis=0)[filled] / counts.mean(axis=0)[filled])),
                            "corr neighbour bins": c_bins, "corr consecutive pairs": c_pairs,
                            "beta (pooled late)": beta, "w std (pooled late) [d]": w_gn,
                            "single-pair w sd [d]": float(np.std(ws, ddof=1))})
        for y, d in pairs[first_pair:]:
            ys.append(y)
            ds.append(d)
    y, d = np.concatenate(ys), np.concatenate(ds)
    idx = np.digitize(y, edges) - 1
    for k in range(x.size):
        v = d[idx == k]
        if v.size > 10:
            mad = 1.4826 * np.median(np.abs(v - np.median(v)))
            out["spread"].append({"y-y0 [d]": float(x[k]), "grains": int(v.size),
                                  "mean D": float(v.mean()), "sd": float(v.std(ddof=1)),
                                  "mad sd": float(mad)})
    return out


def coverage(analysis_dirs, pooled_csv=None, first_pair=5, error="w_err"):
    """Coverage of each realization's ``w ± w_err`` of the ensemble's w, pair by pair.

    ``analysis_dirs``: the realizations' analysis directories (``<run>/analysis``, or an
    ``analyze -o`` directory); the ensemble's w is their pool fitted by the current estimator
    (:func:`analysis.ensemble.pool.estimate`), or read from ``pooled_csv`` (an ensemble's
    ``widths.csv``, e.g. one written by an older version).  Also against the pool of the
    other realizations (current estimator).  ``error``: the column of the realizations'
    errors (``w_err``; ``w_fit_err`` is the propagated error alone).
    """
    import pandas as pd

    from analysis.ensemble.pool import EnsembleProfiles, estimate, read_realization

    tabs = [read_realization(d) for d in analysis_dirs]
    ens = EnsembleProfiles.from_tables(tabs)
    if pooled_csv is not None:
        pooled = pd.read_csv(pooled_csv)["surface: w"].to_numpy(float)
    else:
        pooled = estimate(ens, layers=["surface"]).w["surface"]
    hits, hits_loo, ratio = [], [], []
    for i, t in enumerate(tabs):
        w = t.widths["surface: w"].to_numpy(float)
        e = t.widths[f"surface: {error}"].to_numpy(float)
        others = estimate(ens, [j for j in range(len(tabs)) if j != i], ["surface"])
        loo = others.w["surface"]
        ok = (np.isfinite(w) & np.isfinite(e) & np.isfinite(pooled) & np.isfinite(loo)
              & (np.arange(w.size) >= first_pair))
        hits.append(np.abs(w - pooled)[ok] < e[ok])
        hits_loo.append(np.abs(w - loo)[ok] < e[ok])
        ratio.append(float(np.std((w - pooled)[ok], ddof=1) / np.median(e[ok])))
    n = len(tabs)
    return {"realizations": n, "points": int(sum(h.size for h in hits)),
            "coverage vs pooled": float(np.concatenate(hits).mean()),
            "coverage vs others": float(np.concatenate(hits_loo).mean()),
            "expected vs pooled": float(_two_sided(np.sqrt(n / (n - 1.0)))),
            "expected vs others": float(_two_sided(np.sqrt((n - 1.0) / n))),
            "sd(w_r - w_pool) / median w_err": ratio}


def _two_sided(z):
    from scipy.stats import norm

    return norm.cdf(z) - norm.cdf(-z)


def _shape(x, mean):
    """Generalised-normal shape β and std width of a pooled profile (least squares)."""
    from scipy.optimize import curve_fit

    good = np.isfinite(mean)
    try:
        p, _ = curve_fit(lambda y, y0, w, b: expected_profile(y, y0, w, b), x[good],
                         mean[good], p0=[0.0, 3.0, 2.0], bounds=([-5, 0.3, 0.8], [5, 15, 6]))
    except RuntimeError:
        return float("nan"), float("nan")
    return float(p[2]), float(p[1])


def _print_table(rows):
    print(f"{'w[d]':>5} {'beta':>4} {'pairs':>5} {'s_zn':>5} {'s_fl':>5}  {'estimator':<28} "
          f"{'bias':>7} {'± se':>6} {'spread':>7} {'fail':>4}")
    for r in rows:
        print(f"{r['w [d]']:5.1f} {r['beta']:4.1f} {r['pairs']:5d} {r['s_zone']:5.2f} "
              f"{r['s_floor']:5.3f}  {r['estimator']:<28} {r['bias']:+7.2%} "
              f"{r['bias_se']:6.2%} {r['spread']:7.2%} {r['failed']:4d}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300, help="synthetic profiles per case")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="two cases, 60 profiles each")
    ap.add_argument("--cylinder", action="store_true",
                    help="the default with and without its cut of noisy ends on synthetic "
                         "cylinder profiles (noisy axis side) instead")
    ap.add_argument("--straight-cut", metavar="ENSEMBLE",
                    help="what the cylinder's cut of noisy ends would do to the full and the "
                         "leave-one-out pools of a straight DEM ensemble instead")
    ap.add_argument("--noise", nargs="+", metavar="RUN_DIR",
                    help="measure the noise structure of these DEM run directories instead")
    ap.add_argument("--coverage", nargs="+", metavar="ANALYSIS_DIR",
                    help="coverage of the realizations' w_err of the pooled w instead")
    ap.add_argument("--pooled", metavar="WIDTHS_CSV",
                    help="with --coverage: the ensemble's widths.csv (default: pool anew)")
    ap.add_argument("--error", default="w_err", choices=("w_err", "w_fit_err"),
                    help="with --coverage: the realizations' error column")
    args = ap.parse_args(argv)
    started = __import__("datetime").datetime.now(__import__("datetime").timezone.utc)
    t0 = time.perf_counter()
    if args.straight_cut:
        res = straight_cut(args.straight_cut)
        print(f"{res['ensemble']}: the cut acts in {res['cut']} of {res['fits']} fits "
              f"({res['pools']} pools: all and leave-one-out)")
        for r in res["rows"]:
            print(f"  {r['pool']:<12} pair {r['pair']:3d}  w {r['w whole [d]']:.3f} d -> "
                  f"{r['w cut [d]']:.3f} d ({r['change']:+.1%})")
        write_result("estimator_straight_cut", res, args=args, started=started)
        return 0
    if args.noise:
        res = noise_structure(args.noise)
        for r in res["runs"]:
            print("  ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                            for k, v in r.items()))
        print(f"{'y-y0':>6} {'grains':>7} {'mean D':>7} {'sd':>7} {'mad sd':>7}")
        for r in res["spread"]:
            print(f"{r['y-y0 [d]']:6.1f} {r['grains']:7d} {r['mean D']:7.4f} {r['sd']:7.4f} "
                  f"{r['mad sd']:7.4f}")
        write_result("estimator_noise", {"runs": res["runs"], "spread": res["spread"]},
                     args=args, started=started)
        return 0
    if args.cylinder:
        rows = cylinder_table(60 if args.quick else args.n, args.seed)
        print(f"{'w[d]':>5}  {'estimator':<22} {'bias':>7} {'± se':>6} {'spread':>7} "
              f"{'cover':>5} {'fail':>4}")
        for r in rows:
            print(f"{r['w [d]']:5.2f}  {r['estimator']:<22} {r['bias']:+7.2%} "
                  f"{r['bias_se']:6.2%} {r['spread']:7.2%} {r['coverage']:5.2f} "
                  f"{r['failed']:4d}")
        cost = cut_cost(60 if args.quick else 200, args.seed)
        print(f"\n{'profiles':<40} {'estimator':<22} {'µs/fit':>8} {'× no cut':>8}")
        for r in cost:
            print(f"{r['profiles']:<40} {r['estimator']:<22} {r['cpu_us_per_fit']:8.0f} "
                  f"{r['ratio_to_no_cut']:8.2f}")
        write_result("estimator_cylinder", {"table": rows, "cost": cost}, args=args,
                     quick=args.quick, started=started)
        return 0
    if args.coverage:
        res = coverage(args.coverage, args.pooled, error=args.error)
        for k, v in res.items():
            print(f"{k}: {np.round(v, 3) if isinstance(v, (float, list)) else v}")
        write_result("estimator_coverage", {"coverage": res}, args=args, started=started)
        return 0
    n = 60 if args.quick else args.n
    rows = table(n, args.seed, QUICK if args.quick else CASES)
    _print_table(rows)
    worst = max(abs(r["bias"]) for r in rows if r["estimator"] == DEFAULT and r["s_zone"] > 0)
    print(f"default ({DEFAULT}): largest |bias| on DEM-like noise {worst:.2%} "
          f"({time.perf_counter() - t0:.0f} s)")
    write_result("estimator", {"table": rows, "summary": {"default": DEFAULT,
                                                          "max_abs_bias": worst}},
                 args=args, quick=args.quick, started=started)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
