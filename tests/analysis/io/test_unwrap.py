"""Periodic unwrapping: image flags against frame-to-frame minimum image."""

from __future__ import annotations

import datafiles as D
import numpy as np
import pytest

import analysis
from analysis.io import Frame, unwrap


def _displacements(pairs):
    """Unwrapped positions of every frame minus those of the first (ids of the first frame)."""
    (f0, u0), *rest = list(pairs)
    out = []
    for f, u in rest:
        np.testing.assert_array_equal(f["id"], f0["id"])
        out.append(u - u0)
    return np.array(out)


def test_image_flags_equal_minimum_image_on_shipped_dump():
    traj = analysis.read(D.SPHERES)
    by_image = _displacements(unwrap(traj, method="image"))
    by_min = _displacements(traj.unwrapped(method="minimum_image"))
    # grains crossed the periodic x boundary during the run
    ix = np.array([f["ix"] for f in traj])
    assert np.any(ix != ix[0])
    assert np.max(np.abs(by_image[..., 0])) > traj[0].lengths[0]
    np.testing.assert_allclose(by_min, by_image, rtol=0, atol=1e-15)


def test_auto_uses_image_flags_when_present():
    traj = analysis.read(D.SPHERES)
    for (f, u), g in zip(traj.unwrapped(), traj, strict=True):
        np.testing.assert_array_equal(u, g.positions(unwrapped=True))
        assert f.timestep == g.timestep


def test_minimum_image_on_dump_without_image_flags_matches_the_other_dump():
    # the one-file-per-frame dump has no ix iy iz (scaled positions, 6 digits)
    pattern = analysis.read(D.SPHERES_PATTERN)
    disp = _displacements(pattern.unwrapped())
    plain = analysis.read(D.SPHERES)[::2]
    ref = _displacements(unwrap(plain, method="image"))
    assert np.max(np.abs(disp[..., 0])) > pattern[0].lengths[0]
    np.testing.assert_allclose(disp, ref, rtol=0, atol=2e-7)


def _frame(ts, ids, x, length=1.0):
    ids = np.asarray(ids)
    x = np.asarray(x, dtype=float)
    zeros = np.zeros_like(x)
    return Frame(ts, [[0, length], [0, length], [0, length]], (True, True, False),
                 {"id": ids, "x": x, "y": zeros, "z": zeros})


def test_ids_appearing_and_disappearing():
    frames = [
        _frame(0, [1, 2], [0.95, 0.5]),
        _frame(1, [1, 2, 3], [0.05, 0.6, 0.9]),  # 1 crossed +x; 3 appears
        _frame(2, [1, 3], [0.15, 0.1]),  # 2 gone; 3 crossed +x
        _frame(3, [1, 2, 3], [0.25, 0.2, 0.2]),  # 2 is back: restarts from wrapped
    ]
    got = [u[:, 0] for _, u in unwrap(frames, method="minimum_image")]
    np.testing.assert_allclose(got[0], [0.95, 0.5])
    np.testing.assert_allclose(got[1], [1.05, 0.6, 0.9])
    np.testing.assert_allclose(got[2], [1.15, 1.1])
    np.testing.assert_allclose(got[3], [1.25, 0.2, 1.2])


def test_non_periodic_axis_is_not_unwrapped():
    a = Frame(0, [[0, 1]] * 3, (False, False, False),
              {"id": np.array([1]), "x": np.array([0.95]), "y": np.zeros(1), "z": np.zeros(1)})
    b = Frame(1, [[0, 1]] * 3, (False, False, False),
              {"id": np.array([1]), "x": np.array([0.05]), "y": np.zeros(1), "z": np.zeros(1)})
    got = [u[0, 0] for _, u in unwrap([a, b], method="minimum_image")]
    np.testing.assert_allclose(got, [0.95, 0.05])


def test_insertion_dump_unwraps_with_changing_counts():
    traj = analysis.read(D.INSERT)
    img = {f.timestep: u for f, u in unwrap(traj, method="image")}
    assert [f.n for f in traj] == list(D.INSERT_COUNTS)
    for f, u in unwrap(traj, method="minimum_image"):
        assert u.shape == (f.n, 3)
        # grains are inserted inside the box (ix = 0), so both methods agree absolutely
        np.testing.assert_allclose(u, img[f.timestep], rtol=0, atol=1e-15)


def test_bad_method():
    with pytest.raises(ValueError, match="image, minimum_image"):
        list(unwrap(analysis.read(D.SPHERES), method="fast"))
