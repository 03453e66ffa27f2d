"""Sub-voxel targets: signed distance grids put the surface between cell centres."""

import numpy as np
import pytest
import trimesh

from splice_core.errors import ShapeDataError
from splice_neural.data.distance_grid import interpolate_distance
from splice_neural.data.record import build_record, load_record, occupancy_at, sample_training_points, save_record
from splice_neural.data.record_query import occupancy_under_transforms
from splice_neural.data.segmented_mesh import SegmentedMesh

TILT = np.radians(17.0)


def _tilted_slab_mesh() -> tuple[SegmentedMesh, np.ndarray, np.ndarray]:
    """A slab tilted about x, and a box beside it; returns the mesh and the slab's plane (normal, offset)."""
    rotation = trimesh.transformations.rotation_matrix(TILT, [1, 0, 0])
    slab = trimesh.creation.box(extents=(0.6, 0.12, 0.5), transform=rotation)
    block = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    block.apply_translation((0.0, 0.3, 0.0))
    vertices = np.concatenate([slab.vertices, block.vertices])
    faces = np.concatenate([slab.faces, block.faces + len(slab.vertices)])
    face_part = np.concatenate([np.zeros(len(slab.faces), int), np.ones(len(block.faces), int)])
    mesh = SegmentedMesh(vertices, faces, face_part, ["slab", "block"], "test", "test:tilted-slab")
    normal = rotation[:3, :3] @ np.array([0.0, 1.0, 0.0])
    return mesh, normal, 0.06


@pytest.fixture(scope="module")
def record():
    mesh, _, _ = _tilted_slab_mesh()
    return build_record(mesh, voxel_resolution=8, occupancy_resolution=24, n_surface=2048, distance_grids=True)


def test_sign_at_cell_centres_is_the_occupancy_away_from_the_surface(record):
    g = record.occupancy_resolution
    cell = 1.1 / g
    centres = np.stack(np.meshgrid(*[np.arange(g)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(float)
    for p in range(record.n_parts):
        values = interpolate_distance(record.distance_grids[p], centres)
        occupied = record.occupancy_grids[p].reshape(-1)
        far = np.abs(values) >= cell  # within a cell of the surface the normals may correct the grid
        np.testing.assert_array_equal(values[far] < 0, occupied[far])
        assert np.mean((values < 0) == occupied) > 0.97


def test_the_interpolated_surface_is_finer_than_the_voxels(record):
    _, normal, half = _tilted_slab_mesh()
    rng = np.random.default_rng(0)
    # points in a band around the slab's upper and lower faces, away from its edges
    base = rng.uniform([-0.2, 0, -0.15], [0.2, 0, 0.15], size=(20000, 2 * 1 + 1))
    offsets = rng.uniform(-1.5, 1.5, size=len(base)) * (1.1 / 24)  # ±1.5 cells of the 24³ grid
    side = rng.choice([-1.0, 1.0], size=len(base))
    points = base - (base @ normal)[:, None] * normal + (side * half + offsets)[:, None] * normal
    truth = np.abs(points @ normal) < half
    voxel, _ = occupancy_at(record, points)
    subvoxel, _ = occupancy_at(record, points, use_distance=True)
    voxel_error, subvoxel_error = (voxel != truth).mean(), (subvoxel != truth).mean()
    # measured: a 0.20 staircase error in this band, none with distances (tangent planes of outward normals)
    assert voxel_error > 0.1 and subvoxel_error < 0.02, (voxel_error, subvoxel_error)


def test_distance_targets_follow_transforms(record):
    rng = np.random.default_rng(1)
    points = rng.uniform(-0.5, 0.5, size=(5000, 3))
    transforms = np.tile(np.eye(4), (record.n_parts, 1, 1))
    transforms[0, :3, :3] = trimesh.transformations.rotation_matrix(0.4, [0, 0, 1])[:3, :3] * 1.2
    transforms[0, :3, 3] = (0.05, -0.02, 0.0)
    moved = points @ transforms[0, :3, :3].T + transforms[0, :3, 3]
    common = dict(part_boxes=record.distance_boxes, distance_grids=record.distance_grids)
    before = occupancy_under_transforms(record.occupancy_grids, record.occupancy_bounds, points, None, **common)
    after = occupancy_under_transforms(record.occupancy_grids, record.occupancy_bounds, moved, transforms, **common)
    np.testing.assert_array_equal(before[0], after[0])


def test_distance_grids_survive_the_file_and_are_required_when_asked(record, tmp_path):
    save_record(record, tmp_path / "r.npz")
    loaded = load_record(tmp_path / "r.npz")
    np.testing.assert_array_equal(loaded.distance_grids, record.distance_grids)
    points, occ, _ = sample_training_points(
        loaded, np.random.default_rng(0), n_uniform=256, n_surface=256, use_distance=True
    )
    assert points.shape == (512, 3) and occ.mean() == pytest.approx(0.5)
    plain = build_record(_tilted_slab_mesh()[0], voxel_resolution=8, occupancy_resolution=16, n_surface=512)
    assert plain.distance_grids is None
    with pytest.raises(ShapeDataError, match="--distance-grids"):
        sample_training_points(plain, np.random.default_rng(0), n_uniform=8, n_surface=8, use_distance=True)


def test_augmentation_keeps_distance_grids_with_their_parts(record):
    from splice_neural.train.augment import select_parts

    chosen = select_parts(record, np.array([1, 0, 1]))
    assert chosen.distance_grids.shape == (3, *record.distance_grids.shape[1:])
    np.testing.assert_array_equal(chosen.distance_grids[0], record.distance_grids[1])
