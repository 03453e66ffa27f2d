"""The last coarse-to-fine level on fine cells: what it queries, and that it meshes like dense."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_core.errors import InvalidValueError
from splice_neural.meshing.analytic import Box, Cylinder, Sphere, union_of
from splice_neural.meshing.coarse_to_fine import coarse_to_fine_logits
from splice_neural.meshing.corner_grid import dense_logits
from splice_neural.meshing.fine_cells import CellIndex, corner_offsets, fine_cells_of

H128 = 1.1 / 128


def chair_like(width: float):
    """A seat, a back and a thin leg: flat, curved-free and thin surfaces together."""
    return union_of(
        [
            Box(center=(0.0, 0.0, 0.0), half_extents=(0.3, 0.03, 0.3)),
            Box(center=(0.0, 0.25, -0.27), half_extents=(0.28, 0.22, 0.025)),
            Cylinder(center=(0.2, -0.25, 0.2), radius=0.015, half_height=0.22),
            Sphere(center=(-0.15, -0.3, -0.1), radius=0.08),
        ],
        width=width,
    )


def straddling_cells(volume: np.ndarray) -> np.ndarray:
    """(n, m, l) bool: cells whose corners lie on both sides of 0 (> 0 and <= 0)."""
    inside = volume > 0
    n, m, l = (size - 1 for size in volume.shape)
    corners = [inside[a : a + n, b : b + m, c : c + l] for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    return np.logical_or.reduce(corners) & ~np.logical_and.reduce(corners)


def all_corners_evaluated(evaluated: np.ndarray) -> np.ndarray:
    n, m, l = (size - 1 for size in evaluated.shape)
    return np.logical_and.reduce(
        [evaluated[a : a + n, b : b + m, c : c + l] for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    )


def test_corner_offsets_and_the_fine_cells_of_a_coarse_cell() -> None:
    shape = (5, 7, 9)
    offsets = corner_offsets(shape)
    grid = np.arange(np.prod(shape)).reshape(shape)
    assert sorted(offsets) == sorted(int(v) for v in grid[:2, :2, :2].reshape(-1))
    coarse = np.zeros((2, 3, 4), dtype=bool)
    coarse[1, 2, 3] = True
    cells = fine_cells_of(coarse, shape)
    expected = {int(grid[2 + a, 4 + b, 6 + c]) for a in (0, 1) for b in (0, 1) for c in (0, 1)}
    assert set(cells.tolist()) == expected


def test_cells_touching_a_sample_are_the_eight_around_it_inside_the_grid() -> None:
    shape = (4, 5, 6)
    grid = np.arange(np.prod(shape)).reshape(shape)
    index = CellIndex(shape)
    middle = index.touching(np.array([grid[1, 2, 1]]))
    assert set(middle.tolist()) == {int(grid[1 - a, 2 - b, 1 - c]) for a in (0, 1) for b in (0, 1) for c in (0, 1)}
    assert index.touching(np.array([grid[3, 0, 5]])).tolist() == [int(grid[2, 0, 4])]
    assert index.touching(np.array([grid[0, 0, 0]])).tolist() == [0]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 4), st.integers(0, 5)), min_size=1, max_size=12))
def test_cells_touching_matches_the_definition(samples) -> None:
    """Against the definition on coordinates: every cell (all coordinates within the
    grid's cells) one of whose 8 corners is a given sample."""
    shape = (4, 5, 6)
    flat = np.array([np.ravel_multi_index(s, shape) for s in samples])
    expected = set()
    for i, j, k in samples:
        for a in (0, 1):
            for b in (0, 1):
                for c in (0, 1):
                    cell = (i - a, j - b, k - c)
                    if all(0 <= x < n - 1 for x, n in zip(cell, shape, strict=True)):
                        expected.add(int(np.ravel_multi_index(cell, shape)))
    index = CellIndex(shape)
    assert index.touching(flat).tolist() == sorted(expected)
    assert index.unique(np.array([5, 3, 5, 0])).tolist() == [0, 3, 5]


@pytest.mark.parametrize("resolution", [64, 128])
def test_fine_cells_match_whole_coarse_cells_and_dense_with_fewer_queries(resolution: int) -> None:
    field = chair_like(width=H128)
    dense = dense_logits(field, resolution)
    whole = coarse_to_fine_logits(field, resolution, fine_band=None)
    fine = coarse_to_fine_logits(field, resolution)
    np.testing.assert_array_equal(fine.volume > 0, dense.volume > 0)
    np.testing.assert_array_equal(whole.volume > 0, dense.volume > 0)
    np.testing.assert_array_equal(fine.volume[fine.evaluated], dense.volume[fine.evaluated])
    assert fine.queries == np.count_nonzero(fine.evaluated)
    assert fine.queries < whole.queries


def test_every_cell_the_surface_crosses_has_all_corners_queried() -> None:
    """What marching cubes needs to place every vertex as on a dense grid."""
    fine = coarse_to_fine_logits(chair_like(width=H128), 128)
    crossed = straddling_cells(fine.volume)
    assert crossed.sum() > 1000
    assert all_corners_evaluated(fine.evaluated)[crossed].all()


def test_following_fine_cells_closes_what_the_seeds_leave_open() -> None:
    """Plain MISE (no bands) seeds only the cells the interpolated surface crosses; on
    the thin plate that leaves holes, which following on fine cells closes."""
    field = union_of(
        [
            Box(center=(0.0, 0.0, 0.0), half_extents=(0.35, 0.012, 0.3)),
            Cylinder(center=(0.1, -0.2, 0.1), radius=0.012, half_height=0.2),
        ],
        width=H128,
    )
    dense = dense_logits(field, 128).volume > 0
    plain = {"band": 0.0, "dilation": 0, "slope_band": 0.0, "fine_band": 0.0}
    seeds_only = coarse_to_fine_logits(field, 128, follow_surface=False, **plain)
    followed = coarse_to_fine_logits(field, 128, **plain)
    assert np.count_nonzero((seeds_only.volume > 0) != dense) > 0
    np.testing.assert_array_equal(followed.volume > 0, dense)
    assert (followed.evaluated | ~seeds_only.evaluated).all()  # following only adds


@settings(max_examples=8, deadline=None)
@given(center=st.tuples(*(st.floats(-0.15, 0.15),) * 3), radius=st.floats(0.05, 0.3))
def test_random_spheres_on_fine_cells_match_dense(center, radius) -> None:
    field = union_of([Sphere(center=center, radius=radius)], width=1.1 / 64)
    dense = dense_logits(field, 64)
    fine = coarse_to_fine_logits(field, 64, coarse_resolution=16)
    np.testing.assert_array_equal(fine.volume > 0, dense.volume > 0)
    assert all_corners_evaluated(fine.evaluated)[straddling_cells(fine.volume)].all()


@pytest.mark.parametrize("bad", [{"fine_band": -0.1}, {"fine_band": float("nan")}])
def test_bad_settings_are_refused(bad: dict) -> None:
    with pytest.raises(InvalidValueError):
        coarse_to_fine_logits(chair_like(width=H128), 64, **bad)
