"""What this machine offers the runner: the LIGGGHTS binary and its version, MPI, cores."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile

__all__ = ["available_cores", "liggghts_info", "mpi_info"]


def available_cores() -> int:
    """Cores this process may use (the CPU affinity mask, else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def liggghts_info() -> dict[str, str | None]:
    """Path and version of the LIGGGHTS binary, or None entries when it is missing."""
    path = shutil.which("liggghts")
    info: dict[str, str | None] = {"path": path, "version": None}
    if path is None:
        return info
    try:
        # `liggghts -h` prints the version banner and exits without reading an input; it still
        # opens log.liggghts in its working directory, so run it in a scratch directory.
        with tempfile.TemporaryDirectory(prefix="splitbottom-doctor-") as scratch:
            out = subprocess.run(
                [path, "-h"], capture_output=True, text=True, timeout=30,
                stdin=subprocess.DEVNULL, cwd=scratch,
            ).stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        info["version"] = f"could not run: {exc}"
        return info
    m = re.search(r"LIGGGHTS[^\n]*?(\d+\.\d+(?:\.\d+)?)[^\n]*", out)
    info["version"] = m.group(0).strip() if m else out.strip().splitlines()[0] if out else "?"
    return info


def mpi_info() -> dict[str, str | None]:
    """Path and first version line of ``mpirun``."""
    path = shutil.which("mpirun")
    if path is None:
        return {"path": None, "version": None}
    try:
        out = subprocess.run(
            [path, "--version"], capture_output=True, text=True, timeout=30,
            stdin=subprocess.DEVNULL,
        )
        first = (out.stdout or out.stderr).strip().splitlines()
        return {"path": path, "version": first[0] if first else "?"}
    except (OSError, subprocess.TimeoutExpired) as exc:
        return {"path": path, "version": f"could not run: {exc}"}
