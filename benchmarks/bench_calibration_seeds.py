"""The model noise of a calibration's profile: χ²_tot(H̃) of one synthetic target over seeds.

Run with ``python benchmarks/bench_calibration_seeds.py INDEX --seeds 0 1 2 3 [--R 128]``.

Target ``INDEX`` of ``splitbottom bench calibration`` (the same injection, truth seed, noise
and demo ensemble; :mod:`bench_calibration`) is calibrated with each model ``seed`` (no
further seeds: ``n_seed_boot`` = 0, so the profile is one seed's), the data fixed.  Per seed
it prints the profile (χ²_tot, the shape's χ², the height term and the best σ_r/m_r per
lattice); at the end, per lattice the spread of χ²_tot over the seeds and its pooled value —
to set beside the intervals' thresholds Δχ² = 1 and 3.84.  The model cache is ``DIR/cache``
(``-o DIR``, default /tmp/coverage_seeds).
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_calibration as bc  # noqa: E402
from _results import write_result  # noqa: E402


def profile_of(idx: int, seed: int, R: int, cache: Path) -> dict:
    """One seed's profile of target ``idx``."""
    from analysis.calibration import CalibrationConfig, ModelCache, calibrate
    from analysis.calibration.synthetic import Injection, synthetic_target

    noise, height_d, n_real = bc.noise_of(bc.DEMO)
    h, r, s = bc.injections(idx + 1)[idx]
    inj = Injection(h, r, s, height_d)
    cfg = CalibrationConfig(R=R, n_grid=9, H_tilde_range=(3, 14), n_seed_boot=0,
                            gamma_min=0.05, allow_unreliable=True, seed=seed)
    tg = synthetic_target(inj, noise, n_real, idx, cfg, R_truth=2048, cache=ModelCache(cache))
    t0 = time.process_time()
    res = calibrate(tg, inj.height_d, config=cfg, cache_dir=cache)
    t = res.profile
    return {"index": idx, "injection": [h, r, s], "seed": seed, "R": R,
            "cpu_s": time.process_time() - t0,
            "w_s_rel_err": res.w_stationary_err_d / res.w_stationary_d,
            "H_tilde": t["H_tilde"].tolist(), "chi2_tot": t["chi2_tot"].round(2).tolist(),
            "chi2_shape": t["chi2"].round(2).tolist(),
            "height_term": t["height_term"].round(2).tolist(),
            "ratio": t["ratio"].round(4).tolist()}


def spread(rows: list[dict]) -> dict:
    """Per lattice scanned by every seed: σ of χ²_tot over the seeds; and pooled."""
    common = sorted(set.intersection(*[set(r["H_tilde"]) for r in rows]))
    per = {}
    for h in common:
        v = [r["chi2_tot"][r["H_tilde"].index(h)] for r in rows]
        per[int(h)] = float(np.std(v, ddof=1))
    pooled = float(np.sqrt(np.mean(np.square(list(per.values()))))) if per else float("nan")
    best = [int(r["H_tilde"][int(np.argmin(r["chi2_tot"]))]) for r in rows]
    return {"sd_chi2_tot": per, "sd_pooled": pooled, "best_H_tilde_per_seed": best}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("index", type=int, help="the bench's target number")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--R", type=int, default=128)
    ap.add_argument("-o", "--output", dest="out", type=Path, default=Path("/tmp/coverage_seeds"))
    args = ap.parse_args(argv)
    started = datetime.datetime.now(datetime.UTC)
    rows = []
    for seed in args.seeds:
        rows.append(profile_of(args.index, seed, args.R, args.out / "cache"))
        print(json.dumps(rows[-1]), flush=True)
    if len(rows) < 2:
        raise SystemExit("bench_calibration_seeds: a spread needs at least 2 seeds")
    summary = spread(rows)
    print(json.dumps(summary))
    path = write_result("calibration_seeds", {"profiles": rows, **summary}, args=args,
                        started=started)
    print(f"result: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
