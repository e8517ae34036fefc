"""A 3-D snapshot of the cell: the grains of one frame as spheres coloured by their
displacement since the shear start, rendered off-screen with pyvista (VTK).

Off-screen rendering needs no display: without ``DISPLAY`` VTK is told to use its EGL render
window (``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``), which on a machine without a GPU
renders in software through Mesa (Debian ``libegl1``, ``libegl-mesa0``,
``libgl1-mesa-dri``; installed by ``make bootstrap``).  With a display, VTK's default
(X) window is used off-screen.
"""

from __future__ import annotations

import io
import os
from collections import deque
from dataclasses import dataclass

import numpy as np
from matplotlib.image import imsave

from analysis.export import grain_frames
from splitbase.extras import optional

__all__ = ["Snapshot", "render_frame", "render_snapshot"]

#: Debian packages of the software (Mesa) EGL path of VTK's off-screen rendering.
RENDER_PACKAGES = ("libegl1", "libegl-mesa0", "libgl1-mesa-dri")


@dataclass
class Snapshot:
    """A rendered snapshot.

    Attributes
    ----------
    png : bytes
        The PNG image.
    timestep : int
        Timestep of the frame shown.
    n_grains : int
        Grains drawn.
    max_displacement : float
        Largest displacement magnitude [d] (the top of the colour scale).
    """

    png: bytes
    timestep: int
    n_grains: int
    max_displacement: float


def _offscreen_env() -> None:
    # VTK's wheels pick the X window first and fall back to EGL with a warning when there is
    # no display; choosing EGL up front is silent
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def render_frame(positions, radius, displacement_d, box=None, window_size=(1000, 640),
                 title: str = "") -> bytes:
    """Render grains as spheres coloured by a displacement; return the PNG.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Grain centres [m].
    radius : array_like, shape (n,)
        Grain radii [m].
    displacement_d : array_like, shape (n,)
        The colour: displacement [d].
    box : array_like, shape (3, 2), optional
        Box bounds, drawn as an outline (up to the top of the grains).
    window_size : (int, int)
        Image size in pixels.
    title : str
        Text in the upper left corner.

    Returns
    -------
    bytes
        PNG.

    Raises
    ------
    RuntimeError
        When VTK cannot render off-screen (the message names the packages it needs).
    splitbase.extras.MissingExtra
        When pyvista is not installed (the ``viz`` extra).
    """
    _offscreen_env()
    with optional("viz", "the 3-D snapshot"):
        import pyvista as pv

    pos = np.asarray(positions, float).reshape(-1, 3)
    if pos.shape[0] == 0:
        raise ValueError("snapshot: the frame has no grains")
    cloud = pv.PolyData(pos)
    cloud.point_data["radius"] = np.asarray(radius, float)
    cloud.point_data["displacement [d]"] = np.asarray(displacement_d, float)
    spheres = cloud.glyph(geom=pv.Sphere(radius=1.0, theta_resolution=14, phi_resolution=10),
                          scale="radius", orient=False)
    try:
        pl = pv.Plotter(off_screen=True, window_size=list(window_size))
        pl.set_background("white")
        pl.add_mesh(spheres, scalars="displacement [d]", cmap="viridis", smooth_shading=True,
                    scalar_bar_args={"title": "displacement [d]", "color": "black",
                                     "vertical": True, "position_x": 0.88,
                                     "position_y": 0.15})
        if box is not None:  # the box up to the top of the bed (LIGGGHTS boxes reach higher)
            b = np.array(box, float)
            b[2, 1] = min(b[2, 1], float(np.max(pos[:, 2] + cloud.point_data["radius"])))
            pl.add_mesh(pv.Box(bounds=b.ravel()).outline(), color="gray", line_width=1)
        if title:
            pl.add_text(title, font_size=9, color="black")
        pl.camera_position = "iso"
        pl.camera.azimuth = 180  # look from the fixed side, down onto the moving half
        pl.camera.zoom(1.15)
        img = pl.screenshot(return_img=True)
        pl.close()
    except Exception as exc:  # VTK raises plain RuntimeError/others from the GL layer
        raise RuntimeError(f"snapshot: off-screen rendering failed ({exc}); VTK needs an X "
                           f"display or EGL (Debian {', '.join(RENDER_PACKAGES)})") from exc
    if img is None or np.ptp(np.asarray(img)) == 0:
        raise RuntimeError("snapshot: the off-screen render is blank; VTK needs an X display "
                           f"or EGL (Debian {', '.join(RENDER_PACKAGES)})")
    buf = io.BytesIO()
    imsave(buf, np.asarray(img), format="png")
    return buf.getvalue()


def render_snapshot(run_dir, frame: int = -1, every: int = 1,
                    window_size=(1000, 640)) -> Snapshot:
    """Render one frame of a run, grains coloured by their displacement since the shear start.

    Parameters
    ----------
    run_dir : path-like
        A run directory (or what :func:`analysis.io.rundir.find_inputs` takes).
    frame : int
        Which of the frames from the shear start (every ``every``-th) to show; −1 the last.
    every : int
        Frames between those followed for the unwrapped displacement.
    window_size : (int, int)
        Image size in pixels.

    Returns
    -------
    Snapshot
    """
    if frame == -1:  # only the last frame is kept while the displacements are followed
        chosen = deque(grain_frames(run_dir, every), maxlen=1)[0]
    else:
        frames = list(grain_frames(run_dir, every))
        if not -len(frames) <= frame < len(frames):
            raise ValueError(f"snapshot: frame = {frame} outside the {len(frames)} frames "
                             "from the shear start")
        chosen = frames[frame]
    fr = chosen.frame
    d = chosen.cell.d if chosen.cell is not None else 1.0
    if "radius" not in fr.columns:
        raise ValueError(f"snapshot: the dump needs a 'radius' column; columns: "
                         f"{', '.join(fr.columns)}")
    mag = np.linalg.norm(chosen.displacement, axis=1) / d
    title = (f"step {int(fr.timestep)}, t = {chosen.time:.3g} s after the shear start; "
             f"{fr.n} grains")
    png = render_frame(fr.positions(unwrapped=False), fr["radius"], mag, fr.box, window_size,
                       title)
    return Snapshot(png, int(fr.timestep), int(fr.n), float(mag.max()))
