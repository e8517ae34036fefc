"""Damaged inputs give errors that name the file (issue 11)."""

from __future__ import annotations

from pathlib import Path

import pytest

import analysis
from analysis.io.frame import DumpFormatError
from analysis.io.rundir import read_run_json
from tests.support import datafiles as df


@pytest.mark.parametrize("where", [0.1, 0.5])
def test_a_corrupt_gzip_names_the_file(tmp_path, where):
    data = bytearray(Path(df.SPHERES_GZ).read_bytes())
    at = int(len(data) * where)
    for i in range(at, at + 60):
        data[i] ^= 0xFF
    bad = tmp_path / "dump.bad.gz"
    bad.write_bytes(bytes(data))
    with pytest.raises(DumpFormatError, match=r"dump\.bad\.gz: corrupt gzip data"):
        list(analysis.read(str(bad)))


@pytest.mark.parametrize("content", [b'{"status": "running", "case":', b"\xff\xfe{}"])
def test_a_corrupt_run_json_names_the_file(tmp_path, content):
    (tmp_path / "run.json").write_bytes(content)
    with pytest.raises(ValueError, match=r"run\.json: not valid JSON"):
        read_run_json(tmp_path)


def test_file_names_that_disagree_with_their_timestep_headers_are_refused(tmp_path):
    src = sorted((Path(df.SPHERES).parent / "spheres_frames").glob("dump.spheres_*.txt"))
    a, b = src[0], src[1]  # timesteps 20000, 22000 (one frame each)
    (tmp_path / a.name).write_bytes(b.read_bytes())  # named 20000, holds 22000
    (tmp_path / b.name).write_bytes(a.read_bytes())
    with pytest.raises(DumpFormatError, match=r"dump\.spheres_20000\.txt \(named 20000\) "
                                              r"holds timestep 22000"):
        analysis.read(str(tmp_path / "dump.spheres_*.txt"))
    for p in src:  # the shipped files agree
        (tmp_path / p.name).write_bytes(p.read_bytes())
    steps = list(analysis.read(str(tmp_path / "dump.spheres_*.txt")).timesteps)
    assert steps == sorted(int(p.stem.split("_")[-1]) for p in src)


def _frames_with_a_column_dropped(tmp_path: Path, column: str) -> Path:
    """The five shipped frames copied into ``tmp_path``, the third without ``column``; the
    file of the third."""
    src = sorted((Path(df.SPHERES).parent / "spheres_frames").glob("dump.spheres_*.txt"))
    for p in src:
        (tmp_path / p.name).write_bytes(p.read_bytes())
    victim = tmp_path / src[2].name
    lines = victim.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    j = lines[i].split()[2:].index(column)
    body = [" ".join(w for k, w in enumerate(ln.split()) if k != j) for ln in lines[i + 1:]]
    head = "ITEM: ATOMS " + " ".join(w for k, w in enumerate(lines[i].split()[2:]) if k != j)
    victim.write_text("\n".join([*lines[:i], head, *body]) + "\n")
    return victim


def test_a_frame_missing_a_column_names_file_and_timestep(tmp_path):
    victim = _frames_with_a_column_dropped(tmp_path, "radius")
    frame = analysis.read(str(tmp_path / "dump.spheres_*.txt"))[2]
    with pytest.raises(KeyError) as err:
        frame["radius"]
    assert str(err.value).startswith(f"file {victim}, timestep {frame.timestep}: no column "
                                     f"'radius'")


def test_a_frame_missing_a_position_column_names_file_and_timestep(tmp_path, capsys):
    """`analyze` of frames one of which lacks ys said only "frame has no position columns"."""
    from analysis.cli import main

    victim = _frames_with_a_column_dropped(tmp_path, "ys")
    assert main(["analyze", str(tmp_path / "dump.spheres_*.txt"), "-o", str(tmp_path / "o"),
                 "--geometry", "straight", "--d", "2e-3", "--timestep", "1e-5",
                 "--speed", "0.1", "--stationary-zone", "0.008", "0.004",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"file {victim}, timestep 24000: frame has no position columns" in err
