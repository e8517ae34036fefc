"""``splitbottom bench read``: speed and memory of the text dump reader against numpy.loadtxt.

Writes (or reuses, with ``--file``) a LIGGGHTS-style ``dump custom`` text file of 12 columns
(``id type x y z ix iy iz vx vy vz radius``, ``%g`` numbers, unsorted ids) in a temporary
directory, then in the same run times

1. the index scan (``analysis.read``), no frame parsed;
2. reading all columns of all frames (scan included), on the reader's threads (default: the
   CPUs this process may use, at most 4) and on one thread;
3. reading 4 of the 12 columns (``id x y z``) of all frames;
4. ``numpy.loadtxt`` on the same file, frame by frame (header lines skipped), all columns
   and the same 4 columns (``usecols``);
5. ``pandas.read_csv(engine="c")`` on the same frames, all columns and ``usecols``, for
   reference (the library a hand-written tokenizer has to beat; goal: ours >= 2.5x);
6. the same dump gzip-compressed (level 1): ``analysis.read`` of the ``.gz`` (index pass
   included) against each inflater alone -- zlib (the standard library), ISA-L (``isal``)
   and rapidgzip's first pass (which the reader's index pass is) -- the floor; goal: ours
   >= 0.85x the faster inflater alone;
7. random access inside the ``.gz``: a middle frame from the seek index of a closed (then
   reopened) trajectory against inflating the stream from its start up to that frame;
8. where one frame's time goes (one thread): the kernel tokenizing only, + the float
   conversion, + the ordering by id, + reading the text (``read_frame``);
9. with ``--run-dir``: ``analyze`` of a copy of a real run directory with the reader asked for
   all columns against only the columns analyze uses, and the reading alone both ways;

and reports MB/s (file bytes / wall time; best of ``--repeat`` rounds, each running every
reader once in turn, so that the machine's load hits them alike), and the peak traced memory
(tracemalloc) while streaming the first frames and all frames, which must not grow with the
number of frames, and the resident memory added by streaming the ``.gz``.  The values read
are checked against numpy.loadtxt.  Every printed figure is also written as JSON under
``benchmarks/results/`` (see ``_results.py``).

Usage: ``splitbottom bench read [--quick] [--size-mb 120] [--file DUMP] [--repeat 3]
[--run-dir RUN]``
"""

from __future__ import annotations

import argparse
import datetime
import gc
import gzip
import io
import itertools
import os
import sys
import tempfile
import time
import tracemalloc
import zlib
from pathlib import Path

import numpy as np

import analysis
from analysis.io.text import default_workers

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

COLUMNS = ("id", "type", "x", "y", "z", "ix", "iy", "iz", "vx", "vy", "vz", "radius")
SUBSET = ("id", "x", "y", "z")


def write_dump(path: Path, n_particles: int, n_frames: int, seed: int = 1) -> int:
    """Write a synthetic dump custom file; returns its size in bytes.

    Four distinct frame bodies (random positions in a 0.1 m box, small velocities, shuffled
    ids) are formatted with ``%g`` like LIGGGHTS and cycled over the frames with their own
    headers, so writing 100 MB takes seconds.
    """
    rng = np.random.default_rng(seed)
    bodies = []
    for _ in range(min(4, n_frames)):
        ids = rng.permutation(n_particles) + 1
        a = np.empty((n_particles, 12))
        a[:, 0] = ids
        a[:, 1] = rng.integers(1, 3, n_particles)
        a[:, 2:5] = rng.uniform(0.0, 0.1, (n_particles, 3))
        a[:, 5:8] = rng.integers(-3, 4, (n_particles, 3))
        a[:, 8:11] = rng.normal(0.0, 0.05, (n_particles, 3))
        a[:, 11] = rng.choice([0.0009, 0.0011], n_particles)
        buf = io.StringIO()
        np.savetxt(buf, a, fmt=["%d", "%d", "%g", "%g", "%g", "%d", "%d", "%d", "%g", "%g",
                                "%g", "%g"], delimiter=" ", newline=" \n")
        bodies.append(buf.getvalue().encode())
    with open(path, "wb") as fh:
        for k in range(n_frames):
            header = (
                f"ITEM: TIMESTEP\n{1000 * k}\nITEM: NUMBER OF ATOMS\n{n_particles}\n"
                "ITEM: BOX BOUNDS pp pp fm\n0 0.1\n0 0.1\n0 0.1\n"
                f"ITEM: ATOMS {' '.join(COLUMNS)} \n"
            )
            fh.write(header.encode())
            fh.write(bodies[k % len(bodies)])
    return path.stat().st_size


def read_all(path, columns=None, workers=None):
    traj = analysis.read(path, columns=columns)
    total = 0
    for f in traj.reader.iter_frames(range(len(traj)), workers=workers):
        total += f.n
    return traj, total


def loadtxt_all(path, usecols=None):
    """numpy.loadtxt frame by frame on the same file (the 9 header lines are skipped)."""
    out = []
    with open(path) as fh:
        while True:
            header = list(itertools.islice(fh, 9))
            if not header:
                break
            n = int(header[3])
            a = np.loadtxt(itertools.islice(fh, n), usecols=usecols, ndmin=2)
            out.append(a.shape[0])
    return out


def pandas_all(path, usecols=None):
    import pandas as pd

    traj = analysis.read(path)
    reader = traj.reader
    out = []
    with open(path, "rb") as fh:
        for i in range(reader.n_frames):
            fi = reader.index(i)
            fh.seek(fi.data_start)
            block = fh.read(fi.end - fi.data_start)
            df = pd.read_csv(io.BytesIO(block), sep=" ", header=None, engine="c",
                             usecols=usecols)
            out.append(len(df))
    return out


def interleaved(fns, repeat):
    """Best wall and CPU time of each callable of ``fns`` (name -> callable) over ``repeat``
    rounds, each round running every callable once in turn (so that a change of the machine's
    load hits all of them alike): name -> (wall, cpu)."""
    wall = {k: [] for k in fns}
    cpu = {k: [] for k in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            gc.collect()
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
    return {k: (min(wall[k]), min(cpu[k])) for k in fns}


def best_time(fn, repeat):
    """Best wall time and best CPU time (this process) of ``repeat`` runs, and the result."""
    wall, cpu = [], []
    result = None
    for _ in range(repeat):
        gc.collect()
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return (min(wall), min(cpu)), result


def peak_memory(path, n_frames):
    """Peak traced memory (bytes) while streaming the first ``n_frames`` frames."""
    gc.collect()
    tracemalloc.start()
    traj = analysis.read(path)
    for k, f in enumerate(traj):
        f.positions()
        if k + 1 >= n_frames:
            break
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def check_values(path):
    """The reader and numpy.loadtxt give the same numbers (first and last frame)."""
    traj = analysis.read(path)
    with open(path) as fh:
        lines = fh.read().splitlines()
    n = int(lines[3])
    per = 9 + n
    for k in (0, len(traj) - 1):
        a = np.loadtxt(lines[k * per + 9:(k + 1) * per])
        a = a[np.argsort(a[:, 0])]
        f = traj[k]
        for j, c in enumerate(COLUMNS):
            if not np.array_equal(f[c], a[:, j]):
                raise AssertionError(f"column {c} of frame {k} differs from numpy.loadtxt")


def _row(name, t, mb):
    """One printed reader row (wall, MB/s, CPU, MB/s of CPU) and its JSON record."""
    w, c = t
    print(f"{name:44s} {w:7.3f} {mb / w:7.1f} {c:7.3f} {mb / max(c, 1e-9):8.1f}")
    return {"reader": name, "wall_s": w, "mb_per_s": mb / w, "cpu_s": c,
            "mb_per_s_cpu": mb / max(c, 1e-9)}


def _parse(argv):
    p = argparse.ArgumentParser(prog="splitbottom bench read", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="small file, one repeat (smoke test)")
    p.add_argument("--size-mb", type=float, default=120.0, help="size of the generated dump")
    p.add_argument("--particles", type=int, default=20000, help="particles per frame")
    p.add_argument("--file", help="time this existing dump custom file instead of a generated one")
    p.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    p.add_argument("--no-loadtxt", action="store_true", help="skip the numpy.loadtxt baseline")
    p.add_argument("--run-dir", help="also time splitbottom analyze of a copy of this run "
                                     "directory, all columns against those analyze uses")
    args = p.parse_args(argv)
    if args.quick:
        args.size_mb, args.particles, args.repeat = 1.5, 2000, 1
    if args.size_mb <= 0 or args.particles <= 0 or args.repeat < 1:
        raise SystemExit("--size-mb and --particles must be > 0 and --repeat >= 1")
    return args


def _input(args, tmp):
    """The dump to time: ``--file`` or a generated one in ``tmp``; (path, bytes, figures)."""
    if args.file:
        path = Path(args.file)
        return path, path.stat().st_size, {"generated": False}
    path = Path(tmp) / "dump.bench"
    bytes_per_frame = args.particles * 84 + 150
    n_frames = max(3, int(np.ceil(args.size_mb * 1e6 / bytes_per_frame)))
    t0 = time.perf_counter()
    size = write_dump(path, args.particles, n_frames)
    took = time.perf_counter() - t0
    print(f"wrote {path.name}: {size / 1e6:.1f} MB, {n_frames} frames of "
          f"{args.particles} particles, 12 columns ({took:.1f} s)")
    return path, size, {"generated": True, "particles": args.particles, "write_s": took}


def _plain(path, mb, args, columns, subset):
    """Sections 1-5 on the plain file: printed table; (figures, all-columns time)."""
    n_frames = len(analysis.read(path))
    sub_idx = [columns.index(c) for c in subset]
    names = {
        "scan": "index scan (analysis.read)",
        "all": f"analysis.read, all {len(columns)} columns (scan incl.)",
        "one": f"analysis.read, all {len(columns)} columns, 1 thread",
        "sub": f"analysis.read, {len(subset)} columns ({' '.join(subset)})",
        "pd": "pandas.read_csv(engine='c') per frame",
        "pd4": f"pandas.read_csv, usecols {len(subset)} columns",
    }
    timed = interleaved({
        "scan": lambda: analysis.read(path),
        "all": lambda: read_all(path),
        "one": lambda: read_all(path, workers=1),
        "sub": lambda: read_all(path, columns=list(subset)),
        "pd": lambda: pandas_all(path),
        "pd4": lambda: pandas_all(path, usecols=sub_idx),
    }, args.repeat)
    t_all, t_one, t_sub, t_pd = timed["all"], timed["one"], timed["sub"], timed["pd"]
    rows = [(names[k], timed[k]) for k in names]
    t_lt = None
    if not args.no_loadtxt:
        t_lt, _ = best_time(lambda: loadtxt_all(path), 1)
        rows.append(("numpy.loadtxt per frame (1 run)", t_lt))
        t_lt4, _ = best_time(lambda: loadtxt_all(path, usecols=sub_idx), 1)
        rows.append((f"numpy.loadtxt, usecols {len(subset)} columns (1 run)", t_lt4))

    print(f"\nfile: {mb:.1f} MB, {n_frames} frames; best of {args.repeat} interleaved rounds "
          f"(loadtxt: 1 run); python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"{os.cpu_count()} cpus")
    print("MB/s = file MB / time; 'cpu' uses this process's CPU time (robust to a loaded "
          "machine)")
    print(f"{'reader':44s} {'wall/s':>7s} {'MB/s':>7s} {'cpu/s':>7s} {'MB/s cpu':>8s}")
    fig = {"file_mb": mb, "n_frames": n_frames, "repeat": args.repeat,
           "numpy": np.__version__, "readers": [_row(name, t, mb) for name, t in rows]}
    if t_lt is not None:
        print(f"\nall columns: {t_lt[0] / t_all[0]:.1f}x numpy.loadtxt wall, "
              f"{t_lt[1] / t_all[1]:.1f}x cpu (target >= 2x); {mb / t_all[0]:.0f} MB/s wall, "
              f"{mb / t_all[1]:.0f} MB/s cpu (target >= 200)")
        fig["speedup_over_loadtxt_wall"] = t_lt[0] / t_all[0]
        fig["speedup_over_loadtxt_cpu"] = t_lt[1] / t_all[1]
    print(f"all columns: {mb / t_all[0]:.0f} MB/s wall on {default_workers()} threads "
          f"(goal >= 500 idle), {t_pd[0] / t_all[0]:.2f}x pandas' C engine (goal >= 2.5); "
          f"1 thread: {mb / t_one[0]:.0f} MB/s, {t_pd[0] / t_one[0]:.2f}x pandas")
    fig["threads"] = default_workers()
    fig["mb_per_s_all"] = mb / t_all[0]
    fig["mb_per_s_all_1_thread"] = mb / t_one[0]
    fig["mb_per_s_pandas"] = mb / t_pd[0]
    fig["speedup_over_pandas_wall"] = t_pd[0] / t_all[0]
    fig["speedup_over_pandas_wall_1_thread"] = t_pd[0] / t_one[0]
    fig["speedup_over_pandas_cpu"] = t_pd[1] / t_all[1]
    print(f"{len(subset)} of {len(columns)} columns: {t_all[0] / t_sub[0]:.2f}x faster than "
          f"all columns (wall), {t_all[1] / t_sub[1]:.2f}x (cpu)")
    fig["subset_speedup_wall"] = t_all[0] / t_sub[0]
    fig["subset_speedup_cpu"] = t_all[1] / t_sub[1]
    return fig, t_all, n_frames


def _profile(path, rounds=25):
    """Where one frame's time goes: the kernel tokenizing only (every field skipped), parsing
    every field in file order (+ float conversion), the fused frame kernel (+ ordering by id
    and the int64 split), and ``read_frame`` (+ reading the text, the Python around it);
    interleaved rounds on one frame of the middle, best of each."""
    from analysis.io import _tokenize
    from analysis.io.frame import INT_COLUMNS

    reader = analysis.read(path).reader
    i = reader.n_frames // 2
    fi = reader.index(i)
    raw = reader._raw(fi)
    nb, ncols, n = raw.size - 1, len(fi.columns), fi.n
    every = np.arange(ncols, dtype=np.int64)
    none = np.full(ncols, -1, dtype=np.int64)
    is_int = np.array([c in INT_COLUMNS for c in fi.columns])
    out = np.empty((ncols, n))
    scratch, slots = np.empty((ncols, n)), np.empty(5 * n + 1, dtype=np.int64)
    id_slot = fi.columns.index("id") if "id" in fi.columns else -1

    def fused():
        out_f = np.empty((int((~is_int).sum()), n))
        out_i = np.empty((int(is_int.sum()), n), dtype=np.int64)
        _tokenize.parse_frame(raw, n, ncols, every, id_slot, is_int, scratch, slots, out_f,
                              out_i, _tokenize._POW10)

    steps = {
        "tokenize only (every field skipped)":
            lambda: _tokenize.parse_block(raw, n, ncols, none, out, _tokenize._POW10),
        "+ float conversion (file order)":
            lambda: _tokenize.parse_block(raw, n, ncols, every, out, _tokenize._POW10),
        "+ order by id, int64 split (parse_frame)": fused,
        "+ read the text, Python (read_frame)": lambda: reader.read_frame(i),
    }
    timed = interleaved(steps, rounds)
    print(f"\none frame ({nb / 1e6:.2f} MB, {n} rows), one thread, best of {rounds} interleaved:")
    rows = []
    for name, (w, _) in timed.items():
        print(f"  {name:44s} {w * 1e3:6.2f} ms {nb / w / 1e6:7.0f} MB/s")
        rows.append({"step": name, "ms": w * 1e3, "mb_per_s": nb / w / 1e6})
    return rows


def _run_dir(run_dir, repeat):
    """``analyze`` of a copy of a real run directory, the reader asked for all columns (as
    analyze does) against only those analyze uses (the velocities dropped: analyze checks
    them for NaN only), interleaved; and the reading alone, both ways."""
    import shutil
    import unittest.mock

    import analysis.pipelines.analyze as pipeline
    from analysis.io.rundir import find_inputs

    src = Path(run_dir)
    with tempfile.TemporaryDirectory(prefix="bench_read_run_") as tmp:
        run = Path(tmp) / src.name
        shutil.copytree(src, run, ignore=shutil.ignore_patterns("analysis", "restart"))
        dumps = find_inputs(run)[0]
        columns = analysis.read(dumps).columns
        used = [c for c in columns if c not in ("vx", "vy", "vz")]
        mb = sum(p.stat().st_size for p in analysis.read(dumps).reader.paths) / 1e6

        def analyze(cols):
            def run_it():
                read = pipeline.read
                with unittest.mock.patch.object(  # the reader asked for ``cols`` only
                        pipeline, "read", lambda *a, **k: read(*a, columns=cols, **k)):
                    pipeline.analyze_dumps(run, out=Path(tmp) / "out", overwrite=True)
            return run_it

        def read_only(cols):
            return lambda: [f.n for f in analysis.read(dumps, columns=cols)]

        analyze(None)()  # warm: numba, matplotlib
        timed = interleaved({"analyze, all columns": analyze(None),
                             f"analyze, {len(used)} columns": analyze(used),
                             "read only, all columns": read_only(None),
                             f"read only, {len(used)} columns": read_only(used)}, repeat)
    names = list(timed)
    print(f"\nrun directory {src} ({mb:.1f} MB of grain dumps, {len(columns)} columns); "
          f"best of {repeat} interleaved:")
    for name in names:
        print(f"  {name:32s} {timed[name][0]:7.3f} s wall {timed[name][1]:7.3f} s cpu")
    a_all, a_sub, r_all, r_sub = (timed[k][0] for k in names)
    print(f"analyze: {a_all:.2f} s with all columns, {a_sub:.2f} s with {len(used)}: "
          f"{a_all / a_sub:.3f}x; reading is {r_all / a_all:.1%} of analyze, the columns save "
          f"{r_all - r_sub:.3f} s of it")
    return {"run_dir": str(src), "dump_mb": mb, "columns_all": list(columns),
            "columns_used": used, "repeat": repeat,
            **{name: {"wall_s": w, "cpu_s": c} for name, (w, c) in timed.items()},
            "analyze_speedup": a_all / a_sub, "read_share_of_analyze": r_all / a_all}


def _inflaters(gz):
    """Each inflater alone on the .gz, as ``name -> callable`` (those installed)."""
    def zlib_alone():
        dec = zlib.decompressobj(wbits=31)
        with open(gz, "rb", buffering=0) as fh:
            while raw := fh.read(1 << 20):
                dec.decompress(raw)

    out = {"zlib (standard library)": zlib_alone}
    try:
        from isal import isal_zlib

        def isal_alone():
            dec = isal_zlib.decompressobj(31)
            with open(gz, "rb", buffering=0) as fh:
                while raw := fh.read(1 << 20):
                    dec.decompress(raw)

        out["isal (ISA-L)"] = isal_alone
    except ImportError:
        print("isal is not installed: no ISA-L figure")
    try:
        import rapidgzip

        def rapidgzip_alone():
            with rapidgzip.open(str(gz), parallelization=1) as fh:
                while fh.read(1 << 22):
                    pass

        out["rapidgzip first pass (the index pass)"] = rapidgzip_alone
    except ImportError:
        print("rapidgzip is not installed: no rapidgzip figure")
    return out


def _gzip(path, tmp, mb, args, columns, subset, t_all):
    """Section 6: the same dump gzip-compressed (level 1) against each inflater alone."""
    gz = Path(tmp) / "dump.bench.gz"
    t0 = time.perf_counter()
    with open(path, "rb") as src, gzip.open(gz, "wb", compresslevel=1) as dst:
        while chunk := src.read(1 << 24):
            dst.write(chunk)
    gz_mb, took = gz.stat().st_size / 1e6, time.perf_counter() - t0
    print(f"\ngzip: {gz_mb:.1f} MB compressed (level 1, {took:.1f} s); MB/s of uncompressed "
          f"bytes")
    fns = {f"{name} alone": fn for name, fn in _inflaters(gz).items()}
    fns[f"analysis.read .gz, all {len(columns)} columns"] = lambda: read_all(gz)
    fns[f"analysis.read .gz, {len(subset)} columns"] = lambda: read_all(gz, columns=list(subset))
    timed = list(interleaved(fns, args.repeat).items())
    g_all = timed[-2][1]
    rows = [_row(name, t, mb) for name, t in timed]
    floor = {name: t for name, t in timed if name.endswith(" alone")}
    fastest = min(floor, key=lambda k: floor[k][0])
    ratio = floor[fastest][0] / g_all[0]
    print(f"all columns from .gz: {mb / g_all[0]:.0f} MB/s, {ratio:.2f}x the fastest inflater "
          f"alone ({fastest}, {mb / floor[fastest][0]:.0f} MB/s; goal >= 0.85x), "
          f"{floor['zlib (standard library) alone'][0] / g_all[0]:.2f}x zlib alone, "
          f"{t_all[0] / g_all[0]:.2f}x the plain file")
    fig = {"compressed_mb": gz_mb, "compress_s": took, "readers": rows,
           "fastest_inflater": fastest, "all_vs_fastest_inflater": ratio,
           "all_vs_zlib": floor["zlib (standard library) alone"][0] / g_all[0],
           "all_vs_plain": g_all[0] / t_all[0]}
    fig.update(_random_access(gz, args.repeat))
    fig.update(_gzip_memory(gz))
    return fig


def _random_access(gz, repeat):
    """Section 7: a middle frame of the .gz from the seek index (the trajectory closed, so the
    file is reopened and nothing is cached) against inflating the stream up to that frame."""
    traj = analysis.read(gz)
    mid = len(traj) // 2
    fi = traj.reader.index(mid)

    def indexed():
        traj.close()
        return traj[mid]

    def sequential():
        with gzip.open(gz, "rb") as fh:  # what a reader without an index does
            fh.seek(fi.start)  # inflates everything before the frame
            fh.read(fi.end - fi.start)

    t_idx, frame = best_time(indexed, repeat)
    t_seq, _ = best_time(sequential, repeat)
    if frame.timestep != fi.timestep:
        raise AssertionError("the middle frame read at random has the wrong timestep")
    print(f"middle frame {mid} of {len(traj)} in the .gz: {t_idx[0] * 1e3:.1f} ms from the "
          f"seek index (reopened, parsed) against {t_seq[0] * 1e3:.1f} ms inflating up to it "
          f"(gzip module, not parsed): {t_seq[0] / t_idx[0]:.1f}x")
    traj.close()
    return {"random_frame": mid, "random_frame_ms": t_idx[0] * 1e3,
            "sequential_to_frame_ms": t_seq[0] * 1e3, "random_speedup": t_seq[0] / t_idx[0]}


def _rss_mb() -> float | None:
    """Resident memory of this process now (Linux ``/proc``), MB."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1e3
    except OSError:  # pragma: no cover - not on Linux
        return None
    return None


def _gzip_memory(gz):
    """Resident memory added by streaming every frame of the .gz, the file still open
    (rapidgzip keeps a bounded cache of inflated chunks), and after closing it."""
    gc.collect()
    before = _rss_mb()
    traj = analysis.read(gz)
    for _ in traj:
        pass
    during = _rss_mb()
    traj.close()
    del traj
    gc.collect()
    after = _rss_mb()
    if before is None:
        return {}
    print(f"resident memory before / after streaming the .gz (open) / closed: {before:.0f} / "
          f"{during:.0f} / {after:.0f} MB")
    return {"rss_before_gz_mb": before, "rss_streamed_gz_open_mb": during,
            "rss_gz_closed_mb": after}


def _memory(path, mb, n_frames):
    """Peak traced memory streaming a quarter of the frames and all of them."""
    few = max(2 * default_workers() + 1, n_frames // 4)  # more than the frames in flight
    peak_few = peak_memory(path, few)
    peak_all = peak_memory(path, n_frames)
    frame_mb = mb / n_frames
    print(f"\npeak traced memory (tracemalloc) streaming {few} frames: "
          f"{peak_few / 1e6:.1f} MB; all {n_frames} frames: {peak_all / 1e6:.1f} MB "
          f"(one frame of text is {frame_mb:.1f} MB; file {mb:.1f} MB)")
    growth = peak_all / max(peak_few, 1)
    print(f"memory growth all/few frames: {growth:.2f} (streaming: ~1)")
    fig = {"frames_few": few, "peak_few_mb": peak_few / 1e6, "peak_all_mb": peak_all / 1e6,
           "frame_mb": frame_mb, "growth": growth, "max_rss_mb": None}
    try:
        import resource

        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
        print(f"max RSS of this process: {rss:.0f} MB")
        fig["max_rss_mb"] = rss
    except ImportError:  # pragma: no cover - not on Linux
        pass
    return fig


def main(argv=None) -> int:
    args = _parse(argv)
    started = datetime.datetime.now(datetime.UTC)
    with tempfile.TemporaryDirectory(prefix="bench_read_") as tmp:
        path, size, source = _input(args, tmp)
        mb = size / 1e6
        analysis.read(path)[0]  # compile the numba tokenizer (cached) outside the timings
        import pandas  # noqa: F401  (import time is not reading time)
        if not args.file and mb < 20:
            check_values(path)
        columns = analysis.read(path).columns
        subset = SUBSET if set(SUBSET) <= set(columns) else columns[:4]
        plain, t_all, n_frames = _plain(path, mb, args, columns, subset)
        profile = _profile(path, 3 if args.quick else 25)
        gz = _gzip(path, tmp, mb, args, columns, subset, t_all)
        memory = _memory(path, mb, n_frames)
    figures = {"input": source, "plain": plain, "profile": profile, "gzip": gz,
               "memory": memory}
    if args.run_dir:
        figures["run_dir"] = _run_dir(args.run_dir, args.repeat)
    out = write_result("read", figures, args=args, quick=args.quick, started=started)
    print(f"results: {out}", file=sys.stderr)
    if memory["growth"] > 1.5:
        print("WARNING: peak memory grows with the number of frames", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
