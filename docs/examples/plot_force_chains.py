"""
Force chains in ParaView files: ``splitbottom export``
======================================================

``splitbottom export RUN -o DIR`` writes a run as ParaView files (see :doc:`/analysis/export`):
the grains of every frame, the force chains of the contact dump as lines, the base halves
and walls as surfaces moving with the drive, the coarse-grained fields, and ``run.pvd``,
which opens all of them as one dataset.  This example exports the real
``tiny_spheres_straight`` run shipped with the package (``analysis.exampledata.path(
"contacts_run")``, also ``tests/data/contacts_run``: 481 spheres of d = 2 mm, sheared 2 d,
with the contact dump ``"contacts"``) and renders its last frame off-screen with pyvista
from the exported files alone: the contacts of flowing grains as lines whose width and
colour give the normal force, the moving half of the base and its wall in orange.
"""

import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyvista as pv

from analysis import exampledata
from analysis.export import export
from analysis.fields import FieldOptions

RUN = exampledata.path("contacts_run")  # read only: the export goes to a temporary directory
out = Path(tempfile.mkdtemp()) / "vtk"
export(RUN, out, field_options=FieldOptions(width=1.0, spacing=0.5), progress=None)
for path in sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file()):
    print(path)

# %%
# ``run.pvd`` groups the parts; ParaView (and pyvista's reader) opens it as one
# multi-block dataset per time.
rows = ET.parse(out / "run.pvd").getroot().iter("DataSet")
last = max(float(r.get("timestep")) for r in rows)
reader = pv.get_reader(out / "run.pvd")
reader.set_active_time_value(last)
blocks = reader.read()
grains, forces, walls = (blocks[k] for k in range(3))
print(f"t = {last:.3f} s: {grains.n_points} grains, {forces.n_cells} contacts, "
      f"{walls.n_cells} surface cells; arrays of the force chains: "
      f"{', '.join(forces.cell_data.keys())}")
print("units:", ", ".join(forces.field_data["units"]))

# %%
# The force chains of the last frame.  Contacts between two glued base grains
# (``flowing == 0``) carry meaningless forces and are left out; the others are drawn as
# tubes of radius ∝ the normal force, coloured by it.
keep = np.flatnonzero(forces.cell_data["flowing"] >= 1)
chains = forces.extract_cells(keep).extract_surface(algorithm=None)
fn = np.asarray(chains.cell_data["normal_force_magnitude"])
print(f"{chains.n_cells} contacts of flowing grains; normal force median {np.median(fn):.2e} N, "
      f"max {fn.max():.2e} N; tangential/normal median "
      f"{np.median(chains.cell_data['tangential_force_magnitude'] / fn):.2f}")
chains = chains.cell_data_to_point_data()
tubes = chains.tube(scalars="normal_force_magnitude", radius=0.00004, radius_factor=8.0,
                    absolute=False, n_sides=8)

# off-screen: without an X display VTK's wheels render with EGL (no Xvfb needed); choosing it
# up front keeps VTK from first trying X and warning (as analysis.snapshot does)
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
pv.OFF_SCREEN = True
plotter = pv.Plotter(off_screen=True, window_size=(1100, 700))
plotter.add_mesh(tubes, scalars="normal_force_magnitude", cmap="inferno_r",
                 scalar_bar_args={"title": "normal force [N]"})
low = walls.clip("z", origin=(0, 0, 1.4 * grains.points[:, 2].max()))  # the bed, not the box
moving = low.extract_cells(np.flatnonzero(low.cell_data["moving"]))
fixed = low.extract_cells(np.flatnonzero(
    (low.cell_data["moving"] == 0) & np.isin(low.cell_data["part"], [1, 3])))
plotter.add_mesh(moving, color="orange", opacity=0.35)
plotter.add_mesh(fixed, color="steelblue", opacity=0.2)
plotter.camera_position = [(0.045, -0.05, 0.035), (0.007, 0.0, 0.005), (0, 0, 1)]
image = plotter.screenshot(return_img=True)
plotter.close()

fig, ax = plt.subplots(figsize=(9, 5.7), layout="constrained")
ax.imshow(image)
ax.set_axis_off()
ax.set_title(f"force chains at t = {last:.2f} s (the base half moved 2 d); orange: the "
             "moving base half and wall, blue: the fixed ones", fontsize=9)
plt.show()
