"""Generalized winding numbers, flood fill, soup repair."""

from __future__ import annotations

import numpy as np
from splice_data_testlib import box

from splice_neural.data.cell_grid import grid_centers
from splice_neural.data.mesh_repair import drop_duplicate_faces, is_closed, orient_outward
from splice_neural.data.voxelize import flood_fill_occupancy
from splice_neural.data.winding import solid_angles, winding_numbers, winding_numbers_exact


def _two_boxes():
    v0, f0 = box((-0.5, -0.5, -0.5), (0.0, 0.5, 0.5))
    v1, f1 = box((-0.2, -0.2, -0.2), (0.4, 0.2, 0.2))  # interpenetrates the first
    return np.concatenate([v0, v1]), np.concatenate([f0, f1 + 8])


def test_solid_angle_sign_and_total():
    v, f = box((0, 0, 0), (1, 1, 1))
    omega = solid_angles(np.array([[0.5, 0.5, 0.5], [3.0, 0.5, 0.5]]), v[f])
    np.testing.assert_allclose(omega.sum(axis=1), [4 * np.pi, 0.0], atol=1e-9)


def test_exact_and_fast_agree_on_interpenetrating_boxes():
    v, f = _two_boxes()
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.7, 0.7, (400, 3))
    exact = winding_numbers_exact(v, f, q)
    fast = winding_numbers(v, f, q, leaf_size=2)  # force a deep tree on 24 triangles
    assert np.abs(exact - fast).max() < 0.05
    in0 = np.all((q > [-0.5, -0.5, -0.5]) & (q < [0, 0.5, 0.5]), axis=1)
    in1 = np.all((q > [-0.2, -0.2, -0.2]) & (q < [0.4, 0.2, 0.2]), axis=1)
    np.testing.assert_allclose(exact, in0.astype(float) + in1, atol=1e-9)
    assert np.array_equal(fast >= 0.5, in0 | in1)


def test_open_box_still_inside():
    """A box with one face missing: w ~ 1 - (solid angle of the hole)/4pi inside."""
    v, f = box((0, 0, 0), (1, 1, 1))
    open_f = f[2:]  # drop the z=0 face
    w = winding_numbers_exact(v, open_f, np.array([[0.5, 0.5, 0.7], [0.5, 0.5, -0.5]]))
    assert w[0] > 0.7 and abs(w[1]) < 0.3


def test_flood_fill_box_and_leak():
    bounds = np.array([[-0.55] * 3, [0.55] * 3])
    v, f = box((-0.3, -0.3, -0.3), (0.3, 0.3, 0.3))
    occ, shell = flood_fill_occupancy(v, f, bounds, 16)
    c = grid_centers(bounds, 16)
    truth = np.all(np.abs(c) < 0.3, axis=-1)
    assert np.all(occ[truth])  # every centre inside the box is filled
    assert not occ[0, 0, 0] and shell.sum() < occ.sum()
    occ_open, _ = flood_fill_occupancy(v, f[2:], bounds, 16)  # open box leaks
    assert occ_open.sum() < occ.sum()


def test_repair_inverted_and_two_sided_components():
    v, f = _two_boxes()
    assert not is_closed(v, f[:-1]) and is_closed(v, f)
    inverted = f.copy()
    inverted[12:] = inverted[12:, ::-1]  # second box inside-out
    assert not is_closed(v, np.concatenate([f, f[:, ::-1]]))
    fixed = orient_outward(v, inverted)
    q = np.array([[0.3, 0.0, 0.0]])  # inside the second box only
    assert winding_numbers_exact(v, inverted, q)[0] < -0.9
    assert winding_numbers_exact(v, fixed, q)[0] > 0.9
    two_sided = np.concatenate([f, f[:, ::-1]])  # every face plus its reversed copy
    assert abs(winding_numbers_exact(v, two_sided, q)[0]) < 1e-9
    dedup = drop_duplicate_faces(v, two_sided)
    assert len(dedup) == len(f)
    assert winding_numbers_exact(v, orient_outward(v, dedup), q)[0] > 0.9


def test_orient_consistently_fixes_random_flips_and_two_sided_soups():
    import trimesh

    from splice_neural.data.mesh_repair import orient_consistently

    sphere = trimesh.creation.icosphere(2)
    v, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    rng = np.random.default_rng(3)
    messy = f.copy()
    flip = rng.random(len(f)) < 0.4
    messy[flip] = messy[flip][:, ::-1]
    centre = np.zeros((1, 3))
    assert abs(winding_numbers_exact(v, messy, centre)[0] - 1) > 0.1
    fixed = orient_consistently(v, messy)
    assert is_closed(v, fixed)
    np.testing.assert_allclose(winding_numbers_exact(v, fixed, centre), 1.0, atol=1e-9)
    inside_out = orient_consistently(v, f[:, ::-1])  # whole surface inverted
    np.testing.assert_allclose(winding_numbers_exact(v, inside_out, centre), 1.0, atol=1e-9)
    # two-sided copy with the copies in random order: dedupe keeps arbitrary copies
    both = np.concatenate([f, f[:, ::-1]])[rng.permutation(2 * len(f))]
    repaired = orient_consistently(v, drop_duplicate_faces(v, both))
    np.testing.assert_allclose(winding_numbers_exact(v, repaired, centre), 1.0, atol=1e-9)


def test_agreement_script_on_a_real_psb_shape():
    from splice_data_testlib import REAL_DATA

    from splice_neural.data.occupancy_agreement import compare_methods

    r = compare_methods(__import__("pathlib").Path(f"{REAL_DATA}/chair/train/psb_101.npz"), 16)
    assert r["disagree_offshell"] == 0.0  # closed PSB surface: both methods agree
    assert 0 < r["disagree_all"] < 0.1 and r["occupied_flood"] > r["occupied_winding"] > 0
