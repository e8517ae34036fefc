"""Per pair of an analysis directory (a run's or an ensemble's ``profiles.csv`` and
``summary.json``): the zone strain Δγ_k of the pair's surface increment in the drive's
direction, and the net ``|Σ Δγ|`` and path ``Σ |Δγ|`` strains after each pair — the numbers of
docs/science/claims.rst, "The reversed branch".

Usage: ``python docs/science/claims_reverse_strain.py ANALYSIS_DIR [...]``, e.g. the
``analysis-reverse`` directories of ``splitbottom analyze ENSEMBLE --branch reverse`` or the
``OUT/<material>/reverse`` and ``OUT/<material>/realizations/reverse/*`` of ``splitbottom
claims -o OUT``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.strain import local_strain, zone_strain


def increments(analysis_dir) -> tuple[np.ndarray, float]:
    """Δγ_k (sign: + along the pair's drive) and w_s [m] of one analysis directory."""
    an = Path(analysis_dir)
    prof = pd.read_csv(an / "profiles.csv")
    zone = json.loads((an / "summary.json").read_text())["stationary_zone"]
    y0, w_s = zone["y0 [m]"], zone["w [m]"]
    if "y [m]" not in prof:
        raise ValueError(f"{an / 'profiles.csv'}: no column 'y [m]' (straight cells only)")
    widths = an / "widths.csv"  # its "drive" column: the pair's drive displacement, signed
    drives = pd.read_csv(widths)["drive"].to_numpy(float) if widths.exists() else None
    out = []
    for k, (_, g) in enumerate(prof[prof["layer"] == "surface"].groupby("pair")):
        x, u, dn = (g[c].to_numpy(float) for c in ("y [m]", "u [m]", "D [1]"))
        ok = np.isfinite(u)
        u = np.interp(x, x[ok], u[ok])
        if drives is not None and k < drives.size and np.isfinite(drives[k]):
            drive = drives[k]
        else:  # from the profile (undefined where the surface barely moves: no |D| > 0.2)
            big = ok & (np.abs(dn) > 0.2)
            drive = np.median(u[big] / dn[big]) if big.any() else np.nan
        out.append(float(zone_strain(x, local_strain(x, u), y0, w_s)) * np.sign(drive))
    return np.array(out), float(w_s)


def main(paths) -> None:
    for path in paths:
        dg, w_s = increments(path)
        print(f"{path}: w_s {w_s * 1e3:.2f} mm, {dg.size} pairs, {(dg < 0).sum()} against the "
              f"drive")
        for name, v in (("dgamma", dg), ("net", np.abs(np.cumsum(dg))),
                        ("path", np.cumsum(np.abs(dg)))):
            print(f"  {name:6s}", " ".join(f"{x:+.3f}" if name == "dgamma" else f"{x:.3f}"
                                           for x in v[:10]), "..." if v.size > 10 else "")


if __name__ == "__main__":
    main(sys.argv[1:])
