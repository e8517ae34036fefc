"""``bench dem --inputs`` / ``--margin``: what the LIGGGHTS inputs cost, and how far the
timestep can be pushed, on short shear segments from one sheared state.

A *state* is made once: the preset is settled (through the runner's packing cache) and sheared
``--state-d`` grain diameters by :func:`dem_cases.runner.run_case`; its
``restart/shear.end.restart`` is a packing in steady shear.  Every *segment* then renders the
preset's shear input for ``--segment-d`` diameters of slider displacement (the case's own
template, with case-level changes such as ``output.dumps`` or ``protocol.dt``), applies the
variant's line edits (``neighbor``, ``neigh_modify``, ``atom_modify sort``, ...), copies the state
in as ``restart/settled.restart`` and runs bare ``liggghts -in`` on it.  The evidence per
segment is LIGGGHTS' own timing block of the run (``Loop time``, ``Pair``, ``Neigh``,
``Comm``, ``Outpt``, ``Other`` = Modify and the rest), the neighbour-list builds, and the child
process's CPU seconds; per variant the figure is CPU seconds per 1000 shear steps and per grain
diameter of displacement (the timestep variants take fewer steps for the same displacement).

Physics checks of each segment (from its thermo and one frame of every grain at its end): grains
lost, the largest kinetic energy per grain and speed, the largest and the 99.9th percentile
grain–grain overlap in units of d, and the mean drive force over the segment.  Variants that
change only the neighbour lists or the atom order leave forces unchanged (up to the summation
order); the timestep variants are judged by these checks (``--margin``).
"""

from __future__ import annotations

import contextlib
import re
import resource
import shutil
import statistics
import subprocess
from pathlib import Path

import numpy as np

#: timing lines of a LIGGGHTS 3.8 run ("Outpt" is output, "Other" holds Modify (the fixes))
TIMING = ("Pair", "Neigh", "Comm", "Outpt", "Other")

#: a segment "goes wrong" when one of these holds (see :func:`failures`): the largest
#: grain-grain overlap above OVERLAP_GROWTH x the reference segment's (the reference's is the
#: contact law's own overlap under the packing's load, ~1 % of d here) or above MAX_OVERLAP_D,
#: the largest kinetic energy per grain above KE_BLOWUP x the reference's, grains lost, or the
#: mean drive force off the reference's by more than FDRIVE_TOL (thermo every 100 steps)
OVERLAP_GROWTH = 1.5
MAX_OVERLAP_D = 0.05
KE_BLOWUP = 10.0
FDRIVE_TOL = 0.25


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def parse_timing(log: Path) -> dict:
    """LIGGGHTS' timing block of the last ``run`` with steps in ``log``.

    Returns
    -------
    dict
        ``loop_s``, ``steps``, ``atoms``, seconds per :data:`TIMING` entry (lower-case keys),
        ``neigh_builds`` and ``dangerous_builds``.
    """
    # LIGGGHTS logs are not always valid UTF-8 (a smoke run once held a stray byte)
    text = log.read_text(errors="replace")
    blocks = [m for m in re.finditer(r"Loop time of ([\d.eE+-]+) on \d+ procs for (\d+) steps "
                                     r"with (\d+) atoms", text) if int(m.group(2)) > 0]
    if not blocks:
        raise RuntimeError(f"{log}: no 'Loop time' of a run with steps")
    m = blocks[-1]
    tail = text[m.end():]
    out = {"loop_s": float(m.group(1)), "steps": int(m.group(2)), "atoms": int(m.group(3))}
    for key in TIMING:
        t = re.search(rf"^{key}\s+time \(%\) = ([\d.eE+-]+)", tail, re.M)
        out[key.lower() + "_s"] = float(t.group(1)) if t else float("nan")
    for key, pat in (("neigh_builds", r"Neighbor list builds = (\d+)"),
                     ("dangerous_builds", r"Dangerous builds = (\d+)")):
        t = re.search(pat, tail)
        out[key] = int(t.group(1)) if t else -1
    return out


def parse_thermo(log: Path) -> dict:
    """The shear run's thermo rows: lost grains, largest KE per grain and speed, mean force."""
    rows, cols = [], None
    for line in log.read_text(errors="replace").splitlines():
        s = line.split()
        if s[:2] == ["Step", "Atoms"]:
            cols = s
            continue
        if cols and len(s) == len(cols):
            try:
                rows.append([float(x) for x in s])
            except ValueError:
                cols = None
        elif cols and s[:1] == ["Loop"]:
            cols = None
    a = np.array(rows)
    ix = {c: i for i, c in enumerate(cols or ["Step", "Atoms", "ngrain", "kegrain", "vmax",
                                              "disp", "fdrive"])}
    with np.errstate(invalid="ignore"):
        return {"grains_lost": int(a[0, ix["ngrain"]] - a[-1, ix["ngrain"]]),
                "ke_max_J": float(np.nanmax(a[:, ix["kegrain"]])),
                "vmax_max": float(np.nanmax(a[:, ix["vmax"]])),
                "fdrive_mean_N": float(np.nanmean(a[1:, ix["fdrive"]]))}


def overlaps(frame: Path, length: float, d: float) -> dict:
    """Largest and 99.9th-percentile grain-grain overlap (in d) of one ``id x y z radius`` frame
    (periodic along x with period ``length``)."""
    from scipy.spatial import cKDTree

    lines = frame.read_text(errors="replace").splitlines()
    start = next(i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS")) + 1
    a = np.loadtxt(lines[start:], ndmin=2)
    xyz, r = a[:, 1:4], a[:, 4]
    xyz -= xyz.min(axis=0)
    xyz[:, 0] = np.mod(xyz[:, 0], length)
    tree = cKDTree(xyz, boxsize=[length, 1e9, 1e9])
    pairs = tree.query_pairs(2.0 * r.max(), output_type="ndarray")
    dx = xyz[pairs[:, 0]] - xyz[pairs[:, 1]]
    dx[:, 0] -= length * np.round(dx[:, 0] / length)
    ov = r[pairs[:, 0]] + r[pairs[:, 1]] - np.linalg.norm(dx, axis=1)
    ov = ov[ov > 0] / d
    if ov.size == 0:
        return {"overlap_max_d": 0.0, "overlap_p999_d": 0.0, "contacts": 0}
    return {"overlap_max_d": float(ov.max()), "overlap_p999_d": float(np.quantile(ov, 0.999)),
            "contacts": int(ov.size)}


@contextlib.contextmanager
def timestep_limit_lifted():
    """Lift the case's timestep refusal (``DT_MAX_*``) for the margin study only: the study
    measures where the refusal belongs, so it must run past it."""
    from dem_cases.case import physics

    old = physics.DT_MAX_RAYLEIGH, physics.DT_MAX_HERTZ
    physics.DT_MAX_RAYLEIGH, physics.DT_MAX_HERTZ = 1e3, 1e3
    try:
        yield
    finally:
        physics.DT_MAX_RAYLEIGH, physics.DT_MAX_HERTZ = old


def _edit(text: str, edits) -> str:
    """Apply ``(pattern, replacement)`` line edits (regex, multiline); each must match."""
    for pat, rep in edits:
        new, n = re.subn(pat, rep, text, flags=re.M)
        if n == 0:
            raise RuntimeError(f"bench dem: variant edit {pat!r} matches no line of the input")
        text = new
    return text


def make_state(preset: str, state_d: float, root: Path):
    """Settle ``preset`` (cached) and shear it ``state_d`` d; the run directory and case."""
    from dem_cases.case import Case
    from dem_cases.runner import run_case

    d = Case.from_preset(preset).to_dict()
    d["protocol"]["shear_displacement"] = state_d * d["grains"]["diameter"]
    d["protocol"].pop("shear_strain", None)
    d["output"]["dumps"] = ["surface"]
    case = Case.from_dict(d)
    run_dir = root / "state"
    run_case(case, run_dir, cache_dir=root / "cache", progress=lambda *a: None)
    return run_dir / "restart" / "shear.end.restart", case


def segment_case(preset: str, segment_d: float, changes: dict | None = None):
    """The preset shortened to ``segment_d`` d of shear, with ``changes`` (section -> fields)."""
    from dem_cases.case import Case

    d = Case.from_preset(preset).to_dict()
    d["protocol"]["shear_displacement"] = segment_d * d["grains"]["diameter"]
    d["protocol"].pop("shear_strain", None)
    for section, fields in (changes or {}).items():
        d[section].update(fields)
    return Case.from_dict(d)


def run_segment(case, state: Path, run_dir: Path, exe: str, edits=()) -> dict:
    """Render, edit and run one shear segment from ``state``; timing, thermo and overlaps."""
    from dem_cases.render import render_stage

    if run_dir.exists():
        shutil.rmtree(run_dir)
    path = render_stage(case, "shear", run_dir, read_restart=Path("restart/settled.restart"),
                        start_step=0)
    text = _edit(path.read_text(errors="replace"), edits)
    # one frame of every grain at the end (after the timed run) for the overlaps
    text += ("\ndump            final flow custom 1 final.txt id x y z radius\n"
             "run             0\nundump          final\n")
    path.write_text(text)
    shutil.copy(state, run_dir / "restart" / "settled.restart")
    c0 = _child_cpu()
    proc = subprocess.run([exe, "-in", path.name, "-log", "log.shear", "-screen", "screen.shear"],
                          cwd=run_dir, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                          stdin=subprocess.DEVNULL)
    cpu = _child_cpu() - c0
    out = {"returncode": proc.returncode, "cpu_s": cpu, "dt_s": case.timestep}
    if proc.returncode != 0 or not (run_dir / "final.txt").is_file():
        log = (run_dir / "log.shear").read_text(errors="replace")
        err = [s for s in log.splitlines() if "ERROR" in s]
        out["error"] = err[-1] if err else f"liggghts exited {proc.returncode}"
        return out
    out.update(parse_timing(run_dir / "log.shear"))
    out.update(parse_thermo(run_dir / "log.shear"))
    out.update(overlaps(run_dir / "final.txt", case.geometry["length"], case.d))
    out["segment_d"] = out["steps"] * case.drive_speed * case.timestep / case.d
    return out


def _skin(case, frac):
    return (r"^neighbor\s+\S+\s+bin$", f"neighbor        {frac * case.d:.6g} bin")


#: the inputs before issue 26: a skin of 0.5 d and dt = min(0.10 t_R, 0.04 t_H)
PREVIOUS_SKIN_D, PREVIOUS_DT_FRACTIONS = 0.5, (0.10, 0.04)


def previous_timestep(case) -> float:
    """The automatic timestep of the former fractions (rounded as the case rounds it)."""
    fr, fh = PREVIOUS_DT_FRACTIONS
    return float(f"{min(fr * case.rayleigh_time, fh * case.hertz_time):.3g}")


def input_variants(case) -> list[tuple[str, dict, list]]:
    """The variants of section 4: (label, case changes, line edits), the first is the reference
    (the inputs as the templates render them)."""
    from dem_cases.render import NEIGHBOR_SKIN_D

    every = r"^neigh_modify\s+delay 0$"
    sort_at = (r"^(read_restart\s+\S+)$", r"\1\natom_modify     sort {} {}")
    half_cut = 0.5 * (case.d * 1.05 + NEIGHBOR_SKIN_D * case.d)
    prev_dt = {"protocol": {"dt": previous_timestep(case)}}
    variants = [(f"as rendered (skin {NEIGHBOR_SKIN_D:g} d, dt {case.timestep:.3g})", {}, []),
                (f"previous: skin {PREVIOUS_SKIN_D:g} d + dt {previous_timestep(case):.3g}",
                 prev_dt, [_skin(case, PREVIOUS_SKIN_D)])]
    if previous_timestep(case) != case.timestep:
        variants.append((f"previous dt {previous_timestep(case):.3g} only", prev_dt, []))
    for f in (PREVIOUS_SKIN_D, 0.25, 1.0, 0.1, 0.05):  # each skin but the rendered one
        if f != NEIGHBOR_SKIN_D and (f != PREVIOUS_SKIN_D
                                     or previous_timestep(case) != case.timestep):
            variants.append((f"skin {f:g} d", {}, [_skin(case, f)]))
    variants += [
        ("neigh_modify every 5 check yes", {},
         [(every, "neigh_modify    every 5 delay 0 check yes")]),
        ("neigh_modify every 20 check yes", {},
         [(every, "neigh_modify    every 20 delay 0 check yes")]),
        ("atom_modify sort 0 (off)", {}, [(sort_at[0], sort_at[1].format(0, 0.0))]),
        ("atom_modify sort 100", {}, [(sort_at[0], sort_at[1].format(100, f"{half_cut:.4g}"))]),
        ("communicate vel no", {}, [(r"^communicate\s+single vel yes$",
                                     "communicate     single vel no")]),
        ("no check/timestep/gran", {}, [(r"^fix\s+dtcheck .*$", "")]),
        ("thermo every 10000", {}, [(r"^thermo\s+\d+$", "thermo          10000")]),
        ("dumps: none", {}, [(r"^dump\s+surface .*$", ""), (r"^dump_modify\s+surface .*$", "")]),
        ("dumps: surface + bulk", {"output": {"dumps": ["surface", "bulk"]}}, []),
        ("dumps: surface + contacts", {"output": {"dumps": ["surface", "contacts"]}}, []),
    ]
    for f in (1.5, 2.0):
        variants.append((f"dt {f * previous_timestep(case):.3g} ({f:g}x previous)",
                         {"protocol": {"dt": f * previous_timestep(case)}}, []))
    return variants


def _summary(label, runs):
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return {"variant": label, "error": runs[0].get("error")}
    # the least-disturbed repeat (the machine is shared: load only adds CPU time, through
    # caches and hyper-threads); its timing block is the breakdown
    best = min(ok, key=lambda r: r["cpu_s"])
    steps = best["steps"]
    row = {"variant": label, "steps": steps, "dt_s": best["dt_s"], "segment_d": best["segment_d"],
           "cpu_per_1000_steps_s": best["cpu_s"] * 1000 / steps,
           "cpu_median_per_1000_steps_s": statistics.median(r["cpu_s"] for r in ok) * 1000 / steps,
           "cpu_per_d_s": best["cpu_s"] / best["segment_d"],
           "loop_per_1000_steps_s": best["loop_s"] * 1000 / steps}
    for key in TIMING:
        row[f"{key.lower()}_per_1000_steps_s"] = best[f"{key.lower()}_s"] * 1000 / steps
    for key in ("neigh_builds", "dangerous_builds", "grains_lost", "ke_max_J", "vmax_max",
                "fdrive_mean_N", "overlap_max_d", "overlap_p999_d"):
        row[key] = best[key]
    return row


def _print_rows(rows, ref):
    print(f"   {'variant':<34}{'CPU s/1000':>10}{'x ref':>7}{'s/d':>7}  "
          + "".join(f"{k:>7}" for k in TIMING) + f"{'builds':>7}{'dang':>5}{'F_drive':>9}"
          f"{'ov_max/d':>9}")
    for r in rows:
        if "error" in r:
            print(f"   {r['variant']:<34} refused by LIGGGHTS: {r['error']}")
            continue
        r["speedup_vs_ref"] = ref["cpu_per_d_s"] / r["cpu_per_d_s"]
        print(f"   {r['variant']:<34}{r['cpu_per_1000_steps_s']:10.3f}{r['speedup_vs_ref']:7.2f}"
              f"{r['cpu_per_d_s']:7.2f}  "
              + "".join(f"{r[f'{k.lower()}_per_1000_steps_s']:7.3f}" for k in TIMING)
              + f"{r['neigh_builds']:7d}{r['dangerous_builds']:5d}{r['fdrive_mean_N']:9.4f}"
              f"{r['overlap_max_d']:9.4f}")


def inputs_section(preset, state_d, segment_d, repeat, root, exe, adopted=None):
    """Section 4: every input variant on the same segment, interleaved ``repeat`` times."""
    state, _ = make_state(preset, state_d, root)
    base = segment_case(preset, segment_d)
    variants = input_variants(base)
    if adopted:
        variants += adopted(base)
    runs = {label: [] for label, _, _ in variants}
    for i in range(repeat):
        for label, changes, edits in variants:
            case = segment_case(preset, segment_d, changes)
            runs[label].append(run_segment(case, state, root / f"seg{i}", exe, edits))
    rows = [_summary(label, runs[label]) for label, _, _ in variants]
    print(f"\n4. LIGGGHTS inputs on {preset}: {segment_d:g} d segments ({rows[0]['steps']} "
          f"steps at the rendered dt) from one state sheared {state_d:g} d; CPU of the "
          f"liggghts process, least of {repeat} interleaved; timing columns: LIGGGHTS' own "
          "wall s/1000 steps (Other = Modify, the fixes); x ref: CPU per d of displacement, "
          "reference / variant")
    _print_rows(rows, rows[0])
    if "error" not in rows[1]:
        gain = 1 / rows[1]["speedup_vs_ref"]
        rows[0]["speedup_vs_previous"] = gain
        print(f"   as rendered against the previous inputs: {gain:.2f}x less LIGGGHTS CPU per d "
              "of shear")
    return {"preset": preset, "state_d": state_d, "segment_d": segment_d, "repeat": repeat,
            "n_grains": base.n_grains, "variants": rows}


def failures(row, ref) -> list[str]:
    """Why a segment went wrong against the reference segment (empty: it did not)."""
    if "error" in row:
        return [f"LIGGGHTS stopped: {row['error']}"]
    out = []
    if row["grains_lost"] > 0:
        out.append(f"{row['grains_lost']} grains lost")
    if not np.isfinite(row["ke_max_J"]) or row["ke_max_J"] > KE_BLOWUP * ref["ke_max_J"]:
        out.append(f"KE per grain {row['ke_max_J']:.3g} J > {KE_BLOWUP:g}x the reference")
    lim = min(MAX_OVERLAP_D, OVERLAP_GROWTH * ref["overlap_max_d"])
    if row["overlap_max_d"] > lim:
        out.append(f"largest overlap {row['overlap_max_d']:.3g} d > {lim:.3g} d")
    if abs(row["fdrive_mean_N"] / ref["fdrive_mean_N"] - 1) > FDRIVE_TOL:
        out.append(f"drive force {row['fdrive_mean_N']:.4g} N off the reference "
                   f"{ref['fdrive_mean_N']:.4g} by > {100 * FDRIVE_TOL:g} %")
    return out


def margin_section(preset, state_d, segment_d, factors, root, exe):
    """Section 5: the timestep pushed to ``factors`` x the automatic one, one segment each."""
    state, _ = make_state(preset, state_d, root)
    case0 = segment_case(preset, segment_d)
    auto = case0.timestep
    rows = []
    with timestep_limit_lifted():
        for f in factors:
            case = segment_case(preset, segment_d, {"protocol": {"dt": f * auto}})
            seg = run_segment(case, state, root / "margin", exe,
                              [(r"^thermo\s+\d+$", "thermo          100")])
            row = _summary(f"dt = {f:g} x auto", [seg])
            row.update(factor=f, dt_over_t_hertz=case.timestep / case.hertz_time,
                       dt_over_t_rayleigh=case.timestep / case.rayleigh_time)
            rows.append(row)
    ref = rows[0]
    print(f"\n5. timestep margin on {preset}: {segment_d:g} d segments from one state sheared "
          f"{state_d:g} d; auto dt {auto:.4g} s; a segment fails on lost grains, KE per grain > "
          f"{KE_BLOWUP:g}x, largest overlap > min({OVERLAP_GROWTH:g}x, {MAX_OVERLAP_D:g} d) or "
          f"drive force off by > {100 * FDRIVE_TOL:g} % (against {factors[0]:g} x); auto dt = "
          f"{auto / case0.hertz_time:.3g} t_H = {auto / case0.rayleigh_time:.3g} t_R")
    _print_rows(rows, ref)
    first_bad = None
    for r in rows:
        r["failures"] = failures(r, ref)
        if r["failures"]:
            print(f"   {r['variant']}: FAILS: {'; '.join(r['failures'])}")
            first_bad = first_bad or r["factor"]
    print(f"   first failing factor: {first_bad}")
    return {"preset": preset, "auto_dt_s": auto, "factors": list(factors), "rows": rows,
            "first_failure_factor": first_bad, "criteria": {
                "max_overlap_d": MAX_OVERLAP_D, "overlap_growth": OVERLAP_GROWTH,
                "ke_blowup": KE_BLOWUP,
                "fdrive_tol": FDRIVE_TOL}}


def regress_margin_section(preset, baseline, factors, realizations, root, alpha=0.01):
    """Section 6: whole realizations of ``preset`` at ``factors`` x the automatic timestep,
    each ensemble checked statistically (``regress check --statistical``) against the baseline
    recorded at the automatic one: which observables move beyond the ensemble noise."""
    from analysis.regress import workflow
    from dem_cases.case import Case

    base = Case.from_preset(preset)
    auto = base.timestep
    rows = []
    print(f"\n6. timestep margin by regress check: {realizations} fresh realizations of {preset} "
          f"per factor against the baseline {baseline} (Holm alpha {alpha:g}); auto dt "
          f"{auto:.4g} s = {auto / base.hertz_time:.3g} t_H = {auto / base.rayleigh_time:.3g} "
          "t_R")
    with timestep_limit_lifted():
        for f in factors:
            d = base.to_dict()
            d["protocol"]["dt"] = f * auto
            toml = root / f"case_dt{f:g}.toml"
            root.mkdir(parents=True, exist_ok=True)
            Case.from_dict(d).to_toml(toml)
            row = {"factor": f, "dt_s": f * auto, "dt_over_t_hertz": f * auto / base.hertz_time,
                   "dt_over_t_rayleigh": f * auto / base.rayleigh_time}
            try:
                res = workflow.check(baseline, realizations, cases=[str(toml)], statistical=True,
                                     runs_root=root / "runs", alpha=alpha)
            except Exception as exc:  # a blown-up run: the failure is the measurement
                row.update(passed=False, error=f"{type(exc).__name__}: {exc}"[:300])
                print(f"   {f:g} x auto: the runs failed: {row['error']}")
                rows.append(row)
                continue
            js = res.to_json()
            row.update(passed=bool(res.passed), flagged=[r.observable for r in res.regressions],
                       comparisons=js["rows"], power_warnings=js["power_warnings"])
            print(f"   {f:g} x auto (dt/t_H {row['dt_over_t_hertz']:.3f}): "
                  f"{'passes' if res.passed else 'FLAGGED: ' + ', '.join(row['flagged'])}")
            for line in res.table_lines(only_moved=False):
                print(f"      {line}")
            rows.append(row)
    first_bad = next((r["factor"] for r in rows if not r["passed"]), None)
    print(f"   first failing factor: {first_bad}")
    return {"preset": preset, "baseline": str(baseline), "realizations": realizations,
            "alpha": alpha, "auto_dt_s": auto, "rows": rows, "first_failure_factor": first_bad}
