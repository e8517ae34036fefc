"""Non-finite positions are refused by name, never silently dropped (issue 11)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import analysis
from analysis.cli import main
from analysis.io.frame import DumpFormatError, check_finite
from tests.support import datafiles as df


def _poison(src: str, dest: Path, frame: int, n_atoms: int, value: str = "nan") -> int:
    """Copy a dump with ``value`` as x of the first ``n_atoms`` atoms of ``frame``; returns
    that frame's timestep."""
    lines = Path(src).read_text().splitlines(keepends=True)
    starts = [i for i, ln in enumerate(lines) if ln.startswith("ITEM: TIMESTEP")]
    head = starts[frame]
    step = int(lines[head + 1])
    atoms = next(i for i in range(head, len(lines)) if lines[i].startswith("ITEM: ATOMS"))
    cols = lines[atoms].split()[2:]
    ix = cols.index("x")
    for i in range(atoms + 1, atoms + 1 + n_atoms):
        parts = lines[i].split()
        parts[ix] = value
        lines[i] = " ".join(parts) + "\n"
    dest.write_text("".join(lines))
    return step


def test_nan_positions_name_file_frame_timestep_column_and_count(tmp_path, capsys):
    bad = tmp_path / "dump.rods"
    step = _poison(df.RODS, bad, frame=2, n_atoms=60)
    frame = analysis.read(str(bad))[2]
    assert np.isnan(frame["x"]).sum() == 60  # the reader keeps them
    with pytest.raises(DumpFormatError) as err:
        check_finite(frame, 2)
    msg = str(err.value)
    assert str(bad) in msg and "frame 2" in msg and f"timestep {step}" in msg
    assert "x: 60" in msg and f"60 of {frame.n} atoms" in msg
    common = ["--geometry", "straight", "--d", "2e-3", "--timestep", "1e-5", "--no-progress",
              "--speed", "0.1", "--stationary-zone", "0.008", "0.004"]
    out = tmp_path / "o"
    assert main(["analyze", str(bad), "-o", str(out), *common]) == 2
    err = capsys.readouterr().err
    assert "frame 2" in err and "x: 60" in err
    assert not (out / "widths.csv").exists()


def test_inf_is_refused_too(tmp_path):
    bad = tmp_path / "dump.rods"
    _poison(df.RODS, bad, frame=0, n_atoms=1, value="inf")
    with pytest.raises(DumpFormatError, match="x: 1"):
        check_finite(analysis.read(str(bad))[0], 0)
    check_finite(analysis.read(df.RODS)[0], 0)  # the clean file passes


def test_skip_nonfinite_skips_the_frame_with_a_named_warning(tmp_path):
    from analysis.observables.series import CellParams, NonFiniteFrameWarning, ShearSeries

    bad = tmp_path / "dump.rods"
    step = _poison(df.RODS, bad, frame=2, n_atoms=60)
    params = CellParams("straight", d=2e-3, timestep=1e-5, speed=0.1,
                        stationary_zone=(0.008, 0.004))
    clean = ShearSeries(params).compute(analysis.read(df.RODS))
    with pytest.warns(NonFiniteFrameWarning, match=rf"frame 2, timestep {step}.*x: 60.*skipped"):
        series = ShearSeries(params).compute(analysis.read(str(bad)), skip_nonfinite=True)
    assert series.gamma.size == clean.gamma.size - 1  # that frame only, no grain dropped


def test_analyze_skip_nonfinite_prints_a_warning_line_and_records_the_frame(tmp_path, capsys):
    """The CLI: a `warning:` line naming the frame (not a Python warning with a source line),
    and summary.json lists the skipped frame."""
    import json

    bad = tmp_path / "dump.rods"
    step = _poison(df.RODS, bad, frame=2, n_atoms=60)
    out = tmp_path / "o"
    assert main(["analyze", str(bad), "-o", str(out), "--skip-nonfinite", "--geometry",
                 "straight", "--d", "2e-3", "--timestep", "1e-5", "--no-progress",
                 "--speed", "0.1", "--stationary-zone", "0.008", "0.004"]) == 0
    cap = capsys.readouterr()
    line = next(ln for ln in cap.out.splitlines() if ln.startswith("warning:"))
    assert f"frame 2, timestep {step}" in line and "x: 60" in line and "skipped" in line
    assert "NonFiniteFrameWarning" not in cap.err
    skipped = json.loads((out / "summary.json").read_text())["skipped_frames"]
    assert skipped == [{"frame": 2, "timestep": step, "file": str(bad)}]
