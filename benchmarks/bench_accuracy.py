"""``splitbottom bench accuracy``: DEM run time against the error of w_s and of w(γ).

One-factor-at-a-time study around a base case (default: the ``calib_glass_beads_straight``
preset with a shorter shear, 30 d of slider displacement, γ ≈ 2.7): each axis varies one knob
and every other knob stays at the base value.

======================  =============================================  ==========================
axis                    values                                         reference (most accurate)
======================  =============================================  ==========================
``speed``               inertial number I ≈ 0.005 … 0.1 (slider speed)  the slowest
``youngs_modulus``      5e6, 2e7, 1e8 Pa (soft limit of the build: 5e6)  the stiffest
``dt_fraction``         0.5, 1, 1.5 × the automatic timestep             the smallest
``length``              4, 5, 8 d (periodic length of the cell, >= 4 d)  the longest
``realizations``        N = 1, 2, 4, 8 (subsets of the base ensemble)    all N
======================  =============================================  ==========================

Every point is an ensemble (:mod:`dem_cases.ensemble`) of ``--n`` realizations with the same
seeds as the base ensemble (common random numbers: where only the drive changes the packings
are the very same, through the packing cache, so the difference to the reference is the effect
of the knob and not seed noise).  The base values of every axis are the base ensemble itself.
A combined reference (slowest *and* stiffest *and* ...) would cost more than the whole study;
each axis is measured against its own most accurate value instead.

Errors, relative to the reference's stationary width ``w_s,ref``:

- ``err_ws``: ``|w_s − w_s,ref| / w_s,ref``;
- ``err_curve``: RMS over a common γ grid (the overlap of both strain ranges, γ ≥ 0.05) of
  ``(w(γ) − w_ref(γ)) / w_s,ref``, both curves pooled over the point's realizations;
- ``z_ws``: the w_s difference in units of its jackknife error (|z| < 2: not resolved).

Cost.  ``grain_steps``: grains × (settle + shear) timesteps of the point's realizations run
afresh (the settle of its packing counted also where the study took that packing from the
cache).  ``cpu_s``: grain_steps × the study's median LIGGGHTS CPU time per grain-step (user +
sys of the completed attempts, from run.json).  The CPU time a run measures on this shared
virtual machine varies by a factor ~2 with the hypervisor's steal (the same tiny point took
13.5 s and 27 s of CPU in one day), far more than the knobs change the cost per grain-step,
so the front is drawn on this modelled cost; ``cpu_per_grain_step_measured`` (per point) and
``cpu_recorded_s`` (what the runs' workers measured around them; an interrupted attempt is
missing from it) are in the table too.  The Pareto front is the set of points no other point
beats in both ``cpu_s`` and ``err_curve``.

The study is resumable: every realization is a content-addressed run directory under
``-o DIR/points/`` and a finished one is skipped; an interrupted study started again recomputes
nothing finished.  Runs go through the dask engine (:mod:`analysis.sweep.engine`, an embedded
``LocalCluster`` of ``--workers`` single-core workers) when it is importable, else one after
the other.  ``--quick`` runs the ``tiny_spheres_straight`` preset with 4 d of shear, two values
per axis (the other one cheaper than the base) and at most 2 realizations: a smoke run of a
few minutes.

Outputs: ``DIR/accuracy.csv`` (one row per point), ``DIR/pareto.png`` and the JSON result under
``benchmarks/results/``.
"""

from __future__ import annotations

import argparse
import copy
import datetime
import json
import resource
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import claim_directory, write_result  # noqa: E402

FULL = {
    "preset": "calib_glass_beads_straight",
    "shear_d": 30.0,
    "n_base": 8,
    "n_point": 2,
    "speed": [0.25, 0.5, 1.0, 2.5, 5.0],  # × the base speed (base I ≈ 0.019)
    "youngs_modulus": [5e6, 2e7, 1e8],
    "dt_fraction": [0.5, 1.0, 1.5],
    "length_d": [4.0, 5.0, 8.0],
}
QUICK = {  # every other value is cheaper than the base (faster, larger dt, shorter cell)
    "preset": "tiny_spheres_straight",
    "shear_d": 4.0,
    "n_base": 2,
    "n_point": 1,
    "speed": [1.0, 2.0],
    "youngs_modulus": [5e6, 1e7],
    "dt_fraction": [1.0, 1.5],
    "length_d": [4.0, 6.0],
}
#: the axis value whose run is the most accurate (the reference of the axis)
REFERENCE = {"speed": min, "youngs_modulus": max, "dt_fraction": min, "length_d": max}
GAMMA_MIN = 0.05
AXES = ("speed", "youngs_modulus", "dt_fraction", "length_d")


@dataclass
class Point:
    """One point of the study: an axis value and the case it runs."""

    axis: str
    value: float
    case: object  # dem_cases.case.Case with realizations = n
    n: int
    base: bool = False

    @property
    def label(self) -> str:
        return f"{self.axis}={self.value:g}"


def base_case_dict(spec: dict) -> dict:
    """The base case as a plain dict (preset with the study's shear)."""
    from dem_cases.case import Case

    d = Case.from_preset(spec["preset"]).to_dict()
    d["protocol"]["shear_displacement"] = spec["shear_d"] * d["grains"]["diameter"]
    d["protocol"].pop("shear_strain", None)
    d["name"] = f"accuracy_{spec['preset']}"
    return d


def _with(d: dict, axis: str, value: float, base_dt: float) -> dict:
    d = copy.deepcopy(d)
    if axis == "speed":
        key = "speed" if d["geometry"]["kind"] == "straight" else "angular_velocity"
        d["protocol"][key] = d["protocol"][key] * value
    elif axis == "youngs_modulus":
        d["material"]["youngs_modulus"] = value
    elif axis == "dt_fraction":
        d["protocol"]["dt"] = base_dt * value
    elif axis == "length_d":
        d["geometry"]["length"] = value * d["grains"]["diameter"]
    else:
        raise ValueError(f"unknown axis {axis!r}")
    return d


def base_values(d: dict) -> dict[str, float]:
    """Each axis' value at the base case ``d`` (a case dict)."""
    return {"speed": 1.0, "youngs_modulus": d["material"]["youngs_modulus"],
            "dt_fraction": 1.0, "length_d": d["geometry"]["length"] / d["grains"]["diameter"]}


def study_points(spec: dict) -> list[Point]:
    """The points of the study, the base ensemble first (its members serve every axis)."""
    from dem_cases.case import Case

    base = base_case_dict(spec)
    base_case = Case.from_dict(base | {"realizations": spec["n_base"]})
    base_dt = base_case.summary()["timestep_s"]
    at_base = base_values(base)
    points = [Point("base", 0.0, base_case, spec["n_base"], base=True)]
    for axis in AXES:
        for v in spec[axis]:
            if np.isclose(v, at_base[axis]):
                continue
            d = _with(base, axis, v, base_dt) | {"realizations": spec["n_point"]}
            points.append(Point(axis, float(v), Case.from_dict(d), spec["n_point"]))
    return points


def parse_more(items: list[str] | None, spec: dict) -> list[tuple[str, float, int]]:
    """``--more AXIS=VALUE:N`` options as ``(axis, value, N)``, checked against the study."""
    out = []
    for item in items or []:
        try:
            left, n = item.rsplit(":", 1)
            axis, value = left.split("=", 1)
            value, n = float(value), int(n)
        except ValueError:
            raise SystemExit(f"bench accuracy: --more {item!r}: expected AXIS=VALUE:N, e.g. "
                             "youngs_modulus=1e8:4") from None
        if axis not in AXES:
            raise SystemExit(f"bench accuracy: --more {item!r}: the axis must be one of "
                             f"{', '.join(AXES)}")
        if not any(np.isclose(value, v) for v in spec[axis]):
            raise SystemExit(f"bench accuracy: --more {item!r}: {value:g} is not a value of "
                             f"the study's {axis} axis ({', '.join(f'{v:g}' for v in spec[axis])})")
        if n <= spec["n_point"]:
            raise SystemExit(f"bench accuracy: --more {item!r}: N must exceed the "
                             f"{spec['n_point']} realizations every point has")
        out.append((axis, value, n))
    return out


def more_points(points: list[Point], more: list[tuple[str, float, int]]) -> list[Point]:
    """Points of ``--more``: a study point with N realizations (its first ones are the study
    point's own, as the realizations of a case do not depend on their number)."""
    from dem_cases.case import Case

    out = []
    for axis, value, n in more:
        match = [p for p in points if p.axis == axis and np.isclose(p.value, value)]
        if not match:  # the base value of the axis: the base ensemble is already the larger
            raise SystemExit(f"bench accuracy: --more {axis}={value:g}: that is the base value, "
                             f"whose ensemble has {points[0].n} realizations already")
        p = match[0]
        out.append(Point(axis, p.value, Case.from_dict(p.case.to_dict() | {"realizations": n}),
                         n))
    return out


# ------------------------------------------------------------------ running
def _cpu_file(root: Path, run_hash: str) -> Path:
    return root / "cpu" / f"{run_hash}.json"


def run_timed(case_data: dict, run_dir: str, cpu_path: str) -> dict:
    """Run one realization (on a worker) and add the LIGGGHTS CPU time it took to ``cpu_path``.

    Module-level and picklable: the engine ships it to a dask worker.
    """
    from dem_cases.ensemble import run_realization
    from splitbase.files import write_json

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = run_realization(case_data, run_dir)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    spent = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    path = Path(cpu_path)
    old = json.loads(path.read_text()) if path.is_file() else {"cpu_s": 0.0, "attempts": 0}
    if spent > 0.5:  # a finished realization skipped at once adds nothing
        write_json(path, {"cpu_s": old["cpu_s"] + spent, "attempts": old["attempts"] + 1})
    return out


def _engine(workers: int):
    try:
        from analysis.sweep.engine import Engine
    except ImportError:  # the engine is optional: run in turn
        return None
    return Engine(n_workers=workers)


def _cost_estimate(case_data: dict) -> float:
    """Grain-steps of a realization, its settle guessed at a tenth of the settle budget."""
    from dem_cases.case import Case

    summ = Case.from_dict(case_data).summary()
    return summ["n_grains"] * (summ["shear_steps"] + summ["reverse_steps"]
                               + 0.1 * summ["settle_max_steps"])


def run_study(points: list[Point], root: Path, workers: int | None = 2,
              progress=None) -> None:
    """Run every realization of every point (finished ones are skipped at once)."""
    import concurrent.futures as cf

    from dem_cases.ensemble import realization_cases

    root.mkdir(parents=True, exist_ok=True)
    (root / "cpu").mkdir(exist_ok=True)
    tasks = []
    for p in points:
        for i, c in enumerate(realization_cases(p.case)):
            run_dir = root / "points" / f"{c.name}-r{i:03d}-{c.hash()}"
            tasks.append((c.to_dict(), str(run_dir), str(_cpu_file(root, c.hash()))))
    # the base ensemble first (every axis compares with it), then the cheapest points: a
    # study stopped part way has the most axes complete (see analyse_study's skipping)
    base_dirs = {str(d) for p in points if p.base for d in _realization_dirs(p, root)}
    unique = sorted({t[1]: t for t in tasks}.values(),
                    key=lambda t: (t[1] not in base_dirs, _cost_estimate(t[0])))
    engine = _engine(workers) if workers else None
    done = 0
    if engine is None:
        for t in unique:
            run_timed(*t)
            done += 1
            if progress:
                progress(done, len(unique))
        return
    with engine as eng, eng.executor(cores=1) as ex:
        futures = [ex.submit(run_timed, *t) for t in unique]
        for f in cf.as_completed(futures):
            f.result()
            done += 1
            if progress:
                progress(done, len(unique))


# ------------------------------------------------------------------ analysis
def _realization_dirs(p: Point, root: Path) -> list[Path]:
    from dem_cases.ensemble import realization_cases

    return [root / "points" / f"{c.name}-r{i:03d}-{c.hash()}"
            for i, c in enumerate(realization_cases(p.case))]


def _finished(p: Point, root: Path) -> bool:
    """Whether every realization of ``p`` has completed (run.json status)."""
    for d in _realization_dirs(p, root):
        try:
            if json.loads((d / "run.json").read_text()).get("status") != "completed":
                return False
        except (OSError, ValueError):
            return False
    return True


def _profiles(dirs: list[Path]):
    from analysis.ensemble.pool import EnsembleProfiles, read_realization
    from analysis.pipelines.analyze import analyze_run

    return EnsembleProfiles.from_tables([read_realization(analyze_run(d)) for d in dirs])


def _curve(ens, members) -> dict:
    from analysis.ensemble.pool import estimate
    from analysis.ensemble.stats import jackknife_errors

    est = estimate(ens, members=members, layers=["surface"])
    jk = jackknife_errors(ens, members=members, layers=["surface"]) if len(members) > 1 else None
    return {"gamma": est.gamma, "w": est.w["surface"], "w_s": est.w_s,
            "w_s_err": float(jk.w_s) if jk is not None else float("nan"),
            "w_err": jk.w["surface"] if jk is not None else np.full_like(est.gamma, np.nan)}


def curve_error(cur: dict, ref: dict) -> float:
    """RMS of ``(w − w_ref) / w_s,ref`` on the overlap of the two strain ranges (γ ≥ 0.05)."""
    ok_c, ok_r = np.isfinite(cur["w"]), np.isfinite(ref["w"])
    if ok_c.sum() < 2 or ok_r.sum() < 2:
        return float("nan")
    g = ref["gamma"][ok_r]
    lo = max(GAMMA_MIN, cur["gamma"][ok_c].min(), g.min())
    hi = min(cur["gamma"][ok_c].max(), g.max())
    grid = g[(g >= lo) & (g <= hi)]
    if grid.size < 2:
        return float("nan")
    diff = (np.interp(grid, cur["gamma"][ok_c], cur["w"][ok_c])
            - np.interp(grid, g, ref["w"][ok_r]))
    return float(np.sqrt(np.mean(diff**2)) / ref["w_s"])


def _completed_attempt(stage: dict) -> dict | None:
    done = [a for a in stage.get("attempts", []) if a.get("status") == "completed"]
    return done[-1] if done else None


def _run_costs(root: Path) -> tuple[dict, dict]:
    """From the run.json of every realization of the study: ``{packing hash: settle steps}``
    and ``{run hash: {"grains", "shear_steps", "cpu_per_grain_step"}}``.

    The CPU per grain and step is that of the completed attempts that recorded their CPU time
    (user + sys of LIGGGHTS, in run.json), over the steps those attempts ran.
    """
    settle, runs = {}, {}
    for path in sorted((root / "points").glob("*/run.json")):
        meta = json.loads(path.read_text())
        summ, stages = meta.get("case_summary", {}), meta.get("stages", {})
        n = meta.get("n_grains") or summ.get("n_grains")
        cpu = steps = 0.0
        for name, st in stages.items():
            att = _completed_attempt(st) if isinstance(st, dict) else None
            if att is None:
                continue
            if name == "settle":
                settle[summ.get("packing_hash")] = att["end_step"]
            if att.get("cpu_s") and att["end_step"] > att["start_step"]:
                cpu += att["cpu_s"]
                steps += att["end_step"] - att["start_step"]
        runs[summ.get("hash")] = {
            "grains": n, "shear_steps": summ.get("shear_steps", 0) + summ.get("reverse_steps", 0),
            "packing_hash": summ.get("packing_hash"),
            "cpu_per_grain_step": cpu / (steps * n) if steps and n else float("nan")}
    return settle, runs


def _grain_steps(p: Point, members, costs) -> float:
    """Grain-steps a user pays for the point's realizations run afresh: settle (its packing's
    steps, also where the study took the packing from the cache) plus shear."""
    from dem_cases.ensemble import realization_cases

    settle, runs = costs[0], costs[1]
    total = 0.0
    for i in members:
        r = runs.get(realization_cases(p.case)[i].hash())
        if r is None or r["packing_hash"] not in settle:
            return float("nan")
        total += r["grains"] * (settle[r["packing_hash"]] + r["shear_steps"])
    return total


def _cpu_per_grain_step(p: Point, members, costs) -> float:
    from dem_cases.ensemble import realization_cases

    vals = [costs[1].get(realization_cases(p.case)[i].hash(), {}).get(
        "cpu_per_grain_step", float("nan")) for i in members]
    return float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")


def _cpu(p: Point, root: Path, members) -> float:
    from dem_cases.ensemble import realization_cases

    cases = realization_cases(p.case)
    total = 0.0
    for i in members:
        path = _cpu_file(root, cases[i].hash())
        total += json.loads(path.read_text())["cpu_s"] if path.is_file() else float("nan")
    return total


def _row(p: Point, label_value, members, cur, ref, root, costs, d) -> dict:
    run = p.case.summary()
    z = (cur["w_s"] - ref["w_s"]) / np.hypot(cur["w_s_err"], ref["w_s_err"])
    steps = _grain_steps(p, members, costs)
    return {"axis": p.axis, "value": label_value, "N": len(members),
            "inertial_number": run["inertial_number"], "timestep_s": run["timestep_s"],
            "youngs_modulus_Pa": p.case.to_dict()["material"]["youngs_modulus"],
            "length_d": p.case.to_dict()["geometry"]["length"] / d,
            "grain_steps": steps, "cpu_s": steps * costs[2],
            "cpu_recorded_s": _cpu(p, root, members),
            "cpu_per_grain_step_measured": _cpu_per_grain_step(p, members, costs),
            "w_s_d": cur["w_s"] / d, "w_s_err_d": cur["w_s_err"] / d,
            "err_ws": abs(cur["w_s"] - ref["w_s"]) / ref["w_s"],
            "err_curve": curve_error(cur, ref), "z_ws": float(z)}


def analyse_study(points: list[Point], root: Path, spec: dict):
    """One row per point: its knobs, CPU time, w_s and its errors against the axis reference."""
    import pandas as pd

    base = points[0]
    if not _finished(base, root):
        raise SystemExit(f"bench accuracy: the base ensemble in {root} is not finished; run "
                         "the study (without --analyse-only) to complete it")
    pending = [p.label for p in points[1:] if not _finished(p, root)]
    if pending:
        print(f"not finished, left out of the table: {', '.join(pending)}")
    points = [base] + [p for p in points[1:] if _finished(p, root)]
    d = base.case.to_dict()["grains"]["diameter"]
    settle, runs = _run_costs(root)
    per = np.array([r["cpu_per_grain_step"] for r in runs.values()], float)
    costs = (settle, runs, float(np.nanmedian(per)) if np.isfinite(per).any() else float("nan"))
    base_dirs = _realization_dirs(base, root)
    base_ens = _profiles(base_dirs)
    members_point = list(range(spec["n_point"]))
    base_full = _curve(base_ens, list(range(base.n)))
    base_sub = _curve(base_ens, members_point)
    rows = []
    for m in sorted({1, 2, 4, base.n} & set(range(1, base.n + 1))):
        cur = _curve(base_ens, list(range(m)))
        rows.append(_row(base, m, list(range(m)), cur, base_full, root, costs, d)
                    | {"axis": "realizations"})
    at_base = base_values(base.case.to_dict())
    curves_of, unanalysable = _point_curves(points[1:], root, members_point)
    for axis in AXES:
        pts = [p for p in points if p.axis == axis and p.label in curves_of]
        curves = {p.value: curves_of[p.label] for p in pts}
        curves[at_base[axis]] = base_sub
        ref_value = REFERENCE[axis](curves)
        by_value = {p.value: p for p in pts}
        for v, cur in sorted(curves.items()):
            p = by_value.get(v, base)
            rows.append(_row(p, v, members_point, cur, curves[ref_value], root, costs, d)
                        | {"axis": axis, "reference": bool(v == ref_value)})
    df = pd.DataFrame(rows)
    df["pareto"] = pareto_front(df["cpu_s"].to_numpy(), df["err_curve"].to_numpy())
    df.attrs["pending"] = pending
    df.attrs["unanalysable"] = unanalysable
    return df


def _point_curves(points: list[Point], root: Path, members: list[int]):
    """``{label: curve}`` of the finished points, and ``[{point, reason}]`` of those whose
    realizations cannot be analysed (a one-realization point of the tiny preset can end
    without a stationary zone to fit: "no stationary zone in the surface profile ..."),
    left out of the table with the reason printed instead of ending the study."""
    curves, failed = {}, []
    for p in points:
        try:
            curves[p.label] = _curve(_profiles(_realization_dirs(p, root)), members)
        except ValueError as exc:
            failed.append({"point": p.label, "reason": str(exc)})
            print(f"could not be analysed, left out of the table: {p.label} ({exc})")
    return curves, failed


def analyse_more(extras: list[Point], base: Point, root: Path) -> list[dict]:
    """Each ``--more`` point against the base ensemble over the same seeds (its first N
    members; the packings differ where the knob changes the settle): w_s of both with their
    jackknife errors over the N realizations, their difference in units of its error, and
    the RMS difference of the two w(γ) curves relative to the base's w_s."""
    rows = []
    d = base.case.to_dict()["grains"]["diameter"]
    base_ens = None
    for p in extras:
        if not _finished(p, root):
            print(f"--more {p.label}:{p.n}: not finished, left out")
            continue
        if base_ens is None:
            base_ens = _profiles(_realization_dirs(base, root))
        members = list(range(min(p.n, base.n)))
        cur = _curve(_profiles(_realization_dirs(p, root)), list(range(p.n)))
        ref = _curve(base_ens, members)
        diff = cur["w_s"] - ref["w_s"]
        rows.append({"axis": p.axis, "value": p.value, "N": p.n, "w_s_d": cur["w_s"] / d,
                     "w_s_err_d": cur["w_s_err"] / d, "base_N": len(members),
                     "base_w_s_d": ref["w_s"] / d, "base_w_s_err_d": ref["w_s_err"] / d,
                     "diff_ws": diff / ref["w_s"],
                     "z_ws": float(diff / np.hypot(cur["w_s_err"], ref["w_s_err"])),
                     "err_curve_vs_base": curve_error(cur, ref)})
    return rows


def pareto_front(cost: np.ndarray, err: np.ndarray) -> np.ndarray:
    """True for the points that no other point beats in both cost and error (NaN: never)."""
    ok = np.isfinite(cost) & np.isfinite(err) & (err > 0)
    front = np.zeros(cost.size, bool)
    for i in np.flatnonzero(ok):
        better = ok & (cost <= cost[i]) & (err <= err[i]) & ((cost < cost[i]) | (err < err[i]))
        front[i] = not better.any()
    return front


def plot_pareto(df, path: Path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.add_subplot()
    for axis, g in df.groupby("axis"):
        ok = g["err_curve"] > 0
        ax.loglog(g["cpu_s"][ok], g["err_curve"][ok], "o-", label=axis)
        for _, r in g[ok].iterrows():
            ax.annotate(f"{r['value']:g}", (r["cpu_s"], r["err_curve"]), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    front = df[df["pareto"]].sort_values("cpu_s")
    ax.loglog(front["cpu_s"], front["err_curve"], "k--", lw=1, label="Pareto front")
    # the seed noise of a point: N realizations of the base against all of the base's
    n_point = df.loc[df["axis"] != "realizations", "N"].max()
    noise = df.loc[(df["axis"] == "realizations") & (df["N"] == n_point), "err_curve"]
    if len(noise) and np.isfinite(noise.iloc[0]) and noise.iloc[0] > 0:
        ax.axhline(noise.iloc[0], color="0.5", ls=":", lw=1,
                   label=f"seed noise of N = {n_point:g} (base, against all its realizations)")
    ax.set_xlabel("CPU time of the point [s] (grain-steps × median CPU per grain-step)")
    ax.set_ylabel("RMS error of w(γ) / w_s of the reference")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path


def _claim_study(root: Path, spec: dict) -> None:
    """A study directory holds one study: ``study.json`` records its spec, and another spec
    (``--quick`` into a full study's directory, say) is refused instead of mixing the two."""
    claim_directory(root, spec, "bench accuracy", "study.json")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="splitbottom bench accuracy", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", dest="out", type=Path, default=Path("runs/accuracy"),
                    help="study directory (resumable; default runs/accuracy[-quick])")
    ap.add_argument("--quick", action="store_true", help="tiny preset, minutes")
    ap.add_argument("--workers", type=int, default=2, help="engine workers (one core each)")
    ap.add_argument("--sequential", action="store_true", help="no dask: one run after another")
    ap.add_argument("--analyse-only", action="store_true",
                    help="only tabulate the finished realizations")
    ap.add_argument("--more", action="append", metavar="AXIS=VALUE:N",
                    help="also run N realizations of one point (e.g. youngs_modulus=1e8:4) and "
                    "compare it with the base ensemble over the same seeds; repeatable")
    args = ap.parse_args(argv)
    spec = QUICK if args.quick else FULL
    root = args.out if args.out != Path("runs/accuracy") or not args.quick else Path(
        "runs/accuracy-quick")
    started = datetime.datetime.now(datetime.UTC)
    _claim_study(root, spec)
    points = study_points(spec)
    extras = more_points(points, parse_more(args.more, spec))
    n_runs = len({str(d) for p in points + extras for d in _realization_dirs(p, root)})
    print(f"accuracy study: {len(points)} points, {n_runs} realizations, in {root}")
    if not args.analyse_only:
        run_study(points + extras, root, None if args.sequential else args.workers,
                  progress=lambda i, n: print(f"  realizations done: {i}/{n}", flush=True))
    df = analyse_study(points, root, spec)
    root.mkdir(parents=True, exist_ok=True)
    df.to_csv(root / "accuracy.csv", index=False)
    plot_pareto(df, root / "pareto.png")
    with np.printoptions(precision=3):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    per = df["cpu_per_grain_step_measured"].dropna()
    if len(per):
        print(f"LIGGGHTS CPU per grain-step measured: median {np.median(per):.3g} s, range "
              f"{per.min():.3g}–{per.max():.3g} s over {len(per)} rows")
    print(f"wrote {root / 'accuracy.csv'} and {root / 'pareto.png'}")
    more = analyse_more(extras, points[0], root)
    if more:
        import pandas as pd

        print("\n--more: points with more realizations against the base ensemble over the "
              "same seeds")
        print(pd.DataFrame(more).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    rows = json.loads(df.to_json(orient="records"))
    path = write_result("accuracy", {"points": rows, "pending": df.attrs.get("pending", []),
                                     "unanalysable": df.attrs.get("unanalysable", []),
                                     "more": more},
                        args=args, quick=args.quick,
                        started=started)
    print(f"result: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
