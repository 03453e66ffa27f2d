"""Validation judges a network trained on sub-voxel targets by the surface truth too."""

import numpy as np

from splice_neural.train.validate import evaluate, validation_truths
from tests.box_records import box_record, translation
from tests.tiny_models import tiny_model


def _stool(distance_grids: bool):
    boxes = [("seat", (0.5, 0.06, 0.4), np.eye(4)), ("post", (0.06, 0.35, 0.06), translation((0.0, -0.2, 0.0)))]
    return box_record(boxes, occupancy_resolution=16, n_surface=1024, distance_grids=distance_grids)


def test_sub_voxel_training_is_validated_against_both_truths():
    with_distances, without = _stool(True), _stool(False)
    assert validation_truths([with_distances], subvoxel_targets=True) == ("voxels", "surface")
    assert validation_truths([with_distances], subvoxel_targets=False) == ("voxels",)
    assert validation_truths([with_distances, without], subvoxel_targets=True) == ("voxels",)
    model = tiny_model(seed=2)
    both = evaluate(model, [with_distances], resolution=8, truths=("voxels", "surface"))
    plain = evaluate(model, [with_distances], resolution=8)
    assert set(both) == {"iou", "edit_iou", "ghost", "surface_iou", "surface_edit_iou", "surface_ghost", "shapes"}
    assert {k: both[k] for k in plain} == plain  # the voxel keys keep their meaning
