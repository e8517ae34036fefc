"""``splitbottom sweep``: an invalid sweep stops before anything runs, with every message."""

from __future__ import annotations

import re

import pytest

from analysis.cli import main
from tests.support.band_sweep import write_band_sweep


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


@pytest.mark.slow
def test_a_sweep_prints_its_dashboard_link_at_start_and_progress_per_point(tmp_path, capsys,
                                                                          monkeypatch):
    """One line with the dashboard's address, before any point's result, also without -v;
    from a real embedded LocalCluster.  The bar on stderr counts points as each ends."""
    monkeypatch.setenv("SPLITBOTTOM_PROGRESS", "always")  # bars into the captured stderr
    path = write_band_sweep(tmp_path / "band.toml")
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "--workers", "1"]) == 0
    captured = capsys.readouterr()
    bar = captured.err.replace("\r", "\n")
    assert re.search(r"points: +0%.* 0/2 ", bar)  # tqdm may skip 1/2 (redrawn every 0.1 s)
    assert re.search(r"points: 100%.* 2/2 ", bar), bar
    lines = captured.out.splitlines()
    dash = [i for i, s in enumerate(lines) if s.startswith("dask dashboard:")]
    assert len(dash) == 1, lines
    assert re.fullmatch(r"dask dashboard: http://127\.0\.0\.1:\d+/status", lines[dash[0]])
    assert dash[0] == 1 and lines[0].startswith("sweep band: 2 points")
    assert (tmp_path / "out" / "results.parquet").is_file()
