"""Record bench-calibration profiles and replay the interval rules on them (the docs'
"Coverage" paragraph on how the rules were chosen).

    python docs/science/profile_replay.py record DIR FIRST LAST N_SEED_BOOT [R]
    python docs/science/profile_replay.py replay DIR/profiles_N.jsonl

``record`` calibrates the injections FIRST..LAST-1 of ``splitbottom bench calibration`` (the
same targets, demo ensemble, grid and range; DIR/cache is its model cache, so a copy of a
bench directory's cache makes it cheap) and appends per target the profile table, every
further seed's (χ²_shape, height term) per lattice, and what the intervals were made from.
``replay`` prints the 68 % / 95 % coverage of H̃ by the admissible lattices alone ("point")
and by their span ("span", what a result reports), and of σ_r/m_r by the union rule with and
without the seed spread's widening.  A diagnostic: it wraps library functions to see their
inputs.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
_P = {"68": 0.6826894921370859, "95": 0.95}
RATIO_BOUNDS = (0.05, 1.0)


def record(root: Path, first: int, last: int, n_seed_boot: int, R: int = 128) -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_calibration as B

    import analysis.calibration.fit as F
    import analysis.calibration.scan as S
    from analysis.calibration import ModelCache, calibrate
    from analysis.calibration.synthetic import Injection, synthetic_target

    class Args:  # the bench's defaults
        H_min, H_max, n_grid, gamma_min, survey = 2, 14, 9, 0.05, True

    args = Args()
    args.R, args.n_seed_boot = R, n_seed_boot
    cfg = B.config(args)
    noise, height_d, n_real = B.noise_of(B.DEMO)
    cap: dict = {}
    seed_profile, profile_intervals, at_least = S.seed_profile, F.profile_intervals, F.at_least

    def spy_seeds(best, seeds, c):
        cap.update(seeds=seeds, seed_H=[int(b["H_tilde"]) for b in best], seed_c=c)
        return seed_profile(best, seeds, c)

    def spy_intervals(points, table, scale, *a, **k):
        cols = ["H_tilde", "ratio", "gamma0", "strain_scale", "chi2", "height_term"]
        cap.update(points=points[cols].to_dict("list"), scale=scale)
        return profile_intervals(points, table, scale, *a, **k)

    def spy_at_least(entry, sigma, bounds):
        cap.setdefault("at_least", []).append(float(sigma))
        return at_least(entry, sigma, bounds)

    S.seed_profile, F.profile_intervals, F.at_least = spy_seeds, spy_intervals, spy_at_least
    out = root / f"profiles_{n_seed_boot}.jsonl"
    done = {json.loads(line)["index"] for line in out.open()} if out.exists() else set()
    for i in range(first, last):
        if i in done:
            continue
        cap.clear()
        h, r, s = B.injections(i + 1)[i]
        inj = Injection(h, r, s, height_d)
        tg = synthetic_target(inj, noise, n_real, i, cfg, R_truth=2048,
                              cache=ModelCache(root / "cache"))
        t0 = time.time()
        res = calibrate(tg, inj.height_d, config=cfg, cache_dir=root / "cache")
        tab = res.profile
        rec = {"index": i, "inj": inj.to_dict(), "intervals": res.intervals,
               "ratio_seed_std": res.ratio_seed_std,
               "table": tab[[k for k in tab.columns if tab[k].dtype.kind in "fiub"]]
               .to_dict("list"), **cap, "dt": time.time() - t0}
        with out.open("a") as f:
            f.write(json.dumps(rec, default=float) + "\n")
        print(i, h, r, s, f"{rec['dt']:.0f} s", flush=True)


def _sets(r):
    """The lattices, their seed-mean χ²_tot, admissible masks and thresholds per level."""
    from analysis.calibration.profile import noisy_chi2_quantile

    c, hs = r["seed_c"], np.array(r["seed_H"])
    vals = [np.array([a / c + b for a, b in sv]) for sv in r["seeds"]]
    n = vals[0].size
    q = np.array([v.mean() for v in vals])
    sig = math.sqrt(sum(((v - v.mean()) ** 2).sum() for v in vals)
                    / sum(v.size - 1 for v in vals))
    kb = int(np.argmin(q))
    allowance = math.sqrt(2.0 / n) * sig  # as profile.seed_profile
    d = {lev: np.full(hs.size, noisy_chi2_quantile(p, allowance)) for lev, p in _P.items()}
    adm = {lev: q - q[kb] <= d[lev] for lev in _P}
    return hs, q, adm, d, kb


def _ratio_entry(r, hs, q, adm, d, kb, widen):
    from analysis.calibration import profile as P

    pts, t = pd.DataFrame(r["points"]), pd.DataFrame(r["table"]).set_index("H_tilde")
    off = q - t.loc[hs, "chi2_tot_seed0"].to_numpy()
    out = {}
    for lev in _P:
        los, his = [], []
        for k, h in enumerate(hs):
            if adm[lev][k]:
                rows = pts[(pts.H_tilde == h) & (pts.chi2 < 1e11)]
                rows = rows[np.isclose(rows.gamma0, t.loc[h, "gamma0"])]
                rows = rows.drop_duplicates("ratio").sort_values("ratio")
                lo, hi = P._lattice_interval(rows, r["scale"], q[kb] + d[lev][k] - off[k],
                                             "ratio", True)
                los += [lo, t.loc[h, "ratio"]]
                his += [hi, t.loc[h, "ratio"]]
        out[lev] = (float(np.nanmin(los)), float(np.nanmax(his)))
    e = P.interval_entry(float(t.loc[hs[kb], "ratio"]), out["68"], out["95"], RATIO_BOUNDS)
    e = P.at_least(e, r["at_least"][0], RATIO_BOUNDS)
    # the former rule: the seed refits' spread of the best ratio in quadrature (profiles
    # recorded since the refits are skipped for a profiled H̃ have NaN there: a no-op)
    if widen:
        b, sd = e["best"], float(r.get("ratio_seed_std", math.nan))
        if math.isfinite(sd):
            for lev, z in (("68", 1.0), ("95", 1.96)):
                e[f"lo{lev}"] = b - math.hypot(b - e[f"lo{lev}"], z * sd)
                e[f"hi{lev}"] = b + math.hypot(e[f"hi{lev}"] - b, z * sd)
    return e


def replay(path: Path) -> None:
    rows = []
    for line in path.open():
        r = json.loads(line)
        hs, q, adm, d, kb = _sets(r)
        H, ratio = r["inj"]["H_tilde"], r["inj"]["ratio"]
        o = {}
        for lev in _P:
            o[f"H point {lev}"] = bool(adm[lev][list(hs).index(H)])
            o[f"H span {lev}"] = bool(hs[adm[lev]].min() <= H <= hs[adm[lev]].max())
            for widen in (False, True):
                e = _ratio_entry(r, hs, q, adm, d, kb, widen)
                o[f"ratio{' widened' if widen else ''} {lev}"] = bool(
                    e[f"lo{lev}"] <= ratio <= e[f"hi{lev}"])
        rows.append(o)
    table = pd.DataFrame(rows)
    print(f"{len(table)} targets")
    print(table.mean().round(3).to_string())


if __name__ == "__main__":
    if sys.argv[1] == "record":
        record(Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]),
               *(int(x) for x in sys.argv[6:7]))
    else:
        replay(Path(sys.argv[2]))
