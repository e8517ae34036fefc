"""Numba compilation flags, kept in one place for every kernel of the package."""

from __future__ import annotations

#: Flags for serial kernels.  ``fastmath`` stays off: the exact minimal-path solver compares
#: floating-point costs and must not have its arithmetic reassociated.
NJIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: Flags for the parallel ensemble drivers (``prange`` over realizations).
NJIT_PARALLEL = {**NJIT, "parallel": True}
