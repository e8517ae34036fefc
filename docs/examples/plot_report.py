"""
One report of a run: fields, μ = τ/p and a 3D snapshot
======================================================

``splitbottom report RUN -o DIR`` writes one self-contained ``index.html``.  This example
builds it for the real ``tiny_spheres_straight`` run shipped with the package
(``analysis.exampledata.path("contacts_run")``, also ``tests/data/contacts_run``)
(481 spheres, sheared 2 d, with the contact dump ``"contacts"`` of ``[output] dumps``) and
shows two of its sections: the coarse-grained maps (velocity, packing fraction, shear rate
and, from the contact forces, the friction μ = τ/p in the bulk) and the 3D snapshot of the
cell rendered off-screen with pyvista, grains coloured by their displacement since the shear
start.  See :doc:`/analysis/fields` for the definitions.
"""

import io
import re
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from analysis import exampledata
from analysis.fields import FieldOptions, field_maps, run_fields
from analysis.report import SECTIONS, write_html_report
from analysis.snapshot import render_snapshot

RUN = exampledata.path("contacts_run")  # read only: the report goes to a temporary directory

# %%
# The page: the sections of :data:`analysis.report.SECTIONS` this run has data for (a run
# without an analysis has no w(γ) section; the page lists what it leaves out), images
# embedded.
out = Path(tempfile.mkdtemp()) / "report"
page = write_html_report(RUN, out, field_options=FieldOptions(width=1.0, spacing=0.5))
html = page.read_text()
print(f"{page.name}: {len(html) / 1e3:.0f} kB, {html.count('data:image/png')} embedded images")
for sid, title in SECTIONS:
    sec = re.search(rf'<section id="{sid}">(.*?)</section>', html, re.S)
    if sec is not None:
        print(f"  {title}: {'figure' if 'data:image' in sec.group(1) else 'table'}")

# %%
# The maps of the fields section (the same figure as ``splitbottom fields RUN -o DIR``).
rf = run_fields(RUN, FieldOptions(width=1.0, spacing=0.5))
print(f"bulk μ = τ/p: median {np.nanmedian(rf.mu_bulk()):.3f} from "
      f"{len(rf.source['contact_frames'])} contact frames")
fig = field_maps(rf)
plt.figure(figsize=fig.get_size_inches())
buf = io.BytesIO()
fig.savefig(buf, format="png", dpi=90)
plt.imshow(Image.open(buf))
plt.axis("off")

# %%
# The 3D snapshot of the snapshot section: the last frame, off-screen (EGL without a
# display).
snap = render_snapshot(RUN, window_size=(900, 560))
plt.figure(figsize=(9, 5.6))
plt.imshow(Image.open(io.BytesIO(snap.png)))
plt.axis("off")
plt.title(f"step {snap.timestep}: {snap.n_grains} grains, displacement up to "
          f"{snap.max_displacement:.2f} d", fontsize=9)
plt.show()
