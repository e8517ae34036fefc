"""Slow, obviously-correct references of the fast code (pure Python, or dense numpy).

- :func:`shortest_path`: textbook Dijkstra (``heapq``) over the 8-connected lattice with the
  model's step cost ``dl * (c_i + c_j) / 2``; the target is the whole top row.
- :func:`distances_to_top`, :func:`strip_crossing`: costs to the top row from every site, and
  the cheapest crossing of a strip of rows (references of the pruning bounds).
- :func:`path_cost`, :func:`check_path`: recompute a path's cost / check its shape.
- :class:`Xoshiro`, :func:`trunc_normal`: the generator and sampler re-written in plain Python
  integers and ``math`` (same algorithms as ``bandmodel._rng``), so that
- :func:`run_events` can replay a whole ensemble event by event and be compared with
  ``bandmodel.run`` number by number.
- :func:`moved_fraction`: the band model's surface profile, realization by realization
  (reference of :func:`analysis.band.surface_profile`).
- :func:`pooled_profile`: the pooled displacement profile of an ensemble's realizations, binned
  grain by grain from scratch (reference of :mod:`analysis.ensemble.pool`).
- :func:`coarse_grain_dense`: kernel sums and their gradients on a grid by dense numpy
  broadcasting over every (grain, grid point) pair, the kernels written from their formulas
  (reference of :func:`analysis.fields.kernels.deposit`).
- :func:`window_packing_velocity`: the packing fraction and mean velocity of one γ window of a
  straight run by explicit loops over the frame pairs, their grains and the grid points, the
  pair's γ interpolated by hand (reference of :func:`analysis.fields.windows.field_series`).
- :func:`parse_block`, :func:`needs_fallback`: the dump tokenizer by ``split`` and ``float()``,
  and when its exact fast path does not apply (references of ``analysis.io._tokenize``).
- :func:`grain_overlaps`: sphere overlaps by a loop over all pairs (reference of the
  ``bench dem`` overlap check).
- :func:`parse_frame`: a frame's columns by ``float()``, the rows sorted by id with
  ``sorted``, the int columns by ``int()`` (reference of ``_tokenize.parse_frame``).
- :func:`frame_headers`: the frame markers and header lines of a dump found with
  ``splitlines`` (reference of the one-pass streaming scan of gzip dumps,
  ``analysis.io.scan.stream_headers``).
- :func:`frame_stats`: an ensemble's per-frame mean, error and range over the realizations
  (reference of :func:`analysis.ensemble.frames.frame_means`).
- :func:`holm`: Holm's adjusted p-values by the definition (reference of
  :func:`analysis.regress.stats.holm`).
- :func:`interpolated_chi2`: the χ² of a model curve linearly interpolated in σ_r/m_r
  between two evaluated ones, point by point (reference of
  :mod:`analysis.calibration.posterior`).
- :func:`pooled_variance`: the χ²'s pooled data variance by an explicit window per point
  (reference of :func:`analysis.calibration.objective.pooled_variance`).
- :func:`largest_hole`: the largest hole of a rough base by brute force over a grid (reference
  of :func:`dem_cases.grains.largest_hole`).
- :func:`moment_width`: the zone width as the standard deviation of dD/dy, by Python loops
  over the differences, its error and the cut of noisy ends by finite differences (reference
  of :func:`analysis.erffit.fit_width`).
- :func:`width_scatter`: the pair-to-pair scatter of a width series by explicit neighbour
  lists (reference of :func:`analysis.observables.series.width_scatter`).
- :func:`bin_averaged_erf`: the exact bin averages of an erf profile by fine quadrature, as
  binning grains gives them (the input of the bin-width corrections of
  :func:`analysis.erffit.fit_width` and :func:`analysis.observables.fit_zone`).
"""

from __future__ import annotations

import heapq
import math
import statistics
import warnings

import numpy as np
from scipy.special import erf

M64 = (1 << 64) - 1
SQ2 = math.sqrt(2.0)


# --------------------------------------------------------------------------- shortest path
def neighbours(z, y, H, W):
    """The 8 neighbours of (z, y) inside the lattice, with the step length."""
    for dz in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dz == 0 and dy == 0:
                continue
            z2, y2 = z + dz, y + dy
            if 0 <= z2 < H and 0 <= y2 < W:
                yield z2, y2, (SQ2 if dz and dy else 1.0)


def shortest_path(c, source=None):
    """Minimal cost and one minimal path from (0, source) to any top-row site.

    Parameters
    ----------
    c : array_like, shape (H, W)
        Site costs >= 0.

    Returns
    -------
    cost : float
    path : list of (z, y)
    """
    c = np.asarray(c, dtype=float)
    H, W = c.shape
    s = W // 2 if source is None else source
    dist = {(0, s): 0.0}
    prev = {}
    heap = [(0.0, (0, s))]
    done = set()
    while heap:
        d, v = heapq.heappop(heap)
        if v in done:
            continue
        done.add(v)
        if v[0] == H - 1:
            path = [v]
            while path[-1] in prev:
                path.append(prev[path[-1]])
            return d, path[::-1]
        z, y = v
        for z2, y2, dl in neighbours(z, y, H, W):
            nd = d + dl * (c[z, y] + c[z2, y2]) / 2
            if nd < dist.get((z2, y2), math.inf):
                dist[(z2, y2)] = nd
                prev[(z2, y2)] = v
                heapq.heappush(heap, (nd, (z2, y2)))
    raise AssertionError("top row unreachable")


def distances_to_top(c):
    """Minimal cost from every site to the top row (multi-source Dijkstra from the top row;
    the step cost is symmetric), shape (H, W)."""
    c = np.asarray(c, dtype=float)
    H, W = c.shape
    dist = np.full((H, W), math.inf)
    heap = []
    for y in range(W):
        dist[H - 1, y] = 0.0
        heap.append((0.0, (H - 1, y)))
    heapq.heapify(heap)
    while heap:
        d, (z, y) = heapq.heappop(heap)
        if d > dist[z, y]:
            continue
        for z2, y2, dl in neighbours(z, y, H, W):
            nd = d + dl * (c[z, y] + c[z2, y2]) / 2
            if nd < dist[z2, y2]:
                dist[z2, y2] = nd
                heapq.heappush(heap, (nd, (z2, y2)))
    return dist


def strip_crossing(c, z0, z1):
    """Cheapest path from any site of row z0 to any site of row z1 inside rows z0..z1."""
    c = np.asarray(c, dtype=float)[z0 : z1 + 1]
    return float(distances_to_top(c)[0].min())


def path_cost(c, path):
    """Cost of a path (sequence of (z, y)) with the model's step cost."""
    c = np.asarray(c, dtype=float)
    tot = 0.0
    for (z0, y0), (z1, y1) in zip(path[:-1], path[1:], strict=True):
        dl = SQ2 if (z0 != z1 and y0 != y1) else 1.0
        tot += dl * (c[z0, y0] + c[z1, y1]) / 2
    return tot


def check_path(path, H, W, source=None):
    """Assert: starts at the split, ends on the top row, 8-neighbour steps, inside, simple."""
    s = W // 2 if source is None else source
    path = [tuple(int(v) for v in p) for p in path]
    assert path[0] == (0, s), f"path starts at {path[0]}, not the split (0, {s})"
    assert path[-1][0] == H - 1, f"path ends at {path[-1]}, not on the top row {H - 1}"
    for z, y in path:
        assert 0 <= z < H and 0 <= y < W, f"site {(z, y)} outside the lattice"
    for (z0, y0), (z1, y1) in zip(path[:-1], path[1:], strict=True):
        assert max(abs(z1 - z0), abs(y1 - y0)) == 1, f"step {(z0, y0)}->{(z1, y1)} not 8-conn."
    assert len(set(path)) == len(path), "path visits a site twice"


# --------------------------------------------------------------------------- random numbers
def _mix(z):
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return z ^ (z >> 31)


class Xoshiro:
    """xoshiro256** (Blackman & Vigna) seeded like ``bandmodel._rng.seed_states``."""

    GOLDEN = 0x9E3779B97F4A7C15
    STREAM = 0xD1B54A32D192ED03

    def __init__(self, seed, r):
        base = _mix((seed + self.GOLDEN) & M64)
        x = (base + r * self.STREAM) & M64
        self.s = []
        for _ in range(4):
            x = (x + self.GOLDEN) & M64
            self.s.append(_mix(x))
        if not any(self.s):
            self.s[0] = self.GOLDEN

    @staticmethod
    def _rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & M64

    def next_u64(self):
        s = self.s
        result = (self._rotl((s[1] * 5) & M64, 7) * 9) & M64
        t = (s[1] << 17) & M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = self._rotl(s[3], 45)
        return result

    def uniform(self):
        return (self.next_u64() >> 11) * (1.0 / 9007199254740992.0)

    def exponential(self):
        return -math.log(1.0 - self.uniform())

    def normal(self):
        while True:
            u = 2.0 * self.uniform() - 1.0
            v = 2.0 * self.uniform() - 1.0
            q = u * u + v * v
            if 0.0 < q < 1.0:
                return u * math.sqrt(-2.0 * math.log(q) / q)


def trunc_normal(rng, m, sigma):
    """G(m, sigma) restricted to >= 0; same algorithm as the kernel (see its docstring)."""
    if sigma == 0.0:
        return max(m, 0.0)
    a = -m / sigma
    if a <= 0.0:
        while True:
            z = rng.normal()
            if z >= a:
                break
    elif a > 1e100:
        return sigma * rng.exponential() / a
    else:
        lam = 0.5 * (a + math.sqrt(a * a + 4.0))
        while True:
            z = a + rng.exponential() / lam
            if rng.uniform() <= math.exp(-0.5 * (z - lam) ** 2):
                break
    x = m + sigma * z
    return x if x > 0.0 else 0.0


# --------------------------------------------------------------------------- event loop
def cost_factor(p):
    """p(z) * r(y)**2, shape (H, W), written out site by site."""
    f = np.empty((p.H, p.W))
    for z in range(p.H):
        for y in range(p.W):
            r = p.R_tilde + (y - p.W // 2) if p.geometry == "cylinder" else 1.0
            f[z, y] = (p.H - z - 0.5) * r * r
    return f


def run_events(p, seed):
    """Replay an ensemble in pure Python; returns (path_cost (R, T), top_col (R, T), mu (R,H,W),
    gamma (R, H, W), paths [R][T] list of site lists)."""
    H, W = p.H, p.W
    fac = cost_factor(p)
    costs = np.empty((p.R, p.T))
    tops = np.empty((p.R, p.T), dtype=int)
    mus = np.empty((p.R, H, W))
    gams = np.zeros((p.R, H, W))
    paths = []
    for r in range(p.R):
        rng = Xoshiro(seed, r)
        mu = np.array([[trunc_normal(rng, p.m_p, p.sigma_p) for _ in range(W)] for _ in range(H)])
        gam = np.zeros((H, W))
        mine = []
        for n in range(p.T):
            cost, path = shortest_path(mu * fac)
            costs[r, n] = cost
            tops[r, n] = path[-1][1]
            mine.append(path)

            def draw(z, y, gam=gam, rng=rng):
                if p.gamma0 > 0 and rng.uniform() < math.exp(-gam[z, y] / p.gamma0):
                    return trunc_normal(rng, p.m_p, p.sigma_p)
                return trunc_normal(rng, p.m_r, p.sigma_r)

            for z, y in path:
                gam[z, y] += p.delta
            for z, y in path:
                mu[z, y] = draw(z, y)
            if p.refresh == "path+neighbours":
                seen = set(path)
                for zc, yc in path:
                    for dz in (-1, 0, 1):
                        for dy in (-1, 0, 1):
                            z, y = zc + dz, yc + dy
                            if 0 <= z < H and 0 <= y < W and (z, y) not in seen:
                                seen.add((z, y))
                                mu[z, y] = draw(z, y)
        mus[r] = mu
        gams[r] = gam
        paths.append(mine)
    return costs, tops, mus, gams, paths


# --------------------------------------------------------------------------- band profiles
def moved_fraction(columns, W, geometry):
    """The surface profile of the band model by looping over realizations (the obvious
    definition): a site beyond a realization's path column moved (1), the path's own site
    half (1/2); "beyond" is the larger y for the straight cell, the smaller for the cylinder."""
    d = np.zeros(W)
    for yp in columns:
        for y in range(W):
            if y == yp:
                d[y] += 0.5
            elif (y > yp) == (geometry == "straight"):
                d[y] += 1.0
    return d / len(columns)


# --------------------------------------------------------------------------- ensemble pooling
def pooled_profile(grains, edges, drive):
    """Reference of the ensemble pooling: bin the grains of every realization from scratch.

    Parameters
    ----------
    grains : list of (array, array)
        For each realization, the binned coordinate and the displacement of each grain of one
        frame pair (the same pair in every realization).
    edges : array_like
        Increasing bin edges (a grain on the last edge is outside, as ``np.digitize`` puts it).
    drive : float
        The drive of the pair.

    Returns
    -------
    mean, D, D_err, n : list of float / int, one value per bin
        Mean displacement, mean / drive, its standard error ``std(ddof=1) / sqrt(n) / |drive|``
        (NaN with fewer than 2 grains; mean NaN without grains) and the grain count.
    """
    edges = [float(e) for e in edges]
    members = [[] for _ in range(len(edges) - 1)]
    for coord, disp in grains:
        for c, u in zip(coord, disp, strict=True):
            for b in range(len(edges) - 1):
                if edges[b] <= c < edges[b + 1]:
                    members[b].append(float(u))
                    break
    mean, dn, de, n = [], [], [], []
    for vals in members:
        k = len(vals)
        m = sum(vals) / k if k else math.nan
        var = sum((v - m) ** 2 for v in vals) / (k - 1) if k > 1 else math.nan
        mean.append(m)
        dn.append(m / drive)
        de.append(math.sqrt(var / k) / abs(drive) if k > 1 else math.nan)
        n.append(k)
    return mean, dn, de, n


# --------------------------------------------------------------------------- coarse graining
def coarse_grain_dense(a, z, weights, a_centres, z_centres, kernel, width, cutoff=3.0,
                       chunk=256):
    """Dense reference of the coarse-graining deposit.

    ``val[k, i, j] = Σ_n w[k, n] ψ(|(a_i, z_j) − (a_n, z_n)|)`` with the 2-D Gaussian
    ``exp(−ρ²/2c²) / (2πc²(1 − exp(−k²/2)))`` for ρ < k c or the 2-D Lucy kernel
    ``5/(πc²) (1 + 3q)(1 − q)³``, q = ρ/c < 1, and the gradients of ``val`` with respect to
    the evaluation point by the kernel's derivative.  Every grain meets every grid point
    (chunks of ``chunk`` grains bound the memory).
    """
    a = np.asarray(a, float)
    z = np.asarray(z, float)
    w = np.atleast_2d(np.asarray(weights, float))
    A = np.asarray(a_centres, float)[None, :, None]
    Z = np.asarray(z_centres, float)[None, None, :]
    c = float(width)
    shape = (w.shape[0], A.shape[1], Z.shape[2])
    val, ga, gz = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    for s in range(0, a.size, chunk):
        ra = A - a[s:s + chunk, None, None]
        rz = Z - z[s:s + chunk, None, None]
        rho = np.sqrt(ra**2 + rz**2)
        if kernel == "gaussian":
            h = cutoff**2 / 2
            norm = 1 / (2 * np.pi * c**2 * (1 - (1 + h) * np.exp(-h)))
            inside = rho < cutoff * c
            psi = np.where(inside, norm * (np.exp(-rho**2 / (2 * c**2)) - np.exp(-h)), 0.0)
            dpsi_drho = np.where(inside, -rho / c**2 * norm * np.exp(-rho**2 / (2 * c**2)), 0.0)
        else:
            q = rho / c
            inside = q < 1
            psi = np.where(inside, 5 / (np.pi * c**2) * (1 + 3 * q) * (1 - q) ** 3, 0.0)
            dpsi_drho = np.where(inside, 5 / (np.pi * c**2) * -12 * q * (1 - q) ** 2 / c, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit_a = np.where(rho > 0, ra / rho, 0.0)
            unit_z = np.where(rho > 0, rz / rho, 0.0)
        ws = w[:, s:s + chunk]
        val += np.einsum("kn,nij->kij", ws, psi)
        ga += np.einsum("kn,nij->kij", ws, dpsi_drho * unit_a)
        gz += np.einsum("kn,nij->kij", ws, dpsi_drho * unit_z)
    return val, ga, gz


def _gamma_at(step, steps, gammas):
    """γ at ``step``: linear between the two analysed frames around it (None outside)."""
    for k in range(len(steps) - 1):
        t0, t1, g0, g1 = steps[k], steps[k + 1], gammas[k], gammas[k + 1]
        if t0 <= step <= t1:
            return g0 + (g1 - g0) * (step - t0) / (t1 - t0)
    return None


def window_packing_velocity(frames, types, timestep, steps, gammas, lo, hi, last, a_centres,
                            z_centres, width, cutoff=3.0):
    """φ and the volume-weighted velocity v_x of one γ window of a straight cell, grain by
    grain.

    ``frames``: the trajectory's frames (``id type x y z ix radius``, x periodic); a pair of
    consecutive frames belongs to the window when the γ of its midpoint timestep (``steps``
    / ``gammas``: the analysed frames) lies in ``[lo, hi)`` (``[lo, hi]`` when ``last``).
    Every grain of ``types`` present in both frames deposits its volume ``4/3 π r³`` and
    its volume times its velocity ``Δx_unwrapped / Δt`` at the midpoint of its
    displacement with the cut, shifted 2-D Gaussian of width ``width`` onto every grid
    point; φ = mean ΣV ψ / L_x, u = Σ V u ψ / Σ V ψ (NaN where nothing reaches).
    """
    h = cutoff**2 / 2
    norm = 1 / (2 * math.pi * width**2 * (1 - (1 + h) * math.exp(-h)))
    na, nz = len(a_centres), len(z_centres)
    sv = [[0.0] * nz for _ in range(na)]
    sp = [[0.0] * nz for _ in range(na)]
    n = 0
    for p in range(len(frames) - 1):
        f0, f1 = frames[p], frames[p + 1]
        g = _gamma_at(0.5 * (int(f0.timestep) + int(f1.timestep)), steps, gammas)
        if g is None or not (lo <= g < hi or (last and g == hi)):
            continue
        n += 1
        dt = (int(f1.timestep) - int(f0.timestep)) * timestep
        length = float(f0.box[0][1] - f0.box[0][0])
        rows1 = {int(i): k for k, i in enumerate(f1["id"])}
        for k0, gid in enumerate(f0["id"]):
            k1 = rows1.get(int(gid))
            if k1 is None or int(f0["type"][k0]) not in types:
                continue
            x0 = float(f0["x"][k0]) + int(f0["ix"][k0]) * length
            x1 = float(f1["x"][k1]) + int(f1["ix"][k1]) * length
            y = 0.5 * (float(f0["y"][k0]) + float(f1["y"][k1]))
            z = 0.5 * (float(f0["z"][k0]) + float(f1["z"][k1]))
            vol = 4.0 / 3.0 * math.pi * float(f0["radius"][k0]) ** 3
            u = (x1 - x0) / dt
            for i, a_c in enumerate(a_centres):
                for j, z_c in enumerate(z_centres):
                    rho = math.hypot(a_c - y, z_c - z)
                    if rho < cutoff * width:
                        psi = norm * (math.exp(-rho**2 / (2 * width**2)) - math.exp(-h))
                        sv[i][j] += vol * psi
                        sp[i][j] += vol * u * psi
    top = max(max(row) for row in sv)
    phi = np.array([[v / n / length for v in row] for row in sv])
    vel = np.array([[sp[i][j] / sv[i][j] if sv[i][j] > 1e-12 * top else math.nan
                     for j in range(nz)] for i in range(na)])
    return phi, vel, n


# --------------------------------------------------------------------------- dump tokenizer
def parse_block(text: bytes, nrows: int, ncols: int, colmap):
    """Reference of the dump tokenizer (``analysis.io._tokenize.parse_block``): split the lines
    and fields, ``float()`` each requested field into row ``colmap[c]`` of the output."""
    lines = text.split(b"\n")
    out = np.empty((max(colmap) + 1 if max(colmap) >= 0 else 0, nrows))
    for r in range(nrows):
        toks = lines[r].split()
        assert len(toks) == ncols
        for c, k in enumerate(colmap):
            if k >= 0:
                out[k, r] = float(toks[c])
    return out


def needs_fallback(text: bytes) -> bool:
    """Some token of ``text`` has more than 15 significant digits or a decimal exponent beyond
    22 in magnitude: the tokenizer's exact fast path does not apply (Clinger's condition)."""
    for tok in text.split():
        t = tok.lstrip(b"+-")
        mant, _, exp = t.lower().partition(b"e")
        intpart, _, frac = mant.partition(b".")
        digits = (intpart + frac).lstrip(b"0")
        e = (int(exp) if exp else 0) - len(frac)
        sig = digits.rstrip(b"0")
        e += len(digits) - len(sig)
        if len(digits) > 15 or (sig and abs(e) > 22):
            return True
    return False


def parse_frame(text: bytes, nrows: int, ncols: int, colmap, id_slot: int, is_int):
    """Reference of ``analysis.io._tokenize.parse_frame``: parse with :func:`parse_block`,
    order the rows by the ids of parsed column ``id_slot`` (-1: file order) with ``sorted``,
    and return ``(float_rows, int_rows)`` as lists of lists (ints by ``int()``)."""
    table = parse_block(text, nrows, ncols, colmap).tolist()
    rows = list(range(nrows))
    if id_slot >= 0:
        rows = sorted(rows, key=lambda r: table[id_slot][r])
    floats = [[table[k][r] for r in rows] for k in range(len(table)) if not is_int[k]]
    ints = [[int(table[k][r]) for r in rows] for k in range(len(table)) if is_int[k]]
    return floats, ints


def frame_headers(text: bytes):
    """Reference of the streaming scan: ``(start, data_start, header_lines)`` of every
    ``ITEM: TIMESTEP`` line that starts a line and has 9 header lines, found by walking the
    lines of the whole text."""
    lines = text.split(b"\n")  # every line but the last was ended by a newline
    offsets = [0]
    for ln in lines:
        offsets.append(offsets[-1] + len(ln) + 1)
    out = []
    for i, ln in enumerate(lines):
        if ln.startswith(b"ITEM: TIMESTEP") and i + 9 < len(lines):
            out.append((offsets[i], offsets[i + 9], lines[i:i + 9]))
    return out


# --------------------------------------------------------------------------- ensemble frames
def frame_stats(tables, col: str, k: int) -> tuple[float, float, float, float]:
    """(mean, standard error, min, max) of row ``k`` of column ``col`` over the realizations'
    tables, the non-finite values left out (reference of :func:`analysis.ensemble.frames.
    frame_means`)."""
    vals = [float(t[col].iloc[k]) for t in tables if math.isfinite(t[col].iloc[k])]
    err = statistics.stdev(vals) / math.sqrt(len(vals)) if len(vals) > 1 else math.nan
    return statistics.fmean(vals), err, min(vals), max(vals)


# --------------------------------------------------------------------------- regression statistics
def holm(p):
    """Holm by its definition: reject H_(i) when p_(j) <= alpha / (m - j + 1) for all j <= i;
    the adjusted p-value is the smallest alpha that rejects it (reference of
    :func:`analysis.regress.stats.holm`)."""
    p = list(p)
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


# --------------------------------------------------------------------------- rough base
def largest_hole(xy, grid) -> float:
    """The largest distance from a point of ``grid`` (shape (m, 2)) to its nearest point of
    ``xy`` (shape (n, 2)), by brute force (reference of :func:`dem_cases.grains.largest_hole`)."""
    d2 = ((np.asarray(grid)[:, None, :] - np.asarray(xy)[None, :, :]) ** 2).sum(axis=2)
    return float(np.sqrt(d2.min(axis=1)).max())


def moment_width(y, d, window=6.0, bin_width=None, sigma=None, edge_noise=math.inf):
    """(w, y0, w_err) of :func:`analysis.erffit.fit_width`, written out with loops.

    The mass ``D[i+1] − D[i]`` sits at the midpoint of its interval and is spread uniformly
    over it (variance ``Δ²/12``, removed); the window keeps the intervals whose midpoint lies
    within ``window · w`` of the mean, recomputed until it no longer changes (at most four
    passes); the moments on the span ``[lo, hi]`` of the differences used are those of a
    Gaussian truncated to it (``scipy.stats.truncnorm``, solved by ``scipy.optimize.fsolve``);
    the error is the first-order propagation of ``sigma`` by central differences.  With
    ``sigma`` and a finite ``edge_noise`` (the cylinder's ``EDGE_NOISE``) the noisy ends are cut
    first: on the erf fit of the profile (``fit_erf``,
    errors floored at their median) taken noise-free, the end point of the window whose
    ``sigma`` exceeds the median ``sigma`` and times the central-difference derivative of
    ``w`` exceeds ``edge_noise · w`` is dropped with all beyond it, the larger of the two ends
    first, until neither does or the cut would leave less than ``MIN_REACH`` widths on a side.
    """
    from scipy.optimize import fsolve
    from scipy.stats import truncnorm

    from analysis.erffit import MIN_REACH, erf_profile, fit_erf

    def untruncate(mean_t, var_t, lo, hi):
        def eqs(p):
            mu, sd = p
            dist = truncnorm((lo - mu) / sd, (hi - mu) / sd, loc=mu, scale=sd)
            return [dist.mean() - mean_t, dist.var() - var_t]
        mu, sd = fsolve(eqs, [mean_t, math.sqrt(var_t)], xtol=1e-12)
        return mu, sd * sd

    order = sorted(range(len(y)), key=lambda i: y[i])
    ys = [float(y[i]) for i in order]
    sig = None if sigma is None else [float(sigma[i]) for i in order]

    def moments(dvals, first, last):
        """w, y0 and the indices of the end points used, from the differences first..last."""
        pairs = [((ys[i], dvals[i]), (ys[i + 1], dvals[i + 1])) for i in range(first, last + 1)]
        keep = None
        for rep in range(4):
            mass, first_m, second = 0.0, 0.0, 0.0
            used = []
            for (ya, da), (yb, db) in pairs:
                mid = (ya + yb) / 2
                if keep is not None and mid not in keep:
                    continue
                m = db - da
                used.append(mid)
                mass += m
                first_m += m * mid
            mean = first_m / mass
            for (ya, da), (yb, db) in pairs:
                mid = (ya + yb) / 2
                if mid in used:
                    second += (db - da) * ((mid - mean) ** 2 - (yb - ya) ** 2 / 12)
            var = second / mass
            lo = min(ya for (ya, _), (yb, _) in pairs if (ya + yb) / 2 in used)
            hi = max(yb for (ya, _), (yb, _) in pairs if (ya + yb) / 2 in used)
            new = {(ya + yb) / 2 for (ya, _), (yb, _) in pairs
                   if abs((ya + yb) / 2 - mean) <= window * math.sqrt(var)}
            if rep == 3 or new == set(used):
                break
            keep = new
        mean_c, var = untruncate(mean, var, lo, hi)
        reach = min(mean_c - lo, hi - mean_c) / math.sqrt(var)  # in widths before the bins'
        if bin_width is not None:
            var -= bin_width ** 2 / 12
        return math.sqrt(var), mean_c, ys.index(lo), ys.index(hi), reach

    def derivative(dvals, i, first, last, h=1e-6):
        up, dn = list(dvals), list(dvals)
        up[i] += h
        dn[i] -= h
        return (moments(up, first, last)[0] - moments(dn, first, last)[0]) / (2 * h)

    dsorted = [float(d[i]) for i in order]
    first, last = 0, len(ys) - 2
    if sig is not None and edge_noise < math.inf:
        floor = statistics.median(sig)
        fit = fit_erf(ys, dsorted, [max(v, floor) for v in sig])
        if fit.ok:
            model = [float(erf_profile(v, fit.y0, fit.w)) for v in ys]
            while True:
                with warnings.catch_warnings():  # fsolve at the rounding floor on the model
                    warnings.simplefilter("ignore", RuntimeWarning)
                    w, _, i_lo, i_hi, _ = moments(model, first, last)
                    rel_lo = abs(derivative(model, i_lo, first, last)) * sig[i_lo] / w
                    rel_hi = abs(derivative(model, i_hi, first, last)) * sig[i_hi] / w
                    rel_lo = rel_lo if sig[i_lo] > floor else 0.0  # only ends noisier than most
                    rel_hi = rel_hi if sig[i_hi] > floor else 0.0
                    if max(rel_lo, rel_hi) <= edge_noise:
                        break
                    trial = (i_lo + 1, last) if rel_lo >= rel_hi else (first, i_hi - 2)
                    if moments(model, *trial)[4] < MIN_REACH:  # a cut never runs into the zone
                        break
                    first, last = trial
    w, y0 = moments(dsorted, first, last)[:2]
    w_err = float("nan")
    if sig is not None:
        total = sum((derivative(dsorted, i, first, last) * sig[i]) ** 2 for i in range(len(ys)))
        w_err = math.sqrt(total)
    return w, y0, w_err


def width_scatter(w, half=5):
    """:func:`analysis.observables.series.width_scatter` by explicit neighbour lists."""
    finite = [(k, v) for k, v in enumerate(w) if math.isfinite(v)]
    out = [float("nan")] * len(w)
    if len(finite) < 3:
        return out
    vals = [v for _, v in finite]
    res = []
    for p, v in enumerate(vals):
        nb = vals[max(0, p - half):p] + vals[p + 1:p + half + 1]
        mean = sum(nb) / len(nb)
        res.append((v - mean) ** 2 * len(nb) / (len(nb) + 1))
    for p, (k, _) in enumerate(finite):
        near = res[max(0, p - half):p + half + 1]
        out[k] = math.sqrt(sum(near) / len(near))
    return out

# --------------------------------------------------------------------------- calibration posterior
def bin_averaged_erf(half: float, b: float, y0: float, w: float):
    """Bins of width ``b`` on ``[-half, half]`` and the mean of D(y) = ½(1 + erf((y − y0)/(√2
    w))) over each, by 20 000 samples a unit length; ``(centres, means)``."""
    edges = np.arange(-half, half + b / 2, b)
    centres = 0.5 * (edges[1:] + edges[:-1])
    fine = np.linspace(-half, half, int(round(20_000 * half)) + 1)
    idx = np.clip(np.digitize(fine, edges) - 1, 0, centres.size - 1)
    d = 0.5 * (1.0 + erf((fine - y0) / (np.sqrt(2.0) * w)))
    return centres, np.bincount(idx, d) / np.bincount(idx)


def _interp1(x, xp, fp):
    """Linear interpolation of one value, held beyond the ends (a loop, no numpy)."""
    if x <= xp[0]:
        return float(fp[0])
    for k in range(len(xp) - 1):
        if xp[k] <= x <= xp[k + 1]:
            if xp[k + 1] == xp[k]:
                return float(fp[k + 1])
            t = (x - xp[k]) / (xp[k + 1] - xp[k])
            return float(fp[k] + t * (fp[k + 1] - fp[k]))
    return float(fp[-1])


def pooled_variance(err, w, half):
    """Per point i: the mean of ``(err_j/w_j)²`` over ``j`` within ``half`` positions of
    ``i`` (cut at the ends) times the square of the mean of ``w_j`` over the same ``j``."""
    n = len(err)
    out = []
    for i in range(n):
        js = [j for j in range(n) if abs(j - i) <= half]
        rel = sum((err[j] / w[j]) ** 2 for j in js) / len(js)
        mean_w = sum(w[j] for j in js) / len(js)
        out.append(rel * mean_w ** 2)
    return out


def tail_amplitude(m, g_tail, s):
    """``w̃_s · f_tail``: the model's stationary width times its mean ``w̃/w̃_s`` over the
    measured strains ``g_tail`` at strain scale ``s`` (linear between events, held beyond the
    ends; one strain at a time)."""
    ok = [k for k in range(len(m.w)) if math.isfinite(m.w[k])]
    xs = [float(m.gamma[k]) for k in ok]
    f = [m.w[k] / m.w_s for k in ok]
    return m.w_s * sum(_interp1(g / s, xs, f) for g in g_tail) / len(g_tail)


def interpolated_chi2(m0, m1, t, s, gamma, w, w_err, gamma_err, w_s, g_tail=()):
    """χ² of the model curve ``(1 − t) m0 + t m1`` (shape, its error and its slope each
    interpolated) at strain scale ``s`` against ``w`` with errors ``w_err`` (model error
    ``w_s σ_f`` and γ error ``w_s f' σ_γ`` in the variance), one point at a time; with
    ``g_tail`` each curve's widths divided by their mean over the strains ``g_tail`` (where
    w_s was measured) first, and σ_f the widths' own error (w̃_s cancels)."""
    total = 0.0
    for g, wi, ei, gi in zip(gamma, w, w_err, gamma_err, strict=True):
        vals = []
        for m in (m0, m1):
            ok = [k for k in range(len(m.w)) if math.isfinite(m.w[k])]
            xs = [float(m.gamma[k]) for k in ok]
            f = [m.w[k] / m.w_s for k in ok]
            fe = [math.hypot(m.w_err[k] / m.w_s, f[j] * m.w_s_err / m.w_s)
                  for j, k in enumerate(ok)]
            if len(g_tail):
                f_tail = sum(_interp1(gt / s, xs, f) for gt in g_tail) / len(g_tail)
                f = [v / f_tail for v in f]
                fe = [m.w_err[k] / m.w_s / f_tail for k in ok]
            x = g / s
            slope = 0.0
            if xs[0] <= x <= xs[-1]:
                for k in range(len(xs) - 1):
                    if xs[k] <= x <= xs[k + 1] and xs[k + 1] > xs[k]:
                        slope = (f[k + 1] - f[k]) / (xs[k + 1] - xs[k]) / s
                        # the right-continuous segment at a node, as searchsorted(right)
                        if x == xs[k + 1] and k + 2 < len(xs):
                            continue
                        break
            vals.append((_interp1(x, xs, f), _interp1(x, xs, fe), slope))
        f = (1 - t) * vals[0][0] + t * vals[1][0]
        fe = (1 - t) * vals[0][1] + t * vals[1][1]
        sl = (1 - t) * vals[0][2] + t * vals[1][2]
        var = ei ** 2 + (w_s * fe) ** 2 + (w_s * sl * gi) ** 2
        total += (wi - w_s * f) ** 2 / var
    return total



def grain_overlaps(xyz, r, length):
    """Every positive overlap ``r_i + r_j - |x_i - x_j|`` of a set of spheres, periodic along x
    with period ``length`` (nearest image), by a double loop over all pairs (reference of
    ``benchmarks/_dem_inputs.overlaps``)."""
    out = []
    n = len(r)
    for i in range(n):
        for j in range(i + 1, n):
            dx = xyz[i][0] - xyz[j][0]
            dx -= length * round(dx / length)
            dist = math.sqrt(dx * dx + (xyz[i][1] - xyz[j][1]) ** 2
                             + (xyz[i][2] - xyz[j][2]) ** 2)
            if r[i] + r[j] - dist > 0:
                out.append(r[i] + r[j] - dist)
    return out


def contact_forces(path, length_x=None):
    """``[(id1, id2, branch_length, |f·n|, |f − (f·n) n|), ...]`` of one contact-dump frame
    file (gzip), rows in file order; ``n`` the unit vector from grain 2 to grain 1, its x
    component the nearest image when ``length_x`` (the periodic length along x) is given."""
    import gzip

    lines = gzip.open(path, "rt").read().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ENTRIES")) + 1
    out = []
    for line in lines[start:]:
        v = [float(t) for t in line.split()]
        b = [v[0] - v[3], v[1] - v[4], v[2] - v[5]]
        if length_x is not None:
            b[0] -= length_x * round(b[0] / length_x)
        dist = math.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
        n = [c / dist for c in b]
        f = v[9:12]
        fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2]
        ft = [f[k] - fn * n[k] for k in range(3)]
        out.append((int(v[6]), int(v[7]), dist, abs(fn),
                    math.sqrt(ft[0] ** 2 + ft[1] ** 2 + ft[2] ** 2)))
    return out
