"""TrainingRecord: build, query under per-part transforms, sample, save/load."""

from __future__ import annotations

import json

import numpy as np
import pytest

from splice_neural.data.cell_grid import grid_centers
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.record import (
    TrainingRecord,
    build_record,
    load_record,
    occupancy_at,
    sample_training_points,
    save_record,
)

G = 32


@pytest.fixture(scope="module")
def record():
    from splice_data_testlib import boxes_mesh

    mesh = boxes_mesh(
        [
            ((-0.5, 0.1, -0.3), (0.5, 0.2, 0.3)),
            ((-0.45, -0.5, -0.05), (-0.35, 0.1, 0.05)),
            ((0.35, -0.5, -0.05), (0.45, 0.1, 0.05)),
        ],
        labels=["top", "leg", "leg"],
        category="table",
    )
    return build_record(mesh, voxel_resolution=16, occupancy_resolution=G, n_surface=2048, rng=np.random.default_rng(0))


def _pitch(record) -> float:
    lo, hi = record.occupancy_bounds
    return float((hi - lo)[0] / record.occupancy_resolution)


def test_record_fields(record):
    assert record.part_voxels.shape == (3, 16, 16, 16) and record.part_voxels.dtype == bool
    assert record.occupancy_grids.shape == (3, G, G, G)
    assert record.part_centroids.dtype == np.float32
    assert record.surface_points.dtype == np.float32 and record.surface_part.dtype == np.int64
    assert np.all(np.bincount(record.surface_part) >= 64)
    assert 2048 <= len(record.surface_points) <= 2048 + 3 * 64
    np.testing.assert_allclose(record.part_centroids[1], [-0.4, -0.2, 0.0], atol=_pitch(record))
    assert record.part_labels == ("top", "leg", "leg") and record.category == "table"
    # closed boxes: each part filled on its own (independent rule)
    assert all(record.occupancy_grids[k].sum() > 0 for k in range(3))


def test_identity_reproduces_stored_occupancy(record):
    centres = grid_centers(record.occupancy_bounds, G).reshape(-1, 3)
    occ, part = occupancy_at(record, centres)
    grids = record.occupancy_grids.reshape(3, -1)
    np.testing.assert_array_equal(occ, grids.any(axis=0))
    single = grids.sum(axis=0) == 1
    np.testing.assert_array_equal(part[single], np.argmax(grids, axis=0)[single])
    assert np.all(part[~occ] == -1)
    eye = np.tile(np.eye(4), (3, 1, 1))
    occ2, part2 = occupancy_at(record, centres, eye)  # explicit identity: same answer
    np.testing.assert_array_equal(occ2, occ)
    np.testing.assert_array_equal(part2, part)
    far = np.array([[0.0, 0.0, 0.9], [2.0, 2.0, 2.0]])
    assert not occupancy_at(record, far)[0].any()  # outside the box is outside


def test_translating_a_part_moves_its_region_exactly(record):
    step = 3 * _pitch(record)
    t = np.tile(np.eye(4), (3, 1, 1))
    t[2, :3, 3] = [-step, 0.0, 2 * step]  # move the right leg by whole voxels
    centres = grid_centers(record.occupancy_bounds, G).reshape(-1, 3)
    leg = record.occupancy_grids[2].reshape(-1)
    others = record.occupancy_grids[:2].reshape(2, -1).any(axis=0)
    moved = centres[leg] + t[2, :3, 3]
    occ_moved, part_moved = occupancy_at(record, moved, t)
    assert occ_moved.all()
    below_top = moved[:, 1] < 0.05  # (the leg's upper end touches the top slab)
    assert below_top.sum() > 10 and np.all(part_moved[below_top] == 2)
    occ_all, _ = occupancy_at(record, centres, t)
    # the leg grid shifted by (-3, 0, +6) voxels, built independently of occupancy_at
    shifted = np.zeros_like(record.occupancy_grids[2])
    shifted[: G - 3, :, 6:] = record.occupancy_grids[2][3:, :, : G - 6]
    moved_leg_cells = shifted.reshape(-1)
    np.testing.assert_array_equal(occ_all, others | moved_leg_cells)
    # the vacated cells are empty now
    vacated = leg & ~moved_leg_cells & ~others
    assert vacated.any() and not occ_all[vacated].any()


def test_part_ids_under_overlap_follow_nearest_surface(record):
    t = np.tile(np.eye(4), (3, 1, 1))
    t[1, :3, 3] = [0.4, 0.15, 0.0]  # push the left leg up into the middle of the top
    # a point on the moved leg's axis, well below the top: only the leg contains it
    occ, part = occupancy_at(record, np.array([[0.0, -0.1, 0.0]]), t)
    assert occ[0] and part[0] == 1
    # inside both, but right under the top's upper face: nearest surface is the top's
    occ, part = occupancy_at(record, np.array([[0.0, 0.19, 0.0], [0.04, 0.14, 0.0]]), t)
    assert occ.all() and part.tolist() == [0, 1]
    # scaling: a leg shrunk about its centre keeps only the middle
    s = np.tile(np.eye(4), (3, 1, 1))
    c = record.part_centroids[2].astype(float)
    s[2, :3, :3] *= 0.5
    s[2, :3, 3] = c - 0.5 * c
    occ, _ = occupancy_at(record, np.array([c + [0, 0.25, 0], c + [0, 0.1, 0]]), s)
    assert occ.tolist() == [False, True]


def test_sampling_is_balanced_deterministic_and_consistent(record):
    p1, o1, k1 = sample_training_points(record, np.random.default_rng(5))
    p2, o2, k2 = sample_training_points(record, np.random.default_rng(5))
    np.testing.assert_array_equal(p1, p2)
    assert p1.shape == (6000, 3) and p1.dtype == np.float32
    assert o1.dtype == np.float32 and k1.dtype == np.int64
    assert o1.sum() == 3000
    np.testing.assert_array_equal(k1 >= 0, o1 == 1)
    occ, part = occupancy_at(record, p1)
    np.testing.assert_array_equal(occ, o1 == 1)
    np.testing.assert_array_equal(part, k1)

    t = np.tile(np.eye(4), (3, 1, 1))
    t[0, :3, 3] = [0.0, 0.2, 0.0]
    pt, ot, kt = sample_training_points(record, np.random.default_rng(1), t, n_uniform=500, n_surface=700, sigma=0.01)
    assert len(pt) == 1200 and ot.sum() == 600
    occ, part = occupancy_at(record, pt, t)
    np.testing.assert_array_equal(occ, ot == 1)
    np.testing.assert_array_equal(part, kt)
    assert (kt == 0).any() and pt[kt == 0][:, 1].min() > 0.25  # the moved top


def test_save_load_roundtrip_and_errors(record, tmp_path):
    path = tmp_path / "r.npz"
    save_record(record, path)
    back = load_record(path)
    for name in (
        "part_voxels",
        "occupancy_grids",
        "part_centroids",
        "surface_points",
        "surface_part",
        "occupancy_bounds",
    ):
        np.testing.assert_array_equal(getattr(back, name), getattr(record, name))
    assert back.part_labels == record.part_labels and back.source == record.source
    with np.load(path, allow_pickle=False) as data:  # bit-packed, no object arrays
        assert data["occupancy"].dtype == np.uint8
        assert data["occupancy"].size == int(np.ceil(record.occupancy_grids.size / 8))

    with pytest.raises(ShapeDataError, match="file not found"):
        load_record(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_text("junk")
    with pytest.raises(ShapeDataError, match="unreadable record"):
        load_record(tmp_path / "junk.npz")
    with np.load(path) as data:
        arrays = dict(data)
    meta = json.loads(str(arrays["meta"]))
    meta["version"] = 99
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "v99.npz", **arrays)
    with pytest.raises(ShapeDataError, match="version 99"):
        load_record(tmp_path / "v99.npz")


def test_record_validation(record):
    with pytest.raises(ShapeDataError, match="part_centroids"):
        TrainingRecord(
            record.part_voxels,
            record.part_centroids[:2],
            record.occupancy_grids,
            record.surface_points,
            record.surface_part,
            record.part_labels,
        )
    with pytest.raises(ShapeDataError, match="sorted by part"):
        TrainingRecord(
            record.part_voxels,
            record.part_centroids,
            record.occupancy_grids,
            record.surface_points,
            record.surface_part[::-1],
            record.part_labels,
        )
    with pytest.raises(ValueError, match=r"\(3, 4, 4\)"):
        occupancy_at(record, np.zeros((1, 3)), np.eye(4)[None])


def test_build_rejects_non_canonical_mesh():
    from splice_data_testlib import boxes_mesh

    with pytest.raises(ShapeDataError, match="canonical"):
        build_record(boxes_mesh([((0, 0, 0), (2, 1, 1))]), 8, 8)
