"""Derived results of a run recomputed when stale; run directories protected (issue 11).

One tiny real LIGGGHTS run (``tiny_spheres_straight``): interrupted by a wall-clock limit,
analysed, resumed to completion, analysed again; then the directory is attacked by
``render`` of another case and by a deleted run.json, and started afresh.
"""

from __future__ import annotations

import json

import pytest

from analysis.cli.commands.calibrate import partial_note
from analysis.outputs import analysis_is_current, default_options
from analysis.pipelines.analyze import analyze_run, load_target
from analysis.pipelines.status import needs_analysis, partial_run_note
from dem_cases.case import Case
from dem_cases.errors import RunDirError, WallLimitExceeded
from dem_cases.rundir import RunDir
from dem_cases.runner import render_case, run_case

#: Shear frames of a completed tiny_spheres_straight run.
FRAMES = 9


def _interrupted_run(case, run, cache, binary) -> int:
    """Run until the wall limit stops the shear with >= 6 of its 9 frames; the number of
    frames.  A calibration needs 4 w(γ) points, i.e. 5 frames (4 pairs), and one more allows
    a pair whose fit fails (with >= 4 frames a loaded machine stopped at 4 frames, 3 points,
    and the test failed there).  The machine's speed varies, so the limit is searched: it
    grows while a run stops too early and is bisected between a limit that stopped too early
    and one that let the run complete (fixed steps of 2 s once jumped over the window)."""
    limit, early, complete = 7.0, None, None
    for _ in range(12):
        try:
            run_case(case, run, wall_limit=limit, resume=False, cache_dir=cache, binary=binary)
        except WallLimitExceeded:
            n = len(RunDir(run).frames().get("shear_surface", []))
            if 6 <= n < FRAMES:
                return n
            if n < 6:
                early = limit
            else:  # stopped after the last frame (a loaded machine): as good as complete
                complete = limit
        else:
            complete = limit
        if complete is None:
            limit = 1.5 * limit
        elif early is None:
            limit = complete / 1.5
        else:
            limit = 0.5 * (early + complete)
    pytest.fail(f"no wall limit interrupted the shear stage with >= 6 frames (last tried: "
                f"{early} s stopped too early, {complete} s completed)")


@pytest.mark.dem
@pytest.mark.slow
def test_analysis_follows_the_run_and_the_run_directory_is_protected(liggghts_bin, tmp_path,
                                                                     capsys):
    case = Case.from_preset("tiny_spheres_straight")
    run, cache = tmp_path / "run", tmp_path / ".cache"
    n_partial = _interrupted_run(case, run, cache, liggghts_bin)
    note = partial_run_note(run)
    assert "PARTIAL run" in note and "interrupted" in note and "dem run" in note
    partial_note(str(run))  # what compare/calibrate print first, before the analysis
    load_target(run)
    assert "warning:" in capsys.readouterr().out and "PARTIAL run" in note
    an = run / "analysis"
    first = json.loads((an / "summary.json").read_text())["n_frames"]
    manifest = json.loads((an / "manifest.json").read_text())
    assert manifest["run_state"]["status"] == "interrupted"
    assert first == n_partial and not needs_analysis(run)
    assert analyze_run(run) == an and (an / "widths.csv").stat().st_mtime > 0  # reused

    run_case(case, run, cache_dir=cache, binary=liggghts_bin)  # resume to completion
    n_all = len(RunDir(run).frames()["shear_surface"])
    assert n_all > n_partial
    assert needs_analysis(run) and not analysis_is_current(run, default_options(run))
    curve, meta = load_target(run)  # what compare/calibrate do: analyse again, all frames
    assert json.loads((an / "summary.json").read_text())["n_frames"] == n_all
    assert json.loads((an / "manifest.json").read_text())["run_state"]["status"] == "completed"
    assert not needs_analysis(run) and partial_run_note(run) is None

    # another case never touches the run directory
    before = {p: p.read_bytes() for p in (run / "case.toml", run / "in.shear.liggghts")}
    other = Case.from_preset("tiny_rods_straight")
    with pytest.raises(RunDirError, match="belongs to another case"):
        render_case(other, run)
    with pytest.raises(RunDirError, match="belongs to another case"):
        run_case(other, run, cache_dir=cache, binary=liggghts_bin)
    (run / "run.json").unlink()
    with pytest.raises(RunDirError, match="belongs to another case"):
        render_case(other, run)
    with pytest.raises(RunDirError, match=r"no run\.json.*--fresh"):
        run_case(case, run, cache_dir=cache, binary=liggghts_bin)
    assert {p: p.read_bytes() for p in before} == before
    assert len(RunDir(run).frames()["shear_surface"]) == n_all

    run_case(case, run, resume=False, cache_dir=cache, binary=liggghts_bin)  # --fresh
    assert not an.exists() and needs_analysis(run)  # the old analysis went with the old run
