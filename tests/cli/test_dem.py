"""`splitbottom dem presets|render|status` (no LIGGGHTS run needed)."""

from __future__ import annotations

from analysis.cli import main
from dem_cases.case import Case
from dem_cases.presets import list_presets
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
    assert main(["dem", "run"]) == 1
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
