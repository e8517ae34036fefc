"""The one way the command modules import the library's heavy modules: :func:`load`, a
``lazy_loader.load`` proxy bound at the top of the module (``analyze_pipeline =
load("analysis.pipelines.analyze")``) and imported on its first attribute access, in the
handler that uses it.

``splitbottom`` imports every command module to build its parser, so a plain top-level import of
a pipeline would make every command — ``--help``, ``dem run`` — pay for the scipy, numba,
matplotlib and pandas of all the others (seconds instead of ~0.1 s, see
:mod:`analysis.cli.main`).  Light modules (``analysis.cli._progress``, ``dem_cases.errors``,
``splitbase.*``) are imported plainly.
"""

from __future__ import annotations

import sys
import types

import lazy_loader

__all__ = ["load"]


def load(name: str) -> types.ModuleType:
    """A proxy of the module ``name`` (its import happens on the first attribute access),
    bound as the attribute of its parent package, as ``import name`` binds it.

    ``lazy_loader.load`` imports the parent packages now (its warning about that is
    silenced: the parents named here are light, ``tests/cli/test_startup.py`` checks that
    building the parser imports no heavy library) but does not bind the proxy in its parent,
    so that ``import a.b`` followed by ``a.b.x`` (or ``monkeypatch.setattr("a.b.x", ...)``)
    would fail with "module 'a' has no attribute 'b'"; this binds it.  A module that does not
    exist (a misspelt name) raises ModuleNotFoundError now, when the parser is built.

    Not for a module whose import may fail on purpose (an optional extra): a proxy whose
    first access fails stays in ``sys.modules`` half-initialised (Python 3.11's
    ``importlib.util.LazyLoader``), so a second access raises AttributeError instead of the
    ImportError again; such imports stay inside their function, under
    :func:`splitbase.extras.optional`.
    """
    module = lazy_loader.load(name, error_on_import=True, suppress_warning=True)
    parent, _, child = name.rpartition(".")
    if parent and child not in vars(sys.modules[parent]):  # never over a name of the parent's
        setattr(sys.modules[parent], child, module)
    return module
