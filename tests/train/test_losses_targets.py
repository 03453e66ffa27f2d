import numpy as np
import torch
from scipy.stats import multivariate_normal

from splice_neural.data.record_query import occupancy_under_transforms
from splice_neural.model.pose import pack_gaussian_tensors
from splice_neural.model.rotation import quaternion_to_matrix
from splice_neural.train.losses import (
    attention_guiding_loss,
    gaussian_nll,
    kl_divergence,
    occupancy_loss,
)
from splice_neural.train.objective import ellipsoid_union_target
from splice_neural.train.synthetic_records import record_from_boxes
from splice_neural.train.targets import voxel_moments


def test_nll_from_moments_equals_mean_over_voxels():
    rng = np.random.default_rng(0)
    coords = rng.normal(size=(500, 3)) * [0.1, 0.03, 0.2] + [0.1, -0.2, 0.0]
    mean = coords.mean(0)
    cov = (coords - mean).T @ (coords - mean) / len(coords)
    center = torch.tensor([0.05, -0.1, 0.02], dtype=torch.float64)
    radii = torch.tensor([0.12, 0.05, 0.15], dtype=torch.float64)
    rotation = quaternion_to_matrix(torch.tensor([0.9, 0.1, -0.3, 0.2], dtype=torch.float64))
    packed = pack_gaussian_tensors(center, radii, rotation)[None, None]
    ours = gaussian_nll(
        packed,
        torch.tensor(mean)[None, None],
        torch.tensor(cov)[None, None],
        torch.ones(1, 1, dtype=torch.bool),
    )
    sigma = (rotation * radii**2) @ rotation.T
    expected = -multivariate_normal(center.numpy(), sigma.numpy()).logpdf(coords).mean()
    np.testing.assert_allclose(ours.item(), expected, rtol=1e-4)


def test_nll_ignores_padding():
    packed = torch.zeros(1, 2, 15)
    packed[0, 0] = pack_gaussian_tensors(torch.zeros(3), torch.full((3,), 0.1), torch.eye(3))
    mean = torch.zeros(1, 2, 3)
    cov = torch.eye(3).expand(1, 2, 3, 3) * 0.01
    one = gaussian_nll(packed, mean, cov, torch.tensor([[True, False]]))
    assert torch.isfinite(one)


def test_kl_zero_at_prior_and_positive_elsewhere():
    valid = torch.ones(1, 2, dtype=torch.bool)
    assert kl_divergence(torch.zeros(1, 2, 4), torch.zeros(1, 2, 4), valid) == 0
    assert kl_divergence(torch.ones(1, 2, 4), torch.zeros(1, 2, 4), valid) == 2.0


def test_attention_loss_is_minus_log_of_true_part():
    attention = torch.tensor([[[0.5, 0.25, 0.25], [0.1, 0.8, 0.1], [0.2, 0.2, 0.6]]])
    part = torch.tensor([[0, 1, -1]])
    inside = torch.tensor([[True, True, True]])
    loss = attention_guiding_loss(attention, part, inside, eps=0.0)
    np.testing.assert_allclose(loss.item(), -(np.log(0.5) + np.log(0.8)) / 2, rtol=1e-6)


def test_occupancy_loss_respects_weights():
    logits = torch.tensor([[10.0, -10.0, 3.0]])
    occ = torch.tensor([[1.0, 0.0, 0.0]])
    assert occupancy_loss(logits, occ, torch.tensor([[1.0, 1.0, 0.0]])) < 1e-3
    assert occupancy_loss(logits, occ, torch.tensor([[0.0, 0.0, 1.0]])) > 3.0


def test_voxel_moments_of_a_block():
    res, h = 16, 1.0 / 16
    voxels = np.zeros((1, res, res, res), dtype=bool)
    voxels[0, 2:10, 5:7, 4:12] = True  # 8 x 2 x 8 voxels
    centroid = np.array([[0.1, -0.2, 0.3]])
    mean, cov = voxel_moments(voxels, centroid)
    lo = centroid[0] - 0.5 + np.array([2, 5, 4]) * h
    extent = np.array([8, 2, 8]) * h
    np.testing.assert_allclose(mean[0], lo + extent / 2, atol=1e-6)
    # Voxels count as uniform boxes: the block is a uniform box, variance extent²/12.
    np.testing.assert_allclose(cov[0], np.diag(extent**2 / 12), atol=1e-7)


def test_part_occupancy_follows_the_transform():
    box = np.array([[[-0.1, -0.1, -0.1], [0.1, 0.1, 0.1]]])
    record = record_from_boxes(box, voxel_resolution=8, grid_resolution=44)
    moved = np.eye(4)[None].copy()
    moved[0, :3, 3] = [0.3, 0, 0]
    points = np.array([[0.0, 0, 0], [0.3, 0, 0], [0.38, 0.05, 0], [0.45, 0, 0]])
    np.testing.assert_array_equal(
        occupancy_under_transforms(record.occupancy_grids, record.occupancy_bounds, points)[0], [1, 0, 0, 0]
    )
    np.testing.assert_array_equal(
        occupancy_under_transforms(record.occupancy_grids, record.occupancy_bounds, points, moved)[0], [0, 1, 1, 0]
    )


def test_ellipsoid_union_target():
    g = pack_gaussian_tensors(
        torch.tensor([[[0.0, 0, 0], [0.5, 0, 0]]]),
        torch.tensor([[[0.1, 0.1, 0.1], [0.1, 0.1, 0.1]]]),
        torch.eye(3).expand(1, 2, 3, 3),
    )
    points = torch.tensor([[[0.0, 0, 0], [0.17, 0, 0], [0.19, 0, 0], [0.5, 0.1, 0]]])
    occ, part = ellipsoid_union_target(g, torch.tensor([[True, True]]), points, 1.75)
    assert occ.tolist() == [[1, 1, 0, 1]] and part.tolist() == [[0, 0, -1, 1]]
    occ, _ = ellipsoid_union_target(g, torch.tensor([[True, False]]), points, 1.75)
    assert occ.tolist() == [[1, 1, 0, 0]]
