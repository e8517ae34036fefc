"""Writing the figures of the DEM report and the calibration (matplotlib ``Figure`` objects).

The figures are built on :class:`matplotlib.figure.Figure` directly, without pyplot: no global
figure state, no backend selection at import, safe in tests, threads and batch jobs.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["save_figure"]


def save_figure(fig: Figure, path, dpi: int = 110) -> Path:
    """Lay out ``fig`` (``tight_layout``) and write it as PNG.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (not created by pyplot: nothing to close).
    path : str or pathlib.Path
        PNG file to write.
    dpi : int
        Resolution.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
