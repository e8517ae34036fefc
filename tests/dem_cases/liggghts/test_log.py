"""LIGGGHTS log parsing and checks (dem_cases.liggghts.log): thermo blocks, version, loop
time, blow-ups and lost grains, incremental reading of a growing file.  No LIGGGHTS run."""

from __future__ import annotations

import pytest

from dem_cases import errors
from dem_cases.liggghts.log import Limits, LogMonitor, parse_log

LOG_TEXT = """\
LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26-19:42:32 by buildd, git commit unknown)
run 1000
    Step    Atoms         KinEng           kepg
       0        0              0              0
INFO: Particle insertion ins: inserted 200 particle templates (mass 2.094395e-03) at step 1
     500      200  2.5144188e-06  1.2572094e-08
    1000      200  1.0067746e-05            nan
Loop time of 0.42 on 1 procs for 1000 steps with 200 atoms
"""


def test_parse_log_reads_thermo_version_and_loop_time():
    mon = parse_log(LOG_TEXT)
    assert mon.version == "LIGGGHTS-PUBLIC 3.8.0"
    assert mon.blocks[0].columns == ["Step", "Atoms", "KinEng", "kepg"]
    assert mon.blocks[0].column("Step").tolist() == [0, 500, 1000]
    assert mon.step == 1000 and mon.atoms == 200 and mon.loop_times == [0.42]


def test_nan_in_checked_ke_column_is_a_blow_up_but_not_in_kineng():
    with pytest.raises(errors.BlowUpError) as exc:
        parse_log(LOG_TEXT, limits=Limits(ke_columns=("kepg",)))
    assert exc.value.step == 1000 and any("nan" in ln for ln in exc.value.log_lines)
    # the plain KinEng column may read nan with frozen wall grains: not checked by default
    parse_log(LOG_TEXT.replace("1.0067746e-05", "nan").replace("            nan", " 1e-8"))


def test_atom_count_drop_is_lost_grains():
    text = LOG_TEXT.replace("    1000      200", "    1000      150")
    with pytest.raises(errors.LostGrainsError, match="50 of 200"):
        parse_log(text)


def test_partial_lines_wait_for_their_newline(tmp_path):
    p = tmp_path / "log"
    p.write_text("    Step Atoms\n       0  200\n     100   1")
    mon = LogMonitor(p)
    mon.poll()
    assert mon.atoms == 200  # "100 1" is not complete yet: no false loss
    with open(p, "a") as fh:
        fh.write("90\n")
    with pytest.raises(errors.LostGrainsError, match="10 of 200"):
        mon.poll()
    assert mon.step == 100
