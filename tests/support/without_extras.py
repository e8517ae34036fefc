"""Run Python as if the optional dependencies were not installed: ``python without_extras.py
-m MODULE [ARGS...]`` or ``python without_extras.py -c CODE [ARGS...]``.

A finder first on ``sys.meta_path`` makes every import of dask, distributed, bokeh, pyvista and
VTK fail as a missing module does (``ModuleNotFoundError`` with its ``name``), so that a test can
check that the core paths of ``pip install splitbottom`` (no extras) never import them, and that
the products of an extra say which extra they need.
"""

from __future__ import annotations

import runpy
import sys

#: top-level modules of the extras (splitbase.extras.EXTRAS)
BLOCKED = ("dask", "distributed", "bokeh", "pyvista", "vtk", "vtkmodules")


class Blocker:
    """A meta-path finder that refuses :data:`BLOCKED`; ``attempted`` collects the names that
    were asked for (also those whose ImportError the caller caught)."""

    def __init__(self):
        self.attempted: set[str] = set()

    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            self.attempted.add(name)
            raise ModuleNotFoundError(f"No module named {name!r} (blocked)", name=name)
        return None


def attempted() -> list[str]:
    """The blocked modules asked for so far in this process (for the code run with ``-c``)."""
    return sorted(set().union(*(f.attempted for f in sys.meta_path if type(f).__name__ ==
                                "Blocker")))


def install() -> None:
    sys.meta_path.insert(0, Blocker())


def main(argv: list[str]) -> None:
    if len(argv) < 2 or argv[0] not in ("-m", "-c"):
        raise SystemExit(f"usage: {__file__} -m MODULE [ARGS...] | -c CODE [ARGS...]")
    install()
    sys.modules["without_extras"] = sys.modules["__main__"]  # `from without_extras import ...`
    sys.path[0] = ""  # as python -m / -c have it: the working directory, not this folder
    if argv[0] == "-m":
        sys.argv = [argv[1], *argv[2:]]
        runpy.run_module(argv[1], run_name="__main__", alter_sys=True)
    else:
        sys.argv = ["-c", *argv[2:]]
        exec(compile(argv[1], "<string>", "exec"), {"__name__": "__main__"})


if __name__ == "__main__":
    main(sys.argv[1:])
