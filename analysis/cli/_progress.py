"""The command line's progress bars: the one place that imports tqdm.

Library code reports progress through callbacks and never draws anything itself:

- counters call ``progress(done, total)`` with cumulative counts (band-model events, model
  evaluations): :class:`Counter`;
- frame loops take a wrapper ``progress(frames) -> iterable``: :meth:`Counter.wrap`;
- the DEM runner calls ``progress(report)`` with a ``dem_cases`` progress report per check of
  the log: :class:`StageBars` (one bar per stage).

Bars go to stderr, so that the tables printed on stdout stay clean, and only when stderr is a
terminal (:func:`shown`): a log file or a pipe gets no bars, with or without ``--no-progress``,
unless ``$SPLITBOTTOM_PROGRESS`` is ``always`` (bars into a pipe: a test that watches them, a
log that wants them).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable

from tqdm import tqdm

__all__ = ["Counter", "StageBars", "shown", "stderr_is_terminal"]


#: ``always``: draw the bars when stderr is not a terminal too
ENV_VAR = "SPLITBOTTOM_PROGRESS"


def stderr_is_terminal() -> bool:
    """Whether stderr is an interactive terminal (tqdm's own test for ``disable=None``), or
    ``$SPLITBOTTOM_PROGRESS`` is ``always``."""
    if os.environ.get(ENV_VAR, "").strip().lower() == "always":
        return True
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced by an object without it, or closed
        return False


def shown(enabled: bool) -> bool:
    """Whether a bar is drawn: asked for (not ``--no-progress``) and stderr a terminal."""
    return bool(enabled) and stderr_is_terminal()


class _Bar:
    """One tqdm bar at a time (``self.bar``), closed by :meth:`close` or at the end of a
    ``with`` block."""

    bar: tqdm | None = None

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Counter(_Bar):
    """A tqdm bar fed by ``(done, total)`` callbacks; a context manager that closes it.

    Parameters
    ----------
    desc, unit : str
        Label and unit of the bar.
    enabled : bool
        ``False`` draws nothing (``--no-progress``); ``True`` draws the bar when stderr is a
        terminal (:func:`shown`).
    unit_scale : bool
        Show 1.2k instead of 1200.
    """

    def __init__(self, desc: str, unit: str, enabled: bool = True, unit_scale: bool = False):
        self.desc, self.unit, self.enabled, self.unit_scale = desc, unit, enabled, unit_scale
        self.bar: tqdm | None = None

    def _open(self, total: int | None) -> tqdm:
        if self.bar is None:
            self.bar = tqdm(total=total, desc=self.desc, unit=self.unit, file=sys.stderr,
                            unit_scale=self.unit_scale, disable=not shown(self.enabled))
        return self.bar

    def __call__(self, done: int, total: int | None = None) -> None:
        bar = self._open(total)
        if total is not None and bar.total != total:
            bar.total = total
        bar.update(max(int(done) - bar.n, 0))

    def wrap(self, frames: Iterable, total: int | None = None) -> Iterable:
        """The iterable ``frames`` with a bar over its items (the frame-loop protocol)."""
        if total is None and hasattr(frames, "__len__"):
            total = len(frames)
        return tqdm(frames, total=total, desc=self.desc, unit=self.unit, file=sys.stderr,
                    disable=not shown(self.enabled))


class StageBars(_Bar):
    """Progress callback of the DEM runner: one bar per stage, ETA from tqdm's rate estimate.

    Each report has ``stage``, ``step``, ``first_step``, ``last_step`` (``None`` for the
    settle, whose length is bounded, not known), ``atoms``, ``values`` and ``done``.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled  # drawn when stderr is a terminal (shown), checked per stage
        self.bar: tqdm | None = None
        self.stage = None
        self.first = 0

    def __call__(self, p) -> None:
        if not shown(self.enabled):
            return
        if p.stage != self.stage:
            self.close()
            self.stage = p.stage
            total = None if p.last_step is None else max(p.last_step - p.first_step, 1)
            desc = p.stage if p.stage != "settle" else "settle (bounded)"
            self.bar = tqdm(total=total, desc=f"{desc:>16}", unit="step", unit_scale=True,
                            dynamic_ncols=True, file=sys.stderr, initial=0)
            self.first = p.first_step
        if p.step is not None:
            n = p.step - self.first
            if self.bar.total is not None:
                n = min(n, self.bar.total)
            self.bar.update(max(n - self.bar.n, 0))
        post = {}
        if p.atoms is not None:
            post["atoms"] = p.atoms
        for key in ("kegrain", "vmax"):
            if key in p.values:
                post[key] = f"{p.values[key]:.3g}"
        if post:
            self.bar.set_postfix(post, refresh=False)
        if p.done and self.bar.total is not None and p.stage != "settle":
            self.bar.update(self.bar.total - self.bar.n)
