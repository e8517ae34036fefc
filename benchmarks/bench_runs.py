"""``splitbottom bench runs``: what the run index costs on a root of many runs.

Builds, in a temporary directory, ``--runs`` run directories holding the records of the shipped
run analysed once (``analysis.exampledata`` ``contacts_run``: ``run.json``, ``case.toml``,
``analysis/summary.json``; no dumps, which the index never reads), then times in the same run:

1. :func:`analysis.runs.rebuild` (every directory read and recorded);
2. :func:`analysis.runs.refresh` with nothing changed (the walk and a ``stat`` per file: what
   every ``runs find`` pays first);
3. :func:`analysis.runs.find` of ``I<=0.02 material=spheres`` (every row matches) with the
   refresh, and without it (the query and the DataFrame alone);
4. the walk alone (:func:`analysis.runs.scan.walk`), the floor of any refresh.

Every printed figure is also written as JSON under ``benchmarks/results/`` (``_results.py``).

Usage: ``splitbottom bench runs [--quick] [--runs 2000]``
"""

from __future__ import annotations

import argparse
import datetime
import shutil
import sys
import tempfile
import time
from pathlib import Path

from analysis import exampledata, runs
from analysis.pipelines.analyze import analyze_run
from analysis.runs.scan import walk

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

RECORDS = ("run.json", "case.toml", "analysis/summary.json")


def _timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2000, help="run directories (default 2000)")
    ap.add_argument("--quick", action="store_true", help="50 runs (a smoke run)")
    args = ap.parse_args(argv)
    n = 50 if args.quick else args.runs
    started = datetime.datetime.now(datetime.UTC)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "src"
        shutil.copytree(exampledata.path("contacts_run"), src)
        analyze_run(src)
        root = Path(tmp) / "root"
        for i in range(n):
            d = root / "runs" / f"r{i:05d}"
            (d / "analysis").mkdir(parents=True)
            for name in RECORDS:
                shutil.copy(src / name, d / name)
        t_rebuild, counts = _timed(lambda: runs.rebuild(root))
        t_refresh, _ = _timed(lambda: runs.refresh(root))
        t_find, df = _timed(lambda: runs.find(root, "I<=0.02", material="spheres"))
        t_query, _ = _timed(lambda: runs.find(root, "I<=0.02", material="spheres",
                                              refresh_first=False))
        t_walk, found = _timed(lambda: sum(1 for _ in walk(root)))
        size_mb = runs.index_path(root).stat().st_size / 1e6
    assert counts["recorded"] == n == len(df) == found, (counts, len(df), found)
    rows = [{"step": "rebuild", "wall_s": t_rebuild, "ms_per_run": 1e3 * t_rebuild / n},
            {"step": "refresh (nothing changed)", "wall_s": t_refresh,
             "ms_per_run": 1e3 * t_refresh / n},
            {"step": "find (with refresh)", "wall_s": t_find, "ms_per_run": 1e3 * t_find / n},
            {"step": "find (no refresh)", "wall_s": t_query, "ms_per_run": 1e3 * t_query / n},
            {"step": "walk only", "wall_s": t_walk, "ms_per_run": 1e3 * t_walk / n}]
    print(f"run index on {n} run directories (index {size_mb:.1f} MB, {df.shape[1]} columns)")
    for r in rows:
        print(f"  {r['step']:<28} {r['wall_s']:8.3f} s  {r['ms_per_run']:7.3f} ms per run")
    path = write_result("runs", {"setup": {"runs": n, "index_mb": size_mb,
                                           "columns": int(df.shape[1])}, "steps": rows},
                        args=args, quick=args.quick, started=started)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
