"""The data shipped in ``analysis/data/`` are found through the package, whatever the working
directory, and an unknown name is refused with the names that exist."""

from __future__ import annotations

from pathlib import Path

import pytest

import analysis
from analysis import exampledata


@pytest.mark.parametrize("name", exampledata.NAMES)
def test_a_shipped_data_set_is_found_through_the_package(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    found = exampledata.path(name)
    assert found.exists() and found.is_absolute()
    assert found.parent.parent == Path(analysis.__file__).parent


def test_the_shipped_data_are_what_their_users_read():
    frames = sorted(exampledata.path("surface_frames").glob("shear_surface.*.txt"))
    assert len(frames) == 9
    assert (exampledata.path("contacts_run") / "run.json").is_file()
    assert exampledata.path("wgamma_glass_beads_dem.csv").read_text().count("\n") > 100
    assert exampledata.path("wgamma_glass_beads_15d.csv").read_text().count("\n") > 70


def test_an_unknown_data_set_is_refused_with_the_known_names():
    with pytest.raises(ValueError, match="no example data 'nope'.*contacts_run"):
        exampledata.path("nope")
