"""Print the band model's stationary w̃_s/H̃ over H̃ and σ_r/m_r: which w_s/H it can reach.

The height condition H̃·a = H with a = w_s/w̃_s says the measured w_s/H must equal the model's
w̃_s/H̃ at the calibrated (H̃, σ_r/m_r).  This table shows where a measured ratio can land.

Usage (from the repository root; about 15 s on 2 cores)::

    python docs/science/model_reach.py [--R 128] [--H 4 6 9 14] [--ratio 0.2 0.3 0.4 0.5]

The model runs as the calibration runs it (:func:`analysis.calibration.model.model_curve`, the
default :class:`~analysis.calibration.config.CalibrationConfig` but ``R``), seed 0.
"""

import argparse

from analysis.calibration.config import CalibrationConfig
from analysis.calibration.model import _band_params, model_curve


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--R", type=int, default=128, help="realizations per model run")
    ap.add_argument("--H", type=int, nargs="+", default=[4, 6, 9, 14])
    ap.add_argument("--ratio", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5])
    args = ap.parse_args(argv)
    cfg = CalibrationConfig(R=args.R)
    head = "H̃ | σ_r/m_r"
    print(f"{head:>14} " + " ".join(f"{r:>7.2f}" for r in args.ratio))
    for H in args.H:
        q = [model_curve(_band_params(cfg, H, r, 0.0, 6.0), 0, 6.0).w_s / H for r in args.ratio]
        print(f"{H:>14} " + " ".join(f"{v:>7.3f}" for v in q), flush=True)


if __name__ == "__main__":
    main()
