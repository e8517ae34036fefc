"""w_s of every distinct seed of tiny_spheres_straight under some runs roots: is its scatter
normal, and how often does the pooled 2 + 2 Student test flag two groups of distinct seeds of
the unchanged case?

Usage: ``python docs/dem/regress_ws_seeds.py [--variants] RUNS_ROOT [RUNS_ROOT ...]`` (reads
the run directories of ``regress record`` / ``check`` and ``bench regress_power``; writes
nothing).  Prints every seed's w_s, the Shapiro-Wilk p-value, the fraction of all 2 + 2 splits
of 4 distinct seeds with p < 0.05, 0.01, 0.001, and what that fraction is for as many seeds
drawn from one normal distribution (400 simulated pools: median and 95th percentile; the
splits share seeds, so the fraction of one pool scatters widely).  ``--variants`` analyses
every run again into a scratch directory with other stationary-zone choices (bin width 0.5 d,
the last 1/2 or all of the frame pairs; ~4 s a run and choice) and prints the same figures.
"""

import itertools
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy import stats

from analysis.regress.baseline import case_key, resolve_case
from dem_cases.case import Case

BASE = case_key(resolve_case("tiny_spheres_straight")[0])  # the physics, not the seed
VARIANTS = {"bin 0.5 d": {"bin_width": 0.5}, "last 1/2 of the pairs": {"stationary_fraction": 0.5},
            "all pairs": {"stationary_fraction": 1.0}}
LEVELS = (0.05, 0.01, 0.001)


def splits(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (a, b) of every 2 + 2 split of 4 of n items (each split once)."""
    a, b = [], []
    for i, j, k, m in itertools.combinations(range(n), 4):
        for x, y in (((i, j), (k, m)), ((i, k), (j, m)), ((i, m), (j, k))):
            a.append(x)
            b.append(y)
    return np.array(a), np.array(b)


def split_p(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pooled two-sample t-test p of every split (vectorised; df = 2)."""
    wa, wb = w[a], w[b]
    sp = np.sqrt((wa.var(axis=1, ddof=1) + wb.var(axis=1, ddof=1)) / 2)
    t = (wa.mean(axis=1) - wb.mean(axis=1)) / (sp * np.sqrt(0.5 + 0.5))
    return 2 * stats.t.sf(np.abs(t), 2)


def report(label: str, w: np.ndarray, g: np.ndarray) -> None:
    a, b = splits(w.size)
    ps = split_p(w, a, b)
    rng = np.random.default_rng(0)
    sim = np.array([[np.mean(split_p(rng.normal(size=w.size), a, b) < lv) for lv in LEVELS]
                    for _ in range(400)])
    print(f"{label}: n = {w.size} seeds, mean {w.mean():.3f} d, std {w.std(ddof=1):.3f} d, "
          f"Shapiro-Wilk p = {stats.shapiro(w).pvalue:.3g}, "
          f"corr(w_s, gamma_final) = {np.corrcoef(w, g)[0, 1]:.2f}")
    print(f"  sorted: {' '.join(f'{v:.2f}' for v in np.sort(w))}")
    for i, lv in enumerate(LEVELS):
        print(f"  2 + 2 splits ({ps.size}) with p < {lv:g}: {np.mean(ps < lv):.4f}; normal "
              f"pools of {w.size}: median {np.median(sim[:, i]):.4f}, 95th percentile "
              f"{np.percentile(sim[:, i], 95):.4f}")


def main(argv: list[str]) -> None:
    variants = "--variants" in argv
    roots = [a for a in argv if a != "--variants"]
    seen = {}
    for root in roots:
        for r in sorted(Path(root).glob("tiny_spheres_straight-x*/realizations/*/")):
            if case_key(Case.from_toml(r / "case.toml")) != BASE:
                continue  # a changed case (the power benchmark's variants)
            m = json.loads((r / "run.json").read_text())
            s = json.loads((r / "analysis" / "summary.json").read_text())
            d = m["geometry"]["d"]
            seen.setdefault(m["case"]["hash"], (m["seeds"]["seed"], s["stationary_zone"][
                "w [m]"] / d, s["gamma_final"], r))
    rows = sorted(seen.values(), key=lambda x: x[1])
    for seed, w, g, _ in rows:
        print(f"seed {seed:>10}  w_s {w:.3f} d  gamma_final {g:.3f}")
    w, g = np.array([x[1] for x in rows]), np.array([x[2] for x in rows])
    report("as analysed (bin 1 d, last 1/3 of the pairs)", w, g)
    if not variants:
        return
    from analysis.pipelines.analyze import analyze_dumps

    for label, cell in VARIANTS.items():
        wv, gv = [], []
        for *_, r in rows:
            with tempfile.TemporaryDirectory() as tmp:
                s = analyze_dumps(r, Path(tmp) / "a", cell=cell).series
                wv.append(s.stationary_zone[1] / s.params.d)
                gv.append(float(s.gamma[-1]))
        report(label, np.array(wv), np.array(gv))


if __name__ == "__main__":
    main(sys.argv[1:])
