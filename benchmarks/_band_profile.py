"""Per-event profile of the band model's event loop: what one event's CPU time is spent on.

numba code cannot be profiled from Python, so the pieces are timed apart on the same inputs:
``S`` fields (half costs, previous path) are captured along a run after a warm-up, then numba
loops time, over those fields, the minimal-path search (pruning bound and
:func:`bandmodel._path.sweep_solve`, the row-crossing lower bound given), the refresh draws
(one truncated Gaussian per path site) and the update of the crossing bounds
(:func:`bandmodel._path.cross_sites_changed_once`); the whole event loop
(:func:`bandmodel._events.run_chunk`) runs the same number of events from the last captured
state, and the rest of its time is bookkeeping (histograms, strain, path copies).  One thread,
process CPU time, best of ``repeat`` interleaved rounds.  Inside the search, :func:`line_counts`
counts how often each line of the solver runs per event (its numba-free Python source on a few
of the captured fields, traced): the inner steps of the row scans are the work.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from bandmodel import _events, _path
from bandmodel._events import _draw
from bandmodel._rng import seed_states
from bandmodel.model import cost_factor


def _state(p):
    """A batch of one realization after ``prepare``, as the arguments of ``run_chunk``."""
    H, W = p.H, p.W
    st = {"mu": np.empty((1, H, W)), "hc": np.empty((1, H, W + 2)), "gam": np.empty((1, H, W)),
          "rng": seed_states(2, 0, 1), "mc": np.zeros((1, H - 1, W + 2)),
          "bc": np.zeros((1, H - 1)),
          "prev_n": np.zeros(1, np.int64), "prev_z": np.empty((1, H * W), np.int64),
          "prev_y": np.empty((1, H * W), np.int64)}
    st["fac"] = 0.5 * cost_factor(p)
    st["dstate"] = np.array([[1, 0]], np.int64)
    st["work"] = _events.workspace(H, W, np.zeros(0, np.int64), _events.SOLVER_SWEEP)
    _events.prepare(st["mu"], st["hc"], st["gam"], st["rng"], st["fac"], p.m_p, p.sigma_p,
                    st["mc"], st["bc"])
    return st


def _events_run(p, st, n0, n1):
    H = p.H
    kk = np.zeros(0, np.int64)
    slast = np.full((1, 2), -1, np.int64)
    snap = np.zeros(n1 + 1, np.bool_)
    _events.run_chunk(
        st["mu"], st["hc"], st["gam"], st["rng"], st["prev_n"], st["prev_z"], st["prev_y"],
        st["fac"], st["mc"], st["bc"], kk, np.zeros((1, 0, H)), np.zeros((1, H)),
        np.zeros((1, 1, 1)), slast, np.zeros(1), st["dstate"], n0, n1, 0,
        p.m_p, p.sigma_p, p.m_r, p.sigma_r, p.delta, p.gamma0, False, False, 0, 0,
        snap, np.zeros(n1 + 1, np.int64), np.zeros((0, H, p.W)),
        np.empty((1, n1 - n0), np.int64), np.empty((1, 0, H), np.int64),
        np.empty((1, n1 - n0)), st["work"])  # fmt: skip


@njit
def _time_solve(states, pns, pzs, pys, hrows, reps):
    S, H, Wp = states.shape
    W = Wp - 2
    src = W // 2 + 1
    g = np.full((H, Wp), np.inf)
    rows = np.empty((H, 6), np.int64)
    rows[:, 0] = W + 1
    rows[:, 1] = 0
    qnext = np.full(H * Wp + _path.QBUCKETS, -1, np.int64)
    inq = np.zeros(H * Wp, np.uint8)
    pz = np.empty(H * W, np.int64)
    py = np.empty(H * W, np.int64)
    tot = 0.0
    for _ in range(reps):
        for k in range(S):
            hc = states[k]
            ub = min(_path.vertical_cost(hc, src), _path.path_cost_padded(hc, pzs[k], pys[k],
                                                                          pns[k]))
            c, n = _path.sweep_solve(hc, src, ub, hrows[k], g, rows, qnext, inq, pz, py)
            tot += c + n
    return tot


@njit
def _time_draws(pns, reps, m_p, sigma_p, m_r, sigma_r, gamma0):
    s = seed_states(5, 0, 1)[0]
    tot = 0.0
    for _ in range(reps):
        for k in range(pns.shape[0]):
            for _j in range(pns[k]):
                tot += _draw(s, 0.0, gamma0, m_p, sigma_p, m_r, sigma_r)
    return tot


@njit
def _time_cross(states, pns, pzs, pys, reps):
    S, H, Wp = states.shape
    mc = np.zeros((H - 1, Wp))
    bc = np.zeros(H - 1)
    hrow = np.zeros(H)
    stale = np.zeros(H - 1, np.bool_)
    mark = np.zeros((H - 1, Wp), np.int64)
    tag = 0
    tot = 0.0
    for _ in range(reps):
        _path.cross_init(states[0], mc, bc)
        for k in range(S):
            tag += 1
            _path.cross_sites_changed_once(states[k], mc, bc, stale, pzs[k], pys[k], pns[k],
                                           hrow, mark, tag)
            tot += hrow[0]
    return tot


def _capture(p, S, warm):
    """``S`` consecutive fields after ``warm`` events, with their previous paths and bounds."""
    H, W = p.H, p.W
    st = _state(p)
    _events_run(p, st, 0, warm)
    states = np.empty((S, H, W + 2))
    pns = np.empty(S, np.int64)
    pzs = np.empty((S, H * W), np.int64)
    pys = np.empty((S, H * W), np.int64)
    hrows = np.empty((S, H))
    mc, bc, stale = np.zeros((H - 1, W + 2)), np.zeros(H - 1), np.zeros(H - 1, np.bool_)
    e = np.empty(0, np.int64)
    for k in range(S):
        _events_run(p, st, warm + k, warm + k + 1)
        states[k], pns[k], pzs[k], pys[k] = st["hc"][0], st["prev_n"][0], st["prev_z"][0], \
            st["prev_y"][0]
        _path.cross_init(states[k], mc, bc)
        _path.cross_sites_changed(states[k], mc, bc, stale, e, e, 0, hrows[k])
    return st, (states, pns, pzs, pys, hrows)


def profile(p, S=300, warm=300, reps=10, repeat=3):
    """CPU microseconds per event of each piece (one thread); see the module docstring."""
    st, (states, pns, pzs, pys, hrows) = _capture(p, S, warm)
    jobs = {
        "path search": lambda r: _time_solve(states, pns, pzs, pys, hrows, r),
        "refresh draws": lambda r: _time_draws(pns, r, p.m_p, p.sigma_p, p.m_r, p.sigma_r,
                                               p.gamma0),
        "crossing-bound update": lambda r: _time_cross(states, pns, pzs, pys, r),
    }
    for f in jobs.values():  # compile
        f(1)
    n0 = warm + S
    _events_run(p, st, n0, n0 + 1)
    best = {}
    for _ in range(repeat):
        for name, f in jobs.items():
            t = time.process_time()
            f(reps)
            best[name] = min(best.get(name, np.inf), (time.process_time() - t) / (S * reps))
        t = time.process_time()
        _events_run(p, st, n0 + 1, n0 + 1 + S * reps)
        n0 += S * reps
        best["whole event"] = min(best.get("whole event", np.inf),
                                  (time.process_time() - t) / (S * reps))
    parts = sum(v for k, v in best.items() if k != "whole event")
    best["bookkeeping (the rest)"] = max(0.0, best["whole event"] - parts)
    return {k: v * 1e6 for k, v in best.items()}, float(pns.mean())


def line_counts(p, S=20, warm=300, top=8):
    """The ``top`` most executed loops of the search (sweeps, bucket queue, path read-back) per
    event: ``[(iterations per event, function, loop line)]`` (a traced Python run), and the
    labelled sites of the last search."""
    import inspect
    import sys
    from collections import Counter

    _, (states, pns, pzs, pys, hrows) = _capture(p, S, warm)
    funcs = {"sweep_solve": _path.sweep_solve, "_queue_finish": _path._queue_finish,
             "_extract_tight": _path._extract_tight}
    codes = {d.py_func.__code__: name for name, d in funcs.items()}
    count = Counter()

    def tracer(frame, event, arg):
        if frame.f_code not in codes:
            return None

        def lines(fr, ev, a):
            if ev == "line":
                count[(codes[fr.f_code], fr.f_lineno)] += 1
            return lines
        return lines

    glob = _path.sweep_solve.py_func.__globals__  # the module's namespace: Python helpers
    saved = {k: glob[k] for k in ("_queue_finish", "_extract_tight")}
    H, W = p.H, p.W
    g = np.full((H, W + 2), np.inf)
    rows = np.empty((H, 6), np.int64)
    rows[:, 0], rows[:, 1] = W + 1, 0
    qnext = np.full(H * (W + 2) + _path.QBUCKETS, -1, np.int64)
    inq = np.zeros(H * (W + 2), np.uint8)
    pz, py = np.empty(H * W, np.int64), np.empty(H * W, np.int64)
    try:
        glob.update({k: funcs[k].py_func for k in saved})
        sys.settrace(tracer)
        for k in range(S):
            hc = states[k]
            ub = min(_path.vertical_cost(hc, W // 2 + 1),
                     _path.path_cost_padded(hc, pzs[k], pys[k], pns[k]))
            _path.sweep_solve.py_func(hc, W // 2 + 1, ub, hrows[k], g, rows, qnext, inq, pz, py)
    finally:
        sys.settrace(None)
        glob.update(saved)
    src = {}
    for code, name in codes.items():
        lines, start = inspect.getsourcelines(code)
        src |= {(name, start + i): line.strip() for i, line in enumerate(lines)}
    labelled = int(np.isfinite(g).sum())
    loops = [(c / S, key[0], src[key]) for key, c in count.most_common()
             if src[key].startswith(("while ", "for "))]
    return loops[:top], labelled
