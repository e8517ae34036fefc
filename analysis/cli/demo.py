"""``splitbottom demo -o DIR``: the main job of ``make demo``.

For now a band-model run of the paper's reference case (P_p = G(1.5, 0.85), P_r = G(0.8, 0.2),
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


def _demo(args) -> int:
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
    return 0


def register(sub) -> None:
    p = sub.add_parser("demo", help="the main job of `make demo`: a band-model w(γ) run")
    p.add_argument("-o", "--output", default="demo_out", help="output directory")
    p.set_defaults(func=_demo)
