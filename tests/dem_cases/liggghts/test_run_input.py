"""Runner failure detection on real LIGGGHTS runs of tiny hand-written inputs.

Each ``dem`` test runs a granular box of a few hundred spheres (d = 2 mm, well under a second)
made to fail in one specific way, and checks that :func:`dem_cases.runner.run_input` raises
the matching :mod:`dem_cases.errors` class with the log lines that show it.
"""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import pytest

from dem_cases import errors
from dem_cases.liggghts.checks import check_dump_frame
from dem_cases.liggghts.log import Limits
from dem_cases.liggghts.process import (
    ensure_thermo_flush,
    liggghts_command,
    processor_grid,
    run_input,
    set_processors,
)
from dem_cases.liggghts.restart import verify_restart

# grain mass of a d = 2 mm glass sphere, kg; free fall from the 4 cm box top gives < 1 m/s
GRAIN_MASS = 2500 * 3.141592653589793 / 6 * 0.002**3
KE_MAX = 0.5 * GRAIN_MASS * 5.0**2  # 5 m/s: far above anything a settling box reaches
LIMITS = Limits(ke_max=KE_MAX, v_max=5.0, ke_columns=("kepg",))


def box_setup(dt: float = 1e-5, boundary: str = "p p f") -> str:
    """The 2 x 2 x 4 cm box, its material (E = 5 MPa, ν = 0.45, e = 0.3, μ = 0.5), Hertz
    contacts, the timestep and gravity: what every input of these tests starts with."""
    return f"""\
atom_style granular
atom_modify map array
boundary {boundary}
newton off
communicate single vel yes
units si
region reg block 0 0.02 0 0.02 0 0.04 units box
create_box 1 reg
neighbor 0.001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 5.e6
fix m2 all property/global poissonsRatio peratomtype 0.45
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.3
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history
pair_coeff * *
timestep {dt}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0"""


def box_input(*, dt=1e-5, steps=4000, boundary="p p f", bottom_wall=True, lost="ignore",
              extra="", n=200, pre_run=0, restart_every=0, dump_every=1000, thermo=500,
              top_vel=0.0) -> str:
    """A settling box of ``n`` spheres, d = 2 mm, in a 2 x 2 x 4 cm cell."""
    wall = ("fix zwall all wall/gran model hertz tangential history primitive type 1 "
            "zplane 0.0") if bottom_wall else ""
    rst = f"restart {restart_every} restart/restart.*.bin" if restart_every else ""
    pre = f"run {pre_run}" if pre_run else ""
    return f"""\
{box_setup(dt, boundary)}
{wall}
fix pts1 all particletemplate/sphere 15485863 atom_type 1 density constant 2500 &
    radius constant 0.001
fix pdd1 all particledistribution/discrete 32452843 1 pts1 1.0
region ins block 0 0.02 0 0.02 0.005 0.035 units box
fix ins all insert/pack seed 32452867 distributiontemplate pdd1 maxattempt 200 &
    insert_every once overlapcheck yes all_in yes vel constant 0. 0. {top_vel} &
    region ins particles_in_region {n}
fix integr all nve/sphere
variable kepg equal ke/(atoms+1e-20)
thermo_style custom step atoms ke v_kepg
thermo {thermo}
thermo_modify lost {lost} norm no
{rst}
dump d1 all custom {dump_every} dumps/all.*.txt id type x y z vx vy vz radius
{pre}
{extra}
run {steps}
"""


def write_input(tmp_path: Path, text: str, name="in.box.liggghts") -> Path:
    (tmp_path / "dumps").mkdir(exist_ok=True)
    (tmp_path / "restart").mkdir(exist_ok=True)
    p = tmp_path / name
    p.write_text(text)
    ensure_thermo_flush(p)
    return p


def test_processor_grid_never_splits_z_and_follows_the_aspect_ratio():
    assert processor_grid(2, (0.016, 0.08, 0.05)) == (1, 2, 1)   # long along y
    assert processor_grid(2, (0.08, 0.016, 0.05)) == (2, 1, 1)
    assert processor_grid(4, (0.1, 0.1, 0.05)) == (2, 2, 1)
    assert processor_grid(1, (1, 1)) == (1, 1, 1)
    assert processor_grid(3) == (0, 0, 1)
    with pytest.raises(ValueError, match="np"):
        processor_grid(0, (1, 1))


def test_set_processors_goes_before_the_box(tmp_path):
    p = tmp_path / "in.x"
    p.write_text("units si\nread_restart restart/settled.restart\nrun 10\n")
    set_processors(p, (1, 2, 1))
    assert p.read_text().splitlines()[1] == "processors 1 2 1"
    set_processors(p, (0, 0, 1))
    assert p.read_text().count("processors") == 1 and "processors * * 1" in p.read_text()


def test_mpirun_as_root_gets_allow_run_as_root(liggghts_bin):
    cmd = liggghts_command("in.a", "log.a", "screen.a", np=2)
    assert cmd[cmd.index("-np") + 1] == "2" and cmd[-6:] == [
        liggghts_bin, "-in", "in.a", "-log", "log.a", "-screen", "screen.a"][-6:]
    assert ("--allow-run-as-root" in cmd) == (os.geteuid() == 0)
    assert "none" not in cmd  # never `-screen none`


def test_missing_liggghts_says_how_to_install(tmp_path):
    p = write_input(tmp_path, box_input())
    with pytest.raises(errors.LiggghtsNotFound, match="apt-get install liggghts") as exc:
        run_input(p, binary="no-such-liggghts-binary")
    assert "make bootstrap" in str(exc.value)
    assert isinstance(exc.value, errors.DEMRunError)


# ------------------------------------------------------------------------- real LIGGGHTS
@pytest.mark.dem
def test_clean_run_reports_progress_and_checks_frames(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(steps=4000))
    seen = []
    res = run_input(p, stage="box", last_step=4000, limits=LIMITS, progress=seen.append,
                    poll_interval=0.05)
    assert res.returncode == 0 and res.step == 4000 and res.atoms == 200
    assert res.version == "LIGGGHTS-PUBLIC 3.8.0"
    assert res.frames_checked == 5  # steps 0, 1000, ..., 4000
    assert 0 < res.cpu_s <= res.wall_s + 0.2  # wait4: this process's CPU, one rank
    steps = [s.step for s in seen if s.step is not None]
    assert steps == sorted(steps) and seen[-1].done and seen[-1].step == 4000
    assert (tmp_path / "log.box").is_file() and (tmp_path / "screen.box").is_file()


@pytest.mark.dem
def test_a_run_started_from_a_task_thread_after_numba_forks_quietly(tmp_path, liggghts_bin,
                                                                     capfd):
    """A dask worker runs LIGGGHTS from a task thread after numba's parallel kernels started
    their thread pool: the child is started without fork handlers (setpriv, no preexec_fn), so
    numba's "Attempted to fork from a non-main thread" is not printed for each run."""
    import numba
    import numpy as np

    @numba.njit(parallel=True, cache=False)
    def _total(a):
        s = 0.0
        for i in numba.prange(a.size):
            s += a[i]
        return s

    assert _total(np.ones(1000)) == 1000.0  # the threading layer is up in this process
    p = write_input(tmp_path, box_input(steps=500))
    out: list = []
    t = threading.Thread(target=lambda: out.append(
        run_input(p, stage="box", last_step=500, limits=LIMITS, poll_interval=0.05)))
    t.start()
    t.join()
    assert out and out[0].returncode == 0
    err = capfd.readouterr().err
    assert "Attempted to fork" not in err, err


@pytest.mark.dem
def test_error_line_raises_input_error_with_the_line(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(extra="fix broken all no/such/style 1"))
    with pytest.raises(errors.LiggghtsInputError) as exc:
        run_input(p, limits=LIMITS)
    assert any(ln.startswith("ERROR") and "no/such/style" in ln for ln in exc.value.log_lines)
    assert exc.value.to_dict()["reason"] == "liggghts-error"


@pytest.mark.dem
def test_grains_falling_out_of_the_box_are_lost_grains(tmp_path, liggghts_bin):
    # no bottom wall and an open z boundary: the grains fall out and LIGGGHTS drops them
    p = write_input(tmp_path, box_input(bottom_wall=False, steps=20000, thermo=200))
    with pytest.raises(errors.LostGrainsError, match="grains lost") as exc:
        run_input(p, limits=LIMITS)
    assert exc.value.step is not None and exc.value.step > 0


@pytest.mark.dem
def test_lost_atoms_error_of_liggghts_is_lost_grains(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(bottom_wall=False, steps=20000, lost="error"))
    with pytest.raises(errors.LostGrainsError) as exc:
        run_input(p, limits=LIMITS)
    assert any("Lost atoms" in ln for ln in exc.value.log_lines)


@pytest.mark.dem
def test_huge_timestep_blows_up(tmp_path, liggghts_bin):
    # dt = 2e-4 s is ~20x the Rayleigh time of these grains: contacts overshoot and energy grows
    p = write_input(tmp_path, box_input(dt=2e-4, steps=3000, thermo=20, n=400,
                                        boundary="p p p"))
    with pytest.raises(errors.BlowUpError) as exc:
        run_input(p, limits=LIMITS)
    assert "blew up" in exc.value.message


@pytest.mark.dem
def test_double_integration_warning_is_an_error(tmp_path, liggghts_bin):
    # the warning appears at the setup of the next run once grains exist
    p = write_input(tmp_path, box_input(pre_run=1, extra="fix integr2 all nve/sphere",
                                        steps=100000))
    with pytest.raises(errors.DoubleIntegrationError) as exc:
        run_input(p, limits=LIMITS)
    assert any("time integrated more than once" in ln for ln in exc.value.log_lines)


@pytest.mark.dem
def test_wall_limit_stops_the_run(tmp_path, liggghts_bin):
    import time

    p = write_input(tmp_path, box_input(steps=10_000_000))
    t0 = time.monotonic()
    with pytest.raises(errors.WallLimitExceeded) as exc:
        run_input(p, limits=LIMITS, deadline=time.monotonic() + 1.5)
    assert time.monotonic() - t0 < 8
    assert exc.value.status == "interrupted"
    assert 0 < exc.value.cpu_s < 8  # the stopped attempt's CPU time is known too


@pytest.mark.dem
def test_death_by_signal_is_a_crash(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(steps=10_000_000))

    def segv_later(proc):
        threading.Timer(0.8, lambda: os.kill(proc.pid, signal.SIGSEGV)).start()

    with pytest.raises(errors.LiggghtsCrash) as exc:
        run_input(p, limits=LIMITS, on_start=segv_later)
    assert exc.value.signal_name == "SIGSEGV" and exc.value.returncode == -signal.SIGSEGV


@pytest.mark.dem
def test_restart_verification_rejects_a_truncated_file(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(steps=2000, restart_every=1000))
    run_input(p, limits=LIMITS)
    good = tmp_path / "restart" / "restart.2000.bin"
    info = verify_restart(good)
    assert info.step == 2000 and info.atoms == 200
    cut = tmp_path / "restart" / "restart.3000.bin"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size * 2 // 3])
    with pytest.raises(errors.RestartError, match="incomplete"):
        verify_restart(cut)


@pytest.mark.dem
def test_dump_frame_with_nan_velocity_is_a_blow_up(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(steps=1000))
    run_input(p, limits=LIMITS)
    frame = tmp_path / "dumps" / "all.1000.txt"
    assert check_dump_frame(frame, v_max=5.0) == 200
    lines = frame.read_text().splitlines()
    cols = lines[8].split()[2:]
    row = lines[9].split()
    row[cols.index("vx")] = "nan"
    lines[9] = " ".join(row)
    frame.write_text("\n".join(lines) + "\n")
    with pytest.raises(errors.BlowUpError, match="non-finite"):
        check_dump_frame(frame, v_max=5.0)


@pytest.mark.dem
def test_two_mpi_ranks_use_the_processor_grid(tmp_path, liggghts_bin):
    p = write_input(tmp_path, box_input(steps=1000))
    set_processors(p, processor_grid(2, (0.02, 0.04)))
    res = run_input(p, np=2, limits=LIMITS)
    assert res.atoms == 200
    assert "1 by 2 by 1 MPI processor grid" in res.log.read_text()


def test_thermo_flush_is_added_once(tmp_path):
    p = tmp_path / "in.x"
    p.write_text("thermo_style custom step atoms\nthermo 100\nthermo_modify lost warn\nrun 10\n"
                 "thermo_style custom step\nrun 5\n")
    assert ensure_thermo_flush(p)
    lines = p.read_text().splitlines()
    assert lines[2] == "thermo_modify lost warn flush yes"
    assert lines[5] == "thermo_modify flush yes" and p.read_text().count("flush yes") == 2
    assert not ensure_thermo_flush(p)


MULTISPHERE_BOX = box_setup() + """
fix zwall all wall/gran model hertz tangential history primitive type 1 zplane 0.0
fix pts1 all particletemplate/multisphere 15485863 atom_type 1 density constant 2500 &
    nspheres 3 ntry 1000000 spheres 0 0 0 0.001 0.0007 0 0 0.001 0.0014 0 0 0.001 type 1
fix pdd1 all particledistribution/discrete 32452843 1 pts1 1.0
region ins block 0.003 0.017 0.003 0.017 0.005 0.035 units box
fix ins all insert/pack seed 32452867 distributiontemplate pdd1 maxattempt 200 &
    insert_every once overlapcheck yes all_in yes vel constant 0. 0. 0. orientation random &
    region ins particles_in_region 30
fix ms all multisphere
thermo_style custom step atoms
thermo 500
thermo_modify flush yes
restart 1000 restart/restart.*.bin
run 2000
"""


@pytest.mark.dem
def test_multisphere_restart_is_verified_although_liggghts_segfaults_at_exit(tmp_path,
                                                                          liggghts_bin):
    # reading a multisphere restart without `fix multisphere` makes LIGGGHTS 3.8.0 complain
    # and segfault while shutting down, before flushing its log: the check reads the
    # line-buffered screen instead
    p = write_input(tmp_path, MULTISPHERE_BOX)
    res = run_input(p, limits=LIMITS)
    assert res.atoms == 90  # 30 rods of 3 spheres
    info = verify_restart(tmp_path / "restart" / "restart.2000.bin")
    assert info.step == 2000 and info.atoms == 90
    good = tmp_path / "restart" / "restart.2000.bin"
    cut = tmp_path / "restart" / "restart.3000.bin"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(errors.RestartError):
        verify_restart(cut)
    # the same read as a run of its own: LIGGGHTS segfaults on exit before flushing any
    # output, so there is no ERROR line to show, only the signal
    crash = tmp_path / "in.crash.liggghts"
    crash.write_text("read_restart restart/restart.2000.bin\n")
    with pytest.raises(errors.LiggghtsCrash) as exc:
        run_input(crash, limits=LIMITS)
    assert exc.value.signal_name == "SIGSEGV" and "killed by signal SIGSEGV" in str(exc.value)


@pytest.mark.dem
def test_newest_truncated_restart_falls_back_to_the_previous_one(tmp_path, liggghts_bin):
    from dem_cases.liggghts.restart import last_good_restart

    p = write_input(tmp_path, box_input(steps=3000, restart_every=1000))
    run_input(p, limits=LIMITS)
    rst = tmp_path / "restart"
    newest = rst / "restart.3000.bin"
    newest.write_bytes(newest.read_bytes()[:4000])  # what a kill during the write leaves
    (rst / "restart.2000.bin").rename(rst / "restart.2500.bin")  # name and content disagree
    cands = [(int(f.name.split(".")[1]), f) for f in rst.glob("restart.*.bin")]
    info, rejected = last_good_restart(cands, atoms=200)
    assert info is not None and info.step == 1000
    assert any("restart.3000.bin" in r and "incomplete" in r for r in rejected)
    assert any("restart.2500.bin" in r and "holds step 2000" in r for r in rejected)
    info, rejected = last_good_restart(cands, atoms=201)
    assert info is None and len(rejected) == 3
