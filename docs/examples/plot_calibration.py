"""
Calibrating the band model against a DEM w(γ)
=============================================

The measured surface width transient of a real LIGGGHTS run (the demo preset
``small_glass_beads_straight``, shipped as ``examples/wgamma_glass_beads_dem.csv``) fixes the
band model's refresh distribution through ``σ_r/m_r``: the *shape* of ``w/w_s`` against γ is
fitted, the lattice length ``a`` follows from the stationary width and ``H̃`` from the filling
height (see :doc:`/science/calibration`).

One run of an 8 d deep cell does **not** calibrate: its zone is wider relative to the height
than the model's at any H̃ >= 4, so the height condition has no solution (the full command
``splitbottom calibrate examples/wgamma_glass_beads_dem.csv -o out --height-d 8
--w-stationary 2.364`` fails with that reason).  The example forces the fit through
(``allow_unreliable=True``) at ``H̃ = 4`` with the coarse settings
(``CalibrationConfig.quick``: a 5-point grid, R = 96) to show what the flags say; the
strain scale s is fitted as always.
"""

from pathlib import Path

import matplotlib.pyplot as plt

from analysis.calibration import CalibrationConfig, calibrate, load_curve

try:  # run by sphinx-gallery (no __file__) or as a script from anywhere
    ROOT = Path(__file__).resolve().parents[2]
except NameError:
    ROOT = Path.cwd().parents[1]
curve, meta = load_curve(ROOT / "examples" / "wgamma_glass_beads_dem.csv")
print(curve.head())

res = calibrate(curve, height_d=8.0, w_stationary_d=2.364, H_tilde=4,
                config=CalibrationConfig.quick(allow_unreliable=True))
print("\n".join(res.summary_lines()))
print("reliable:", res.reliable)
for reason in res.failures:
    print("failed:", reason)

# %%
# Data against the best model: both as ``w/w_s``; open symbols are the points at strains below
# the model's first event, where the model's width is the first event's.
c = res.curve
used, skipped = c[~c["below_first_event"]], c[c["below_first_event"]]
fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
ax.errorbar(used["gamma"], used["w_over_ws"], yerr=used["w_err"] / res.w_stationary_d,
            fmt="o", ms=4, label="DEM")
ax.plot(skipped["gamma"], skipped["w_over_ws"], "o", mfc="none", ms=4, color="C0",
        label="DEM (below the first model event)")
ax.plot(c["gamma"], c["w_model_over_ws"], "-", color="C1",
        label=f"band model, σ_r/m_r = {res.ratio:.2f}, s = {res.strain_scale:.2g} "
              f"(UNRELIABLE)")
ax.set_xscale("log")
ax.set_xlabel("strain γ")
ax.set_ylabel("w / w_s")
ax.legend(loc="upper right", fontsize="small")
