"""Writing the figures of the DEM report and the calibration (matplotlib ``Figure`` objects).

The figures are built on :class:`matplotlib.figure.Figure` directly, without pyplot: no global
figure state, no backend selection at import, safe in tests, threads and batch jobs.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["save_figure", "set_wrapped_title"]

#: width of an average character of the default font (DejaVu Sans) in units of the font size;
#: a conservative mean over the digits, letters, brackets and Greek letters of our titles
_CHAR_EM = 0.6


def set_wrapped_title(ax, text: str, fontsize: float = 9) -> None:
    """Set ``ax``'s title, wrapped at spaces into lines no wider than the axes.

    A title longer than its axes is cut off at the figure's edge or runs into the next panel's;
    the line length is the axes' width (at the figure's present layout) over an average
    character's width.  Line breaks already in ``text`` are kept, and none is made inside an
    ``x = value``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    text : str
        The title.
    fontsize : float
        Its font size in points.
    """
    width_pt = ax.get_position().width * ax.figure.get_figwidth() * 72
    n = max(20, int(width_pt / (_CHAR_EM * fontsize)))
    # "x = 1" stays on one line: textwrap breaks at ASCII whitespace only, not at U+00A0
    lines = [textwrap.fill(part.replace(" = ", "\u00a0=\u00a0"), n, break_on_hyphens=False)
             for part in text.split("\n")]
    ax.set_title("\n".join(lines).replace("\u00a0", " "), fontsize=fontsize)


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
