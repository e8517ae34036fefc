"""``splitbottom bench fields``: the numba coarse-graining deposit against plain numpy.

Random grains (diameter d = 1) in a straight cell section of ``--width`` × ``--height`` d are
deposited with two weights (volume and volume × velocity, as :func:`analysis.fields.compute_fields`
does) on a grid of spacing ``--spacing`` d with a Gaussian of width ``--c`` d cut off at
``--cutoff`` c, and in the same run with

1. ``analysis.fields.deposit`` (numba; compiled before timing);
2. a dense numpy baseline (every grain meets every grid point, chunked broadcasting; the
   benchmark's own: the tests check the deposit against ``tests/support/naive.py``);
3. a windowed numpy loop (per grain, the kernel on the grid points within the cutoff,
   vectorised over that window) -- what one writes in numpy when the dense one is too big.

The results are checked equal, and the wall time per frame, the cost per grain per frame and
the speed-up over the faster numpy variant are reported (best of ``--repeat``) and written as
JSON under ``benchmarks/results/`` (see ``_results.py``).

Usage: ``splitbottom bench fields [--quick] [--grains 20000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

import numpy as np

from analysis.fields import Grid, Kernel, deposit

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_result  # noqa: E402


def _gaussian(ra, rz, kernel: Kernel):
    """The cut and shifted Gaussian ψ and its radial factor ψ'(ρ)/ρ at offsets (ra, rz)."""
    c, rad, norm, shift = kernel.width, kernel.radius, kernel.norm, kernel.shift
    r2 = ra**2 + rz**2
    ex = np.where(r2 < rad * rad, norm * np.exp(-0.5 * r2 / c**2), 0.0)
    return np.where(r2 < rad * rad, ex - norm * shift, 0.0), -ex / c**2


def dense_numpy(a, z, w, grid: Grid, kernel: Kernel, chunk=256):
    """Plain numpy, every grain against every grid point (chunks of grains bound the memory)."""
    val = np.zeros((w.shape[0], grid.na, grid.nz))
    ga, gz = np.zeros_like(val), np.zeros_like(val)
    for s in range(0, a.size, chunk):
        ra = grid.a[None, :, None] - a[s:s + chunk, None, None]
        rz = grid.z[None, None, :] - z[s:s + chunk, None, None]
        psi, dpsi = _gaussian(ra, rz, kernel)
        ws = w[:, s:s + chunk]
        val += np.einsum("kn,nij->kij", ws, psi)
        ga += np.einsum("kn,nij->kij", ws, dpsi * ra)
        gz += np.einsum("kn,nij->kij", ws, dpsi * rz)
    return val, ga, gz


def windowed_numpy(a, z, w, grid: Grid, kernel: Kernel):
    """Plain numpy, one grain at a time over the grid points of its window."""
    val = np.zeros((w.shape[0], grid.na, grid.nz))
    ga, gz = np.zeros_like(val), np.zeros_like(val)
    ac, zc, rad = grid.a, grid.z, kernel.radius
    for i in range(a.size):
        ia = np.flatnonzero(np.abs(ac - a[i]) < rad)
        iz = np.flatnonzero(np.abs(zc - z[i]) < rad)
        if ia.size == 0 or iz.size == 0:
            continue
        ra = (ac[ia] - a[i])[:, None]
        rz = (zc[iz] - z[i])[None, :]
        psi, dpsi = _gaussian(ra, rz, kernel)
        sl = np.ix_(range(w.shape[0]), ia, iz)
        val[sl] += w[:, i, None, None] * psi
        ga[sl] += w[:, i, None, None] * dpsi * ra
        gz[sl] += w[:, i, None, None] * dpsi * rz
    return val, ga, gz


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def _parse(argv):
    p = argparse.ArgumentParser(prog="splitbottom bench fields",
                                description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="few grains, one repeat (smoke test)")
    p.add_argument("--grains", type=int, default=20000, help="grains per frame")
    p.add_argument("--width", type=float, default=24.0, help="cell width [d]")
    p.add_argument("--height", type=float, default=16.0, help="cell height [d]")
    p.add_argument("--spacing", type=float, default=0.25, help="grid spacing [d]")
    p.add_argument("--c", type=float, default=1.0, help="kernel width [d]")
    p.add_argument("--cutoff", type=float, default=3.0, help="Gaussian cutoff [c]")
    p.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = p.parse_args(argv)
    if args.quick:
        args.grains, args.repeat = 1000, 1
    return args


def main(argv=None) -> int:
    args = _parse(argv)
    started = datetime.datetime.now(datetime.UTC)
    rng = np.random.default_rng(1)
    a = rng.uniform(0, args.width, args.grains)
    z = rng.uniform(0, args.height, args.grains)
    vol = np.full(args.grains, np.pi / 6)
    w = np.vstack([vol, vol * rng.normal(size=args.grains)])
    grid = Grid.spanning((0, args.width), (0, args.height), args.spacing)
    kernel = Kernel("gaussian", args.c, args.cutoff)
    deposit(a[:10], z[:10], w[:, :10], grid, kernel)  # compile
    t_numba, out = best(lambda: deposit(a, z, w, grid, kernel), args.repeat)
    t_dense, ref = best(lambda: dense_numpy(a, z, w, grid, kernel), args.repeat)
    t_win, win = best(lambda: windowed_numpy(a, z, w, grid, kernel), args.repeat)
    scale = np.abs(ref[0]).max()
    err = max(float(np.abs(x - y).max()) / scale for x, y in zip(out, ref, strict=True))
    err_w = max(float(np.abs(x - y).max()) / scale for x, y in zip(win, ref, strict=True))
    t_np = min(t_dense, t_win)
    rows = [
        {"implementation": "numba deposit", "s/frame": t_numba,
         "ns/grain/frame": 1e9 * t_numba / args.grains, "speed-up": t_np / t_numba},
        {"implementation": "numpy dense", "s/frame": t_dense,
         "ns/grain/frame": 1e9 * t_dense / args.grains, "speed-up": t_np / t_dense},
        {"implementation": "numpy windowed", "s/frame": t_win,
         "ns/grain/frame": 1e9 * t_win / args.grains, "speed-up": t_np / t_win},
    ]
    setup = {"grains": args.grains, "grid points": grid.na * grid.nz,
             "kernel": f"gaussian c = {args.c:g} d, cutoff {args.cutoff:g} c",
             "weights": 2, "max relative difference numba/dense": err,
             "max relative difference windowed/dense": err_w}
    print(f"{args.grains} grains, grid {grid.na} x {grid.nz} (spacing {args.spacing:g} d), "
          f"Gaussian c = {args.c:g} d cut at {args.cutoff:g} c, 2 weights + gradients")
    print(f"{'implementation':<16} {'s/frame':>10} {'ns/grain/frame':>15} {'speed-up':>9}")
    for r in rows:
        print(f"{r['implementation']:<16} {r['s/frame']:>10.4f} {r['ns/grain/frame']:>15.0f} "
              f"{r['speed-up']:>9.1f}")
    print(f"max relative difference to the dense numpy baseline: numba {err:.1e}, "
          f"windowed {err_w:.1e}")
    path = write_result("fields", {"setup": setup, "timings": rows}, args=args,
                        quick=args.quick, started=started)
    print(f"results: {path}", file=sys.stderr)
    return 0 if err < 1e-10 and err_w < 1e-10 else 1


if __name__ == "__main__":
    sys.exit(main())
