"""Physics regression on the tiny presets, with real LIGGGHTS through the runner.

One run per preset (settle + shear, the cylinder spheres also reverse), shared by the tests of
that preset.  Dumps are read with plain numpy.  Each preset takes 15-50 s on one core.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from dem_cases.case import GRAVITY, Case
from dem_cases.errors import DEMRunError
from dem_cases.runner import run_case

pytestmark = pytest.mark.dem

TINY = ["tiny_spheres_straight", "tiny_spheres_cylinder", "tiny_rods_straight",
        "tiny_rods_cylinder"]


# ------------------------------------------------------------------------------------------
# plain-numpy readers
# ------------------------------------------------------------------------------------------
def read_frame(path: Path) -> dict:
    """One LIGGGHTS ``dump custom`` text frame: columns as arrays, sorted by id."""
    lines = path.read_text().splitlines()
    assert lines[0] == "ITEM: TIMESTEP"
    ia = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    cols = lines[ia].split()[2:]
    data = np.loadtxt(lines[ia + 1:], ndmin=2)
    assert data.shape[0] == int(lines[3])
    out = {c: data[:, k] for k, c in enumerate(cols)}
    order = np.argsort(out["id"])
    out = {c: v[order] for c, v in out.items()}
    out["step"] = int(lines[1])
    return out


def frames(run_dir: Path, kind: str) -> list[dict]:
    files = sorted((run_dir / "dumps").glob(f"{kind}.*.txt"),
                   key=lambda p: int(p.name.rsplit(".", 2)[1]))
    return [read_frame(p) for p in files]


def thermo(log: Path) -> dict[str, np.ndarray]:
    """Thermo rows of a log (header ``Step Atoms ngrain kegrain vmax [disp]``)."""
    rows, header, names = [], None, None
    for line in log.read_text(errors="replace").splitlines():
        parts = line.split()
        if parts[:2] == ["Step", "Atoms"]:
            header = names = parts
        elif header and len(parts) == len(header) and parts[0].isdigit():
            rows.append([float(v) for v in parts])
        elif not parts or not parts[0].isdigit():
            header = None
    assert rows, f"no thermo rows in {log}"
    a = np.array(rows)
    return {name: a[:, k] for k, name in enumerate(names)}


def common_ids(fs: list[dict]) -> np.ndarray:
    ids = fs[0]["id"]
    for f in fs[1:]:
        ids = np.intersect1d(ids, f["id"])
    return ids


def accumulated(fs: list[dict], quantity) -> tuple[np.ndarray, np.ndarray]:
    """Ids in every frame and the sum over consecutive frames of ``quantity(prev, cur)``.

    Image flags are not reliable for multisphere atoms, so displacements are unwrapped frame by
    frame (consecutive frames are 0.5 d of slider displacement apart)."""
    ids = common_ids(fs)
    total = np.zeros(len(ids))
    for a, b in zip(fs[:-1], fs[1:], strict=True):
        ia, ib = np.searchsorted(a["id"], ids), np.searchsorted(b["id"], ids)
        total += quantity(a, ia, b, ib)
    return ids, total


def straight_profile(fs, length, edges):
    """Mean x displacement since the first frame, binned by the first-frame y."""
    def dx(a, ia, b, ib):
        step = b["x"][ib] - a["x"][ia]
        return step - length * np.round(step / length)
    ids, total = accumulated(fs, dx)
    y = fs[0]["y"][np.searchsorted(fs[0]["id"], ids)]
    k = np.digitize(y, edges) - 1
    return np.array([total[k == i].mean() for i in range(len(edges) - 1)])


def cylinder_profile(fs, edges):
    """Mean azimuthal rotation angle since the first frame, binned by the first-frame radius."""
    def dphi(a, ia, b, ib):
        pa = np.arctan2(a["y"][ia], a["x"][ia])
        pb = np.arctan2(b["y"][ib], b["x"][ib])
        return np.angle(np.exp(1j * (pb - pa)))
    ids, total = accumulated(fs, dphi)
    f0 = fs[0]
    i0 = np.searchsorted(f0["id"], ids)
    r = np.hypot(f0["x"][i0], f0["y"][i0])
    k = np.digitize(r, edges) - 1
    return np.array([total[k == i].mean() for i in range(len(edges) - 1)])


def nematic_order(axes: np.ndarray) -> float:
    """Largest eigenvalue of Q = <(3 u u - I)/2> of the unit vectors along ``axes``."""
    u = axes / np.linalg.norm(axes, axis=1)[:, None]
    q = 1.5 * u.T @ u / len(u) - 0.5 * np.eye(3)
    return float(np.linalg.eigvalsh(q)[-1])


def rod_axes(frame: dict) -> np.ndarray:
    """Axis of every rod: from its first to its last sphere (atom ids run along the rod)."""
    mol = frame["mol"].astype(int)
    order = np.lexsort((frame["id"], mol))
    mol = mol[order]
    pos = np.column_stack([frame["x"], frame["y"], frame["z"]])[order]
    first = np.r_[0, np.flatnonzero(np.diff(mol)) + 1]
    last = np.r_[first[1:] - 1, len(mol) - 1]
    return pos[last] - pos[first]


def packing_fraction(case: Case, frame: dict) -> float:
    """Grain volume over the volume between the top of the rough bottom and the surface.

    The surface is the mean over 2 d x 2 d columns of the highest sphere top in the column."""
    g = case.geometry
    top = frame["z"] + frame["radius"]
    cell = 2 * case.d
    if case.kind == "straight":
        ix, iy = frame["x"] // cell, (frame["y"] + g["width"] / 2) // cell
        area = g["length"] * g["width"]
    else:
        ix = (frame["x"] + g["outer_radius"]) // cell
        iy = (frame["y"] + g["outer_radius"]) // cell
        area = np.pi * g["outer_radius"] ** 2
    key = ix * 10_000 + iy
    surface = np.mean([top[key == k].max() for k in np.unique(key)])
    if case.is_multisphere:
        volume = len(np.unique(frame["mol"])) * case.grain_volume
    else:
        volume = np.sum(4 / 3 * np.pi * frame["radius"] ** 3)
    return float(volume / (area * (surface - case.base_height)))


# ------------------------------------------------------------------------------------------
# one run per preset
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory, liggghts_bin):
    """``runs(name)`` runs the preset on first use (inside the test that asks first, 14-54 s
    on a loaded 2-core machine): every test using it is marked ``slow``."""
    cache = tmp_path_factory.mktemp("packing-cache")
    done = {}

    def get(name: str):
        if name not in done:
            case = Case.from_preset(name)
            run_dir = tmp_path_factory.mktemp(name)
            result = run_case(case, run_dir, cache_dir=cache, binary=liggghts_bin)
            assert result.status == "completed", result.state
            done[name] = (case, run_dir)
        return done[name]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("name", TINY)
def test_grain_count_no_losses_bounded_energy(runs, name):
    case, run_dir = runs(name)
    settle = thermo(run_dir / "log.settle")
    shear = thermo(run_dir / "log.shear")
    # every grain inserted (insertion happens at step 1) and none lost afterwards
    assert settle["ngrain"][settle["Step"] >= 1].min() == case.n_grains
    assert shear["ngrain"].min() == shear["ngrain"].max() == case.n_grains
    assert shear["Atoms"].min() == shear["Atoms"].max() == settle["Atoms"][-1]
    text = (run_dir / "log.shear").read_text(errors="replace")
    assert "Lost atoms" not in text and "ERROR" not in text
    assert "SETTLED:" in (run_dir / "log.settle").read_text(errors="replace")
    # energy bounds: falling grains cannot gain more than their potential energy; while
    # sheared, grains move no faster than a few times the drive on average
    m = case.grain_mass
    drop = case.insert_top - case.base_height
    assert np.all(np.isfinite(settle["kegrain"])) and np.all(np.isfinite(shear["kegrain"]))
    assert settle["kegrain"].max() < m * GRAVITY * drop
    v = case.drive_speed
    assert shear["kegrain"].max() < 0.5 * m * v**2
    assert shear["vmax"].max() < 10 * v
    # the settled packing is at rest: below the settle threshold at the start of the shear
    assert shear["kegrain"][0] < case.settle_ke_threshold


@pytest.mark.slow
@pytest.mark.parametrize("name", TINY)
def test_settled_packing_fraction_plausible(runs, name):
    case, run_dir = runs(name)
    frame = frames(run_dir, "shear_grains")[0]
    phi = packing_fraction(case, frame)
    lo, hi = (0.50, 0.66) if case.shape == "sphere" else (0.40, 0.65)
    assert lo < phi < hi, phi


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tiny_spheres_straight", "tiny_rods_straight"])
def test_shear_zone_straight(runs, name):
    case, run_dir = runs(name)
    g = case.geometry
    disp = thermo(run_dir / "log.shear")["disp"][-1]
    assert disp > 0.9 * case.shear_displacement
    edges = np.linspace(-g["width"] / 2, g["width"] / 2, 9)
    profile = straight_profile(frames(run_dir, "shear_surface"), g["length"], edges) / disp
    centres = 0.5 * (edges[1:] + edges[:-1])
    moving = profile[centres > g["width"] / 4]
    fixed = profile[centres < -g["width"] / 4]
    assert np.all(moving > 0.8), profile
    assert np.all(np.abs(fixed) < 0.15), profile
    assert np.all(np.diff(profile) > -0.1), profile  # rises across the split


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tiny_spheres_cylinder", "tiny_rods_cylinder"])
def test_shear_zone_cylinder(runs, name):
    case, run_dir = runs(name)
    ro = case.geometry["outer_radius"]
    angle = thermo(run_dir / "log.shear")["disp"][-1] / case.geometry["split_radius"]
    edges = np.array([0.0, 2 * case.d, ro - 2 * case.d, ro])
    profile = cylinder_profile(frames(run_dir, "shear_grains"), edges) / angle
    # the core turns with the bottom disk
    assert profile[0] > 0.7, profile
    assert abs(profile[2]) < 0.15, profile  # the rim stays with the container
    assert profile[0] > profile[1] > profile[2]


@pytest.mark.slow
def test_reverse_turns_the_core_back(runs):
    case, run_dir = runs("tiny_spheres_cylinder")
    rev = thermo(run_dir / "log.reverse")
    assert rev["disp"][-1] < -0.9 * case.reverse_displacement
    angle = rev["disp"][-1] / case.geometry["split_radius"]  # negative
    edges = np.array([0.0, 2 * case.d, case.geometry["outer_radius"]])
    fs = frames(run_dir, "reverse_grains")
    assert fs[0]["step"] == case.shear_steps
    profile = cylinder_profile(fs, edges) / angle
    # same sign as the (negative) drive: the core turns back; right after the reversal the
    # zone is wide (the paper's transient), so the core follows only partly over 2 d
    assert profile[0] > 0.3, profile
    assert profile[0] > profile[1] > -0.05, profile
    assert rev["ngrain"].min() == case.n_grains
    # no kick at the reversal: a reverse stage that re-declared the shear stage's `fix drive`
    # got its original coordinates and time origin back from the restart, and the bottom
    # jumped in the first step (the straight tiny case: 2.4 mm).  Max kinetic energy per grain
    # over the first reversed frame interval / over the last forward one, measured: 52.5 and
    # 18.8 with the jump (tiny_spheres_straight_reversal), 1.27 and 1.00 without, 2.0 here
    shear = thermo(run_dir / "log.shear")
    late = shear["kegrain"][shear["Step"] >= shear["Step"].max() - case.dump_every].max()
    first = rev["kegrain"][rev["Step"] <= case.shear_steps + case.dump_every].max()
    assert first < 5 * late, (first, late)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tiny_rods_straight", "tiny_rods_cylinder"])
def test_rod_orientations_random_at_insertion(runs, name):
    case, run_dir = runs(name)
    (frame,) = frames(run_dir, "settle_insert")
    axes = rod_axes(frame)
    assert len(axes) == case.n_grains
    # the axis is the rod's: length L - d between the end sphere centres
    length = np.linalg.norm(axes, axis=1)
    assert np.allclose(length, (case.grains["aspect_ratio"] - 1) * case.d, rtol=1e-3)
    s = nematic_order(axes)
    assert s < 0.15, s
    # the check would catch parallel insertion: aligned copies of one axis give S = 1
    assert nematic_order(np.repeat(axes[:1], len(axes), axis=0)) > 0.99


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tiny_rods_straight", "tiny_rods_cylinder"])
def test_rod_mass_matches_liggghts_template(runs, name):
    case, run_dir = runs(name)
    log = (run_dir / "log.settle").read_text(errors="replace")
    masses = [float(m) for m in re.findall(r"^\s*mass = ([-+0-9.eE]+),", log, re.MULTILINE)]
    assert len(masses) == len(case.templates)
    assert masses[0] == pytest.approx(case.grain_mass, rel=0.01)


def test_settle_that_does_not_converge_fails_loudly(tmp_path, liggghts_bin):
    d = Case.from_preset("tiny_spheres_straight").to_dict()
    d["protocol"].update(settle_ke=1e-9, settle_max_time=0.01)  # impossible in the time
    case = Case.from_dict(d)
    with pytest.raises(DEMRunError) as info:
        run_case(case, tmp_path / "run", use_cache=False, binary=liggghts_bin)
    assert "ERROR: settle" in str(info.value) + "\n".join(info.value.log_lines)
    assert not (tmp_path / "run" / "restart" / "settled.restart").exists()
