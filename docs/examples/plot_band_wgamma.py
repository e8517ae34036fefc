"""
Band model: the width transient w(γ)
====================================

The fluctuating band model of the paper on a small lattice (H̃ = 14, W = 4H̃), with the
refresh of the path's neighbours (the mode that shows the paper's transient).  An ensemble of
R realizations gives the surface profile of every event exactly; its erf fit gives the width
w, and the strain γ is the local strain averaged over the stationary zone, as for DEM and
experiment (see :doc:`/science/definitions`).

The ensemble here is small so that the example runs in a few seconds; the figures of
:doc:`/science/band_model` use ``R = 128`` and several heights.
"""

import warnings

import matplotlib.pyplot as plt

from analysis.band import simulate

params = {"H": 14, "R": 64, "T": 300, "refresh": "path+neighbours", "bulk_every": 10}
with warnings.catch_warnings():
    # a short run may not pass the stationarity test; the warning says so
    warnings.simplefilter("ignore")
    band = simulate(params, seed=0, progress=None)
    wg = band.wgamma(n_log=80)

st = band.stationary
print(f"stationary zone: y0 = {st.y0:.2f} a, w_s = {st.w:.2f} ± {st.w_err:.2f} a, "
      f"stationary: {st.ok}")
wg = wg[wg["fit_ok"]]
print(wg[["event", "gamma", "w_lattice", "w_over_w_stationary"]].tail())

# %%
# The width against the strain, normalised by the stationary width: the zone starts wide,
# narrows through a minimum and relaxes to ``w_s``.
fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
ax.errorbar(wg["gamma"], wg["w_over_w_stationary"], yerr=wg["w_over_w_stationary_err"],
            fmt="o", ms=3, capsize=0, lw=0.8)
ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
ax.set_xscale("log")
ax.set_xlabel("strain γ")
ax.set_ylabel("w / w_s")
ax.set_title(f"band model, H̃ = {params['H']}, R = {params['R']}, refresh = path+neighbours")

# %%
# Surface profiles of a few events, with the stationary erf profile for reference.
prof = band.profiles([1, 10, 100, 300])
print(prof.columns.tolist())
