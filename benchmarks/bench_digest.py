"""``splitbottom bench digest``: what judging staleness and ownership by content costs.

Writes a file of ``--size-mb`` random bytes (a large dump's size) in a temporary directory and
times, in the same run, best of ``--repeat``:

1. :func:`splitbase.provenance.file_digest` (SHA-256 via ``hashlib.file_digest``), the digest
   the manifests and the analyses' ``run_state`` use;
2. BLAKE2b by the same call, the alternative (slower than SHA-256 where the CPU has SHA
   instructions);
3. reading the file (``readinto`` of 1 MiB blocks), the floor of any content check;
4. ``os.stat`` (size + mtime_ns + inode), what a cache keyed by them would cost instead.

A cache keyed by (size, mtime_ns, inode) is not used: an edit in place that keeps the size and
sets the mtime back (``touch -d``) keeps all three, and the suite must notice it (issue 24).
Every printed figure is also written as JSON under ``benchmarks/results/`` (``_results.py``).

Usage: ``splitbottom bench digest [--quick] [--size-mb 512] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import os
import sys
import tempfile
import time
from pathlib import Path

from splitbase.provenance import file_digest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _read(path: Path) -> None:
    buf = bytearray(1 << 20)
    with open(path, "rb", buffering=0) as fh:
        while fh.readinto(buf):
            pass


def _blake2b(path: Path) -> None:
    with open(path, "rb") as fh:
        hashlib.file_digest(fh, "blake2b")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-mb", type=float, default=512.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="16 MB, one repeat (a smoke run)")
    args = ap.parse_args(argv)
    size_mb, repeat = (16.0, 1) if args.quick else (args.size_mb, args.repeat)
    started = datetime.datetime.now(datetime.UTC)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "dump.bin"
        chunk = os.urandom(1 << 20)
        with open(path, "wb") as fh:
            for _ in range(int(size_mb)):
                fh.write(chunk)
        mb = path.stat().st_size / 1e6
        _read(path)  # warm the page cache: every figure below is of cached reads
        rows = []
        for name, fn in (("sha256 (file_digest)", lambda: file_digest(path)),
                         ("blake2b (hashlib.file_digest)", lambda: _blake2b(path)),
                         ("read only (1 MiB blocks)", lambda: _read(path)),
                         ("os.stat only", lambda: os.stat(path))):
            wall = _best(fn, repeat)
            rows.append({"method": name, "wall_s": wall, "mb_per_s": mb / wall})
    print(f"file {mb:.0f} MB (page cache warm), best of {repeat}")
    for r in rows:
        print(f"  {r['method']:<30} {r['wall_s']:9.4f} s  {r['mb_per_s']:10.0f} MB/s")
    per_gb = rows[0]["wall_s"] / mb * 1e3
    print(f"sha256: {per_gb:.2f} s per GB of dumps; {rows[0]['wall_s'] / rows[2]['wall_s']:.1f}x "
          f"the bare read")
    write_result("digest", {"input": {"file_mb": mb, "repeat": repeat},
                            "methods": rows, "sha256_s_per_gb": per_gb},
                 args=args, quick=args.quick, started=started)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
