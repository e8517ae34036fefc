"""The one pattern of every observable: ``compute(...) -> self`` and result properties.

An observable is configured in ``__init__`` (bins, region, ...), filled by ``compute`` (plain
numpy arrays; thin ``compute_frame`` wrappers take reader frames), and read through properties
that raise :class:`NotComputedError` until ``compute`` has run (the freud ``order.Nematic``
pattern).
"""

from __future__ import annotations

import numpy as np

__all__ = ["NotComputedError", "Observable", "as_array"]


class NotComputedError(RuntimeError):
    """A result property was read before ``compute`` was called."""


class Observable:
    """Base class: stores results in ``self._results`` and guards access to them."""

    def __init__(self) -> None:
        self._results: dict = {}

    def _set(self, **values) -> None:
        self._results = dict(values)

    def _get(self, name: str):
        if name not in self._results:
            raise NotComputedError(
                f"{type(self).__name__}.{name} is not available: call compute(...) first"
            )
        return self._results[name]

    @property
    def computed(self) -> bool:
        """True once ``compute`` has run."""
        return bool(self._results)


def as_array(value, name: str, shape: tuple, dtype=float) -> np.ndarray:
    """Convert ``value`` and check its shape; ``None`` entries of ``shape`` match any length.

    Raises
    ------
    ValueError
        Naming ``name``, the expected shape and the one received.
    """
    arr = np.asarray(value, dtype=dtype)
    ok = arr.ndim == len(shape) and all(
        s is None or s == a for s, a in zip(shape, arr.shape, strict=True)
    )
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return arr
