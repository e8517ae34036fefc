"""The optional dependencies (``pip install 'splitbottom[EXTRA]'``) and the error that names them.

``pip install splitbottom`` reads dumps, analyses runs, runs and calibrates the band model.
Two groups of products need more, each installed with its *extra*:

``distributed``
    the dask engine: sweeps and ensembles run in parallel (``dask[distributed]``, and bokeh for
    its dashboard);
``viz``
    the 3-D and ParaView products: ``splitbottom export``, the report's 3-D snapshot, reading
    legacy ``.vtk`` and ``.vtp`` dumps (pyvista, i.e. VTK).

``all`` is both.  Every import of those packages stands inside :func:`optional`, so that a
missing one raises :class:`MissingExtra`, whose message names the extra to install::

    with optional("viz", "the ParaView export"):
        import pyvista as pv
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["EXTRAS", "MissingExtra", "optional"]

#: extra -> the top-level modules it provides (a missing one of these is the extra's absence)
EXTRAS = {
    "distributed": ("dask", "distributed", "bokeh"),
    "viz": ("pyvista", "vtk", "vtkmodules"),
}


class MissingExtra(ModuleNotFoundError):
    """An optional dependency is not installed; the message names the extra that installs it.

    Attributes
    ----------
    name : str
        The missing module (as for :class:`ModuleNotFoundError`).
    extra : str
        The extra of ``splitbottom`` that installs it.
    """

    def __init__(self, what: str, module: str, extra: str):
        super().__init__(f"{what} needs the optional dependency {module}: "
                         f"pip install 'splitbottom[{extra}]'", name=module)
        self.extra = extra


@contextlib.contextmanager
def optional(extra: str, what: str) -> Iterator[None]:
    """Turn the import of a missing module of ``extra`` in the block into :class:`MissingExtra`.

    Parameters
    ----------
    extra : str
        A key of :data:`EXTRAS`.
    what : str
        What needs the extra, the start of the message (``"the ParaView export"``).

    Raises
    ------
    MissingExtra
        When a module of ``extra`` is not installed (a :class:`MissingExtra` raised inside,
        e.g. by a module imported in the block, gets this block's ``what``).  Other import
        errors (an installed module that fails to load) pass unchanged.
    """
    if extra not in EXTRAS:
        raise ValueError(f"extra = {extra!r} is invalid: allowed {', '.join(EXTRAS)}")
    try:
        yield
    except ModuleNotFoundError as exc:
        top = (exc.name or "").partition(".")[0]
        if top not in EXTRAS[extra]:
            raise
        raise MissingExtra(what, top, extra) from exc
