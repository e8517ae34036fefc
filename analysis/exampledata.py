"""Real data shipped with the package, for the documentation's gallery and the tutorials.

The files live in ``analysis/data/`` and are installed with the package (package data), so an
example finds them from any working directory and from an installed wheel:

``surface_frames``
    the 9 ``shear_surface.<step>.txt`` frames of a LIGGGHTS run of the preset
    ``tiny_spheres_straight`` (481 spheres, straight cell 6 d × 14 d, H = 5 d; its
    ``README.md`` says how it was made);
``wgamma_glass_beads_15d.csv``
    the pooled surface w(γ) of the demo's LIGGGHTS ensemble (4 realizations of
    ``demo_glass_beads_straight``, H = 15.6 d; the header says how it was made; also
    ``examples/wgamma_glass_beads_15d.csv``, the README's calibration example);
``wgamma_glass_beads_dem.csv``
    the surface w(γ) of a LIGGGHTS run of ``small_glass_beads_straight`` sheared 30 d (H = 8 d;
    the header says how it was made; also ``examples/wgamma_glass_beads_dem.csv``): a cell too
    shallow for the model, whose calibration fails on the height condition;
``contacts_run``
    a run directory of ``tiny_spheres_straight`` with gzip'd grain and contact dumps
    (``tests/data/README.md``; also ``tests/data/contacts_run``).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["NAMES", "path"]

#: The shipped data sets (files or directories under ``analysis/data/``).
NAMES = ("surface_frames", "wgamma_glass_beads_15d.csv", "wgamma_glass_beads_dem.csv",
         "contacts_run")


def path(name: str) -> Path:
    """The path of the shipped data set ``name`` (one of :data:`NAMES`).

    Parameters
    ----------
    name : str
        A name of :data:`NAMES`.

    Returns
    -------
    pathlib.Path
        The installed file or directory (read it; never write into it).

    Raises
    ------
    ValueError
        For a name that is not shipped.
    FileNotFoundError
        When the package was installed without its data.
    """
    if name not in NAMES:
        raise ValueError(f"no example data {name!r}: expected one of {', '.join(NAMES)}")
    found = Path(str(files("analysis").joinpath("data", name)))
    if not found.exists():
        raise FileNotFoundError(f"{found}: the example data {name!r} is missing from the "
                                "installed package (package data of analysis/data/)")
    return found
