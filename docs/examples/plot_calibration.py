"""
Calibrating the band model against a DEM w(γ)
=============================================

The measured surface width transient of a real LIGGGHTS ensemble (the demo's 4 realizations
of ``demo_glass_beads_straight``, H = 15.6 d, pooled; shipped with the package as
``analysis.exampledata.path("wgamma_glass_beads_15d.csv")``, the same file as
``examples/wgamma_glass_beads_15d.csv``) fixes the band model's refresh distribution through
``σ_r/m_r``: the *shape* of ``w/w_s`` against γ is fitted, the lattice height H̃ is profiled
(every admissible lattice is fitted, and its χ² plus a height term ranks it) and the lattice
length ``a`` follows from the stationary width (see :doc:`/science/calibration`).

This is the README's ``splitbottom calibrate examples/wgamma_glass_beads_15d.csv -o out/cal
--height-d 15.6`` with the coarse settings of ``--quick`` (``CalibrationConfig.quick()``: a
5-point grid of σ_r/m_r, R = 96 realizations per model evaluation, 10 bootstrap refits), so
that it runs in about 40 s.  Its intervals are narrower than the full settings' (the README's
command, 472 s on a loaded 2-core machine, gives H̃ = 10 with 68 % [2.74, 10.7] and
a = 1.56 d with 68 % [1.46, 5.7] d, none of them identifiable; ``--quick`` gives H̃ = 9 with
68 % [8.92, 9.47]): quote the full run's.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
from PIL import Image

from analysis import exampledata
from analysis.calibration import CalibrationConfig, calibrate, load_curve
from analysis.calibration.compare import plot_calibration, plot_profile

curve, meta = load_curve(exampledata.path("wgamma_glass_beads_15d.csv"))
print(f"{len(curve)} points, γ = {curve['gamma'].min():.2f} .. {curve['gamma'].max():.2f}")

res = calibrate(curve, height_d=15.6, config=CalibrationConfig.quick())
print("\n".join(res.summary_lines()))
print("reliable:", res.reliable)

# %%
# Left: the data and the best model (``w`` in d; open symbols are points below the model's
# first event, which are not fitted), the band is the model's error.  Right: χ² of the
# evaluations against ``σ_r/m_r`` at the best H̃, with the 68 % interval of the profile over
# H̃.  This is the ``calibration.png`` that ``splitbottom calibrate`` writes.
out = Path(tempfile.mkdtemp())
plt.figure(figsize=(11, 4.2))
plt.imshow(Image.open(plot_calibration(res, out / "calibration.png", label="DEM")))
_ = plt.axis("off")

# %%
# The profile over H̃ (``profile.png``): for every lattice height the best χ² of the shape
# (scaled by the model's noise) plus the height term, with the 68 % and 95 % thresholds above
# the minimum; the lattices below a threshold form the interval of H̃, and ``a = H/H̃``
# follows on the right axis.
plt.figure(figsize=(7, 4.5))
plt.imshow(Image.open(plot_profile(res, out / "profile.png")))
_ = plt.axis("off")
