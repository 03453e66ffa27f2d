"""Whole-shape and per-part occupancy; encoder voxel grids."""

from __future__ import annotations

import numpy as np
import pytest
from splice_data_testlib import box, boxes_mesh

from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS, grid_centers
from splice_neural.data.occupancy import assign_nearest_part, part_occupancy, shape_occupancy
from splice_neural.data.part_voxels import occupancy_centroid, part_voxel_grid
from splice_neural.data.segmented_mesh import SegmentedMesh
from splice_neural.data.voxelize import sample_triangles_dense


def _split_box_patches() -> SegmentedMesh:
    """One closed, finely tessellated box cut into two open patches at x = 0 (PSB style)."""
    import trimesh

    m = trimesh.creation.box((0.8, 0.4, 0.4))
    for _ in range(3):
        m = m.subdivide()
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    part = (v[f].mean(axis=1)[:, 0] > 0).astype(int)
    return SegmentedMesh(v, f, part, ["left", "right"], source="test:patches")


@pytest.mark.parametrize("method", ["winding", "flood", "auto"])
def test_methods_agree_on_closed_box(method):
    mesh = boxes_mesh([((-0.3, -0.2, -0.1), (0.3, 0.2, 0.1))])
    occ, shell = shape_occupancy(mesh, OCCUPANCY_BOUNDS, 24, method=method, include_surface=False)
    c = grid_centers(OCCUPANCY_BOUNDS, 24)
    truth = np.all(np.abs(c) < [0.3, 0.2, 0.1], axis=-1)
    off = ~shell
    assert np.array_equal(occ[off], truth[off])


def test_nearest_rule_partitions_patch_shape():
    mesh = _split_box_patches()
    grids = part_occupancy(mesh, OCCUPANCY_BOUNDS, 24)  # patches are open: nearest rule
    assert grids.shape == (2, 24, 24, 24)
    assert not np.any(grids[0] & grids[1])  # disjoint
    c = grid_centers(OCCUPANCY_BOUNDS, 24)
    # the x = +/-0.4 end caps belong to one part each; interior near each cap follows
    left_inside = grids[0] & (np.abs(c[..., 1]) < 0.1) & (np.abs(c[..., 2]) < 0.1)
    assert left_inside.any() and np.all(c[left_inside][:, 0] < 0.05)
    union = grids.any(axis=0)
    whole, _ = shape_occupancy(mesh, OCCUPANCY_BOUNDS, 24)
    assert np.array_equal(union, whole)


def test_independent_rule_for_closed_parts_allows_overlap():
    mesh = boxes_mesh([((-0.4, -0.1, -0.1), (0.1, 0.1, 0.1)), ((-0.1, -0.1, -0.1), (0.4, 0.1, 0.1))])
    grids = part_occupancy(mesh, OCCUPANCY_BOUNDS, 20, part_rule="auto")
    assert np.any(grids[0] & grids[1])  # the shared slab is in both
    nearest = part_occupancy(mesh, OCCUPANCY_BOUNDS, 20, part_rule="nearest")
    assert not np.any(nearest[0] & nearest[1])


def test_voxels_as_near_to_two_parts_go_to_the_lower_index_whatever_the_rounding():
    """Issue 18: two parts sharing a face (coincident labelled points) split the interior
    the same way when the coordinates differ only in their last bits."""
    centres = grid_centers(OCCUPANCY_BOUNDS, 16)
    occupancy = (np.abs(centres) < 0.3).all(axis=-1)
    shared = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 7), np.linspace(-0.3, 0.3, 7), [0.0]), -1).reshape(-1, 3)
    points = np.concatenate([shared, shared, [[0, 0, -0.3]], [[0, 0, 0.3]]])
    part = np.array([0] * len(shared) + [1] * len(shared) + [0, 1])
    rng = np.random.default_rng(0)
    splits = [
        assign_nearest_part(occupancy, OCCUPANCY_BOUNDS, points + rng.normal(0, 1e-9, points.shape), part, 2)
        for _ in range(4)
    ]
    for grids in splits[1:]:
        assert np.array_equal(grids, splits[0])
    assert not np.any(splits[0][0] & splits[0][1]) and np.array_equal(splits[0].any(axis=0), occupancy)
    tied = occupancy & (np.abs(centres[..., 2]) < 0.1)  # nearer the shared face than either cap
    assert splits[0][0][tied].all()


def test_thin_part_keeps_voxels():
    """A zero-thickness sheet (single-sided quad) still occupies its surface voxels."""
    v0, f0 = box((-0.3, -0.3, -0.3), (0.3, 0.3, 0.3))
    sheet_v = np.array([[-0.2, 0.4, -0.2], [0.2, 0.4, -0.2], [0.2, 0.4, 0.2], [-0.2, 0.4, 0.2]])
    sheet_f = np.array([[0, 1, 2], [0, 2, 3]]) + 8
    mesh = SegmentedMesh(
        np.concatenate([v0, sheet_v]), np.concatenate([f0, sheet_f]), [0] * 12 + [1] * 2, ["body", "sheet"]
    )
    grids = part_occupancy(mesh, OCCUPANCY_BOUNDS, 16)
    assert grids[1].sum() > 0 and grids[0].sum() > grids[1].sum()


@pytest.mark.parametrize("resolution", [16, 32, 256])
def test_part_voxel_grid_centred_and_scaled(resolution):
    lo, hi = np.array([-0.1, -0.05, -0.2]), np.array([0.1, 0.05, 0.2])
    mesh = boxes_mesh([(lo, hi)])
    occ = part_occupancy(mesh, OCCUPANCY_BOUNDS, 32)[0]
    centroid = occupancy_centroid(occ, OCCUPANCY_BOUNDS)
    np.testing.assert_allclose(centroid, 0, atol=0.02)
    dense, _ = sample_triangles_dense(mesh.vertices, mesh.faces, 0.5 / resolution)
    grid = part_voxel_grid(occ, OCCUPANCY_BOUNDS, dense, centroid, resolution)
    assert grid.shape == (resolution,) * 3 and grid.dtype == bool
    idx = np.argwhere(grid)
    size = 1.0 / resolution
    extent = (idx.max(0) - idx.min(0) + 1) * size
    voxel_occ = float(OCCUPANCY_BOUNDS[1, 0] - OCCUPANCY_BOUNDS[0, 0]) / 32
    # the box (0.2 x 0.1 x 0.4) is covered, give or take a voxel of either grid per side
    assert np.all(np.abs(extent - (hi - lo)) <= 2 * (size + voxel_occ) + 1e-9)
    middle = (idx.min(0) + idx.max(0) + 1) / 2 * size - 0.5
    np.testing.assert_allclose(middle + centroid, (lo + hi) / 2, atol=size + voxel_occ)
    inner = np.floor((np.array([0.0, 0.0, 0.0]) - centroid + 0.5) / size).astype(int)
    assert grid[tuple(inner)]  # solid, not just a shell
