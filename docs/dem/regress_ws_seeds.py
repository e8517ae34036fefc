"""w_s of every distinct seed of tiny_spheres_straight under some runs roots, and how often the
pooled 2 + 2 Student test flags two groups of distinct seeds (an unchanged case).

Usage: ``python docs/dem/regress_ws_seeds.py RUNS_ROOT [RUNS_ROOT ...]`` (reads the run
directories of ``regress record`` / ``check`` and ``bench regress_power``; writes nothing).
"""

import itertools
import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from analysis.regress.baseline import case_key, resolve_case
from dem_cases.case import Case

BASE = case_key(resolve_case("tiny_spheres_straight")[0])  # the physics, not the seed
seen = {}
for root in sys.argv[1:]:
    for r in sorted(Path(root).glob("tiny_spheres_straight-x*/realizations/*/")):
        if case_key(Case.from_toml(r / "case.toml")) != BASE:
            continue  # a changed case (the power benchmark's variants)
        m = json.loads((r / "run.json").read_text())
        s = json.loads((r / "analysis" / "summary.json").read_text())
        d = m["geometry"]["d"]
        seen.setdefault(m["case"]["hash"], (m["seeds"]["seed"], m["frames"]["shear_surface"][
            "count"], s["stationary_zone"]["w [m]"] / d, s["gamma_final"]))
rows = sorted(seen.values(), key=lambda x: x[2])
for seed, frames, w, g in rows:
    print(f"seed {seed:>10}  frames {frames}  w_s {w:.3f} d  gamma_final {g:.3f}")
w, g = np.array([x[2] for x in rows]), np.array([x[3] for x in rows])
print(f"n = {w.size} seeds: mean {w.mean():.3f} d, std {w.std(ddof=1):.3f} d, Shapiro-Wilk "
      f"p = {stats.shapiro(w).pvalue:.3g}, corr(w_s, gamma_final) = {np.corrcoef(w, g)[0, 1]:.2f}")
lo, hi = w[w < w.mean()], w[w >= w.mean()]
print(f"below / above the mean: {lo.size} at {lo.mean():.3f} +- {lo.std(ddof=1):.3f} d, "
      f"{hi.size} at {hi.mean():.3f} +- {hi.std(ddof=1):.3f} d")
ps = np.array([stats.ttest_ind(w[list(b)], w[[i for i in four if i not in b]]).pvalue
               for four in itertools.combinations(range(w.size), 4)
               for b in itertools.combinations(four, 2)])
print(f"every 2 + 2 split of 4 distinct seeds ({ps.size}): p < 0.05 in {np.mean(ps < 0.05):.3f},"
      f" p < 0.01 in {np.mean(ps < 0.01):.3f}, p < 0.001 in {np.mean(ps < 0.001):.3f}")
