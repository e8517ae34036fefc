"""Restart files: can LIGGGHTS read them completely, and which is the newest good one."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ..errors import RestartError
from .process import find_liggghts

__all__ = ["RestartInfo", "last_good_restart", "verify_restart"]

_RESTART_ATOMS_RE = re.compile(r"^\s*(\d+) atoms\s*$", re.MULTILINE)
_RESTART_STEP_RE = re.compile(r"^RESTART_STEP (\d+)\s*$", re.MULTILINE)


@dataclass
class RestartInfo:
    """What a readable restart file holds."""

    path: Path
    step: int
    atoms: int


def verify_restart(path: str | os.PathLike, *, binary: str | None = None,
                   timeout: float = 60.0) -> RestartInfo:
    """Check that LIGGGHTS can read a restart file completely (a file truncated by a killed
    run fails with "Did not assign all atoms correctly"), and return its step and grain count.

    Runs ``read_restart`` in a scratch directory (a fraction of a second) with the screen on
    a line-buffered stdout (``stdbuf -oL``): for multisphere restarts LIGGGHTS complains at exit
    that the body data was not claimed and segfaults while shutting down, after the file was
    read; only what it printed up to then counts.

    Raises
    ------
    RestartError
        When the file is missing or LIGGGHTS cannot read it.
    """
    path = Path(path).resolve()
    if not path.is_file() or path.stat().st_size == 0:
        raise RestartError(f"restart file {path} is missing or empty")
    exe = find_liggghts(binary)
    stdbuf = shutil.which("stdbuf")
    with tempfile.TemporaryDirectory(prefix="sb-restart-") as tmp:
        (Path(tmp) / "in.check").write_text(
            f"read_restart {path}\nvariable sbstep equal step\n"
            'print "RESTART_STEP ${sbstep}"\n')
        cmd = [exe, "-in", "in.check", "-log", "log.check"]
        if stdbuf:
            cmd = [stdbuf, "-oL", *cmd]  # screen = stdout, line-buffered
        else:
            cmd += ["-screen", "screen.check"]
        try:
            proc = subprocess.run(cmd, cwd=tmp, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                                  timeout=timeout, check=False, start_new_session=True)
        except subprocess.TimeoutExpired as exc:
            raise RestartError(f"reading restart {path} timed out") from exc
        text = proc.stdout.decode(errors="replace")
        for name in ("screen.check", "log.check"):
            f = Path(tmp) / name
            if f.exists():
                text += "\n" + f.read_text(errors="replace")
    m_step = _RESTART_STEP_RE.search(text)
    m_atoms = _RESTART_ATOMS_RE.search(text)
    before = text[: m_step.start()] if m_step else text
    if "ERROR" in before or not m_step or not m_atoms:
        lines = [ln for ln in text.splitlines() if ln.strip()][-8:]
        raise RestartError(f"restart file {path.name} is incomplete or unreadable",
                           log_lines=lines)
    return RestartInfo(path=path, step=int(m_step[1]), atoms=int(m_atoms[1]))


def last_good_restart(candidates: Iterable[tuple[int, Path]], *, binary: str | None = None,
                      atoms: int | None = None) -> tuple[RestartInfo | None, list[str]]:
    """Newest readable restart among ``(step, path)`` candidates (tried newest first).

    Returns the :class:`RestartInfo` (None if none is usable) and the reasons the newer ones
    were rejected.  A file whose stored step differs from its name, or whose grain count
    differs from ``atoms``, is rejected too.
    """
    rejected = []
    for step, p in sorted(candidates, reverse=True):
        try:
            info = verify_restart(p, binary=binary)
        except RestartError as exc:
            rejected.append(f"{p.name}: {exc.message}")
            continue
        if info.step != step:
            rejected.append(f"{p.name}: holds step {info.step}")
            continue
        if atoms is not None and info.atoms != atoms:
            rejected.append(f"{p.name}: {info.atoms} grains, expected {atoms}")
            continue
        return info, rejected
    return None, rejected
