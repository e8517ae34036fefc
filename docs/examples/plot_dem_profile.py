r"""
DEM: a surface displacement profile and its erf fit
===================================================

The surface frames of a real LIGGGHTS run of the ``tiny_spheres_straight`` preset (481
spheres, straight cell 6 d × 14 d, H = 5 d; the frames are shipped with the package,
``analysis.exampledata.path("surface_frames")``) are read with :func:`analysis.read`.
Between two frames every grain near the surface is matched by id, its x-displacement is binned
against y and normalised by the slider displacement,
:math:`D(y) = \langle \Delta x \rangle_\mathrm{bin} / \Delta x_\mathrm{slider}`.  The zone
profile is the erf of the paper's Eq. 1,
:math:`D(y) = \tfrac12 \bigl(1 + \operatorname{erf}\frac{y - y_0}{\sqrt2\, w}\bigr)`; its width
is measured by :func:`analysis.fit_width`, the standard deviation of
:math:`\mathrm{d}D/\mathrm{d}y` (the erf's :math:`w` for an erf profile).
"""

import matplotlib.pyplot as plt
import numpy as np
from scipy.special import erf

import analysis
from analysis import exampledata
from analysis.observables import StraightProfile

DATA = exampledata.path("surface_frames")

d = 2e-3  # grain diameter (m)
speed, dt = 0.02, 1.07e-5  # slider speed (m/s) and timestep (s) of the run
traj = analysis.read(str(DATA / "shear_surface.*.txt"))
print(f"{len(traj)} frames, timesteps {traj.timesteps[0]} .. {traj.timesteps[-1]}")
f0, f1 = traj[0], traj[-1]
print(f"{f0.n} surface grains in the first frame, box {f0.box.tolist()}, "
      f"periodic {f0.periodic}")

# %%
# The profile over the whole run (first to last frame: 4 d of slider displacement), in bins of
# one grain diameter across the cell, and its erf fit.
edges = np.arange(-7, 7.01, 1.0) * d
slider_dx = speed * (f1.timestep - f0.timestep) * dt
prof = StraightProfile(edges, depth=1.5 * d).compute_frames(f0, f1, slider_dx)
fit = prof.fit
print(f"w = {fit.w / d:.2f} ± {fit.w_err / d:.2f} d, y0 = {fit.y0 / d:.2f} ± "
      f"{fit.y0_err / d:.2f} d (ok: {fit.ok})")
print(prof.profile.head())

# %%
# The same width by hand: :func:`analysis.fit_width` (the standard deviation of dD/dy, the
# package's one estimator) takes any profile (coordinates, values and optional errors) and
# returns the width, the centre and their standard errors; :func:`analysis.fit_erf` is the
# least-squares erf fit, drawn below.
ok = np.isfinite(prof.normalised)
again = analysis.fit_width(prof.centres[ok], prof.normalised[ok], prof.normalised_err[ok])
erf_fit = analysis.fit_erf(prof.centres[ok], prof.normalised[ok])
print(f"fit_width: w = {again.w / d:.2f} d, y0 = {again.y0 / d:.2f} d; "
      f"erf fit: w = {erf_fit.w / d:.2f} d")

fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
ax.errorbar(prof.centres / d, prof.normalised, yerr=prof.normalised_err, fmt="o",
            label="DEM, surface layer")
y = np.linspace(edges[0], edges[-1], 300)
ax.plot(y / d, 0.5 * (1 + erf((y - fit.y0) / (np.sqrt(2) * fit.w))),
        label=f"erf of the zone width, w = {fit.w / d:.2f} d")
ax.set_xlabel("y / d (split at 0; the y > 0 half moves)")
ax.set_ylabel("D(y)")
ax.legend(loc="upper left")

# %%
# Frame by frame the profile is noisier (0.5 d of slider displacement each); the widths of
# consecutive pairs:
for a, b in zip(traj[:-1], traj[1:], strict=True):
    p = StraightProfile(edges, depth=1.5 * d).compute_frames(
        a, b, speed * (b.timestep - a.timestep) * dt)
    print(f"step {b.timestep:6d}: w = {p.fit.w / d:5.2f} ± {p.fit.w_err / d:4.2f} d")
