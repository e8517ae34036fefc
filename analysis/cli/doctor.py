"""``splitbottom doctor``: what this machine offers the suite."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile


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


def _doctor(args) -> int:
    import numba

    lig = liggghts_info()
    mpi = mpi_info()
    threads = os.environ.get("NUMBA_NUM_THREADS", "unset")
    rows = [
        ("liggghts", lig["path"] or "MISSING (make bootstrap, or: apt-get install liggghts)"),
        ("liggghts version", lig["version"] or "-"),
        ("mpirun", mpi["path"] or "missing"),
        ("mpi version", mpi["version"] or "-"),
        ("numba", numba.__version__),
        ("numba threads",
         f"{numba.get_num_threads()} (NUMBA_NUM_THREADS={threads}, cores {os.cpu_count()})"),
        ("numba threading layer", str(numba.config.THREADING_LAYER)),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return 0 if lig["path"] else 1


def register(sub) -> None:
    p = sub.add_parser("doctor", help="report LIGGGHTS, MPI and numba on this machine")
    p.set_defaults(func=_doctor)
