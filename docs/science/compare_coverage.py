"""Compare two ``splitbottom bench calibration`` directories made with the same injections
(e.g. with and without ``--no-survey``): the coverage of each, and per injection whether the
best lattice and the intervals agree.

Usage (from the repository root)::

    python docs/science/compare_coverage.py DIR_A DIR_B
"""

import argparse
import json
from pathlib import Path

from analysis.calibration.coverage import coverage_table

ENDS = ("best", "lo68", "hi68", "lo95", "hi95")


def records(d: Path) -> dict[int, dict]:
    """The directory's records by injection index (a rerun's later line wins)."""
    out = {}
    for line in (d / "results.jsonl").read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            out[int(r["index"])] = r
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    args = ap.parse_args()
    ra, rb = records(args.a), records(args.b)
    common = sorted(set(ra) & set(rb))
    for kind in ("intervals", "posterior"):
        print(f"{kind}: 68 % coverage / 95 % coverage / relative bias over {len(common)}")
        for name, rec in ((args.a, ra), (args.b, rb)):
            rows = coverage_table([rec[i] for i in common], kind)
            print(f"  {name.name:24s} " + "  ".join(
                f"{r['parameter']} {r['cov68']:.2f}±{r['cov68_err']:.2f} / {r['cov95']:.2f} / "
                f"{r['rel_bias']:+.0%}" for r in rows))
    same_h = sum(ra[i]["H_tilde"] == rb[i]["H_tilde"] for i in common)
    ident, worst = 0, {}
    for i in common:
        ia, ib = ra[i]["intervals"], rb[i]["intervals"]
        d = {k: max(abs(ia[k][e] - ib[k][e]) for e in ENDS) for k in ia if k in ib}
        ident += all(v <= 1e-6 for v in d.values())
        for k, v in d.items():
            worst[k] = max(worst.get(k, 0.0), v)
    print(f"best H̃ equal in {same_h} of {len(common)}; intervals identical (1e-6) in {ident}; "
          "largest difference of an interval end: "
          + ", ".join(f"{k} {v:.3g}" for k, v in worst.items()))


if __name__ == "__main__":
    main()
