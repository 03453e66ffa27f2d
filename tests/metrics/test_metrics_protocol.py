import numpy as np
import pytest
import trimesh

from splice_neural.metrics import compare_meshes, self_sampling_floor, voxel_floor, voxel_remesh

SMALL = {"n_points": 2000, "n_emd": 200}


def _shape():
    # an L of two boxes: asymmetric so ICP has a unique answer
    a = trimesh.creation.box(extents=[1.0, 0.2, 0.6])
    b = trimesh.creation.box(extents=[0.2, 0.8, 0.6])
    b.apply_translation([0.4, 0.5, 0.0])
    return trimesh.util.concatenate([a, b])


def test_keys_deterministic_and_self_floor():
    gt = _shape()
    r1 = compare_meshes(gt, gt, **SMALL)
    r2 = self_sampling_floor(gt, **SMALL)
    assert set(r1) == {"cd", "emd", "acc"}
    assert r1 == r2
    # independent samplings: small but nonzero
    assert 0 < r1["cd"] < 5 and 0 < r1["acc"] < 60 and 0 < r1["emd"] < 300


def test_invariant_to_translation_and_scale():
    gt = _shape()
    moved = gt.copy()
    moved.apply_scale(3.0)
    moved.apply_translation([10.0, -2.0, 1.0])
    base = compare_meshes(gt, gt, **SMALL)
    result = compare_meshes(moved, gt, **SMALL)
    for key in base:
        assert result[key] == pytest.approx(base[key], rel=1e-6)


def test_icp_undoes_small_rotation():
    # bounding-box normalisation is not rotation invariant: here the rotated L's box is
    # 18 % larger, so it is normalised 18 % smaller and ICP (rigid) cannot reach the
    # self floor. Only require that ICP removes most of the error.
    gt = _shape()
    moved = gt.copy()
    moved.apply_transform(trimesh.transformations.rotation_matrix(np.deg2rad(15.0), [0, 1, 1]))
    base = compare_meshes(gt, gt, **SMALL)
    aligned = compare_meshes(moved, gt, **SMALL)
    unaligned = compare_meshes(moved, gt, align=False, **SMALL)
    assert base["cd"] < aligned["cd"] < 6 * base["cd"]
    assert unaligned["cd"] > 2 * aligned["cd"]


def test_voxel_remesh_box_extent():
    box = trimesh.creation.box(extents=[1.0, 0.5, 0.5])
    v, f = voxel_remesh(box, 16)
    assert f.shape[1] == 3 and len(f) > 0
    # normalised box spans [-0.5, 0.5] in x; the re-mesh is within a voxel of it
    np.testing.assert_allclose(v[:, 0].min(), -0.5, atol=1 / 16)
    np.testing.assert_allclose(v[:, 0].max(), 0.5, atol=1 / 16)


def test_voxel_floor_decreases_with_resolution():
    gt = _shape()
    coarse = voxel_floor(gt, resolution=8, **SMALL)
    fine = voxel_floor(gt, resolution=32, **SMALL)
    assert fine["cd"] < coarse["cd"] and fine["acc"] < coarse["acc"]


def test_rejects_emd_larger_than_samples():
    with pytest.raises(ValueError):
        compare_meshes(_shape(), _shape(), n_points=100, n_emd=200)
