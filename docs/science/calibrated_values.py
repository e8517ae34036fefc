"""Write ``calibrated_values.inc``: the paper's band-model values next to our calibrations.

Usage (from the repository root)::

    python docs/science/calibrated_values.py \
        [--cal "silica gel beads=OUT/calibration.json" --source "silica gel beads=PRESET, N runs"] \
        [--cal "corundum=OUT2/calibration.json"] [-o docs/science/calibrated_values.inc]

Without ``--cal`` every row says "not calibrated yet" (the committed state until the
ensembles are calibrated).  The table comes from :func:`analysis.calibration.paper.paper_table`.
"""

import argparse
from pathlib import Path

from analysis.calibration.paper import paper_table_rst


def _pairs(items):
    out = {}
    for item in items or []:
        name, _, value = item.partition("=")
        out[name.strip()] = value.strip()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cal", action="append", help="MATERIAL=path/to/calibration.json")
    ap.add_argument("--source", action="append", help="MATERIAL=where the DEM curve comes from")
    ap.add_argument("-o", "--output", default=str(Path(__file__).with_suffix(".inc")))
    args = ap.parse_args(argv)
    Path(args.output).write_text(paper_table_rst(_pairs(args.cal), _pairs(args.source)))
    print(args.output)


if __name__ == "__main__":
    main()
