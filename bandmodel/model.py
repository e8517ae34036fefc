"""Public API of the band model: :func:`run`, :class:`BandResult`, :func:`minimal_path`."""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, field, replace

import numba
import numpy as np

from bandmodel import _events, _path
from bandmodel._cache import announce
from bandmodel._checkpoint import Checkpoint, DeferredInterrupt, fingerprint
from bandmodel._rng import seed_states, trunc_normal_array
from bandmodel.params import BandParams

__all__ = [
    "BandResult",
    "merge_results",
    "run",
    "minimal_path",
    "cost_factor",
    "site_cost",
    "sample_truncated_gaussian",
]

log = logging.getLogger(__name__)

#: Most realizations simulated together (their state lives in memory at the same time).
BATCH = 256
#: Memory budget of a batch's state, bytes; the batch shrinks for large lattices.
BATCH_MEMORY = 256 * 2**20
#: State bytes per lattice site and realization (mu, half costs, strain, crossing bounds,
#: previous path, strip-bound reference costs), for the batch size.
_STATE_BYTES_PER_SITE = 64
#: Most events x realizations per kernel call between two progress reports (small lattices).
CHUNK_WORK = 40_000
#: Target wall time of one kernel call, seconds: numba code cannot be interrupted, so Ctrl-C
#: and progress reports wait for the call to return.  The events per call follow from the
#: measured time of the previous call (:func:`_next_step`), the first from
#: :func:`event_seconds`; a single event of a very large lattice can still take longer.
CHUNK_SECONDS = 2.0
#: Cost of one event of one realization, seconds per ``(H * (W + 2)) ** 1.5``, a generous
#: estimate: ``splitbottom bench band_chunks --H 200 400 600`` (this 2-core machine at load
#: average 19) measured mean 0.063, 0.54, 1.66 s per event (max 0.14, 1.23, 4.25 s) against
#: 0.15, 1.18, 3.98 s estimated.
_EVENT_SECONDS = 2.3e-9


def event_seconds(H: int, W: int) -> float:
    """A (generous) estimate of the wall time of one event of one realization, seconds.

    ``_EVENT_SECONDS * (H * (W + 2)) ** 1.5``; used for the first kernel call's size and by
    the configuration's time check (:func:`analysis.band.config.estimate_seconds`).
    """
    return _EVENT_SECONDS * float(H * (W + 2)) ** 1.5


def _next_step(step: int, events: int, elapsed: float, cap: int) -> int:
    """Events per realization of the next kernel call: ``CHUNK_SECONDS`` at the rate of the
    last call (``events`` in ``elapsed`` s), at most 16 times ``step`` and at most ``cap``."""
    rate = elapsed / max(events, 1)
    want = int(CHUNK_SECONDS / rate) if rate > 0 else cap
    return max(1, min(want, 16 * step, cap))


def cost_factor(params: BandParams) -> np.ndarray:
    """Site-cost factor ``p(z) * r(y)**2`` with ``c = mu_eff * factor``, shape (H, W).

    ``p(z) = H - z - 1/2`` is the cell-centred hydrostatic pressure (row 0 at the bottom);
    ``r(y) = R_tilde + (y - W // 2)`` for the cylinder, ``r = 1`` for the straight cell.
    """
    H, W = params.H, params.W
    p = H - np.arange(H, dtype=float) - 0.5
    if params.geometry == "cylinder":
        r = params.R_tilde + (np.arange(W, dtype=float) - W // 2)
        return p[:, None] * (r * r)[None, :]
    return np.repeat(p[:, None], W, axis=1)


def site_cost(params: BandParams, mu_eff) -> np.ndarray:
    """Site costs ``c = mu_eff * p(z) * r(y)**2`` of a field ``mu_eff`` of shape (H, W)."""
    mu_eff = np.asarray(mu_eff, dtype=float)
    if mu_eff.shape != (params.H, params.W):
        raise ValueError(f"site_cost: mu_eff must have shape (H, W) = {(params.H, params.W)}")
    return mu_eff * cost_factor(params)


def minimal_path(c, source=None, solver="exact", upper_bound=np.inf, sweeps=None):
    """Exact minimal path from the bottom-row source to the top row for site costs ``c``.

    Parameters
    ----------
    c : array_like, shape (H, W)
        Site costs ``>= 0`` (finite); a step between sites i and j costs
        ``dl * (c_i + c_j) / 2`` with ``dl = 1`` or ``√2`` (8 neighbours).
    source : int, optional
        Column of the source in row 0 (default ``W // 2``).
    solver : {"exact", "dijkstra"}
        The pruned row-sweep solver or the plain binary-heap Dijkstra (both exact).
    upper_bound : float
        Optional cost of some valid path (pruning bound of the ``exact`` solver).  A bound below
        the optimum raises ValueError.
    sweeps : int, optional
        ``exact`` solver: up/down sweep iterations (``>= 1``) before a bucket queue finishes
        the remaining changes (default ``bandmodel._path.SWEEPS``); the result is the same.

    Returns
    -------
    cost : float
        Minimal cost.
    path : ndarray, shape (n, 2), int64
        Sites ``(z, y)`` of the path, from ``(0, source)`` to a top-row site.
    """
    c = np.asarray(c, dtype=float)
    if c.ndim != 2 or c.shape[0] < 2 or c.shape[1] < 1:
        raise ValueError(f"minimal_path: c must have shape (H >= 2, W >= 1), got {c.shape}")
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError("minimal_path: c must be finite and >= 0")
    H, W = c.shape
    source = W // 2 if source is None else int(source)
    if not 0 <= source < W:
        raise ValueError(f"minimal_path: source must be in [0, {W - 1}], got {source}")
    sweeps = _path.SWEEPS if sweeps is None else sweeps
    if isinstance(sweeps, bool) or not isinstance(sweeps, (int, np.integer)) or sweeps < 1:
        raise ValueError(f"minimal_path: sweeps must be an integer >= 1, got {sweeps!r}")
    if not (upper_bound >= 0):
        raise ValueError(f"minimal_path: upper_bound must be >= 0, got {upper_bound}")
    hc = np.zeros((H, W + 2))
    hc[:, 1:-1] = 0.5 * c
    g = np.full((H, W + 2), np.inf)
    pred = np.zeros((H, W + 2), dtype=np.int8)
    pz = np.empty(H * W, dtype=np.int64)
    py = np.empty(H * W, dtype=np.int64)
    if solver == "exact":
        rows = np.empty((H, 6), dtype=np.int64)
        rows[:, 0] = W + 1
        rows[:, 1] = 0
        mc = np.zeros((H - 1, W + 2))
        bc = np.zeros(H - 1)
        hrow = np.zeros(H)
        _path.cross_init(hc, mc, bc)
        empty = np.zeros(0, dtype=np.int64)
        stale = np.zeros(H - 1, dtype=np.bool_)
        _path.cross_sites_changed(hc, mc, bc, stale, empty, empty, 0, hrow)
        qnext = np.full(H * (W + 2) + _path.QBUCKETS, -1, dtype=np.int64)
        inq = np.zeros(H * (W + 2), dtype=np.uint8)
        cost, n = _path.sweep_solve(
            hc, source + 1, float(upper_bound), hrow, g, rows, qnext, inq, pz, py, sweeps
        )
    elif solver == "dijkstra":
        done = np.zeros((H, W + 2), dtype=np.uint8)
        hk = np.empty(8 * H * W + 1)
        hv = np.empty(8 * H * W + 1, dtype=np.int64)
        cost, n = _path.dijkstra_solve(hc, source + 1, g, pred, done, hk, hv, pz, py)
    else:
        raise ValueError(f"minimal_path: solver must be 'exact' or 'dijkstra', got {solver!r}")
    if n == 0:
        raise ValueError(
            f"minimal_path: upper_bound={upper_bound} is below the optimum (no path within it)"
        )
    return cost, np.stack([pz[:n], py[:n] - 1], axis=1)


def sample_truncated_gaussian(m, sigma, n, seed=0):
    """``n`` exact samples of G(m, sigma), the Gaussian restricted to ``>= 0`` (numba sampler).

    Parameters
    ----------
    m, sigma : float
        Mean and standard deviation of the untruncated Gaussian (``sigma >= 0``).
    n : int
        Number of samples.
    seed : int
        Seed (``>= 0``) of the stream (that of realization 0).

    Returns
    -------
    ndarray, shape (n,)
    """
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"sample_truncated_gaussian: sigma must be finite and >= 0, got {sigma}")
    if not np.isfinite(m):
        raise ValueError(f"sample_truncated_gaussian: m must be finite, got {m}")
    return trunc_normal_array(int(seed), float(m), float(sigma), int(n))


@dataclass
class BandResult:
    """Outputs of :func:`run`.

    Attributes
    ----------
    params : BandParams
    seed : int
    surface_hist : ndarray, shape (T, W), int64, or None
        Row ``n - 1``: over the R realizations, how often event n's path ended in each top-row
        column.  In the straight cell the top-row sites with larger y than that column moved by
        ``delta`` in event n (the cylinder: smaller y), so the histogram gives the ensemble
        surface displacement profile exactly (:meth:`surface_displacement`).
    bulk_hist : ndarray, shape (n_bulk, H, W), int64, or None
        At events ``bulk_events``: per row z, the histogram of the path's boundary column in
        that row (largest path column for the straight cell, smallest for the cylinder; the
        sites beyond it are on the moving side).
    bulk_events : ndarray, shape (n_bulk,), int64
        1-based events of ``bulk_hist`` (empty when off).
    snapshots : dict[int, ndarray (H, W) float64]
        ``mu_eff`` of realization 0 after the requested events (0 = prepared state).
    mu_final, gamma_loc_final : ndarray, shape (R, H, W), float32, or None
        Final ``mu_eff`` and accumulated local strain (lattice units) of every realization,
        when ``zone_stats``.
    path_cost : ndarray, shape (R, T), float64
        Minimal cost of each event (units of mu_eff * pressure * length).
    """

    params: BandParams
    seed: int
    surface_hist: np.ndarray | None
    bulk_hist: np.ndarray | None
    bulk_events: np.ndarray
    snapshots: dict = field(default_factory=dict)
    mu_final: np.ndarray | None = None
    gamma_loc_final: np.ndarray | None = None
    path_cost: np.ndarray | None = None

    def surface_displacement(self) -> np.ndarray:
        """Ensemble-mean accumulated surface displacement after each event, shape (T, W).

        Row ``n - 1`` is the mean displacement (lattice units) of the top-row sites after n
        events: each event moves the sites beyond its path's top column by ``delta``.
        """
        if self.surface_hist is None:
            raise ValueError("surface_displacement: run with surface_hist=True")
        p = self.params
        h = self.surface_hist.astype(float)
        if p.geometry == "cylinder":
            # moving side: columns smaller than the path column
            moved = np.cumsum(h[:, ::-1], axis=1)[:, ::-1] - h
        else:
            moved = np.cumsum(h, axis=1) - h
        return p.delta * np.cumsum(moved, axis=0) / p.R


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"run: seed must be an integer >= 0, got {seed!r}")
    if seed >= 2**63:
        raise ValueError(f"run: seed must be < 2**63, got {seed}")
    return int(seed)


def _check_options(first, chunk) -> int:
    """Check ``chunk``; the checked ``first_realization``."""
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise ValueError(f"run: chunk must be an integer >= 1 (or None), got {chunk!r}")
    if isinstance(first, bool) or not isinstance(first, (int, np.integer)) or first < 0:
        raise ValueError(f"run: first_realization must be an integer >= 0, got {first!r}")
    return int(first)


def _outputs(p: BandParams):
    """The result arrays of :func:`run`: surface and bulk histograms, bulk event numbers, path
    costs and the final μ_eff / γ_loc fields (``None`` for what ``p`` does not ask for)."""
    H, W, R, T = p.H, p.W, p.R, p.T
    bulk_events = np.asarray(p.bulk_events, dtype=np.int64)
    return (
        np.zeros((T, W), dtype=np.int64) if p.surface_hist else None,
        np.zeros((len(bulk_events), H, W), dtype=np.int64) if p.bulk_every else None,
        bulk_events,
        np.empty((R, T)),
        np.empty((R, H, W), dtype=np.float32) if p.zone_stats else None,
        np.empty((R, H, W), dtype=np.float32) if p.zone_stats else None,
    )


def _snapshot_slots(p: BandParams):
    """(mask over events 0..T, slot index per event, zeroed snapshot array) for μ snapshots."""
    snap_mask = np.zeros(p.T + 1, dtype=np.bool_)
    snap_index = np.zeros(p.T + 1, dtype=np.int64)
    for k, e in enumerate(p.snapshot_events):
        snap_mask[e] = True
        snap_index[e] = k
    return snap_mask, snap_index, np.zeros((len(p.snapshot_events), p.H, p.W))


def _batch_state(B: int, H: int, W: int, n_strips: int) -> dict[str, np.ndarray]:
    """The per-realization state arrays of one batch of ``B`` realizations (see run_chunk)."""
    slast = np.empty((B, 2), dtype=np.int64)
    slast[:, 0] = -1
    slast[:, 1] = _events.STRIP_MIN_EVENTS
    dstate = np.zeros((B, 2), dtype=np.int64)
    dstate[:, 0] = 1
    return {
        "mu": np.empty((B, H, W)), "hc": np.empty((B, H, W + 2)), "gam": np.empty((B, H, W)),
        "mc": np.zeros((B, H - 1, W + 2)), "bc": np.zeros((B, H - 1)),
        "prev_n": np.zeros(B, dtype=np.int64),
        "prev_z": np.empty((B, H * W), dtype=np.int64),
        "prev_y": np.empty((B, H * W), dtype=np.int64),
        "tval": np.zeros((B, n_strips, H)), "rowbud": np.zeros((B, H)),
        "sref": np.zeros((B, H, W + 2) if n_strips else (B, 1, 1)),
        "slast": slast, "sex0": np.zeros(B), "dstate": dstate,
    }


def _batch_size(H: int, W: int) -> int:
    """Realizations per batch (:data:`BATCH`, fewer for large lattices)."""
    return max(1, min(BATCH, BATCH_MEMORY // (_STATE_BYTES_PER_SITE * H * (W + 2))))


def _first_step(B: int, H: int, W: int, cap: int) -> int:
    """Events per realization of a batch's first kernel call (:data:`CHUNK_SECONDS` at the
    estimated :func:`event_seconds`, the ``B`` realizations spread over numba's threads)."""
    rounds = -(-B // max(1, min(B, numba.get_num_threads())))
    return max(1, min(cap, int(CHUNK_SECONDS / (rounds * event_seconds(H, W)))))


def _chunks(T: int, B: int, H: int, W: int, chunk: int | None, start: int = 0):
    """The event ranges ``(n0, n1)`` of a batch's kernel calls from event ``start``: ``chunk``
    events each, or (``None``) as many as take about :data:`CHUNK_SECONDS` at the time the
    caller took between the previous yield and this one (:func:`_next_step`)."""
    cap = max(1, CHUNK_WORK // B)
    step = chunk if chunk is not None else _first_step(B, H, W, cap)
    n0 = start
    while n0 < T:
        n1 = min(T, n0 + step)
        t0 = time.perf_counter()
        yield n0, n1
        if chunk is None:
            step = _next_step(step, n1 - n0, time.perf_counter() - t0, cap)
        n0 = n1


def _add_histograms(surface, bulk, top_col, bulk_col, n0: int, n1: int, bulk_every: int):
    """Add one chunk's top-row columns (events n0..n1) and bulk boundary columns in place."""
    W = surface.shape[1] if surface is not None else None
    if surface is not None:
        idx = (np.arange(n1 - n0)[None, :] * W + top_col).ravel()
        surface[n0:n1] += np.bincount(idx, minlength=(n1 - n0) * W).reshape(-1, W)
    nb = bulk_col.shape[1]
    if nb:
        _, H, Wb = bulk.shape
        kb0 = n0 // bulk_every
        idx = (np.arange(nb * H).reshape(1, nb, H) * Wb + bulk_col).ravel()
        bulk[kb0 : kb0 + nb] += np.bincount(idx, minlength=nb * H * Wb).reshape(nb, H, Wb)


def run(params: BandParams, seed: int = 0, progress=None, chunk=None,
        first_realization: int = 0, checkpoint=None) -> BandResult:
    """Run the ensemble of the fluctuating band model.

    Each realization: every site drawn from ``P_p`` (row-major); then T events, each finding
    the exact minimal path (see :func:`minimal_path`), recording it, adding ``delta`` to the
    local strain of its sites and refreshing them (``P_r``, or ``P_p`` with probability
    ``exp(-gamma_loc/gamma0)``; refresh ``path+neighbours`` also refreshes the 8 neighbours).
    The displacement of the moving side by ``delta`` is bookkeeping only: translation along
    the flow does not change the (y, z) field, so it enters only the histograms.

    Parameters
    ----------
    params : BandParams
    seed : int
        Seed ``>= 0``; realization r uses its own generator seeded from ``(seed, r)``, so the
        result is bit-for-bit identical for any thread count and batch size.
    progress : callable, optional
        Called with the total number of events done so far (over all realizations), after
        every chunk of events.
    chunk : int, optional
        Events per kernel call (per realization) between two progress reports; default: as
        many as take about :data:`CHUNK_SECONDS` (measured on the previous call), at most
        ``CHUNK_WORK // batch size``.  Does not change any result.  A Ctrl-C
        (KeyboardInterrupt) stops the run when the current call returns.
    first_realization : int
        First realization (``>= 0``): the run holds realizations ``first_realization + (0 ..
        R-1)``; :func:`merge_results` merges shards bit for bit (snapshots: realization 0).
    checkpoint : path-like, optional
        A file (``.npz``) to continue from and save to between kernel calls: a run that
        finds a checkpoint of the same parameters, seed and first realization continues from
        it, bit for bit the uninterrupted run.  It is saved every
        :data:`bandmodel._checkpoint.CHECKPOINT_SECONDS` and, in the main thread, at the first
        SIGINT / SIGTERM, which is deferred until the current kernel call returns and then
        raised as KeyboardInterrupt (a second one raises at once).  Left in place when the run
        completes (the caller removes it once the results are written).

    Returns
    -------
    BandResult
    """
    if not isinstance(params, BandParams):
        raise TypeError("run: params must be a BandParams")
    seed, first = _check_seed(seed), _check_options(first_realization, chunk)
    announce()  # one line on stderr when the kernels are about to be compiled
    p = params
    out = dict(zip(_OUT_NAMES, _outputs(params), strict=True))
    snap_mask, snap_index, out["snaps"] = _snapshot_slots(p)
    key = fingerprint(p, seed, first, _batch_size(p.H, p.W))  # the batch shapes the state
    ck = Checkpoint(checkpoint, key) if checkpoint is not None else None
    saved = ck.load() if ck is not None else None
    if saved is not None:
        log.info("%s: continuing from batch %d, event %d", checkpoint, int(saved["r0"]),
                 int(saved["n_done"]))
    with DeferredInterrupt() if ck is not None else contextlib.nullcontext() as stop:
        _run_batches(p, seed, first, out, (snap_mask, snap_index), progress, chunk, ck,
                     saved, stop)
    snapshots = {int(e): out["snaps"][k].copy() for k, e in enumerate(p.snapshot_events)}
    return BandResult(params=p, seed=seed, surface_hist=out["surface"],
                      bulk_hist=out["bulk"], bulk_events=out["bulk_events"],
                      snapshots=snapshots, mu_final=out["mu_final"],
                      gamma_loc_final=out["gam_final"], path_cost=out["path_cost"])


#: The result arrays of :func:`_outputs`, by name.
_OUT_NAMES = ("surface", "bulk", "bulk_events", "path_cost", "mu_final", "gam_final")
#: What a checkpoint holds besides the batch state and the random-number states.
_SAVED_OUT = ("surface", "bulk", "path_cost", "mu_final", "gam_final", "snaps")


def _save(ck: Checkpoint, out: dict, st: dict | None, rng, r0: int, n_done: int,
          done: int) -> None:
    """Save the outputs and (``st`` given) batch ``r0``'s state after ``n_done`` events;
    ``st=None``: batch ``r0`` has not started."""
    arrays = {f"out_{k}": out[k] for k in _SAVED_OUT if out[k] is not None}
    if st is not None:
        arrays |= {f"st_{k}": v for k, v in st.items()} | {"rng": rng}
    ck.save(arrays | {"r0": np.int64(r0), "n_done": np.int64(n_done),
                      "done_events": np.int64(done)})


def _restore_outputs(saved: dict, out: dict) -> None:
    for k in _SAVED_OUT:
        if out[k] is not None:
            out[k][...] = saved[f"out_{k}"]


def _restore(saved: dict, out: dict, B: int, H: int, W: int, n_strips: int):
    """The batch state, random-number states, events done and total events of ``saved``
    (the outputs restored into ``out`` in place)."""
    _restore_outputs(saved, out)
    st = _batch_state(B, H, W, n_strips)
    for k in st:
        st[k] = np.ascontiguousarray(saved[f"st_{k}"]).astype(st[k].dtype, copy=False)
    rng = np.ascontiguousarray(saved["rng"], dtype=np.uint64)
    return st, rng, int(saved["n_done"]), int(saved["done_events"])


def _run_batches(p, seed, first, out, snap_slots, progress, chunk, ck, saved, stop) -> None:
    """The batches of :func:`run` (from a checkpoint when ``saved``), into ``out``."""
    H, W, R, T = p.H, p.W, p.R, p.T
    fac = 0.5 * cost_factor(p)
    snap_mask, snap_index = snap_slots
    snaps = out["snaps"]
    solver = _events.SOLVER_DIJKSTRA if p.solver == "dijkstra" else _events.SOLVER_SWEEP
    done_events = 0
    batch = _batch_size(H, W)
    kk = _events.strip_heights(H, solver, p.refresh)
    work = _events.workspace(H, W, kk, solver)
    for r0 in range(0, R, batch):
        B = min(batch, R - r0)
        if saved is not None and r0 < int(saved["r0"]):
            continue  # this batch's outputs are in the checkpoint
        if saved is not None and "rng" in saved:
            st, rng, start, done_events = _restore(saved, out, B, H, W, len(kk))
            saved = None
        else:
            if saved is not None:  # the batch had not started: outputs only
                _restore_outputs(saved, out)
                done_events, saved = int(saved["done_events"]), None
            st, start = _batch_state(B, H, W, len(kk)), 0
            rng = seed_states(seed, first + r0, B)
            _events.prepare(st["mu"], st["hc"], st["gam"], rng, fac, p.m_p, p.sigma_p,
                            st["mc"], st["bc"])
            if first + r0 == 0 and snap_mask[0]:
                snaps[snap_index[0]] = st["mu"][0]
        for n0, n1 in _chunks(T, B, H, W, chunk, start):
            nb = n1 // p.bulk_every - n0 // p.bulk_every if p.bulk_every else 0
            top_col = np.empty((B, n1 - n0), dtype=np.int64)
            bulk_col = np.empty((B, nb, H), dtype=np.int64)
            # a C-contiguous buffer, copied below: the slice path_cost[r0:r0+B, n0:n1] is
            # contiguous only when one call covers all T events, and numba compiles the
            # kernel once per array layout (~40 s each; a warm-up's tiny run had 'C', every
            # chunked run 'A', so each sweep worker compiled the kernel again)
            cost = np.empty((B, n1 - n0))
            _events.run_chunk(
                st["mu"], st["hc"], st["gam"], rng, st["prev_n"], st["prev_z"], st["prev_y"],
                fac, st["mc"], st["bc"],
                kk, st["tval"], st["rowbud"], st["sref"], st["slast"], st["sex0"], st["dstate"],
                n0, n1, first + r0,
                p.m_p, p.sigma_p, p.m_r, p.sigma_r, p.delta, p.gamma0,
                p.refresh == "path+neighbours", p.geometry == "cylinder", solver,
                p.bulk_every, snap_mask, snap_index, snaps,
                top_col, bulk_col, cost, work,
            )  # fmt: skip
            out["path_cost"][r0 : r0 + B, n0:n1] = cost
            _add_histograms(out["surface"], out["bulk"], top_col, bulk_col, n0, n1,
                            p.bulk_every)
            done_events += B * (n1 - n0)
            if progress is not None:
                progress(done_events)
            if ck is not None and n1 < T and (stop.pending() or ck.due()):
                _save(ck, out, st, rng, r0, n1, done_events)
                if stop.pending():
                    stop.raise_it()
        if p.zone_stats:
            out["mu_final"][r0 : r0 + B] = st["mu"]
            out["gam_final"][r0 : r0 + B] = st["gam"]
        if ck is not None and r0 + B < R and (stop.pending() or ck.due()):
            _save(ck, out, None, None, r0 + B, 0, done_events)  # the next batch from 0
            if stop.pending():
                stop.raise_it()
    # a signal during the very last kernel call: the run is whole, it returns


def merge_results(parts) -> BandResult:
    """One ensemble from shards of consecutive realizations of the same parameters and seed.

    Shard ``k`` is ``run(replace(params, R=R_k), seed, first_realization=r_k)`` with
    ``r_{k+1} = r_k + R_k`` and ``r_0 = 0``.  The histograms are sums of integers and the
    per-realization arrays are concatenated in realization order, so the merge is bit for bit
    the single run of ``R = sum(R_k)`` realizations.

    Parameters
    ----------
    parts : sequence of (int, BandResult)
        ``(first_realization, result)`` of each shard, in any order.

    Returns
    -------
    BandResult
        With ``params.R`` the total number of realizations.
    """
    parts = sorted(((int(r), res) for r, res in parts), key=lambda x: x[0])
    if not parts:
        raise ValueError("merge_results: no shards given")
    first = parts[0][1]
    nxt = 0
    for r, res in parts:
        if r != nxt:
            raise ValueError(f"merge_results: shards must cover realizations 0.. without gaps "
                             f"or overlaps; expected one starting at {nxt}, got {r}")
        if replace(res.params, R=first.params.R) != first.params or res.seed != first.seed:
            raise ValueError("merge_results: shards differ in parameters (besides R) or seed")
        nxt += res.params.R
    res = [x for _, x in parts]

    def _sum(name):
        vals = [getattr(x, name) for x in res]
        return None if vals[0] is None else np.sum(vals, axis=0, dtype=np.int64)

    def _cat(name):
        vals = [getattr(x, name) for x in res]
        return None if vals[0] is None else np.concatenate(vals, axis=0)

    return BandResult(
        params=replace(first.params, R=nxt), seed=first.seed,
        surface_hist=_sum("surface_hist"), bulk_hist=_sum("bulk_hist"),
        bulk_events=first.bulk_events.copy(),
        snapshots={k: v.copy() for k, v in first.snapshots.items()},
        mu_final=_cat("mu_final"), gamma_loc_final=_cat("gamma_loc_final"),
        path_cost=_cat("path_cost"))
