"""Print the full profile over H̃ of one ``bench calibration`` injection (its table of every
lattice: shape χ², height term, seed-mean χ²_tot).

Usage (from the repository root; BENCH_DIR a ``splitbottom bench calibration -o`` directory,
whose model cache makes a rerun cheap)::

    python docs/science/profile_one_target.py BENCH_DIR INDEX [--R 1024] [--H-min 2]
"""

import argparse
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_calibration as bench  # noqa: E402

from analysis.calibration import ModelCache, calibrate  # noqa: E402
from analysis.calibration.synthetic import Injection, synthetic_target  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bench_dir", type=Path)
    ap.add_argument("index", type=int)
    ap.add_argument("--R", type=int, default=1024)
    ap.add_argument("--H-min", type=int, default=2)
    ap.add_argument("--H-max", type=int, default=14)
    ap.add_argument("--n-seed-boot", type=int, default=3)
    ap.add_argument("--ensemble", type=Path, default=bench.DEMO)
    a = ap.parse_args(argv)
    cfg = bench.config(argparse.Namespace(R=a.R, n_grid=9, H_min=a.H_min, H_max=a.H_max,
                                          n_seed_boot=a.n_seed_boot, gamma_min=0.05))
    noise, height_d, n_real = bench.noise_of(a.ensemble)
    h, r, s = bench.injections(a.index + 1)[a.index]
    inj = Injection(h, r, s, height_d)
    cache = a.bench_dir / "cache"
    tg = synthetic_target(inj, noise, n_real, a.index, cfg, R_truth=2048,
                          cache=ModelCache(cache))
    res = calibrate(tg, inj.height_d, config=cfg, cache_dir=cache)
    cols = ["H_tilde", "ratio", "strain_scale", "chi2", "height_term", "chi2_tot"]
    with pd.option_context("display.width", 160):
        print(f"truth H̃ = {h}, σ_r/m_r = {r}, s = {s}; model-noise allowance "
              f"{res.model_allowance:.2f}")
        print(res.profile[cols].round(3).to_string(index=False))
        print(res.intervals["H_tilde"])


if __name__ == "__main__":
    main()
