"""The z-buffer rasterizer: coverage and depth order."""

from __future__ import annotations

import numpy as np

from splice_neural.render.rasterize import rasterize


def test_triangle_covers_its_area() -> None:
    xy = np.array([[10.0, 10.0], [90.0, 10.0], [10.0, 70.0]])
    ids = rasterize(xy, np.ones(3), np.array([[0, 1, 2]]), 100, 80)
    assert ids.shape == (80, 100)
    assert abs(np.count_nonzero(ids == 0) - 0.5 * 80 * 60) < 80  # about one pixel per edge step
    assert ids[15, 15] == 0 and ids[65, 85] == -1


def test_nearer_face_wins_whatever_the_order() -> None:
    square = np.array([[0.0, 0.0], [64.0, 0.0], [64.0, 64.0], [0.0, 64.0]])
    xy = np.concatenate([square, square])
    depth = np.array([2.0] * 4 + [1.0] * 4)
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    for order in (faces, faces[::-1]):
        ids = rasterize(xy, depth, order, 64, 64)
        near = {i for i, f in enumerate(order) if f[0] >= 4}
        assert set(np.unique(ids)) == near


def test_big_and_offscreen_triangles() -> None:
    xy = np.array(
        [
            [-500.0, -500.0],
            [900.0, -500.0],
            [-500.0, 900.0],
            [1e4, 1e4],
            [1e4 + 5, 1e4],
            [1e4, 1e4 + 5],
        ]
    )
    ids = rasterize(xy, np.ones(6), np.array([[0, 1, 2], [3, 4, 5]]), 50, 40)
    assert (ids == 0).all()
    assert (rasterize(xy, -np.ones(6), np.array([[0, 1, 2]]), 50, 40) == -1).all()  # behind camera
