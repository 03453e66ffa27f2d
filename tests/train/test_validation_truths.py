"""Validation judges a network trained on sub-voxel targets by the surface truth too."""

import numpy as np
import trimesh

from splice_neural.data.record import build_record
from splice_neural.data.segmented_mesh import SegmentedMesh
from splice_neural.train.validate import evaluate, validation_truths
from tests.tiny_models import tiny_model


def _stool(distance_grids: bool):
    seat = trimesh.creation.box(extents=(0.5, 0.06, 0.4))
    post = trimesh.creation.box(extents=(0.06, 0.35, 0.06))
    post.apply_translation((0.0, -0.2, 0.0))
    vertices = np.concatenate([seat.vertices, post.vertices])
    faces = np.concatenate([seat.faces, post.faces + len(seat.vertices)])
    face_part = np.concatenate([np.zeros(len(seat.faces), int), np.ones(len(post.faces), int)])
    mesh = SegmentedMesh(vertices, faces, face_part, ["seat", "post"], "test", "test:stool")
    return build_record(
        mesh, voxel_resolution=8, occupancy_resolution=16, n_surface=1024, distance_grids=distance_grids
    )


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
