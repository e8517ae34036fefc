"""Correctness of the coarse-grained fields: lattices, rigid motion, imposed shear profiles,
convergence, and the fields of a real LIGGGHTS dump."""

import math

import numpy as np
import pytest
from scipy.special import erf

import analysis
from analysis.erffit import fit_erf
from analysis.fields import FieldOptions, Grid, Kernel, compute_fields, fields_from_samples
from analysis.observables.cell import CellParams
from tests.support.datafiles import SPHERES

S = 1.0  # lattice spacing
R = 0.45  # grain radius
V = 4 / 3 * math.pi * R**3
L = 40.0  # lattice extent in y and z


def lattice(offset=(0.0, 0.0)):
    y, z = np.meshgrid(np.arange(0, L, S) + offset[0], np.arange(0, L, S) + offset[1],
                       indexing="ij")
    return y.ravel(), z.ravel()


def grid():
    return Grid.spanning((0, L), (0, L), 0.5)


def interior(f, margin):
    ia = (f.a > margin) & (f.a < L - margin)
    iz = (f.z > margin) & (f.z < L - margin)
    return np.ix_(ia, iz)


def cg(u_of, kernel, offsets=((0.0, 0.0),)):
    samples = []
    for off in offsets:
        y, z = lattice(off)
        samples.append((y, z, np.full(y.size, V), u_of(y, z)))
    return fields_from_samples(samples, grid(), kernel, "straight", length=S)


# a cutoff of 5 c makes the Gaussian's lattice sums exact to ~1e-7 (at 3 c the kink at the
# cutoff leaves 2e-4); the Lucy kernel's are exact to a few 1e-3 at c = 3 s
KERNELS = [Kernel("gaussian", 1.0 * S, 5.0), Kernel("lucy", 3.0 * S)]


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.name)
def test_uniform_lattice_gives_exact_packing_fraction(kernel):
    f = cg(lambda y, z: np.zeros_like(y), kernel)
    phi = f.packing[interior(f, kernel.radius + S)]
    exact = V / S**3
    tol = 1e-6 if kernel.name == "gaussian" else 2e-3
    np.testing.assert_allclose(phi, exact, rtol=tol)
    # near the walls the kernel reaches outside the grains: lower, as stated in the docs
    assert f.packing[0, f.z.size // 2] < 0.9 * exact


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.name)
def test_rigid_translation_has_zero_strain_rate(kernel):
    rng = np.random.default_rng(0)
    offsets = rng.uniform(0, S, (3, 2))
    f = cg(lambda y, z: np.full_like(y, 0.37), kernel, offsets)
    inside = np.isfinite(f.velocity)
    assert inside.sum() > 0.9 * f.velocity.size
    np.testing.assert_allclose(f.velocity[inside], 0.37, rtol=1e-12)
    assert np.nanmax(f.shear_rate) < 1e-10  # including near the walls


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.name)
def test_linear_shear_gives_its_rate_exactly(kernel):
    g_y, g_z = 0.3, -0.1
    f = cg(lambda y, z: g_y * y + g_z * z, kernel)
    sel = interior(f, kernel.radius + S)
    tol = (1e-5 if kernel.name == "gaussian" else 5e-3) * math.hypot(g_y, g_z)
    np.testing.assert_allclose(f.rate_a[sel], abs(g_y), atol=tol)
    np.testing.assert_allclose(f.rate_z[sel], abs(g_z), atol=tol)
    np.testing.assert_allclose(f.shear_rate[sel], math.hypot(g_y, g_z), atol=tol)


def erf_u(y0, w):
    return lambda y, z: 0.5 * (1 + erf((y - y0) / (math.sqrt(2) * w)))


@pytest.mark.parametrize("c", [1.0, 1.5, 3.0])
def test_erf_profile_is_smoothed_to_width_sqrt_w2_plus_c2(c):
    # Gaussian of std c on an erf of std w: an erf of std sqrt(w² + c²); cutoff 5 c makes the
    # truncation negligible (kernel.std says how much a shorter cutoff narrows it)
    y0, w = 20.3, 2.0
    kernel = Kernel("gaussian", c, 5.0)
    f = cg(erf_u(y0, w), kernel)
    ws = math.hypot(w, c)
    row = f.z.size // 2
    ok = (f.a > 5 * c + S) & (f.a < L - 5 * c - S)
    np.testing.assert_allclose(f.velocity[ok, row], erf_u(y0, ws)(f.a[ok], 0), atol=2e-5)
    rate = np.exp(-0.5 * ((f.a[ok] - y0) / ws) ** 2) / (math.sqrt(2 * math.pi) * ws)
    np.testing.assert_allclose(f.rate_a[ok, row], rate, atol=2e-5)
    assert np.nanmax(f.rate_z[ok, row]) < 1e-6
    fit = fit_erf(f.a[ok], f.velocity[ok, row])
    assert fit.w == pytest.approx(ws, rel=1e-3)


def test_width_converges_to_the_imposed_one_as_c_shrinks():
    y0, w = 20.0, 2.0
    errors = []
    for c in (2.0, 1.0, 0.5):
        f = cg(erf_u(y0, w), Kernel("gaussian", c, 4.0), offsets=[(k / 4, 0) for k in range(4)])
        row = f.z.size // 2
        ok = (f.a > 10) & (f.a < 30)
        errors.append(abs(fit_erf(f.a[ok], f.velocity[ok, row]).w - w))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.05 * w


def test_noise_averages_out_as_frames_grow():
    # grains jittered around the lattice with noisy velocities: the error of the mean
    # velocity field shrinks like 1/sqrt(frames)
    rng = np.random.default_rng(7)
    kernel = Kernel("gaussian", 1.0, 3.0)
    exact = 0.1

    def run(n):
        samples = []
        for _ in range(n):
            y, z = lattice()
            y = y + rng.uniform(-0.2, 0.2, y.size)
            z = z + rng.uniform(-0.2, 0.2, z.size)
            samples.append((y, z, np.full(y.size, V), exact + rng.normal(0, 0.05, y.size)))
        f = fields_from_samples(samples, grid(), kernel, "straight", length=S)
        return np.sqrt(np.mean((f.velocity[interior(f, 4)] - exact) ** 2))

    e4, e64 = run(4), run(64)
    assert e64 < 0.4 * e4  # 1/sqrt(16) = 0.25 expected


def test_cylinder_packing_and_rigid_rotation():
    # a full ring lattice: grains on circles r = k s, spaced s along the arc, rotating rigidly
    rs, zs, ths = [], [], []
    for r in np.arange(2 * S, 30 * S, S):
        n = int(round(2 * math.pi * r / S))
        th = 2 * math.pi * np.arange(n) / n
        for z in np.arange(0, 20 * S, S):
            rs.append(np.full(n, r))
            zs.append(np.full(n, z))
            ths.append(th)
    r, z = np.concatenate(rs), np.concatenate(zs)
    kernel = Kernel("gaussian", 1.0, 3.0)
    f = fields_from_samples([(r, z, np.full(r.size, V), np.full(r.size, 0.2))],
                            Grid.spanning((0, 32), (0, 20), 0.5), kernel, "cylinder")
    ia, iz = (f.a > 8) & (f.a < 25), (f.z > 5) & (f.z < 15)
    np.testing.assert_allclose(f.packing[np.ix_(ia, iz)], V / S**3, rtol=2e-2)
    np.testing.assert_allclose(f.velocity[np.ix_(ia, iz)], 0.2)
    assert np.nanmax(f.shear_rate) < 1e-10


# ---- a real LIGGGHTS dump ------------------------------------------------------------------
CELL = CellParams("straight", 2e-3, 1e-5, speed=0.02, types=None)


def test_fields_of_a_real_dump_positions_and_columns_agree():
    traj = analysis.read(SPHERES)
    opts = FieldOptions(width=1.0, spacing=0.5)
    fp = compute_fields(traj, CELL, opts)
    fc = compute_fields(traj, CELL, opts.model_copy(update={"velocity": "columns"}))
    assert fp.n_samples == len(traj) - 1 and fc.n_samples == len(traj)
    bulk = (fp.z > fp.z[0] + 3e-3) & (fp.z < fp.z[-1] - 5e-3)
    phi = fp.packing[:, bulk]
    assert 0.45 < np.nanmean(phi) < 0.7
    # the volume in the field is the grains' volume, less what the kernel spreads past the grid
    frame = traj[0]
    total = (4 / 3 * np.pi * frame["radius"] ** 3).sum()
    box = frame.box
    g = fc.a[1] - fc.a[0], fc.z[1] - fc.z[0]
    cg_total = np.nansum(fc.packing) * (box[0, 1] - box[0, 0]) * g[0] * g[1]
    assert 0.8 * total < cg_total <= 1.0001 * total
    # both velocity estimates see the same flow (bottom sheared along x)
    both = np.isfinite(fp.velocity) & np.isfinite(fc.velocity) & (fp.packing > 0.3)
    corr = np.corrcoef(fp.velocity[both], fc.velocity[both])[0, 1]
    assert corr > 0.6  # instantaneous v against the mean over 1000 steps
    assert np.mean(fp.velocity[both]) == pytest.approx(np.mean(fc.velocity[both]), rel=0.5)


def test_field_options_and_frames_are_checked():
    traj = analysis.read(SPHERES)
    with pytest.raises(ValueError, match="width"):
        FieldOptions(width=0)
    with pytest.raises(ValueError, match="outside the trajectory"):
        compute_fields(traj, CELL, FieldOptions(frames=[0, 99]))
    with pytest.raises(ValueError, match="needs at least 2"):
        compute_fields(traj, CELL, FieldOptions(frames=[3]))
    f = compute_fields(traj, CELL, FieldOptions(frames=[0, 4, 8]))
    assert f.n_samples == 2 and f.meta["frames"] == [0, 4, 8]
    df = f.to_frame()
    assert list(df.columns[:2]) == ["y [m]", "z [m]"] and len(df) == f.a.size * f.z.size


def _frames_rotated(omega, dt_steps, timestep, n=400, seed=2):
    from analysis.io import Frame

    rng = np.random.default_rng(seed)
    r = rng.uniform(2e-3, 20e-3, n)
    th = rng.uniform(-np.pi, np.pi, n)
    z = rng.uniform(1e-3, 10e-3, n)
    box = np.array([[-0.025, 0.025], [-0.025, 0.025], [0.0, 0.02]])
    frames = []
    for k in range(3):
        t = th + omega * k * dt_steps * timestep
        data = {"id": np.arange(1, n + 1), "type": np.ones(n, int),
                "x": r * np.cos(t), "y": r * np.sin(t), "z": z,
                "radius": np.full(n, 1e-3)}
        frames.append(Frame(k * dt_steps, box, (False, False, False), data))
    return frames


def test_trajectory_of_a_rigid_rotation_gives_omega_and_no_shear():
    # compute_fields on frames: angles across ±π unwrap, ω = Δθ/Δt exactly
    omega, steps, timestep = 2.5, 1000, 1e-5
    frames = _frames_rotated(omega, steps, timestep)
    cell = CellParams("cylinder", 2e-3, timestep, angular_velocity=omega, axis=(0.0, 0.0))
    f = compute_fields(frames, cell, FieldOptions(width=1.0, spacing=1.0))
    assert f.n_samples == 2
    ok = np.isfinite(f.velocity)
    assert ok.sum() > 0.5 * ok.size
    np.testing.assert_allclose(f.velocity[ok], omega, rtol=1e-9)
    assert np.nanmax(f.shear_rate) < 1e-6 * omega


def test_trajectory_of_a_shear_across_the_periodic_x_boundary():
    from analysis.io import Frame

    rng = np.random.default_rng(4)
    n, g, dt_steps, timestep = 3000, 5.0, 100, 1e-4
    x = rng.uniform(0, 0.01, n)
    y = rng.uniform(0, 0.03, n)
    z = rng.uniform(0, 0.01, n)
    box = np.array([[0, 0.01], [0, 0.03], [0, 0.01]])
    frames = []
    for k in range(2):
        xs = (x + g * y * k * dt_steps * timestep) % 0.01  # wraps for large y
        frames.append(Frame(k * dt_steps, box, (True, False, False),
                            {"id": np.arange(1, n + 1), "x": xs, "y": y, "z": z,
                             "radius": np.full(n, 5e-4)}))
    cell = CellParams("straight", 1e-3, timestep, speed=1.0, types=None)
    f = compute_fields(frames, cell, FieldOptions(width=2.0, spacing=1.0, cutoff=3.0))
    inner = (f.a > 8e-3) & (f.a < 0.022)
    mid = (f.z > 3e-3) & (f.z < 7e-3)
    sel = np.ix_(inner, mid)
    # u = g y at the midpoints: the kernel's linear-field property on random grains
    np.testing.assert_allclose(f.rate_a[sel], g, rtol=0.1)
    assert np.nanmedian(f.velocity[sel] / (g * f.a[inner, None])) == pytest.approx(1, rel=0.02)


@pytest.mark.parametrize("cutoff", [3.0, 5.0])
def test_zone_width_profile_removes_the_kernel(cutoff):
    from analysis.fields import zone_width_profile

    # u = drive · erf profile of width w(z) = 1.5 + z/20, centre 20.2; c = 1.5
    drive, y0 = 0.02, 20.2

    def u(y, z):
        return drive * erf_u(y0, 1.5 + z / 20)(y, z)

    kernel = Kernel("gaussian", 1.5, cutoff)
    f = cg(u, kernel, offsets=[(0.25 * i, 0) for i in range(4)])
    table = zone_width_profile(f, drive)
    inner = table[(table["z [m]"] > 10) & (table["z [m]"] < 30)]
    assert inner["ok"].all() and len(inner) > 30
    np.testing.assert_allclose(inner["w [m]"], 1.5 + inner["z [m]"] / 20, rtol=2e-2)
    np.testing.assert_allclose(inner["y0 [m]"], y0, atol=1e-3)
    # falling profile (moving side at low y): fitted as 1 − D, same width
    g = cg(lambda y, z: drive - u(y, z), kernel, offsets=[(0.25 * i, 0) for i in range(4)])
    np.testing.assert_allclose(zone_width_profile(g, drive)["w [m]"], table["w [m]"],
                               rtol=1e-6)
    with pytest.raises(ValueError, match="drive = 0"):
        zone_width_profile(f, 0)


def test_multisphere_rods_count_their_true_volume():
    # a lattice of rigid rods along x (4 spheres of radius 0.5, 0.5 apart; one rod per
    # 3.5 × 1.2 × 1.2 cell): φ in the interior is the union volume of a rod over the cell
    # volume, not the sum of its overlapping spheres (which is 31 % more)
    from analysis.io import Frame

    r, gap, lx, s = 0.5, 0.5, 3.5, 1.2  # a body shorter than half the box (unwrapping)
    yz = np.stack(np.meshgrid(np.arange(30) * s, np.arange(30) * s, indexing="ij"),
                  -1).reshape(-1, 2)
    n_b = len(yz)
    xs = 0.3 + gap * np.arange(4)
    pos = np.column_stack([np.tile(xs, n_b), np.repeat(yz[:, 0], 4), np.repeat(yz[:, 1], 4)])
    mol = np.repeat(np.arange(1, n_b + 1), 4)
    data = {"id": np.arange(1, 4 * n_b + 1), "mol": mol, "x": pos[:, 0], "y": pos[:, 1],
            "z": pos[:, 2], "radius": np.full(4 * n_b, r), "vx": np.zeros(4 * n_b),
            "vy": np.zeros(4 * n_b)}
    box = np.array([[0.0, lx], [0.0, 30 * s], [0.0, 30 * s]])
    frame = Frame(0, box, (True, False, False), data)
    cell = CellParams("straight", 1.0, 1.0, speed=1.0, types=None)
    f = compute_fields([frame], cell, FieldOptions(width=s, cutoff=5.0, spacing=0.3,
                                                   velocity="columns"))
    sphere = 4 / 3 * math.pi * r**3
    lens = math.pi * (4 * r + gap) * (2 * r - gap) ** 2 / 12  # two spheres' overlap
    union = 4 * sphere - 3 * lens
    inner = np.ix_((f.a > 8) & (f.a < 26), (f.z > 8) & (f.z < 26))
    np.testing.assert_allclose(f.packing[inner], union / (lx * s * s), rtol=1e-5)
    assert 4 * sphere / union > 1.3  # what counting the spheres alone would give


def test_bulk_zone_recovers_a_quarter_circle_and_the_bed_height():
    from analysis.band import quarter_circle
    from analysis.fields import bulk_zone

    # a bed of 30 lattice rows (step at z = −0.5 and 29.5: H = 30) whose zone width follows
    # w = 3 · quarter_circle(z/H) (floored at 0.3 so the erf stays resolvable on the grid)
    drive, y0, w_top, h = 0.02, 20.2, 3.0, 30.0

    def u(y, z):
        return drive * erf_u(y0, np.maximum(w_top * quarter_circle((z + 0.5) / h), 0.3))(y, z)

    samples = []
    for k in range(4):
        y, z = np.meshgrid(np.arange(0, L, S) + k / 4, np.arange(0, h, S), indexing="ij")
        y, z = y.ravel(), z.ravel()
        samples.append((y, z, np.full(y.size, V), u(y, z)))
    f = fields_from_samples(samples, grid(), Kernel("gaussian", 1.0, 3.0), "straight",
                            length=S)
    bz = bulk_zone(f, drive, z_bottom=-0.5)
    assert bz.height == pytest.approx(h, abs=0.05)
    assert bz.w_top == pytest.approx(w_top, rel=0.02)
    upper = bz.table[bz.table["z_over_H"].between(0.2, 0.9)]
    assert len(upper) > 20
    np.testing.assert_allclose(upper["w_over_w_top"], upper["quarter_circle"], atol=0.03)
    assert bz.rms < 0.05
    # a linear w(z) is no quarter circle: the rms deviation says so
    lin = [(y_, z_, v_, drive * erf_u(y0, 0.3 + 2.7 * (z_ + 0.5) / h)(y_, z_))
           for y_, z_, v_, _ in samples]
    bl = bulk_zone(fields_from_samples(lin, grid(), Kernel("gaussian", 1.0, 3.0), "straight",
                                       length=S), drive, z_bottom=-0.5)
    assert bl.rms > 2 * bz.rms and bl.rms > 0.08
