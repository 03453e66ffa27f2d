"""The fidelity protocol's two ground truths: nearest occupancy cell and sub-voxel surface."""

import numpy as np
import pytest
import trimesh

from splice_core.errors import InvalidValueError
from splice_neural.fidelity import check_truth, evaluate_record, part_truth
from splice_neural.metrics.iou import grid_points
from splice_neural.train.targets import record_bounds
from tests.box_records import box_record, translation
from tests.tiny_models import tiny_model


def _plank_and_block(distance_grids: bool):
    """A thin tilted plank (under two cells of the 24³ grid thick) and a block above it."""
    tilt = trimesh.transformations.rotation_matrix(np.radians(17.0), [1, 0, 0])
    boxes = [("plank", (0.6, 0.07, 0.5), tilt), ("block", (0.12, 0.12, 0.12), translation((0.0, 0.3, 0.0)))]
    return box_record(boxes, distance_grids=distance_grids)


@pytest.fixture(scope="module")
def record():
    return _plank_and_block(distance_grids=True)


def test_the_voxel_truth_is_fatter_than_the_surface_truth(record):
    points = grid_points(record_bounds(record), 48)
    voxels = part_truth(record, points, None, "voxels")
    surface = part_truth(record, points, None, "surface")
    # the plank's exact volume: 0.6 x 0.07 x 0.5
    cell_volume = np.prod(np.diff(record_bounds(record), axis=0)) / 48**3
    exact = 0.6 * 0.07 * 0.5
    surface_volume, voxel_volume = surface[0].sum() * cell_volume, voxels[0].sum() * cell_volume
    assert abs(surface_volume - exact) < 0.15 * exact, (surface_volume, exact)
    assert voxel_volume > 1.3 * exact, (voxel_volume, exact)
    assert (surface[0] & ~voxels[0]).mean() < 0.01  # the surface truth lies inside the voxels


def test_the_surface_truth_moves_with_the_edit(record):
    points = grid_points(record_bounds(record), 24)
    shift = np.array([0.05, -0.02, 0.03])
    transforms = np.tile(np.eye(4), (record.n_parts, 1, 1))
    transforms[1, :3, 3] = shift
    moved = part_truth(record, points, transforms, "surface")[1]
    expected = part_truth(record, points - shift, None, "surface")[1]
    np.testing.assert_array_equal(moved, expected)


def test_a_decoder_of_the_exact_surface_scores_one_only_against_the_surface_truth(record, monkeypatch):
    """The protocol measures against the truth it is asked for, edits included."""
    import splice_neural.fidelity as fidelity

    def perfect_decoder(model, record, points, part_transforms=None, **_):
        return np.where(part_truth(record, points, part_transforms, "surface").any(axis=0), 1.0, -1.0)

    monkeypatch.setattr(fidelity, "decode_record", perfect_decoder)
    rows = {truth: evaluate_record(None, record, resolution=24, truth=truth) for truth in ("voxels", "surface")}
    assert rows["surface"]["iou"] == 1.0 and rows["surface"]["move"] == 1.0 and rows["surface"]["ghost"] == 0.0
    assert rows["voxels"]["iou"] < 0.8 and rows["voxels"]["rotate"] < 0.8


def test_evaluation_runs_under_either_truth(record):
    for truth in ("voxels", "surface"):
        row = evaluate_record(tiny_model(seed=3), record, resolution=12, truth=truth)
        assert set(row) == {"iou", "move", "rotate", "scale", "ghost"}


def test_bad_truths_are_refused(record):
    with pytest.raises(InvalidValueError, match="truth must be one of"):
        check_truth("mesh", record)
    plain = _plank_and_block(distance_grids=False)
    with pytest.raises(InvalidValueError, match="--distance-grids"):
        evaluate_record(tiny_model(seed=3), plain, resolution=8, truth="surface")
    check_truth("voxels", plain)
