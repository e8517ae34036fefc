"""What this machine offers the runner: the LIGGGHTS binary and its version, MPI, cores."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile

__all__ = ["TIME_BUDGET_H", "available_cores", "duration", "liggghts_info", "memory_limit",
           "mpi_info", "time_budget"]

#: Default time budget of one long call (a band-model run, a field grid), hours;
#: ``$SPLITBOTTOM_TIME_BUDGET_H`` overrides it.
TIME_BUDGET_H = 2.0


def memory_limit() -> int:
    """Bytes one long call may use: ``$SPLITBOTTOM_MEMORY_LIMIT_GB`` (GiB), else half of this
    machine's memory.  ValueError for a variable that is not a number."""
    raw = os.environ.get("SPLITBOTTOM_MEMORY_LIMIT_GB")
    if raw is not None:
        try:
            return int(float(raw) * 2**30)
        except ValueError:
            raise ValueError(f"$SPLITBOTTOM_MEMORY_LIMIT_GB: expected a number of GiB, got "
                             f"{raw!r}") from None
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2


def time_budget() -> float:
    """Seconds one long call may be estimated to take before it is refused (or needs
    ``--force``): ``$SPLITBOTTOM_TIME_BUDGET_H`` (hours), else :data:`TIME_BUDGET_H`."""
    raw = os.environ.get("SPLITBOTTOM_TIME_BUDGET_H")
    if raw is None:
        return TIME_BUDGET_H * 3600.0
    try:
        return float(raw) * 3600.0
    except ValueError:
        raise ValueError(f"$SPLITBOTTOM_TIME_BUDGET_H: expected a number of hours, got "
                         f"{raw!r}") from None


def duration(s: float) -> str:
    """``s`` seconds for a message: seconds, minutes or hours."""
    return f"{s:.3g} s" if s < 120 else (f"{s / 60:.3g} min" if s < 7200 else f"{s / 3600:.3g} h")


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
