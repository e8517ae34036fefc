"""Writing the pyplot figures of the DEM report and the calibration comparison."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save_pyplot(fig, path, dpi: int = 110) -> Path:
    """Lay out ``fig`` (``tight_layout``), write it as PNG, close it; return the path."""
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
