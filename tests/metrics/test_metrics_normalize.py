import numpy as np
import pytest
import trimesh

from splice_neural.metrics import (
    apply_transform,
    icp,
    kabsch,
    mesh_centroid,
    normalize_mesh,
    normalize_points,
)


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _cloud(n=400, seed=0):
    # anisotropic, asymmetric, so the alignment is unique
    p = np.random.default_rng(seed).normal(size=(n, 3)) * [1.0, 0.5, 0.25]
    return p + 0.3 * p[:, :1] ** 2


def test_normalize_points():
    p = np.array([[0.0, 0, 0], [4, 0, 0], [0, 2, 0], [0, 0, 1]])
    n, centre, scale = normalize_points(p)
    np.testing.assert_allclose(centre, [1.0, 0.5, 0.25])
    assert scale == 4.0
    np.testing.assert_allclose(n.mean(0), 0, atol=1e-15)
    assert np.max(n.max(0) - n.min(0)) == pytest.approx(1.0)


def test_normalize_mesh_uses_area_weighted_centroid():
    box = trimesh.creation.box(extents=[2.0, 1.0, 0.5])
    box.apply_translation([3.0, -1.0, 2.0])
    v, f, centre, scale = normalize_mesh(box)
    np.testing.assert_allclose(centre, [3.0, -1.0, 2.0], atol=1e-12)
    assert scale == pytest.approx(2.0)
    assert np.max(v.max(0) - v.min(0)) == pytest.approx(1.0)
    # two triangles of areas 1/2 and 2 (centres at x=1/3 and x=10+2/3)
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [10, 0, 0], [12, 0, 0], [10, 2, 0.0]])
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    c = mesh_centroid(verts, faces)
    assert c[0] == pytest.approx((0.5 * (1 / 3) + 2 * (10 + 2 / 3)) / 2.5)


def test_kabsch_exact_and_no_reflection():
    p = _cloud(50)
    r = _rotation([1, 2, 3], 0.7)
    t = np.array([0.1, -0.2, 0.3])
    r_est, t_est = kabsch(p, p @ r.T + t)
    np.testing.assert_allclose(r_est, r, atol=1e-10)
    np.testing.assert_allclose(t_est, t, atol=1e-10)
    mirrored = p * [-1, 1, 1]
    r_m, _ = kabsch(p, mirrored)
    assert np.linalg.det(r_m) == pytest.approx(1.0)


def test_icp_recovers_small_rigid_motion():
    target = _cloud()
    r = _rotation([0.3, 1.0, -0.2], np.deg2rad(8.0))
    t = np.array([0.05, -0.03, 0.02])
    source = target @ r.T + t
    aligned, transform = icp(source, target)
    np.testing.assert_allclose(aligned, target, atol=1e-6)
    # transform is the inverse motion
    np.testing.assert_allclose(transform[:3, :3], r.T, atol=1e-6)
    np.testing.assert_allclose(transform[:3, 3], -r.T @ t, atol=1e-6)
    np.testing.assert_allclose(transform[3], [0, 0, 0, 1])
    np.testing.assert_allclose(apply_transform(source, transform), aligned)


def test_icp_deterministic_and_never_worse():
    target = _cloud(300, 1)
    source = _cloud(300, 2)  # unrelated cloud: ICP must not make things worse
    a1, t1 = icp(source, target, max_iterations=10)
    a2, t2 = icp(source, target, max_iterations=10)
    assert np.array_equal(a1, a2) and np.array_equal(t1, t2)
    from scipy.spatial import cKDTree

    tree = cKDTree(target)
    assert np.mean(tree.query(a1)[0] ** 2) <= np.mean(tree.query(source)[0] ** 2) + 1e-15
