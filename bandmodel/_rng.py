"""Counter-seeded per-realization random numbers and the truncated-Gaussian sampler (numba).

Hand-written because the ensemble must be bit-for-bit reproducible whatever the thread count:
numba's ``np.random`` keeps one state per thread, so results would depend on scheduling.  Every
realization ``r`` owns a xoshiro256** generator whose 256-bit state is seeded by splitmix64 from
``(seed, r)``; a realization's numbers therefore depend only on ``seed`` and ``r``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from splitbase.jit import NJIT

__all__ = ["seed_states", "next_u64", "uniform", "normal", "exponential", "trunc_normal"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_STREAM = np.uint64(0xD1B54A32D192ED03)
_U5 = np.uint64(5)
_U9 = np.uint64(9)
_S7 = np.uint64(7)
_S57 = np.uint64(57)
_S17 = np.uint64(17)
_S45 = np.uint64(45)
_S19 = np.uint64(19)
_S11 = np.uint64(11)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_TWO_M53 = 1.0 / 9007199254740992.0


@njit(**NJIT)
def _mix(z):
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(**NJIT)
def seed_states(seed, r0, n):
    """xoshiro256** states of realizations ``r0 .. r0+n-1``, shape (n, 4) uint64.

    The state of realization r is four successive splitmix64 outputs started from
    ``mix(seed) + r * STREAM``: independent of every other realization and of threads.
    """
    out = np.empty((n, 4), dtype=np.uint64)
    base = _mix(np.uint64(seed) + _GOLDEN)
    for i in range(n):
        x = base + np.uint64(r0 + i) * _STREAM
        for k in range(4):
            x = x + _GOLDEN
            out[i, k] = _mix(x)
        if out[i, 0] == 0 and out[i, 1] == 0 and out[i, 2] == 0 and out[i, 3] == 0:
            out[i, 0] = _GOLDEN  # the all-zero state is the one forbidden state
    return out


@njit(**NJIT)
def next_u64(s):
    """Next 64-bit output of the xoshiro256** state ``s`` (shape (4,) uint64, updated)."""
    s1 = s[1]
    t = s1 * _U5
    result = ((t << _S7) | (t >> _S57)) * _U9
    t = s1 << _S17
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s3 = s[3]
    s[3] = (s3 << _S45) | (s3 >> _S19)
    return result


@njit(**NJIT)
def uniform(s):
    """Uniform double in [0, 1) with 53 random bits."""
    return float(next_u64(s) >> _S11) * _TWO_M53


@njit(**NJIT)
def exponential(s):
    """Standard exponential variate, ``-log(1 - U)``."""
    return -math.log(1.0 - uniform(s))


@njit(**NJIT)
def normal(s):
    """Standard normal variate (Marsaglia's polar method; the second variate is discarded)."""
    while True:
        u = 2.0 * uniform(s) - 1.0
        v = 2.0 * uniform(s) - 1.0
        q = u * u + v * v
        if 0.0 < q < 1.0:
            return u * math.sqrt(-2.0 * math.log(q) / q)


@njit(**NJIT)
def trunc_normal(s, m, sigma):
    """Exact sample of G(m, sigma): the Gaussian N(m, sigma²) restricted to values >= 0.

    ``sigma == 0`` gives the point mass at ``max(m, 0)``.  With the standardized bound
    ``a = -m / sigma``: for ``a <= 0`` plain rejection from N(0, 1) (acceptance >= 1/2); for
    ``a > 0`` Robert's (1995) exponential-proposal rejection with the optimal rate
    ``lam = (a + sqrt(a² + 4)) / 2`` (acceptance >= 0.76 for every a, so deep truncation
    ``m << 0`` stays fast).  For ``a > 1e100`` (beyond double range of a²) the exact limit law
    ``sigma * Exp(1) / a`` is used.
    """
    if sigma == 0.0:
        return m if m > 0.0 else 0.0
    a = -m / sigma
    if a <= 0.0:
        while True:
            z = normal(s)
            if z >= a:
                break
    elif a > 1e100:
        return sigma * exponential(s) / a
    else:
        lam = 0.5 * (a + math.sqrt(a * a + 4.0))
        while True:
            z = a + exponential(s) / lam
            d = z - lam
            if uniform(s) <= math.exp(-0.5 * d * d):
                break
    x = m + sigma * z
    return x if x > 0.0 else 0.0


@njit(**NJIT)
def trunc_normal_array(seed, m, sigma, n):
    """``n`` samples of G(m, sigma) from the stream of realization 0 of ``seed`` (for tests)."""
    s = seed_states(seed, 0, 1)[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = trunc_normal(s, m, sigma)
    return out
