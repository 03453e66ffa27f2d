import attrs
import numpy as np
import pytest
import torch

from splice_core.geometry import similarity_matrix
from splice_neural.train.augment import sample_edit_plan, select_parts
from splice_neural.train.batch import build_batch
from splice_neural.train.config import AugmentConfig
from splice_neural.train.synthetic_records import sample_box_points

NO_AUGMENT = AugmentConfig(global_prob=0, part_edit_prob=0, part_drop_prob=0, part_copy_prob=0)


def _is_similarity(matrix):
    linear = matrix[:3, :3]
    scale = np.cbrt(np.linalg.det(linear))
    return scale > 0 and np.allclose(linear.T @ linear, scale**2 * np.eye(3), atol=1e-9)


def test_no_augmentation_is_identity():
    plan = sample_edit_plan(np.random.default_rng(0), np.zeros((3, 3)), NO_AUGMENT)
    assert plan.part_indices.tolist() == [0, 1, 2]
    np.testing.assert_array_equal(plan.part_transforms, np.tile(np.eye(4), (3, 1, 1)))
    assert not plan.edited.any()


def test_plans_are_similarities_inside_the_box_and_seeded():
    centroids = np.random.default_rng(1).uniform(-0.3, 0.3, size=(6, 3))
    config = AugmentConfig(part_edit_prob=1.0, global_prob=1.0, global_rotate_prob=1.0, part_rotate_prob=1.0)
    for seed in range(30):
        plan = sample_edit_plan(np.random.default_rng(seed), centroids, config)
        assert plan.edited.any()
        for index, matrix in zip(plan.part_indices, plan.part_transforms, strict=True):
            assert _is_similarity(matrix)
            moved = matrix[:3, :3] @ centroids[index] + matrix[:3, 3]
            assert np.all(np.abs(moved) <= config.keep_inside + 1e-9)
    again = sample_edit_plan(np.random.default_rng(29), centroids, config)
    np.testing.assert_array_equal(again.part_transforms, plan.part_transforms)


def test_unedited_parts_share_the_global_transform():
    centroids = np.random.default_rng(1).uniform(-0.3, 0.3, size=(8, 3))
    config = AugmentConfig(
        global_prob=1.0, part_edit_prob=1.0, part_select_prob=0.3, part_drop_prob=0, part_copy_prob=0
    )
    plan = sample_edit_plan(np.random.default_rng(4), centroids, config)
    fixed = plan.part_transforms[~plan.edited]
    assert len(fixed) > 0 and np.allclose(fixed, fixed[0])


def test_drop_copy_and_max_parts():
    centroids = np.zeros((5, 3))
    drop = sample_edit_plan(np.random.default_rng(0), centroids, attrs.evolve(NO_AUGMENT, part_drop_prob=1.0))
    assert len(drop.part_indices) == 4 and len(set(drop.part_indices.tolist())) == 4
    copy = sample_edit_plan(np.random.default_rng(0), centroids, attrs.evolve(NO_AUGMENT, part_copy_prob=1.0))
    assert len(copy.part_indices) == 6 and copy.edited[-1] and copy.edited.sum() == 1
    capped = sample_edit_plan(np.random.default_rng(0), centroids, NO_AUGMENT, max_parts=3)
    assert len(capped.part_indices) == 3


def test_select_parts_relabels_surface(records):
    record = records[0]
    sub = select_parts(record, np.array([2, 0, 2]))
    assert sub.part_voxels.shape[0] == 3 and sub.part_labels == ("leg", "seat", "leg")
    np.testing.assert_array_equal(sub.occupancy_grids[1], record.occupancy_grids[0])
    n_leg = int((record.surface_part == 2).sum())
    assert int((sub.surface_part == 0).sum()) == n_leg == int((sub.surface_part == 2).sum())


def _inside_boxes(points, boxes, transforms):
    inside = np.zeros(len(points), dtype=bool)
    for box, matrix in zip(boxes, transforms, strict=True):
        local = (points - matrix[:3, 3]) @ np.linalg.inv(matrix[:3, :3]).T
        inside |= np.all((local >= box[0] - 0.04) & (local <= box[1] + 0.04), axis=1)
    return inside


def test_batch_targets_follow_the_edit(tiny_train, records):
    config = tiny_train(
        augment={"part_edit_prob": 1.0, "global_prob": 1.0, "part_drop_prob": 0.0, "part_copy_prob": 0.0}
    )
    batch = build_batch(records, np.random.default_rng(3), config, sample_box_points)
    assert batch.part_voxels.shape == (4, 6, 8, 8, 8)
    assert batch.valid.sum(1).tolist() == [6, 6, 2, 4]
    assert batch.points.shape == (4, 128, 3)
    for b, record in enumerate(records):
        p = len(record.part_centroids)
        transforms = batch.part_transforms[b, :p].double().numpy()
        occupied = batch.occupancy[b].numpy() > 0.5
        near = _inside_boxes(batch.points[b].double().numpy(), record.boxes, transforms)
        assert occupied.any()
        # Every occupied target point lies in an edited box (up to one grid cell).
        assert np.all(near[occupied])
        parts = batch.point_part[b].numpy()
        assert np.all((parts >= 0) == occupied) and parts.max() < p
    np.testing.assert_array_equal(batch.point_weight.numpy(), 1.0)


def test_batch_rejects_wrong_resolution(tiny_train, records):
    config = tiny_train(model={"voxel_resolution": 16})
    with pytest.raises(ValueError, match="voxel_resolution"):
        build_batch(records, np.random.default_rng(0), config, sample_box_points)


def test_similarity_matrix_pivot():
    matrix = similarity_matrix(2.0, np.eye(3), np.zeros(3), pivot=np.array([1.0, 0, 0]))
    np.testing.assert_allclose(matrix[:3, :3] @ [1.0, 0, 0] + matrix[:3, 3], [1.0, 0, 0])
    assert torch.is_tensor(torch.from_numpy(matrix))
