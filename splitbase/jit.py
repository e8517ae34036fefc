"""Numba compilation flags, kept in one place for every kernel of the suite (the band model's
solver, the dump tokenizer, the field kernels)."""

from __future__ import annotations

__all__ = ["NJIT", "NJIT_PARALLEL"]

#: Flags for serial kernels.  ``fastmath`` stays off: the exact minimal-path solver compares
#: floating-point costs and must not have its arithmetic reassociated.
NJIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: Flags for the parallel ensemble drivers (``prange`` over realizations).
NJIT_PARALLEL = {**NJIT, "parallel": True}
