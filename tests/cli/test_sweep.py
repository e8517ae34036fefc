"""``splitbottom sweep``: an invalid sweep stops before anything runs, with every message."""

from __future__ import annotations

from analysis.cli import main


def test_invalid_points_stop_the_sweep_before_it_starts(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[sweep]\ncase = "tiny_spheres_straight"\n[grid]\n'
                    'material.friction = [-1.0, 0.4, 9.0]\n')
    assert main(["sweep", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "2 of 3 points are invalid" in err
    assert "point 0 (material.friction=-1.0)" in err and "point 2 (material.friction=9.0)" in err
    assert not (tmp_path / "out").exists()  # nothing ran, nothing was written


def test_status_of_a_directory_that_is_no_sweep(tmp_path, capsys):
    assert main(["sweep", "status", str(tmp_path)]) == 2
    assert "no sweep.json" in capsys.readouterr().err
