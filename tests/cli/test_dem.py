"""`splitbottom dem presets|render|status` (no LIGGGHTS run needed)."""

from __future__ import annotations

import json

import pytest

from analysis.cli import main
from dem_cases.case import Case, list_presets
from dem_cases.rundir import RunDir


def test_presets_lists_every_preset_with_its_size(capsys):
    assert main(["dem", "presets"]) == 0
    out = capsys.readouterr().out
    for p in list_presets():
        line = next(ln for ln in out.splitlines() if ln.startswith(p.name + " "))
        assert str(p.n_grains) in line


def test_render_writes_the_case_and_one_input_per_stage(tmp_path, capsys):
    assert main(["dem", "render", "--preset", "tiny_spheres_straight", "-o",
                 str(tmp_path)]) == 0
    case = Case.from_toml(tmp_path / "case.toml")
    assert case.hash() == Case.from_preset("tiny_spheres_straight").hash()
    settle = (tmp_path / "in.settle.liggghts").read_text()
    shear = (tmp_path / "in.shear.liggghts").read_text()
    assert "write_restart   restart/settled.restart" in settle
    assert "read_restart    restart/settled.restart" in shear
    assert not (tmp_path / "run.json").exists()  # nothing ran


def test_run_without_a_case_is_a_clear_error(capsys):
    assert main(["dem", "run"]) == 2
    assert "--preset NAME" in capsys.readouterr().err


def test_status_reports_stage_and_error(tmp_path, capsys):
    RunDir(tmp_path).save({
        "case": {"name": "c", "hash": "0123456789ab"}, "status": "failed",
        "reason": "lost-grains",
        "stages": {"settle": {"status": "completed", "wall_s": 1.0, "attempts": [{}]},
                   "shear": {"status": "failed", "wall_s": 2.0, "attempts": [{}]}},
        "frames": {"shear_surface": {"count": 3, "first_step": 0, "last_step": 200}},
        "error": {"type": "LostGrainsError", "message": "grains lost: 3 of 500"}})
    assert main(["dem", "status", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "failed (lost-grains)" in out and "LostGrainsError: grains lost" in out
    assert "shear_surface: 3 (steps 0..200)" in out


def test_ensemble_run_records_failures_and_status_lists_realizations(tmp_path, capsys,
                                                                      monkeypatch):
    """`dem run --realizations 3` writes an ensemble directory; with no LIGGGHTS binary every
    realization fails with its reason, the command says so (exit 1), and `dem status` lists
    the realizations."""
    monkeypatch.setenv("LIGGGHTS", str(tmp_path / "no-liggghts"))
    ens = tmp_path / "ens"
    code = main(["dem", "run", "--preset", "tiny_spheres_straight", "--realizations", "3",
                 "-o", str(ens), "--no-progress", "--sequential"])
    out, err = capsys.readouterr()
    assert code == 1
    assert "ensemble of 3 realizations" in out and "0/3 realizations completed" in out
    assert "3 of 3 realizations did not complete" in err
    assert (ens / "ensemble.json").is_file() and (ens / "case.toml").is_file()
    assert main(["dem", "status", str(ens)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert "0/3 realizations completed" in lines[0]
    assert [ln.split()[0] for ln in lines[1:]] == ["r000", "r001", "r002"]
    assert all("failed" in ln and "liggghts-missing" in ln for ln in lines[1:])
    # the ensemble directory resumes with its own N; another N is refused
    assert main(["dem", "run", str(ens), "--realizations", "2", "--no-progress"]) == 2
    assert "ensemble of 3 realizations" in capsys.readouterr().err


@pytest.mark.slow
def test_ensemble_run_goes_through_the_dask_engine(tmp_path, capsys, monkeypatch):
    """Without --sequential the realizations run on an embedded 2-worker LocalCluster (real
    worker processes, which inherit the environment): each realization's failure comes back
    from its worker with its reason, as in the sequential run."""
    monkeypatch.setenv("LIGGGHTS", str(tmp_path / "no-liggghts"))
    ens = tmp_path / "ens"
    code = main(["dem", "run", "--preset", "tiny_spheres_straight", "--realizations", "2",
                 "-o", str(ens), "--no-progress", "--workers", "2"])
    out, err = capsys.readouterr()
    assert code == 1, (out, err)
    assert "0/2 realizations completed" in out and "2 of 2 realizations did not complete" in err
    manifest = json.loads((ens / "ensemble.json").read_text())
    assert [r["reason"] for r in manifest["realizations"]] == ["liggghts-missing"] * 2


def test_render_warns_outside_the_quasi_static_regime(tmp_path, capsys):
    from dem_cases.case.physics import QUASI_STATIC_MAX_I

    d = Case.from_preset("tiny_spheres_straight").to_dict()
    slow = Case.from_dict(d)
    assert slow.inertial_number < QUASI_STATIC_MAX_I and slow.regime_warnings() == []
    d["protocol"]["speed"] *= 2 * QUASI_STATIC_MAX_I / slow.inertial_number  # I ∝ speed
    fast = tmp_path / "fast.toml"
    Case.from_dict(d).to_toml(fast)
    assert main(["dem", "render", str(fast), "-o", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert "outside the quasi-static regime" in err and "inertial number" in err


@pytest.mark.parametrize(("change", "expect"), [
    (('length = "6 d"', 'length = "1e9 d"'), r"rough-base spheres, above the limit"),
    (("speed = 0.02", "speed = 0.02\ndt = 1e-30"), r"protocol\.dt: 1e-30 s is below 0\.001 × "
                                                   r"the automatic timestep .*Rayleigh time"),
])
def test_an_absurd_case_file_is_refused_naming_the_file_before_any_work(tmp_path, capsys,
                                                                       change, expect):
    """`length = "1e9 d"` grew past 4.4 GB; dt = 1e-30 failed inside LIGGGHTS."""
    import re
    import time

    from dem_cases.presets import preset_path

    case = tmp_path / "absurd.toml"
    case.write_text(preset_path("tiny_spheres_straight").read_text().replace(*change))
    for cmd in ("render", "run"):
        t0 = time.perf_counter()
        assert main(["dem", cmd, str(case), "-o", str(tmp_path / "r"), "--no-progress"]
                    if cmd == "run" else ["dem", cmd, str(case), "-o", str(tmp_path / "r")]) == 2
        assert time.perf_counter() - t0 < 10
        err = capsys.readouterr().err
        assert f"error: {case}: " in err and re.search(expect, err), err
    assert not (tmp_path / "r").exists()
