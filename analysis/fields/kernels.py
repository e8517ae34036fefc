"""Coarse-graining kernels and the numba deposit of weighted grains onto a regular 2-D grid.

The fields are averaged over the direction of the flow (x in the straight cell, θ in the
cylinder), so the kernel lives in the plane of the other two coordinates ``(a, z)`` with
``a = y`` or ``a = r``.  Both kernels are normalised in that plane, ``∫ψ da dz = 1``:

Gaussian of width ``c`` (MercuryCG's ``w``; its standard deviation per axis without the
cutoff), cut off at ``R = k c``, shifted to vanish there (so that it is continuous and the
gradient of a field is the sum of the kernel's derivatives, with no term from a jump at
``R``) and renormalised, with ``h = k²/2``::

    ψ(ρ) = (exp(−ρ²/(2c²)) − exp(−h)) / (2π c² (1 − (1 + h) exp(−h)))    for ρ < R

Lucy of width ``c`` (its support radius; its standard deviation per axis is c √(5/56) ≈ 0.30 c)::

    ψ(ρ) = 5/(π c²) (1 + 3q)(1 − q)³,  q = ρ/c < 1

For the Gaussian, the x-average of the 3-D MercuryCG field of width c is exactly the 2-D field
of this kernel (the marginal of a 3-D Gaussian is a 2-D Gaussian of the same width, up to the
cutoff).  The deposit also returns the gradient ``∂/∂a`` and ``∂/∂z`` of the sum, from the
kernel's analytic derivative, so strain rates need no finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from splitbase.jit import NJIT

__all__ = ["GAUSSIAN", "Grid", "KERNELS", "Kernel", "LUCY", "deposit"]

GAUSSIAN = 0
LUCY = 1
KERNELS = {"gaussian": GAUSSIAN, "lucy": LUCY}


@dataclass(frozen=True)
class Kernel:
    """A coarse-graining kernel in the (a, z) plane.

    Parameters
    ----------
    name : {"gaussian", "lucy"}
        The kernel.
    width : float
        ``c`` [m]: the Gaussian's standard deviation, the Lucy kernel's support radius.
    cutoff : float
        The Gaussian is cut off at ``cutoff * width`` (default 3, MercuryCG's); the Lucy kernel
        always ends at ``width`` (its cutoff multiple is 1 and this value is ignored).
    """

    name: Literal["gaussian", "lucy"] = "gaussian"
    width: float = 1.0
    cutoff: float = 3.0

    def __post_init__(self):
        if self.name not in KERNELS:
            raise ValueError(f"kernel name = {self.name!r} is invalid: allowed 'gaussian', 'lucy'")
        for field in ("width", "cutoff"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"kernel {field} = {value!r} is invalid: allowed a finite "
                                 "number > 0")

    @property
    def code(self) -> int:
        """Integer code of the kernel in the numba deposit."""
        return KERNELS[self.name]

    @property
    def radius(self) -> float:
        """Support radius [m]: ``cutoff * width`` (Gaussian) or ``width`` (Lucy)."""
        return self.width * (self.cutoff if self.name == "gaussian" else 1.0)

    @property
    def norm(self) -> float:
        """Prefactor of the kernel (Gaussian: of the shifted exponential)."""
        c = self.width
        if self.name == "gaussian":
            h = 0.5 * self.cutoff**2
            return 1.0 / (2.0 * math.pi * c * c * (1.0 - (1.0 + h) * math.exp(-h)))
        return 5.0 / (math.pi * c * c)

    @property
    def std(self) -> float:
        """Standard deviation of the kernel along one axis [m] (cutoff and shift included)."""
        c = self.width
        if self.name == "lucy":
            return c * math.sqrt(5.0 / 56.0)
        h = 0.5 * self.cutoff**2
        e = math.exp(-h)
        mean_r2 = c * c * (2.0 * (1.0 - (1.0 + h) * e) - h * h * e) / (1.0 - (1.0 + h) * e)
        return math.sqrt(0.5 * mean_r2)

    @property
    def shift(self) -> float:
        """Gaussian: ``exp(−k²/2)``, subtracted from the exponential; Lucy: 0."""
        return math.exp(-0.5 * self.cutoff**2) if self.name == "gaussian" else 0.0


@dataclass(frozen=True)
class Grid:
    """A regular grid of cell centres ``a0 + (i + ½) da``, ``z0 + (j + ½) dz``.

    Parameters
    ----------
    a0, z0 : float
        Lower edges [m].
    da, dz : float
        Spacings [m].
    na, nz : int
        Numbers of cells.
    """

    a0: float
    da: float
    na: int
    z0: float
    dz: float
    nz: int

    @classmethod
    def spanning(cls, a_range, z_range, spacing: float) -> Grid:
        """The grid of spacing about ``spacing`` that covers ``a_range`` × ``z_range`` exactly."""
        (alo, ahi), (zlo, zhi) = a_range, z_range
        if not (spacing > 0 and ahi > alo and zhi > zlo):
            raise ValueError(f"grid: need spacing > 0 and non-empty ranges, got spacing = "
                             f"{spacing!r}, a = {a_range!r}, z = {z_range!r}")
        na = max(1, round((ahi - alo) / spacing))
        nz = max(1, round((zhi - zlo) / spacing))
        return cls(float(alo), (ahi - alo) / na, na, float(zlo), (zhi - zlo) / nz, nz)

    @property
    def a(self) -> np.ndarray:
        """Cell centres along a, shape (na,)."""
        return self.a0 + (np.arange(self.na) + 0.5) * self.da

    @property
    def z(self) -> np.ndarray:
        """Cell centres along z, shape (nz,)."""
        return self.z0 + (np.arange(self.nz) + 0.5) * self.dz


# length: the hot loop of the coarse graining, written out in one piece.
@njit(**NJIT)
def _deposit(a, z, w, a0, da, na, z0, dz, nz, kind, c, radius, norm, shift, val, ga, gz):
    nw, n = w.shape
    r2max = radius * radius
    inv_c2 = 1.0 / (c * c)
    lucy_d = 12.0 * norm * inv_c2  # |dψ/dρ| / ρ = 12 norm (1 − q)² / c²
    mwa = int(2.0 * radius / da) + 3
    mwz = int(2.0 * radius / dz) + 3
    psi = np.zeros((mwa, mwz))
    dpa = np.zeros((mwa, mwz))
    dpz = np.zeros((mwa, mwz))
    ez = np.zeros(mwz)
    for i in range(n):
        ai = a[i]
        zi = z[i]
        ilo = max(0, int(math.ceil((ai - radius - a0) / da - 0.5)))
        ihi = min(na - 1, int(math.floor((ai + radius - a0) / da - 0.5)))
        jlo = max(0, int(math.ceil((zi - radius - z0) / dz - 0.5)))
        jhi = min(nz - 1, int(math.floor((zi + radius - z0) / dz - 0.5)))
        if ihi < ilo or jhi < jlo:
            continue
        # the kernel and its gradient on the grain's window, once for every weight
        if kind == 0:
            for jz in range(jhi - jlo + 1):
                rz = z0 + (jlo + jz + 0.5) * dz - zi
                ez[jz] = math.exp(-0.5 * rz * rz * inv_c2)
        for ja in range(ihi - ilo + 1):
            ra = a0 + (ilo + ja + 0.5) * da - ai
            ea = norm * math.exp(-0.5 * ra * ra * inv_c2) if kind == 0 else 0.0
            for jz in range(jhi - jlo + 1):
                rz = z0 + (jlo + jz + 0.5) * dz - zi
                r2 = ra * ra + rz * rz
                if r2 >= r2max:
                    p = 0.0
                    dp = 0.0
                elif kind == 0:
                    ex = ea * ez[jz]
                    p = ex - norm * shift
                    dp = -ex * inv_c2
                else:
                    q = math.sqrt(r2) / c
                    om = 1.0 - q
                    p = norm * (1.0 + 3.0 * q) * om * om * om
                    dp = -lucy_d * om * om
                psi[ja, jz] = p
                dpa[ja, jz] = dp * ra
                dpz[ja, jz] = dp * rz
        for k in range(nw):
            wk = w[k, i]
            for ja in range(ihi - ilo + 1):
                for jz in range(jhi - jlo + 1):
                    val[k, ilo + ja, jlo + jz] += wk * psi[ja, jz]
                    ga[k, ilo + ja, jlo + jz] += wk * dpa[ja, jz]
                    gz[k, ilo + ja, jlo + jz] += wk * dpz[ja, jz]


def deposit(a, z, weights, grid: Grid, kernel: Kernel, out=None):
    """Kernel sums ``Σ_i w_ki ψ(a − a_i, z − z_i)`` and their gradients on a grid.

    Parameters
    ----------
    a, z : array_like, shape (n,)
        Grain coordinates in the plane [m].
    weights : array_like, shape (k, n)
        ``k`` weights per grain (e.g. volume, volume × velocity).
    grid : Grid
        Where the sums are evaluated.
    kernel : Kernel
        The kernel.
    out : tuple of 3 arrays of shape (k, na, nz), optional
        Accumulated into (not zeroed) when given.

    Returns
    -------
    val, grad_a, grad_z : numpy.ndarray, shape (k, na, nz)
        The sums and their derivatives with respect to the evaluation point.
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    z = np.ascontiguousarray(z, dtype=np.float64)
    w = np.ascontiguousarray(np.atleast_2d(weights), dtype=np.float64)
    if a.ndim != 1 or z.shape != a.shape or w.shape[1] != a.size:
        raise ValueError(f"deposit: a, z must be (n,) and weights (k, n); got {a.shape}, "
                         f"{z.shape}, {w.shape}")
    if out is None:
        out = tuple(np.zeros((w.shape[0], grid.na, grid.nz)) for _ in range(3))
    _deposit(a, z, w, grid.a0, grid.da, grid.na, grid.z0, grid.dz, grid.nz, kernel.code,
             kernel.width, kernel.radius, kernel.norm, kernel.shift, *out)
    return out
