import numpy as np
import pytest
import torch
from hypothesis import given

from splice_core.geometry import (
    axis_angle_to_matrix,
    ellipsoid_endpoints,
    is_rotation_matrix,
    matrix_to_quaternion,
    orthonormalize,
    pack_gaussian_arrays,
    quaternion_to_matrix,
    unpack_gaussian_arrays,
)
from splice_neural.model.pose import PackedGaussian, pack_gaussian_tensors
from tests.strategies import gaussians, rotations


@given(rotations())
def test_quaternion_matrix_round_trip(rotation):
    assert is_rotation_matrix(rotation)
    q = matrix_to_quaternion(rotation)
    assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
    np.testing.assert_allclose(quaternion_to_matrix(q), rotation, atol=1e-10)


def test_axis_angle_matches_known_rotation():
    rz90 = axis_angle_to_matrix(np.array([0, 0, 2.0]), np.pi / 2)
    np.testing.assert_allclose(rz90 @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_bad_quaternion_and_axis_rejected():
    with pytest.raises(ValueError, match="zero norm"):
        quaternion_to_matrix(np.zeros(4))
    with pytest.raises(ValueError, match="axis"):
        axis_angle_to_matrix(np.array([0, 0, np.nan]), 1.0)


def test_orthonormalize_fixes_noise_and_reflection():
    noisy = np.eye(3) + 1e-3 * np.arange(9).reshape(3, 3)
    assert is_rotation_matrix(orthonormalize(noisy))
    assert not is_rotation_matrix(np.diag([1.0, 1.0, -1.0]))


@given(gaussians())
def test_pack_unpack_round_trip_numpy_and_torch(g):
    packed = pack_gaussian_arrays(g.center, g.radii, g.rotation)
    assert packed.shape == (15,)
    for a, b in zip(unpack_gaussian_arrays(packed), (g.center, g.radii, g.rotation), strict=True):
        np.testing.assert_array_equal(a, b)
    batch = torch.tensor(np.stack([packed, packed]))
    center, radii, rotation = unpack_gaussian_arrays(batch)
    assert rotation.shape == (2, 3, 3)
    torch.testing.assert_close(pack_gaussian_tensors(center, radii, rotation), batch)


@given(gaussians())
def test_endpoints_lie_on_the_ellipsoid_and_agree_across_libraries(g):
    ends = ellipsoid_endpoints(g.center, g.radii, g.rotation, 1.75)
    assert ends.shape == (6, 3)
    # Mahalanobis radius of each endpoint is exactly 1.75.
    local = (ends - g.center) @ g.rotation / g.radii
    np.testing.assert_allclose(np.linalg.norm(local, axis=1), 1.75, rtol=1e-9)
    np.testing.assert_allclose(ends[0::2] + ends[1::2], 2 * np.tile(g.center, (3, 1)), atol=1e-12)
    packed = torch.tensor(pack_gaussian_arrays(g.center, g.radii, g.rotation))[None]
    as_torch = PackedGaussian(1.75).endpoints(packed)[0]
    np.testing.assert_allclose(as_torch.numpy(), ends, atol=1e-12)
