"""Exceptions of the DEM runner.

Every failure of a LIGGGHTS run is a :class:`DEMRunError` subclass (itself a ``RuntimeError``,
so the ``splitbottom`` CLI reports it as a one-line error).  Each carries the log lines that
show the failure (``log_lines``), the stage it happened in and, where known, the timestep.
The run directory's ``run.json`` records the same information under ``"error"``.

==========================  ===============================================================
class                       raised when
==========================  ===============================================================
``LiggghtsNotFound``        the ``liggghts`` binary (or ``mpirun`` for ``np > 1``) is missing
``LiggghtsInputError``      LIGGGHTS printed an ``ERROR`` line (bad command, bad value, ...)
``LiggghtsCrash``           non-zero exit without an ERROR line, or death by a signal
``DoubleIntegrationError``  the "time integrated more than once" warning
``BlowUpError``             NaN/inf or exploding kinetic energy or velocities
``DumpWriteError``          a dump frame LIGGGHTS wrote is empty or short (a full disk)
``LostGrainsError``         the grain count dropped (or LIGGGHTS stopped on "Lost atoms")
``WallLimitExceeded``       the wall-clock limit was reached (the run stays resumable)
``RestartError``            no usable restart file to resume from / a corrupt restart file
``RunDirError``             the run directory belongs to another case or is unusable
==========================  ===============================================================
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "DEMRunError",
    "LiggghtsNotFound",
    "LiggghtsInputError",
    "LiggghtsCrash",
    "DoubleIntegrationError",
    "BlowUpError",
    "DumpWriteError",
    "LostGrainsError",
    "WallLimitExceeded",
    "RestartError",
    "RunDirError",
]


class DEMRunError(RuntimeError):
    """Base class of every runner failure.

    Parameters
    ----------
    message : str
        What went wrong, in one sentence.
    log_lines : sequence of str, optional
        The log (or screen) lines that show the failure, oldest first.
    stage : str, optional
        Stage name (``"settle"``, ``"shear"``, ...) or input file the failure happened in.
    step : int, optional
        LIGGGHTS timestep of the failure, when known.
    """

    #: short machine-readable reason written to run.json
    reason = "error"
    #: run.json status this failure leaves behind
    status = "failed"

    def __init__(
        self,
        message: str,
        *,
        log_lines: Sequence[str] = (),
        stage: str | None = None,
        step: int | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.log_lines = [str(line).rstrip("\n") for line in log_lines]
        self.stage = stage
        self.step = step

    def __str__(self) -> str:
        where = []
        if self.stage:
            where.append(f"stage {self.stage}")
        if self.step is not None:
            where.append(f"step {self.step}")
        head = f"{self.message}" + (f" ({', '.join(where)})" if where else "")
        if self.log_lines:
            tail = "\n".join("  | " + line for line in self.log_lines[-12:])
            return f"{head}\n{tail}"
        return head

    def to_dict(self) -> dict:
        """JSON-ready record (``type``, ``reason``, ``message``, ``stage``, ``step``,
        ``log_lines``) as stored in run.json."""
        return {
            "type": type(self).__name__,
            "reason": self.reason,
            "message": self.message,
            "stage": self.stage,
            "step": self.step,
            "log_lines": self.log_lines[-40:],
        }


class LiggghtsNotFound(DEMRunError):
    """The LIGGGHTS binary (or mpirun) is not on PATH."""

    reason = "liggghts-missing"


class LiggghtsInputError(DEMRunError):
    """LIGGGHTS stopped with an ``ERROR:`` line."""

    reason = "liggghts-error"


class LiggghtsCrash(DEMRunError):
    """LIGGGHTS exited non-zero without an ERROR line, or was killed by a signal.

    ``returncode`` is the process's exit code (negative: the signal number);
    ``signal_name`` is e.g. ``"SIGSEGV"`` when a signal ended it.
    """

    reason = "crash"

    def __init__(self, message: str, *, returncode: int | None = None,
                 signal_name: str | None = None, **kw) -> None:
        super().__init__(message, **kw)
        self.returncode = returncode
        self.signal_name = signal_name

    def to_dict(self) -> dict:
        d = super().to_dict()
        d.update(returncode=self.returncode, signal=self.signal_name)
        return d


class DoubleIntegrationError(DEMRunError):
    """"One or more atoms are time integrated more than once": two fixes move the same grains."""

    reason = "double-integration"


class BlowUpError(DEMRunError):
    """NaN/inf, or a kinetic energy or velocity beyond the limit (the timestep is too large,
    or grains overlap at insertion)."""

    reason = "blow-up"


class DumpWriteError(DEMRunError):
    """A dump frame LIGGGHTS wrote is empty or has fewer atom lines than its header says:
    LIGGGHTS does not check its writes, so this is how a full disk (or quota) shows.  The run
    stays resumable from its last good restart once there is space."""

    reason = "dump-write"


class LostGrainsError(DEMRunError):
    """Grains left the simulation box (the atom count dropped)."""

    reason = "lost-grains"


class WallLimitExceeded(DEMRunError):
    """The wall-clock limit was reached; the run was stopped and can be resumed."""

    reason = "wall-limit"
    status = "interrupted"


class RestartError(DEMRunError):
    """No complete restart file to resume from, or a restart that LIGGGHTS cannot read."""

    reason = "restart"


class RunDirError(DEMRunError):
    """The run directory holds another case, or cannot be used."""

    reason = "run-dir"
