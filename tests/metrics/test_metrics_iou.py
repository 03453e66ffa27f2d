import math

import numpy as np
import pytest

from splice_neural.metrics import (
    ghost_fraction,
    grid_points,
    iou,
    iou_of_functions,
    leakage,
    occupancy_grid,
    untouched_region,
)


def _box(lo, hi, n=8):
    g = np.zeros((n, n, n), dtype=bool)
    g[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = True
    return g


def test_iou_of_known_boxes():
    a = _box((0, 0, 0), (4, 4, 4))
    b = _box((2, 2, 2), (6, 6, 6))
    assert iou(a, b) == pytest.approx(8 / 120)
    assert iou(a, a) == 1.0
    assert iou(a, ~a) == 0.0
    empty = np.zeros_like(a)
    assert iou(empty, empty) == 1.0


def test_iou_checks_inputs():
    with pytest.raises(TypeError):
        iou(np.zeros((2, 2, 2)), np.zeros((2, 2, 2), dtype=bool))
    with pytest.raises(ValueError):
        iou(np.zeros((2, 2, 2), dtype=bool), np.zeros((2, 2, 3), dtype=bool))


def test_grid_points_are_cell_centres():
    pts = grid_points([[0, 0, 0], [1, 2, 4]], resolution=2)
    assert pts.shape == (8, 3)
    np.testing.assert_allclose(pts[0], [0.25, 0.5, 1.0])
    np.testing.assert_allclose(pts[1], [0.25, 0.5, 3.0])  # z varies fastest
    np.testing.assert_allclose(pts[-1], [0.75, 1.5, 3.0])


def test_iou_of_half_spaces():
    bounds = [[-1, -1, -1], [1, 1, 1]]
    # 64 cells over [-1, 1]: x < 0 holds 32 slabs, x < 0.5 holds 48 slabs.
    value = iou_of_functions(lambda p: p[:, 0] < 0, lambda p: p[:, 0] < 0.5, bounds)
    assert value == pytest.approx(2 / 3)


def test_occupancy_grid_threshold_and_chunks():
    bounds = [[0, 0, 0], [1, 1, 1]]
    grid = occupancy_grid(lambda p: p[:, 2], bounds, resolution=4, threshold=0.5, chunk_size=7)
    assert grid.shape == (4, 4, 4) and grid.dtype == bool
    assert grid[:, :, 2:].all() and not grid[:, :, :2].any()
    with pytest.raises(ValueError):
        occupancy_grid(lambda p: p[:1, 0], bounds, resolution=2)


def test_leakage_hand_made():
    region = _box((0, 0, 0), (2, 2, 2), n=4)  # 8 voxels
    before = region.copy()
    after = before.copy()
    after[0, 0, 0] = False  # one voxel vanished inside the region
    after[3, 3, 3] = True  # change outside the region is ignored
    assert leakage(before, after, region) == pytest.approx(1 / 8)
    assert leakage(before, before, region) == 0.0
    # growth counts too, and can exceed 1
    big_region = np.ones((4, 4, 4), dtype=bool)
    assert leakage(before, np.ones_like(before), big_region) == pytest.approx(56 / 8)
    assert math.isnan(leakage(np.zeros_like(before), after, region))


def test_untouched_region_excludes_edited_volume():
    u = _box((0, 0, 0), (4, 8, 8))
    e0 = _box((4, 0, 0), (8, 8, 8))
    e1 = _box((3, 0, 0), (5, 8, 8))  # edited part moved into the untouched slab
    m0 = untouched_region(u, e0, e1, margin=0)
    assert m0.sum() == 3 * 64 and m0[:3].all()
    m1 = untouched_region(u, e0, e1, margin=1)
    assert m1.sum() == 2 * 64 and m1[:2].all()


def test_ghost_fraction_hand_made():
    e0 = _box((0, 0, 0), (2, 2, 2), n=4)  # part before the edit: 8 voxels
    e1 = _box((1, 0, 0), (3, 2, 2), n=4)  # moved by one voxel along x
    other = np.zeros_like(e0)
    other[0, 0, 0] = True  # another part covers one vacated voxel
    final = e1 | other
    # vacated R = e0 \ final = x-slab 0 minus (0,0,0): 3 voxels
    decoded = final.copy()
    assert ghost_fraction(decoded, e0, final) == 0.0
    decoded[0, 1, 1] = True
    assert ghost_fraction(decoded, e0, final) == pytest.approx(1 / 3)
    assert ghost_fraction(decoded | e0, e0, final) == 1.0
    assert math.isnan(ghost_fraction(decoded, e0, e0))
