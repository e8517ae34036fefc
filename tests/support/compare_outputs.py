"""Compare two output trees of a command numerically (a refactor must not change them).

``python tests/support/compare_outputs.py OLD_DIR NEW_DIR`` reads every CSV and JSON file below
``OLD_DIR`` and its twin below ``NEW_DIR``: numbers must agree to ``--rtol`` (default 1e-9),
text and NaN patterns exactly. Wall-clock, path and provenance fields (``wall_s``, ``time``,
``path``, ``files``, ...) are skipped, as are caches and restart files. It prints one line per
difference and the count, and exits 1 when there is any. Used to check that ``make demo`` and
``splitbottom band reproduce --quick`` give the same numbers before and after a reshape.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

#: Names of fields that differ between two runs of the same inputs (clocks, paths, provenance).
VOLATILE = re.compile(r"wall|time|elapsed|started|ended|finished|host|pid|cpu|path|files|"
                      r"_dir$|^dir$|source|created|stored|updated|provenance|git_commit")
SKIP_PARTS = {"cache", ".cache", "restart"}


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def _json_diff(a, b, key: str, rtol: float) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if VOLATILE.search(k):
                continue
            if k not in a or k not in b:
                out.append(f"{key}.{k}: only in {'old' if k in a else 'new'}")
            else:
                out += _json_diff(a[k], b[k], f"{key}.{k}", rtol)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{key}: {len(a)} vs {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _json_diff(x, y, f"{key}[{i}]", rtol)]
    if _missing(a) and _missing(b):
        return []  # NaN before, null now: the same missing value
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return [] if math.isclose(a, b, rel_tol=rtol, abs_tol=1e-12) else [f"{key}: {a} vs {b}"]
    return [] if a == b else [f"{key}: {a!r} vs {b!r}"]


def _csv_diff(pa: Path, pb: Path, rtol: float) -> list[str]:
    da, db = pd.read_csv(pa), pd.read_csv(pb)
    if list(da.columns) != list(db.columns) or da.shape != db.shape:
        return ["columns or shape differ"]
    out = []
    for c in da.columns:
        if VOLATILE.search(c):
            continue
        x, y = da[c], db[c]
        if x.dtype.kind in "fiu" and y.dtype.kind in "fiu":
            if not np.allclose(x, y, rtol=rtol, atol=1e-12, equal_nan=True):
                out.append(f"{c}: max difference {np.nanmax(np.abs(x - y)):.3g}")
        elif not (x.fillna("").astype(str) == y.fillna("").astype(str)).all():
            out.append(f"{c}: text differs")
    return out


def compare(old: Path, new: Path, rtol: float = 1e-9) -> list[str]:
    """Every difference between the CSV/JSON files of two trees, as ``file: what`` lines."""
    out = []
    for pa in sorted(p for p in Path(old).rglob("*") if p.is_file()):
        rel = pa.relative_to(old)
        if SKIP_PARTS & set(rel.parts) or pa.suffix not in (".csv", ".json"):
            continue
        pb = Path(new) / rel
        if not pb.exists():
            out.append(f"{rel}: missing in {new}")
        elif pa.suffix == ".csv":
            out += [f"{rel}: {d}" for d in _csv_diff(pa, pb, rtol)]
        else:
            da = json.loads(pa.read_text().replace("NaN", "null"))
            db = json.loads(pb.read_text().replace("NaN", "null"))
            out += [f"{rel}: {d}" for d in _json_diff(da, db, "", rtol)]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-9)
    args = ap.parse_args(argv)
    diffs = compare(args.old, args.new, args.rtol)
    print("\n".join(diffs + [f"differences: {len(diffs)}"]))
    return 1 if diffs else 0


if __name__ == "__main__":
    raise SystemExit(main())
