"""What the calibration's χ² gives on one injection–recovery target of ``splitbottom bench
calibration`` (default: #11, true H̃ = 10, σ_r/m_r = 0.33, s = 1) at two points over five
model seeds — H̃ = 2, σ_r/m_r = 0.05 (where the former χ² put its optimum) and the truth:
the former χ² (``f = w̃/w̃_s`` scaled to the measured w_s, w̃_s's error in every point's
variance), the present one (:meth:`analysis.calibration.objective._Objective.chi2_at`: the
model normalised over the data's tail strains, no w̃_s error), the present one with the data's
errors alone, and the model's median per-point error relative to the data's (present).

Usage (from the repository root; needs the analysed demo ensemble, ``make demo``)::

    python docs/science/objective_check.py [--ensemble DIR] [--index K] [--R 1024]
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import bench_calibration as B  # noqa: E402

from analysis.calibration import ModelCache  # noqa: E402
from analysis.calibration.fit import _check_inputs, _fitted, _tail  # noqa: E402
from analysis.calibration.objective import _Objective  # noqa: E402
from analysis.calibration.synthetic import Injection, synthetic_target  # noqa: E402
from analysis.calibration.target import as_target  # noqa: E402


def _former(obj, m, s) -> float:
    """The former χ² at strain scale s: f = w̃/w̃_s, w̃_s's error in each point's variance."""
    f, fe = m.shape_at(obj.g, s)
    return float(np.sum((obj.w - obj.w_s * f) ** 2 / (obj.e ** 2 + (obj.w_s * fe) ** 2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ensemble", type=Path, default=B.DEMO)
    ap.add_argument("--index", type=int, default=11)
    ap.add_argument("--R", type=int, default=1024)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/objective_check"))
    args = ap.parse_args()
    cfg = B.config(argparse.Namespace(H_min=2, R=args.R, n_grid=9, H_max=14, n_seed_boot=2,
                                      gamma_min=0.05, survey=True))
    noise, height_d, n_real = B.noise_of(args.ensemble)
    h, r, s = B.injections(54, B.H_TILDES)[args.index]
    inj = Injection(h, r, s, height_d)
    cache = ModelCache(args.cache)
    tg = synthetic_target(inj, noise, n_real, args.index, cfg, R_truth=2048, cache=cache)
    data, height_d, w_s = _check_inputs(as_target(tg).curve, height_d, None, None)
    obj = _Objective(_fitted(data, cfg.gamma_min), w_s, cfg, cache, None,
                     g_tail=data["gamma"].to_numpy(float)[_tail(data)])
    print(f"target #{args.index}: H̃ = {h}, σ_r/m_r = {r}, s = {s}; model R = {args.R}, "
          f"{obj.g.size} points")
    print(f"{'H̃':>3} {'σ_r/m_r':>8} {'seed':>4} | {'s':>6} {'former χ²':>9} | {'s':>6} "
          f"{'χ²':>7} {'data err':>8} {'σ_f/σ':>6}")
    for H, ratio in ((2, 0.05), (h, r)):
        for seed in range(5):
            m = obj.curve(H, ratio, 0.0, seed)
            old = [(_former(obj, m, float(np.exp(x))), float(np.exp(x))) for x in obj.log_s]
            c_old, s_old = min(old)
            c2, sc = obj.profile(m)
            f, fe = obj.shape(m, obj.g, sc)
            print(f"{H:3d} {ratio:8.2f} {seed:4d} | {s_old:6.3f} {c_old:9.1f} | {sc:6.3f} "
                  f"{c2:7.1f} {np.sum((obj.w - obj.w_s * f) ** 2 / obj.e ** 2):8.1f} "
                  f"{np.median(obj.w_s * fe / obj.e):6.2f}")


if __name__ == "__main__":
    main()
