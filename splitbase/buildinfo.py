"""The package's version and the commit it was built from (``splitbottom --version``, the
benchmarks' result files).

The version is the installed distribution's (``importlib.metadata``).  The commit comes from a
git checkout when the package runs from one (``git rev-parse HEAD``, ``dirty`` when tracked files
have local changes), and otherwise from ``splitbase/_build.json``, written into the wheel by the
build (``setup.py``): an installed wheel knows its commit without git.
"""

from __future__ import annotations

import json
import os
import subprocess
from functools import cache
from importlib import metadata, resources
from pathlib import Path
from typing import Any

__all__ = ["BUILD_FILE", "DISTRIBUTION", "commit", "describe", "git_commit", "version"]

DISTRIBUTION = "splitbottom"
#: Written at build time into the package (``setup.py``), read by :func:`commit`.
BUILD_FILE = "_build.json"
#: The source tree this module lies in (a checkout when it has ``.git``).
ROOT = Path(__file__).resolve().parents[1]
UNKNOWN = {"commit": "unknown", "commit_short": "unknown", "dirty": None, "source": "unknown"}


def version() -> str:
    """The installed distribution's version (``unknown`` when it is not installed, e.g. run
    from a source tree with ``PYTHONPATH``)."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "unknown"


def _git(root: Path, *args: str) -> str | None:
    # GIT_OPTIONAL_LOCKS=0: ``git status`` only reads (it would refresh the index otherwise)
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                             check=True, timeout=10, stdin=subprocess.DEVNULL, env=env)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def git_commit(root: Path) -> dict[str, Any] | None:
    """The commit checked out in ``root`` (full and short hash, ``dirty``), or None when
    ``root`` is not a git checkout or git is missing."""
    if not (root / ".git").exists():  # a file in a worktree, a directory in a clone
        return None
    full = _git(root, "rev-parse", "HEAD")
    if not full:
        return None
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {"commit": full, "commit_short": full[:10],
            "dirty": bool(status) if status is not None else None, "source": "git"}


@cache
def commit() -> dict[str, Any]:
    """The commit of this code: ``commit``, ``commit_short``, ``dirty`` and ``source``
    (``git`` from a checkout, ``build`` from the wheel's build file, ``unknown``)."""
    info = git_commit(ROOT)
    if info is not None:
        return info
    try:
        built = json.loads(resources.files("splitbase").joinpath(BUILD_FILE).read_text())
    except (OSError, ValueError):
        return dict(UNKNOWN)
    return {**UNKNOWN, **{k: built.get(k) for k in ("commit", "commit_short", "dirty")},
            "source": "build"}


def describe() -> str:
    """One line: ``splitbottom 0.1.0 (commit 874a551e2f, dirty)``."""
    c = commit()
    state = {True: ", dirty", False: "", None: ""}[c["dirty"]]
    return f"{DISTRIBUTION} {version()} (commit {c['commit_short']}{state}, from {c['source']})"
