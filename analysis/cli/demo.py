"""``splitbottom demo -o DIR``: the main job of ``make demo``.

The whole pipeline on a small real DEM case: run the preset through the dem_cases runner
(``DIR/dem/<preset>``, resumable: rerunning continues or reuses it), analyze its dumps
(``DIR/dem/<preset>/analysis``), calibrate the band model against its surface w(γ) and write
the comparison (``DIR/calibration``), plus the band-model reference run (``DIR/band``) and
``DIR/summary.json``.  ``--band-only`` runs only the band-model part below.

The band-model part: a run of the paper's reference case (P_p = G(1.5, 0.85), P_r = G(0.8, 0.2),
straight cell) writing the w(γ) table and plot; well under two minutes on two cores.  It
refreshes the path and its neighbours (``refresh = "path+neighbours"``), the mode in which the
model shows the paper's transient (wide initial zone, a minimum near γ ≈ 2, stationary by
γ ≈ 10); see the README's band section for the model default ``"path"``.
"""

from __future__ import annotations

import time
from pathlib import Path

#: The demo configuration (a small version of examples/band.toml).
DEMO_CONFIG = {
    "model": {"H": 20, "m_p": 1.5, "sigma_p": 0.85, "m_r": 0.8, "sigma_r": 0.2,
              "refresh": "path+neighbours", "R": 128, "T": 800, "bulk_every": 5,
              "zone_stats": True},
    "run": {"seed": 0},
    "analysis": {"events": "log", "n_events": 150},
}


#: DEM preset of the demo: 1750 spheres, straight cell 8 × 24 d, H = 8 d, 39 profile frame
#: pairs up to γ ≈ 1.3, ~35 s CPU.  small_rape_seeds_straight (20 pairs) leaves σ_r/m_r at the
#: bound of its range; the tiny_* presets give only 8 pairs up to γ ≈ 0.5.
DEMO_PRESET = "small_glass_beads_straight"


def _band_part(args) -> dict:
    from analysis.band import run as band_run
    from analysis.band_config import parse_config
    from analysis.band_output import write_run

    cfg = parse_config(DEMO_CONFIG, source="demo")
    out = Path(args.output) / "band"
    t0 = time.perf_counter()
    brun = band_run(cfg.params, seed=cfg.seed, progress=True)
    elapsed = time.perf_counter() - t0
    files = write_run(brun, cfg, out, elapsed_s=elapsed)
    st = brun.stationary
    wg = brun.wgamma(n_log=8)
    print(f"band model demo: H~={brun.H}, R={brun.R}, T={brun.T} in {elapsed:.1f} s")
    print(f"stationary zone width w_s = {st.w:.3f} ± {st.w_err:.3f} lattice units"
          + ("" if st.ok else "  [not stationary: " + st.reason + "]"))
    print(wg[["event", "gamma", "w_lattice", "w_err_lattice", "w_over_w_stationary"]]
          .to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    for role, path in files.items():
        print(f"  {role:12s} {path}")
    return {"H": brun.H, "R": brun.R, "T": brun.T, "w_s_lattice": st.w,
            "w_s_err_lattice": st.w_err, "stationary_ok": st.ok, "wall_s": elapsed,
            "files": {k: str(v) for k, v in files.items()}}


def _demo(args) -> int:
    import copy
    import json
    import sys

    from tqdm import tqdm

    from analysis.calibration.compare import rms_residual, write_calibration, write_comparison
    from analysis.cli.calibrate import config_from_args, fit_target
    from analysis.cli.dem import _Bars
    from analysis.compare import analyze_run
    from dem_cases.case import Case
    from dem_cases.errors import DEMRunError
    from dem_cases.runner import run_case

    t_start = time.perf_counter()
    out = Path(args.output)
    if args.band_only:
        _band_part(args)
        return 0
    case = Case.from_preset(args.preset)
    early = copy.copy(args)  # a bad calibration option fails now, not after the DEM run
    early.geometry = "straight"
    config_from_args(early)
    run_dir = out / "dem" / args.preset
    print(f"[1/4] DEM: preset {args.preset}: {case.n_grains} grains, dt {case.timestep:.3g} s "
          f"-> {run_dir}")
    bars = _Bars(enabled=not args.no_progress)
    try:
        res = run_case(case, run_dir, np=args.np, progress=bars,
                       cache_dir=out / "dem" / ".cache")
    except DEMRunError as exc:
        bars.close()
        print(f"splitbottom demo: DEM run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        print(f"resume with: splitbottom demo -o {out}  (or splitbottom dem run {run_dir})",
              file=sys.stderr)
        return 1
    finally:
        bars.close()
    t_dem = time.perf_counter() - t_start
    print(f"      {res.status} in {res.wall_s:.1f} s (this call)")
    print("[2/4] analysis of the dumps (as `splitbottom analyze RUN_DIR`)")
    an = analyze_run(run_dir, progress=lambda fr: tqdm(fr, desc="frames", unit="frame",
                                                         disable=args.no_progress,
                                                         file=sys.stderr))
    from analysis.calibration import load_curve

    curve, meta = load_curve(run_dir)
    print(f"      {an}: {len(curve)} w(γ) points, γ up to {curve['gamma'].max():.3g}, "
          f"w_s = {meta.get('w_stationary_d', float('nan')):.3f} d, "
          f"H = {meta.get('height_d', float('nan')):.2f} d")
    print("[3/4] band model: reference run of the paper's case")
    band = _band_part(args)
    print("[4/4] calibration of the band model against the DEM w(γ)")
    cal_dir = out / "calibration"
    t0 = time.perf_counter()
    cal = fit_target(curve, meta, args, cal_dir)
    files = write_calibration(cal, cal_dir, label=f"DEM {args.preset}")
    files.update(write_comparison(cal, cal_dir, label=f"DEM {args.preset}"))
    t_cal = time.perf_counter() - t0
    rms, n_used = rms_residual(cal)
    wall = time.perf_counter() - t_start
    summary = {
        "preset": args.preset, "run_dir": str(run_dir), "analysis_dir": str(an),
        "dem_wall_s": t_dem, "calibration_wall_s": t_cal, "total_wall_s": wall,
        "n_points": len(curve), "gamma_max": float(curve["gamma"].max()),
        "rms_w_over_ws": rms, "calibration": cal.to_dict(), "band_reference": band,
        "files": {k: str(v) for k, v in files.items()},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, ensure_ascii=False,
                                                 default=str))
    print("\n=== demo summary ===")
    print(f"DEM {args.preset}: {case.n_grains} grains, {len(curve)} frame pairs, "
          f"γ up to {curve['gamma'].max():.2f}, w_s = {cal.w_stationary_d:.2f} d, "
          f"first w = {curve['w'].iloc[0]:.2f} d")
    print("band model calibrated against it:")
    for line in cal.summary_lines():
        print("  " + line)
    print(f"RMS(DEM − model) of w/w_s = {rms:.3f} over the {n_used} fitted points")
    print(f"plots: {files['plot']}, {files['comparison_plot']}, {an / 'w_vs_gamma.png'}, "
          f"{band['files'].get('plot', out / 'band' / 'band.png')}")
    print(f"tables: {files['comparison']}, {files['table']}; summary: {out / 'summary.json'}")
    print(f"total wall time {wall:.1f} s (DEM {t_dem:.1f} s, calibration {t_cal:.1f} s)")
    return 0


def register(sub) -> None:
    from analysis.cli.calibrate import add_fit_args

    p = sub.add_parser("demo", help="the main job of `make demo`: DEM run, analysis, band-model "
                                    "calibration and comparison", description=__doc__)
    p.add_argument("-o", "--output", default="demo_out", help="output directory")
    p.add_argument("--band-only", action="store_true",
                   help="only the band-model reference run (DIR/band), ~15 s")
    p.add_argument("--preset", default=DEMO_PRESET,
                   help=f"DEM preset (default {DEMO_PRESET}; `splitbottom dem presets`)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks of the DEM run (default 1)")
    add_fit_args(p)
    p.set_defaults(func=_demo)
