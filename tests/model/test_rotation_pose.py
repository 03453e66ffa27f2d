import numpy as np
import torch
from hypothesis import given
from hypothesis import strategies as st

from splice_core import geometry
from splice_neural.model.pose import PackedGaussian, gaussian_from_pose_head, transform_gaussians
from splice_neural.model.rotation import axis_angle_to_matrix, quaternion_to_matrix

quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1)


@given(quats)
def test_quaternion_matches_numpy(q):
    ours = quaternion_to_matrix(torch.tensor(q, dtype=torch.float64)).numpy()
    np.testing.assert_allclose(ours, geometry.quaternion_to_matrix(np.array(q)), atol=1e-9)
    np.testing.assert_allclose(ours @ ours.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(ours) > 0


def test_quaternion_gradient_is_finite():
    q = torch.tensor([[0.3, -0.2, 0.9, 0.1], [1.0, 0.0, 0.0, 0.0]], requires_grad=True)
    quaternion_to_matrix(q).sum().backward()
    assert torch.isfinite(q.grad).all()


def test_axis_angle_matches_numpy():
    axis, angle = np.array([0.2, -1.0, 0.5]), 0.7
    ours = axis_angle_to_matrix(torch.tensor(axis), torch.tensor(angle)).numpy()
    np.testing.assert_allclose(ours, geometry.axis_angle_to_matrix(axis, angle), atol=1e-9)


def _random_packed(gen, n):
    center = torch.rand(n, 3, generator=gen, dtype=torch.float64) - 0.5
    radii = torch.rand(n, 3, generator=gen, dtype=torch.float64) * 0.2 + 0.01
    rotation = quaternion_to_matrix(torch.randn(n, 4, generator=gen, dtype=torch.float64))
    return torch.cat([center, radii, rotation.reshape(n, 9)], dim=-1)


def test_packed_gaussian_matches_geometry():
    packed = _random_packed(torch.Generator().manual_seed(1), 5)
    ours = PackedGaussian(1.75).endpoints(packed)
    theirs = geometry.ellipsoid_endpoints(*geometry.unpack_gaussian_arrays(packed.numpy()))
    np.testing.assert_allclose(ours.numpy(), theirs, atol=1e-12)


def test_transform_gaussians_moves_endpoints_like_points():
    gen = torch.Generator().manual_seed(2)
    packed = _random_packed(gen, 4)
    rotation = quaternion_to_matrix(torch.randn(4, 4, generator=gen, dtype=torch.float64))
    scale = torch.rand(4, generator=gen, dtype=torch.float64) + 0.5
    matrix = torch.eye(4, dtype=torch.float64).repeat(4, 1, 1)
    matrix[:, :3, :3] = scale[:, None, None] * rotation
    matrix[:, :3, 3] = torch.rand(4, 3, generator=gen, dtype=torch.float64)
    moved = transform_gaussians(packed, matrix)
    endpoints = PackedGaussian().endpoints(packed)
    expected = torch.einsum("pij,pkj->pki", matrix[:, :3, :3], endpoints) + matrix[:, None, :3, 3]
    torch.testing.assert_close(PackedGaussian().endpoints(moved), expected)
    _, _, new_rotation = geometry.unpack_gaussian_arrays(moved)
    eye = torch.eye(3, dtype=torch.float64).expand(4, 3, 3)
    torch.testing.assert_close(new_rotation @ new_rotation.transpose(-1, -2), eye)


def test_pose_head_identity_start_and_radius_floor():
    centroid = torch.tensor([[0.1, 0.2, 0.3]])
    zeros = torch.zeros(1, 3)
    packed = gaussian_from_pose_head(
        centroid, zeros, torch.full((1, 3), -50.0), torch.tensor([[1.0, 0, 0, 0]]), 0.1, 0.004
    )
    center, radii, rotation = geometry.unpack_gaussian_arrays(packed)
    torch.testing.assert_close(center, centroid)
    assert torch.all(radii >= 0.004)
    torch.testing.assert_close(rotation[0], torch.eye(3))
