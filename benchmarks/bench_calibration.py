"""``splitbottom bench calibration``: injection–recovery of the calibration (bias, coverage).

Run with ``splitbottom bench calibration [--quick] [-o DIR] [--n-targets N] [--R R]``.

Synthetic targets (:mod:`analysis.calibration.synthetic`): the band model at known
(H̃, σ_r/m_r, s) with a seed the calibration never uses, at the filling height of a real
ensemble (``a = H/H̃``), on that ensemble's γ grid, with as many realizations and the scatter
between realizations measured on it (default: the demo ensemble
``/tmp/demo_out/dem/demo_glass_beads_straight``, 4 realizations, H = 15.6 d; ``--ensemble``).
The injections cycle through H̃ ∈ {4, 6, 10}, σ_r/m_r ∈ {0.25, 0.33, 0.4} and s ∈ {0.6, 1.0}
(interleaved, so a partial run covers every H̃).  Each target is calibrated as
``splitbottom calibrate`` would (height condition, bootstrap over its realizations; the
``--R``, grid and range of this benchmark, stated in the output), with ``allow_unreliable``
so that a failed rule is recorded instead of dropping the target.

Per parameter (a, σ_r/m_r, H̃, s): the bias and the coverage of the 68 % and 95 % intervals
with binomial errors, and the fractions of one-sided and unidentifiable intervals, for every
kind of interval a result has: ``baseline`` (the quoted ``± err``), ``intervals`` (the profile
over H̃, when the calibration provides it) and ``posterior``
(:mod:`analysis.calibration.posterior`, when importable).

``--joint ENSEMBLE2``: injection–recovery of the joint calibration of two depths of one
material (:func:`~analysis.calibration.joint.calibrate_joint`).  Each target is a pair: the
first depth on ``--ensemble``'s γ grid and scatter at its height H_1, the second on
``ENSEMBLE2``'s at ``H_2 = 1.5 H_1`` (not ENSEMBLE2's own height: the model runs on integer
lattices only, and 1.5 puts both truths on lattices, H̃_2 = 1.5 H̃_1 for H̃_1 = 4, 6, 10 ->
a = H_1/H̃_1), one a, σ_r/m_r and s shared by the truth, other truth seeds and noise for the
second depth.  Per target: the joint intervals of a, σ_r/m_r and each depth's H̃ and s, and
the one-a test's p-value (one a is true here: its rejections at p < 0.05 are false alarms).
The joint fit has no posterior.

Incremental and resumable: every calibration appends one JSON line to ``DIR/results.jsonl``
as it finishes; a rerun skips the targets already there (``DIR/bench.json`` records what the
runs depend on; another spec in the same directory is refused).  The model cache
(``DIR/cache``) is shared by all targets (the model curves depend on the parameters and the
γ range only, which every target shares).
"""

from __future__ import annotations

import argparse
import datetime
import itertools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import claim_directory, git_commit, write_result  # noqa: E402

DEMO = Path("/tmp/demo_out/dem/demo_glass_beads_straight")
H_TILDES = (4, 6, 10)
RATIOS = (0.25, 0.33, 0.4)
SCALES = (0.6, 1.0)
KINDS = ("baseline", "intervals", "posterior")
#: The synthetic noise's definition (2: the DEM scatter smoothed by a running RMS, unbiased;
#: 1, unrecorded in a directory's bench.json: a running median, ~0.89× the DEM's scatter).
NOISE_VERSION = 2


def injections(n: int, h_tildes=H_TILDES, ratios=RATIOS, scales=SCALES):
    """The first ``n`` injections (H̃, ratio, s), H̃ varying fastest."""
    combos = [(h, r, s) for r, s in itertools.product(ratios, scales) for h in h_tildes]
    return [combos[i % len(combos)] for i in range(n)]


def noise_of(ensemble: Path):
    """(NoiseModel, height_d, n_realizations) of an analysed ensemble (read only)."""
    from analysis.calibration import load_curve
    from analysis.calibration.synthetic import noise_from_realizations
    from analysis.ensemble.pool import EnsembleProfiles, read_realization
    from analysis.ensemble.target import pooled_curve
    from analysis.pipelines.status import needs_analysis

    if not ensemble.is_dir() or needs_analysis(ensemble):
        raise SystemExit(f"bench calibration: {ensemble}: not an analysed ensemble directory "
                         f"(expected ensemble.json and a current analysis/; run `splitbottom "
                         f"analyze {ensemble}` first)")
    _, meta = load_curve(ensemble)
    dirs = meta.get("realization_analysis_dirs") or []
    if len(dirs) < 3:
        raise SystemExit(f"bench calibration: {ensemble}: {len(dirs)} realization(s); the "
                         f"scatter between realizations needs at least 3")
    ens = EnsembleProfiles.from_tables([read_realization(a) for a in dirs])
    singles = [pooled_curve(ens, [i]) for i in range(ens.n_realizations)]
    return noise_from_realizations(singles, str(ensemble)), float(meta["height_d"]), len(dirs)


def config(args):
    from analysis.calibration import CalibrationConfig

    lo = args.H_min or CalibrationConfig.model_fields["H_tilde_range"].default[0]
    if args.n_seed_boot is None:
        args.n_seed_boot = CalibrationConfig.model_fields["n_seed_boot"].default
    return CalibrationConfig(R=args.R, n_grid=args.n_grid, H_tilde_range=(lo, args.H_max),
                             n_seed_boot=args.n_seed_boot, gamma_min=args.gamma_min,
                             survey=args.survey, allow_unreliable=True)


def _posterior(res, target, cfg, cache_dir):
    try:
        from analysis.calibration.posterior import posterior
    except ImportError:
        return None
    try:
        return posterior(res, target.curve, cfg, cache_dir).intervals
    except ValueError as exc:
        return {"error": str(exc)}


#: The commit of the code this process runs (taken once: a checkout changing under a long run
#: must not relabel its records).
_COMMIT = git_commit()["commit_short"]


def run_one(i, inj, noise, n_real, cfg, root, R_truth):
    """Calibrate target ``i`` and return its JSON record."""
    from analysis.calibration import ModelCache, calibrate
    from analysis.calibration.coverage import baseline_intervals
    from analysis.calibration.synthetic import synthetic_target

    cache_dir = root / "cache"
    t0 = time.process_time()
    tg = synthetic_target(inj, noise, n_real, i, cfg, R_truth=R_truth,
                          cache=ModelCache(cache_dir))
    t1 = time.process_time()
    res = calibrate(tg, inj.height_d, config=cfg, cache_dir=cache_dir)
    t2 = time.process_time()
    rec = {"index": i, "commit": _COMMIT, "injection": inj.to_dict(),
           "truth_seed": tg.meta["truth_seed"],
           "baseline": baseline_intervals(res),
           "intervals": getattr(res, "intervals", None) or None,
           "H_tilde": res.H_tilde, "a_d": res.a_d, "ratio": res.ratio,
           "strain_scale": res.strain_scale, "chi2_red": res.chi2_red,
           "reliable": res.reliable, "failures": list(res.failures), "n_eval": res.n_eval,
           "cpu_target_s": t1 - t0, "cpu_calibrate_s": t2 - t1,
           # what a later posterior needs besides the (seeded, reproducible) target: the
           # evaluated model points of the calibration's seed (their curves are in the cache)
           "evaluated": [[int(x.H_tilde), float(x.ratio), float(x.gamma0)]
                         for x in res.landscape.itertuples() if x.seed == cfg.seed],
           "w_stationary_d": res.w_stationary_d}
    t3 = time.process_time()
    post = _posterior(res, tg, cfg, cache_dir)
    rec["posterior"] = post if post and "error" not in post else None
    if post and "error" in post:
        rec["posterior_error"] = post["error"]
    rec["cpu_posterior_s"] = time.process_time() - t3
    return json.loads(json.dumps(rec, default=float))


#: The second depth's height over the first's in ``--joint`` (both truths on lattices).
JOINT_DEPTH_RATIO = 1.5
#: Added to a target's index for its second depth's truth seed and noise.
JOINT_SECOND_SEED = 100_000


def _joint_entry(iv: dict) -> dict:
    return {k: iv[k] for k in ("best", "lo68", "hi68", "lo95", "hi95", "one_sided",
                               "identifiable") if k in iv}


def run_one_joint(i, inj, noises, n_reals, cfg, root, R_truth):
    """Calibrate the two-depth target ``i`` jointly; its JSON record.

    ``inj`` is the first depth's injection; the second's has the same σ_r/m_r, s and a at
    ``JOINT_DEPTH_RATIO`` times the height (H̃ times the same)."""
    from analysis.calibration import ModelCache
    from analysis.calibration.joint import JointTarget, calibrate_joint
    from analysis.calibration.synthetic import Injection, synthetic_target

    cache_dir = root / "cache"
    k = JOINT_DEPTH_RATIO
    inj2 = Injection(int(round(inj.H_tilde * k)), inj.ratio, inj.strain_scale,
                     inj.height_d * k)
    t0 = time.process_time()
    tgs = [synthetic_target(j, nz, n, idx, cfg, R_truth=R_truth, cache=ModelCache(cache_dir))
           for j, nz, n, idx in ((inj, noises[0], n_reals[0], i),
                                  (inj2, noises[1], n_reals[1], i + JOINT_SECOND_SEED))]
    t1 = time.process_time()
    names = ("shallow", "deep")
    res = calibrate_joint([JointTarget(t, j.height_d, name=nm)
                           for t, j, nm in zip(tgs, (inj, inj2), names, strict=True)],
                          config=cfg, cache_dir=cache_dir)
    t2 = time.process_time()
    iv = res.intervals
    per = {nm: {"H_tilde": _joint_entry(iv[f"H_tilde[{nm}]"]),
                "strain_scale": _joint_entry(iv[f"strain_scale[{nm}]"])}
           for nm in names if f"H_tilde[{nm}]" in iv}
    rec = {"index": i, "commit": _COMMIT, "joint": True,
           "injection": inj.to_dict(), "injection_deep": inj2.to_dict(),
           "truth_seeds": [t.meta["truth_seed"] for t in tgs],
           # one record per depth for coverage_table: the shared a and σ_r/m_r with each
           # depth's own H̃ and s
           "intervals": {"a_d": _joint_entry(iv["a_d"]), "ratio": _joint_entry(iv["ratio"]),
                         **per.get("shallow", {})},
           "intervals_deep": {"a_d": _joint_entry(iv["a_d"]),
                              "ratio": _joint_entry(iv["ratio"]), **per.get("deep", {})},
           "a_d": res.a_d, "ratio": res.ratio, "p_value": res.p_value,
           "one_a_fits": bool(res.one_a_fits), "delta_chi2": res.delta_chi2,
           "model_allowance": res.model_allowance, "n_eval": res.n_eval,
           "cpu_target_s": t1 - t0, "cpu_calibrate_s": t2 - t1}
    return json.loads(json.dumps(rec, default=float))


def summarise_joint(records) -> dict:
    """Coverage of the joint intervals (a and σ_r/m_r once per target; H̃ and s per depth)
    and the one-a test's false-alarm rate."""
    from analysis.calibration.coverage import binomial_band, coverage_table

    deep = [{"injection": r["injection_deep"], "intervals": r["intervals_deep"]}
            for r in records]
    figures = {"coverage_joint": coverage_table(records, "intervals"),
               "coverage_joint_deep": [row for row in coverage_table(deep, "intervals")
                                       if row["parameter"] in ("H_tilde", "strain_scale")]}
    by_h = []
    for h in sorted({r["injection"]["H_tilde"] for r in records}):
        sub = [r for r in records if r["injection"]["H_tilde"] == h]
        by_h.extend({"H_tilde_true": h, **row} for row in coverage_table(sub, "intervals"))
    figures["by_H_tilde"] = by_h
    n = len(records)
    rejected = [not r["one_a_fits"] for r in records]
    fa = float(np.mean(rejected)) if n else math.nan
    lo, hi = binomial_band(0.68, n) if n else (math.nan, math.nan)
    figures["summary"] = {
        "n_targets": n, "one_a_false_alarm": fa,
        "one_a_false_alarm_err": math.sqrt(fa * (1 - fa) / n) if n else math.nan,
        "one_a_alpha": 0.05,
        "p_values": [float(r["p_value"]) for r in records],
        # the one-a test's null (one a true): analysis.calibration.coverage.MEASURED_JOINT
        "null_delta_chi2": sorted(round(float(r["delta_chi2"]), 3) for r in records),
        "null_delta_chi2_mean": float(np.mean([r["delta_chi2"] for r in records])) if n
        else math.nan,
        "cpu_calibrate_s_mean": float(np.mean([r["cpu_calibrate_s"] for r in records])),
        "cpu_total_s": float(sum(r["cpu_calibrate_s"] + r["cpu_target_s"] for r in records)),
        "band99_of_cov68_lo": lo, "band99_of_cov68_hi": hi,
        "record_commits": sorted({r.get("commit", "unrecorded") for r in records}),
    }
    return figures


def _print_joint(figures):
    for key in ("coverage_joint", "coverage_joint_deep"):
        print(f"\n{key}: parameter   n   bias (rel)        cov68          cov95     one-sided "
              f"unident.")
        for r in figures[key]:
            print(f"  {r['parameter']:>12} {r['n']:3d} {r['bias']:+.3f}±{r['bias_err']:.3f} "
                  f"({r['rel_bias']:+.1%})  {r['cov68']:.2f}±{r['cov68_err']:.2f}  "
                  f"{r['cov95']:.2f}±{r['cov95_err']:.2f}  {r['one_sided']:.2f} "
                  f"{r['unidentifiable']:.2f}")
    s = figures["summary"]
    print(f"\none a rejected at p < 0.05 (a false alarm: one a is true): "
          f"{s['one_a_false_alarm']:.2f} ± {s['one_a_false_alarm_err']:.2f} of "
          f"{s['n_targets']}")
    print(json.dumps({k: v for k, v in s.items() if k not in ("p_values", "null_delta_chi2")},
                     indent=1))


def noise_match(noise, n_real, height_d, cfg, root, R_truth) -> dict:
    """The scatter between the synthetic realizations of the first injection, measured as
    on the DEM ensemble (:func:`noise_from_realizations`), next to the DEM's."""
    from analysis.calibration import ModelCache
    from analysis.calibration.synthetic import Injection, noise_from_realizations, synthetic_target

    h, r, s = injections(1)[0]
    k = 40  # many, so the measured scatter is precise (the targets have n_real)
    tg = synthetic_target(Injection(h, r, s, height_d), noise, k, 0, cfg, R_truth=R_truth,
                          cache=ModelCache(root / "cache"))
    syn = noise_from_realizations(tg.realizations, smooth=0)
    # both RMS over the γ points (the per-point sd from few realizations is a χ variate:
    # a median of them is biased low)
    return {"dem_rel_sd_rms": float(np.sqrt(np.mean(noise.rel_sd ** 2))), "dem_lag1": noise.lag1,
            "synthetic_rel_sd_rms": float(np.sqrt(np.mean(syn.rel_sd ** 2))),
            "synthetic_lag1": syn.lag1, "synthetic_realizations": k}


def model_noise_check(Rs, root: Path) -> list[dict]:
    """The calibration's own model noise alone: one injection (H̃ = 4 fixed, σ_r/m_r = 0.25,
    s = 1, H = 15.6 d) with 3 % independent scatter on the demo's γ range, fitted at each R."""
    from analysis.calibration import CalibrationConfig, ModelCache, calibrate
    from analysis.calibration.synthetic import Injection, NoiseModel, synthetic_target

    noise = NoiseModel(gamma=np.linspace(0.0131, 2.52, 59), rel_sd=np.full(59, 0.03), lag1=0.0)
    inj = Injection(4, 0.25, 1.0, 15.6)
    rows = []
    for R in Rs:
        cfg = CalibrationConfig(R=R, n_grid=7, n_seed_boot=0, n_boot=0, gamma_min=0.05,
                                allow_unreliable=True)
        tg = synthetic_target(inj, noise, 4, 900, cfg, R_truth=2048,
                              cache=ModelCache(root / "cache"))
        res = calibrate(tg, inj.height_d, H_tilde=4, config=cfg, cache_dir=root / "cache")
        iv = res.intervals.get("ratio", {})
        rows.append({"R": R, "ratio_true": inj.ratio, "ratio": res.ratio,
                     "ratio_lo95": iv.get("lo95"), "ratio_hi95": iv.get("hi95"),
                     "strain_scale_true": inj.strain_scale, "strain_scale": res.strain_scale,
                     "chi2_red": res.chi2_red})
        print(json.dumps(rows[-1], default=float), flush=True)
    return rows


def _done(path: Path) -> dict[int, dict]:
    out = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                r = json.loads(line)
            except json.JSONDecodeError:  # a line cut by an interruption: recomputed
                continue
            out[int(r["index"])] = r
    return out


def summarise(records):
    from analysis.calibration.coverage import binomial_band, coverage_table

    figures = {}
    for kind in KINDS:
        rows = coverage_table(records, kind)
        if rows:
            figures[f"coverage_{kind}"] = rows
    by_h = []
    for h in sorted({r["injection"]["H_tilde"] for r in records}):
        sub = [r for r in records if r["injection"]["H_tilde"] == h]
        for row in coverage_table(sub, "baseline"):
            by_h.append({"H_tilde_true": h, **row})
        for row in coverage_table(sub, "posterior"):
            by_h.append({"H_tilde_true": h, "kind": "posterior", **row})
    if by_h:
        figures["by_H_tilde"] = by_h
    n = len(records)
    lo, hi = binomial_band(0.68, n) if n else (math.nan, math.nan)
    figures["summary"] = {
        "n_targets": n, "reliable_fraction": float(np.mean([r["reliable"] for r in records])),
        "cpu_calibrate_s_mean": float(np.mean([r["cpu_calibrate_s"] for r in records])),
        "cpu_posterior_s_mean": float(np.mean([r.get("cpu_posterior_s", 0) for r in records])),
        "cpu_total_s": float(sum(r["cpu_calibrate_s"] + r["cpu_target_s"]
                                 + r.get("cpu_posterior_s", 0) for r in records)),
        "band99_of_cov68_lo": lo, "band99_of_cov68_hi": hi,
        # the code that made the records (a resumed directory may hold several; records
        # made before the commit was recorded say "unrecorded")
        "record_commits": sorted({r.get("commit", "unrecorded") for r in records}),
    }
    return figures


def _print(figures):
    for kind in KINDS:
        rows = figures.get(f"coverage_{kind}")
        if not rows:
            continue
        print(f"\n{kind}: parameter   n   bias (rel)        cov68          cov95     "
              f"one-sided unident.")
        for r in rows:
            print(f"  {r['parameter']:>12} {r['n']:3d} {r['bias']:+.3f}±{r['bias_err']:.3f} "
                  f"({r['rel_bias']:+.1%})  {r['cov68']:.2f}±{r['cov68_err']:.2f}  "
                  f"{r['cov95']:.2f}±{r['cov95_err']:.2f}  {r['one_sided']:.2f} "
                  f"{r['unidentifiable']:.2f}")
    print("\n" + json.dumps(figures["summary"], indent=1))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 targets at H̃ = 4, 6, R = 64")
    ap.add_argument("-o", "--output", dest="out", type=Path, default=None,
                    help="resumable directory (default /tmp/coverage_bench[_quick])")
    ap.add_argument("--ensemble", type=Path, default=DEMO,
                    help="the analysed DEM ensemble whose γ grid, height, realization count "
                         "and scatter the targets copy (read only)")
    ap.add_argument("--n-targets", type=int, default=None, help="default 54 (quick 6)")
    ap.add_argument("--R", type=int, default=None, help="model paths per evaluation "
                    "(default 128; quick 64)")
    ap.add_argument("--R-truth", type=int, default=2048, help="paths of the truth curves")
    ap.add_argument("--n-grid", type=int, default=9)
    ap.add_argument("--n-seed-boot", type=int, default=None,
                    help="further model seeds (default: the calibration's own, 8)")
    ap.add_argument("--H-min", type=int, default=None, help="lower end of the scanned H̃ "
                    "range (default: the calibration's own)")
    ap.add_argument("--H-max", type=int, default=14, help="upper end of the scanned H̃ range")
    ap.add_argument("--gamma-min", type=float, default=0.05)
    ap.add_argument("--no-survey", dest="survey", action="store_false",
                    help="fit every lattice in full (the calibration's default surveys each "
                         "on the coarse grid first: analysis.calibration.scan)")
    ap.add_argument("--first", type=int, default=0, metavar="K",
                    help="start at target K (a second process on the same directory takes the "
                         "second half; the records and the model cache are shared, a target "
                         "both ran is kept once)")
    ap.add_argument("--joint", type=Path, default=None, metavar="ENSEMBLE2",
                    help="injection–recovery of the joint calibration: a second depth at 1.5× "
                         "the first's height, on this analysed ensemble's γ grid and scatter")
    ap.add_argument("--model-noise", type=int, nargs="+", metavar="R", default=None,
                    help="only the check of the model's own noise: one low-noise injection at "
                         "fixed H̃ fitted at each of these R")
    args = ap.parse_args(argv)
    if args.model_noise:
        started = datetime.datetime.now(datetime.UTC)
        rows = model_noise_check(args.model_noise, args.out or Path("/tmp/coverage_noise"))
        path = write_result("calibration", {"model_noise": rows}, args=args, started=started)
        print(f"result: {path}")
        return 0
    args.n_targets = args.n_targets or (6 if args.quick else 54)
    args.R = args.R or (64 if args.quick else 128)
    root = args.out or Path("/tmp/coverage_bench_quick" if args.quick else "/tmp/coverage_bench")
    started = datetime.datetime.now(datetime.UTC)

    from analysis.calibration.synthetic import Injection

    noise, height_d, n_real = noise_of(args.ensemble)
    cfg = config(args)
    if args.joint:
        noise2, _, n_real2 = noise_of(args.joint)
    hs = (4, 6) if args.quick else H_TILDES
    spec = {"ensemble": str(args.ensemble), "H_min": cfg.H_tilde_range[0], "R": args.R,
            "R_truth": args.R_truth, "noise": NOISE_VERSION,
            "n_grid": args.n_grid, "n_seed_boot": args.n_seed_boot, "H_max": args.H_max,
            "gamma_min": args.gamma_min, "H_tildes": list(hs), "ratios": list(RATIOS),
            "survey": args.survey,
            "scales": list(SCALES)}
    if args.joint:
        spec |= {"joint": str(args.joint), "depth_ratio": JOINT_DEPTH_RATIO}
    claim_directory(root, spec, "bench calibration", "bench.json")
    print(f"targets: {args.n_targets} on the γ grid of {args.ensemble} ({noise.gamma.size} "
          f"points, {n_real} realizations, H = {height_d:g} d; scatter between realizations "
          f"RMS {np.sqrt(np.mean(noise.rel_sd ** 2)):.3f} of w, lag-1 correlation "
          f"{noise.lag1:.2f}); "
          f"R = {args.R}, truth R = {args.R_truth}, n_grid = {args.n_grid}, "
          f"H̃ range {cfg.H_tilde_range[0]}..{args.H_max}, n_seed_boot = {args.n_seed_boot}",
          flush=True)
    jl = root / "results.jsonl"
    done = _done(jl)
    todo = [(i, inj) for i, inj in enumerate(injections(args.n_targets, hs))
            if i not in done and i >= args.first]
    print(f"{len(done)} done before, {len(todo)} to run -> {jl}", flush=True)
    t_start = time.perf_counter()
    for k, (i, (h, r, s)) in enumerate(todo):
        inj = Injection(h, r, s, height_d)
        if args.joint:
            rec = run_one_joint(i, inj, (noise, noise2), (n_real, n_real2), cfg, root,
                                args.R_truth)
        else:
            rec = run_one(i, inj, noise, n_real, cfg, root, args.R_truth)
        with jl.open("a") as f:
            f.write(json.dumps(rec) + "\n")
        done[i] = rec
        el = time.perf_counter() - t_start
        if args.joint:
            a = rec["intervals"]["a_d"]
            print(f"[{k + 1}/{len(todo)}] #{i} H̃={h},{rec['injection_deep']['H_tilde']} "
                  f"ratio={r} s={s}: a {a['best']:.2f} 68 % [{a['lo68']:.2f}, {a['hi68']:.2f}] "
                  f"(true {inj.a_d:.2f}) ratio {rec['ratio']:.3f} p(one a) "
                  f"{rec['p_value']:.2f} cpu {rec['cpu_calibrate_s']:.0f} s; elapsed {el:.0f} "
                  f"s, eta {el / (k + 1) * (len(todo) - k - 1):.0f} s", flush=True)
            continue
        b = rec["baseline"]
        print(f"[{k + 1}/{len(todo)}] #{i} H̃={h} ratio={r} s={s}: H̃ {rec['H_tilde']} "
              f"a {b['a_d']['best']:.2f}±{b['a_d']['hi68'] - b['a_d']['best']:.2f} "
              f"(true {inj.a_d:.2f}) ratio {rec['ratio']:.3f} χ²/dof {rec['chi2_red']:.2f} "
              f"cpu {rec['cpu_calibrate_s']:.0f}+{rec['cpu_posterior_s']:.1f} s; "
              f"elapsed {el:.0f} s, eta {el / (k + 1) * (len(todo) - k - 1):.0f} s",
              flush=True)
    records = [done[i] for i in sorted(done) if i < args.n_targets]
    if args.joint:
        figures = summarise_joint(records)
        figures["setup"] = {**spec, "height_d": height_d, "n_realizations": [n_real, n_real2],
                            "n_gamma": [int(noise.gamma.size), int(noise2.gamma.size)]}
        _print_joint(figures)
        path = write_result("calibration_joint", figures, args=args, quick=args.quick,
                            started=started)
        print(f"\nresult: {path}")
        return 0
    figures = summarise(records)
    figures["noise_match"] = noise_match(noise, n_real, height_d, cfg, root, args.R_truth)
    figures["setup"] = {**spec, "height_d": height_d, "n_realizations": n_real,
                        "noise_rel_sd_rms": float(np.sqrt(np.mean(noise.rel_sd ** 2))),
                        "noise_lag1": noise.lag1, "n_gamma": int(noise.gamma.size)}
    _print(figures)
    print("scatter between realizations:", json.dumps(figures["noise_match"]))
    path = write_result("calibration", figures, args=args, quick=args.quick, started=started)
    print(f"\nresult: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
