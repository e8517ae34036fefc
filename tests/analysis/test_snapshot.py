"""The off-screen 3-D snapshot (pyvista/VTK; EGL + Mesa without a display)."""

import io

import numpy as np
import pytest
from PIL import Image

from analysis.snapshot import render_frame, render_snapshot
from tests.support.datafiles import CONTACTS_RUN


def rgb(png):
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def test_grains_are_drawn_in_the_colours_of_their_displacement():
    # two blocks of grains: displacement 0 (viridis dark purple) and 1 (viridis yellow)
    g = np.stack(np.meshgrid(np.arange(6), np.arange(4), np.arange(3), indexing="ij"),
                 -1).reshape(-1, 3) * 1e-3
    disp = (g[:, 0] > 2.5e-3).astype(float)
    img = rgb(render_frame(g, np.full(len(g), 0.5e-3), disp, window_size=(400, 300)))
    assert img.shape == (300, 400, 3)
    r, gr, b = img[..., 0], img[..., 1], img[..., 2]
    yellow = (r > 150) & (gr > 150) & (b < 100)
    purple = (r > 30) & (b > 50) & (gr < 40) & (r < 120)
    assert yellow.sum() > 500 and purple.sum() > 500, (yellow.sum(), purple.sum())
    assert ((r > 250) & (gr > 250) & (b > 250)).sum() > 0.2 * r.size  # white background


def test_snapshot_of_a_run_and_bad_frames():
    snap = render_snapshot(CONTACTS_RUN, window_size=(500, 320))
    assert snap.timestep == 18692 and snap.n_grains == 481
    assert 1.0 < snap.max_displacement < 3.0  # the bottom moved 2 d; grains near it follow
    img = rgb(snap.png)
    assert img.shape == (320, 500, 3) and img.std() > 20
    with pytest.raises(ValueError, match="frame = 9 outside the 5 frames"):
        render_snapshot(CONTACTS_RUN, frame=9)
