"""``splitbottom bench dem``: cost of the DEM runner and of scene-aware output.

For a small spheres case (default: the ``small_glass_beads_straight`` preset, 1750 grains;
``--quick``: ``tiny_spheres_straight``) it measures, in the same process and machine:

1. the whole runner — ``splitbottom dem run CASE -o DIR --no-progress`` as a subprocess
   (Python start-up, rendering, log tailing, frame checks, run.json, packing cache) and
   ``run_case()`` called in-process — against bare ``liggghts -in`` runs of the very inputs the
   runner rendered (settle, then shear), run one after the other by ``subprocess.run``;
   overhead target <= 3 %;
2. dump bytes and shear-stage wall time with scene-aware output (``output.dumps =
   ["surface"]``: only grains near the surface, via ``dump_modify thresh``) against full dumps
   (``["bulk"]``: every grain in every frame), both from the same cached settled packing;
3. grain-steps per second of the bare shear run.

Wall times on a shared machine are noisy; two load-robust figures are printed too: the
runner's own CPU time (the Python process alone), and the ratio of LIGGGHTS's own "Loop time"
in interleaved runner/bare pairs of a short shear (``--pairs``) from one cached packing.

The variants run interleaved ``--repeat`` times (wall: the minimum, CPU: the median).
``--quick`` uses the tiny preset, shortens the shear to 1 d of slider displacement and runs
each variant once (a smoke test).
``--sections 4`` / ``--sections 5`` (or ``4,5``) run the LIGGGHTS-input study instead
(``_dem_inputs.py``, default preset ``calib_glass_beads_straight``): 4. CPU seconds per 1000
shear steps of input variants (neighbour skin, ``neigh_modify every``, atom sorting,
``communicate vel``, each dump, thermo, ``fix check/timestep/gran``, the timestep) on short
segments from one sheared state, with LIGGGHTS' own Pair/Neigh/Comm/Output/Other breakdown;
5. the timestep pushed to ``--factors`` × the automatic one until a segment goes wrong;
``--sections 6``: whole realizations of ``--margin-preset`` at those factors, each ensemble
checked by ``regress check --statistical`` against ``--baseline``.  Runs without section 1
are recorded as ``dem_inputs``.

Speed is printed, never asserted; every printed figure is also written as JSON under
``benchmarks/results/`` (see ``_results.py``).
"""

from __future__ import annotations

import argparse
import datetime
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _dem_inputs  # noqa: E402
from _results import write_result  # noqa: E402


def _case(preset: str, shear_d: float | None, dumps: list[str] | None = None):
    from dem_cases.case import Case

    d = Case.from_preset(preset).to_dict()
    if shear_d is not None:
        d["protocol"]["shear_displacement"] = shear_d * d["grains"]["diameter"]
        d["protocol"].pop("shear_strain", None)
    if dumps is not None:
        d["output"]["dumps"] = dumps
    return Case.from_dict(d)


def _bare(run_dir: Path, stages: list[str], exe: str) -> dict[str, float]:
    """Run the rendered inputs of ``run_dir`` with plain ``liggghts -in``; wall time per stage."""
    out = {}
    for name in stages:
        t0 = time.perf_counter()
        subprocess.run([exe, "-in", f"in.{name}.liggghts", "-log", f"log.{name}", "-screen",
                        f"screen.{name}"], cwd=run_dir, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
        out[name] = time.perf_counter() - t0
    return out


def _fresh_copy_of_inputs(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True)
    (dst / "dumps").mkdir()
    (dst / "restart").mkdir()
    for p in src.glob("in.*.liggghts"):
        shutil.copy(p, dst / p.name)


def _cpu() -> float:
    """CPU seconds (user + system) of this process and its waited-for children."""
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def _loop_time(log: Path) -> float:
    """LIGGGHTS's own "Loop time of T" of the last run in a log (s)."""
    import re

    return float(re.findall(r"Loop time of ([\d.eE+-]+)", log.read_text())[-1])


def _self_cpu() -> float:
    """CPU seconds of this Python process only (the runner's own work, no LIGGGHTS)."""
    a = resource.getrusage(resource.RUSAGE_SELF)
    return a.ru_utime + a.ru_stime


# the CLI's parser as ``splitbottom`` builds it (``analysis.cli.main`` after the reshape)
_STARTUP = """
from analysis.cli.main import build_parser
build_parser()
"""


def _dump_bytes(run_dir: Path) -> int:
    return sum(p.stat().st_size for p in (run_dir / "dumps").glob("*.txt"))


def _parse(argv):
    ap = argparse.ArgumentParser(prog="splitbottom bench dem", description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default=None,
                    help="a spheres preset (default small_glass_beads_straight; with --quick "
                         "tiny_spheres_straight)")
    ap.add_argument("--repeat", type=int, default=1, help="interleaved repetitions")
    ap.add_argument("--pairs", type=int, default=4,
                    help="interleaved runner/bare pairs of a 2 d shear for the loop-time ratio")
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: the tiny preset, 1 d of shear, 1 repeat")
    ap.add_argument("--keep", metavar="DIR", help="keep the run directories under DIR")
    ap.add_argument("--sections", default="1,2,3",
                    help="sections to run: 1,2,3 (runner, default) and/or 4 (input variants), "
                         "5 (timestep margin)")
    ap.add_argument("--inputs-preset", default="calib_glass_beads_straight",
                    help="sections 4-5: the preset (default calib_glass_beads_straight)")
    ap.add_argument("--state-d", type=float, default=4.0,
                    help="sections 4-5: shear (d) before the segments (default 4)")
    ap.add_argument("--segment-d", type=float, default=2.0,
                    help="sections 4-5: slider displacement (d) per segment (default 2)")
    ap.add_argument("--baseline", default=str(Path(__file__).resolve().parents[1] / "tests"
                                              / "data" / "baselines"),
                    help="section 6: the regress baseline (default tests/data/baselines)")
    ap.add_argument("--margin-preset", default="tiny_spheres_straight",
                    help="section 6: the baseline's preset (default tiny_spheres_straight)")
    ap.add_argument("--realizations", type=int, default=4,
                    help="section 6: fresh realizations per timestep factor (default 4)")
    ap.add_argument("--factors", default="1,1.5,2,2.5,3,4,5",
                    help="section 5: timestep factors x the automatic one, the first is the "
                         "reference (default 1,1.5,2,2.5,3,4,5)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        raise SystemExit("--repeat must be >= 1")
    try:
        args.sections = sorted({int(x) for x in args.sections.split(",")})
        args.factors = [float(x) for x in args.factors.split(",")]
    except ValueError as exc:
        raise SystemExit(f"--sections / --factors: expected comma-separated numbers "
                         f"({exc})") from None
    if not set(args.sections) <= {1, 2, 3, 4, 5, 6}:
        raise SystemExit(f"--sections: expected numbers among 1-6, got {args.sections}")
    return args


def _measure_overhead(case, case_toml, names, root, exe, repeat):
    """Section 1 measurements: the CLI, ``run_case()`` and bare LIGGGHTS, interleaved."""
    from dem_cases.runner import run_case

    m = {"cli": [], "run_case": [], "bare": []}
    cpu = {"cli": [], "run_case": [], "bare": [], "runner_self": []}
    bare_stage: dict[str, list[float]] = {n: [] for n in names}
    runner_stage: dict[str, list[float]] = {n: [] for n in names}
    for i in range(repeat):
        # (a) the CLI as a user runs it; no cache, so that it settles too
        d_cli = root / f"cli{i}"
        t0, c0 = time.perf_counter(), _cpu()
        subprocess.run([sys.executable, "-m", "analysis.cli", "dem", "run", str(case_toml),
                        "-o", str(d_cli), "--no-progress", "--no-cache"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        m["cli"].append(time.perf_counter() - t0)
        cpu["cli"].append(_cpu() - c0)
        # (b) run_case in this process, with a progress callback like the CLI's
        d_run = root / f"runner{i}"
        t0, c0, s0 = time.perf_counter(), _cpu(), _self_cpu()
        # a fresh cache per repeat: the runner settles and stores the packing every time
        res = run_case(case, d_run, cache_dir=root / f"cache{i}", progress=lambda *a: None)
        m["run_case"].append(time.perf_counter() - t0)
        cpu["run_case"].append(_cpu() - c0)
        cpu["runner_self"].append(_self_cpu() - s0)
        for n in names:
            runner_stage[n].append(res.state["stages"][n]["wall_s"])
        # (c) bare liggghts on the same rendered inputs
        d_bare = root / f"bare{i}"
        _fresh_copy_of_inputs(d_run, d_bare)
        t0, c0 = time.perf_counter(), _cpu()
        per = _bare(d_bare, names, exe)
        m["bare"].append(time.perf_counter() - t0)
        cpu["bare"].append(_cpu() - c0)
        for n in names:
            bare_stage[n].append(per[n])
    return m, cpu, bare_stage, runner_stage


def _overhead(case, case_toml, names, root, exe, repeat):
    """Section 1: runner overhead against bare LIGGGHTS; prints it and returns its figures."""
    m, cpu, bare_stage, runner_stage = _measure_overhead(case, case_toml, names, root, exe,
                                                         repeat)
    best = min  # least-disturbed run: the machine is shared, noise only adds time
    med = statistics.median
    bare = m["bare"]

    def row(label, key):
        wall, cpu_s = m[key], cpu[key]
        print(f"   {label:<36} wall min {best(wall):7.2f} s (median {med(wall):7.2f})  "
              f"{100 * (best(wall) / best(bare) - 1):+6.2f} %   CPU {med(cpu_s):6.2f} s  "
              f"{100 * (med(cpu_s) / med(cpu['bare']) - 1):+6.2f} %")
        return {"variant": label, "wall_min_s": best(wall), "wall_median_s": med(wall),
                "wall_overhead_percent": 100 * (best(wall) / best(bare) - 1),
                "cpu_median_s": med(cpu_s),
                "cpu_overhead_percent": 100 * (med(cpu_s) / med(cpu["bare"]) - 1)}

    print(f"\n1. runner overhead against bare liggghts ({repeat} interleaved repeats; wall: "
          "min and median, overhead from the min; CPU: user+sys of the process tree, median)")
    print(f"   {'bare liggghts -in (settle + shear)':<36} wall min {best(bare):7.2f} s (median "
          f"{med(bare):7.2f})             CPU {med(cpu['bare']):6.2f} s")
    rows = [{"variant": "bare liggghts -in (settle + shear)", "wall_min_s": best(bare),
             "wall_median_s": med(bare), "wall_overhead_percent": 0.0,
             "cpu_median_s": med(cpu["bare"]), "cpu_overhead_percent": 0.0}]
    rows.append(row("run_case() in-process", "run_case"))
    rows.append(row("splitbottom dem run (CLI process)", "cli"))
    rs = med(cpu["runner_self"])
    print(f"   the runner's own CPU (Python: render, tail, frame checks, run.json) {rs:.2f} s = "
          f"{100 * rs / med(cpu['bare']):.2f} % of the bare LIGGGHTS CPU")
    stages = []
    for n in names:
        print(f"   stage {n:<8} LIGGGHTS wall: bare min {best(bare_stage[n]):7.2f} s, under the "
              f"runner min {best(runner_stage[n]):7.2f} s")
        stages.append({"stage": n, "bare_min_s": best(bare_stage[n]),
                       "runner_min_s": best(runner_stage[n])})
    fig = {"repeat": repeat, "variants": rows, "runner_self_cpu_s": rs,
           "runner_self_cpu_percent": 100 * rs / med(cpu["bare"]), "stages": stages}
    return fig, best(bare_stage["shear"])


def _fixed_costs(case, root):
    """CLI start-up and rendering time, independent of the run length."""
    from dem_cases.render import render_all

    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", _STARTUP], check=True)
    startup = time.perf_counter() - t0
    t0 = time.perf_counter()
    render_all(case, root / "render")
    render_s = time.perf_counter() - t0
    within = (startup + render_s) / 0.03
    print(f"   fixed costs: CLI start-up (python, imports, parser) {startup:.2f} s; rendering "
          f"{render_s:.3f} s; so the CLI is within 3 % of bare LIGGGHTS for runs longer than "
          f"about {within:.0f} s")
    return {"cli_startup_s": startup, "render_s": render_s, "within_3_percent_after_s": within}


def _paired(args, root, exe):
    """Section 1b: LIGGGHTS's own loop time in paired shear runs from one cached packing."""
    from dem_cases.runner import run_case

    med = statistics.median
    pairs = 1 if args.quick else max(args.pairs, 1)
    short = _case(args.preset, 1.0 if args.quick else 2.0)
    pair_cache = root / "cache0"
    ratios, loops_r, loops_b = [], [], []
    for i in range(pairs):
        d_r, d_b = root / f"pair_runner{i}", root / f"pair_bare{i}"
        run_case(short, d_r, cache_dir=pair_cache)
        _fresh_copy_of_inputs(d_r, d_b)
        shutil.copy(d_r / "restart" / "settled.restart", d_b / "restart" / "settled.restart")
        _bare(d_b, ["shear"], exe)
        loops_r.append(_loop_time(d_r / "log.shear"))
        loops_b.append(_loop_time(d_b / "log.shear"))
        ratios.append(loops_r[-1] / loops_b[-1])
    print(f"   paired shear runs ({pairs} x {short.shear_steps} steps, same cached packing, "
          f"interleaved): LIGGGHTS loop time under the runner / bare: median ratio "
          f"{med(ratios):.3f}, min {min(loops_r):.2f} s vs {min(loops_b):.2f} s")
    return {"pairs": pairs, "shear_steps": short.shear_steps, "loop_ratio_median": med(ratios),
            "loop_runner_min_s": min(loops_r), "loop_bare_min_s": min(loops_b)}


def _scene_output(args, case, shear_d, root, repeat):
    """Section 2: surface-only vs every grain, from the same settled packing."""
    from dem_cases.runner import run_case

    best, med = min, statistics.median
    cache = root / "cache0"  # holds the packing settled in section 1 (same packing hash)
    surf, full = _case(args.preset, shear_d, ["surface"]), _case(args.preset, shear_d, ["bulk"])
    if surf.packing_hash() != case.packing_hash():
        run_case(surf, root / "warm", cache_dir=cache)  # settle once, fill the cache
    t_s, t_f, c_s, c_f, b_s, b_f = [], [], [], [], 0, 0
    for i in range(repeat):
        for c, times, cpus, tag in ((surf, t_s, c_s, "surface"), (full, t_f, c_f, "bulk")):
            d = root / f"{tag}{i}"
            c0 = _cpu()
            r = run_case(c, d, cache_dir=cache)
            cpus.append(_cpu() - c0)
            times.append(r.state["stages"]["shear"]["wall_s"])
            if tag == "surface":
                b_s = _dump_bytes(d)
            else:
                b_f = _dump_bytes(d)
    print(f"\n2. scene-aware output, shear stage ({surf.shear_steps} steps, frames every "
          f"{surf.dump_every} steps; wall min / CPU median)")
    rows = []
    for label, nbytes, t, c in (("surface-only dumps", b_s, t_s, c_s),
                                ("full (bulk) dumps", b_f, t_f, c_f)):
        print(f"   {label:<19} {nbytes / 1e6:8.3f} MB   {best(t):7.2f} s   CPU {med(c):6.2f} s")
        rows.append({"dumps": label, "mb": nbytes / 1e6, "wall_min_s": best(t),
                     "cpu_median_s": med(c)})
    saved = {"bytes_saved_percent": 100 * (1 - b_s / b_f),
             "wall_saved_percent": 100 * (1 - best(t_s) / best(t_f)),
             "cpu_saved_percent": 100 * (1 - med(c_s) / med(c_f))}
    print(f"   bytes saved {saved['bytes_saved_percent']:.1f} %, wall saved "
          f"{saved['wall_saved_percent']:+.1f} %, CPU saved {saved['cpu_saved_percent']:+.1f} %")
    return {"shear_steps": surf.shear_steps, "dump_every": surf.dump_every, "dumps": rows,
            **saved}


def _runner_sections(args, case, shear_d, names, root, exe, repeat):
    """Sections 1-3: the runner's overhead, scene-aware output, grain-steps per second."""
    case_toml = root / "case.toml"
    case.to_toml(case_toml)
    figures = {}
    figures["overhead"], bare_shear = _overhead(case, case_toml, names, root, exe, repeat)
    figures["fixed_costs"] = _fixed_costs(case, root)
    figures["paired_loop_time"] = _paired(args, root, exe)
    figures["scene_output"] = _scene_output(args, case, shear_d, root, repeat)
    # 3. grain-steps per second of bare LIGGGHTS
    gs = case.n_grains * case.shear_steps / bare_shear
    print(f"\n3. grain-steps per second (bare shear, 1 rank): {gs:.3g} "
          f"({case.n_grains} grains x {case.shear_steps} steps)")
    figures["grain_steps_per_s"] = {"bare_shear_1_rank": gs}
    return figures


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    started = datetime.datetime.now(datetime.UTC)
    from dem_cases.render import stages
    from dem_cases.runner import find_liggghts

    exe = find_liggghts()
    repeat = 1 if args.quick else args.repeat
    args.preset = args.preset or ("tiny_spheres_straight" if args.quick
                                  else "small_glass_beads_straight")
    shear_d = 1.0 if args.quick else None
    case = _case(args.preset, shear_d)
    if case.shape != "sphere":
        raise SystemExit(f"--preset {args.preset}: a spheres case is needed, got {case.shape}")
    names = [s.name for s in stages(case)]
    root = Path(args.keep or tempfile.mkdtemp(prefix="bench-dem-"))
    root.mkdir(parents=True, exist_ok=True)
    if 1 in args.sections:
        print(f"case {case.name}: {case.n_grains} grains, dt {case.timestep:.3g} s, "
              f"shear {case.shear_steps} steps, dumps {list(case.output['dumps'])}; "
              f"{repeat} repeat(s), work dir {root}")
    figures = {}
    if 1 in args.sections:
        figures["case"] = {"preset": args.preset, "name": case.name, "n_grains": case.n_grains,
                           "timestep_s": case.timestep, "shear_steps": case.shear_steps}
        figures.update(_runner_sections(args, case, shear_d, names, root, exe, repeat))
    if 4 in args.sections:
        figures["inputs"] = _dem_inputs.inputs_section(
            args.inputs_preset, args.state_d, args.segment_d, repeat, root / "inputs", exe)
    if 5 in args.sections:
        figures["timestep_margin"] = _dem_inputs.margin_section(
            args.inputs_preset, args.state_d, args.segment_d, args.factors, root / "inputs",
            exe)
    if 6 in args.sections:
        figures["timestep_margin_regress"] = _dem_inputs.regress_margin_section(
            args.margin_preset, args.baseline, [f for f in args.factors if f != 1.0],
            args.realizations, root / "regress")
    if not args.keep:
        shutil.rmtree(root, ignore_errors=True)
    # the input study alone is its own record, so that the newest runner record stays shown
    name = "dem" if 1 in args.sections else "dem_inputs"
    path = write_result(name, figures, args=args, quick=args.quick, started=started)
    print(f"results: {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
