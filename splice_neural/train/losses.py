"""Training losses: occupancy BCE, Gaussian NLL, KL, attention guiding.

Each returns a scalar float32 tensor. Masks select what counts: padded parts and padded
points never contribute.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from splice_core.geometry import unpack_gaussian_arrays

_LOG_2PI = math.log(2.0 * math.pi)


def _masked_mean(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    mask = mask.to(values.dtype)
    return (values * mask).sum() / mask.sum().clamp_min(1.0)


def occupancy_loss(
    logits: torch.Tensor, occupancy: torch.Tensor, weight: torch.Tensor, pos_weight: float = 1.0
) -> torch.Tensor:
    """Binary cross-entropy on logits.

    Args:
        logits: (B, N) predicted occupancy logits.
        occupancy: (B, N) targets in [0, 1].
        weight: (B, N) per-point weights (0 for padding).
        pos_weight: weight of the occupied class (the authors' code uses 0.75).
    """
    per_point = F.binary_cross_entropy_with_logits(logits.float(), occupancy.float(), reduction="none")
    if pos_weight != 1.0:
        per_point = per_point * torch.where(occupancy > 0.5, pos_weight, 1.0)
    return (per_point * weight).sum() / weight.sum().clamp_min(1.0)


def gaussian_nll(
    gaussian: torch.Tensor, voxel_mean: torch.Tensor, voxel_cov: torch.Tensor, valid: torch.Tensor
) -> torch.Tensor:
    """Mean negative log-likelihood of each part's voxels under its predicted Gaussian.

    Uses the voxels' first two moments, which gives the exact average over voxels:
    ``0.5·[tr(Σ⁻¹S) + (m-μ)ᵀΣ⁻¹(m-μ) + log det Σ + 3 log 2π]`` with ``Σ = R diag(r²) Rᵀ``.

    Args:
        gaussian: (B, P, 15) predicted packed Gaussians (radii = standard deviations).
        voxel_mean: (B, P, 3) mean ``m`` of the part's voxel coordinates (shape frame).
        voxel_cov: (B, P, 3, 3) covariance ``S`` of those coordinates about ``m``.
        valid: (B, P) bool.
    Returns:
        scalar: average over valid parts of the per-voxel mean NLL.
    """
    center, radii, rotation = unpack_gaussian_arrays(gaussian.float())
    # Padded slots hold zeros; give them a harmless unit Gaussian so no NaN appears.
    radii = torch.where(valid.unsqueeze(-1), radii, torch.ones_like(radii))
    eye = torch.eye(3, dtype=rotation.dtype, device=rotation.device).expand_as(rotation)
    rotation = torch.where(valid[..., None, None], rotation, eye)
    inv_var = radii.pow(-2)  # (B, P, 3)
    # Covariance and offset expressed in the Gaussian's principal frame.
    local_cov = rotation.transpose(-1, -2) @ voxel_cov.float() @ rotation
    local_offset = (rotation.transpose(-1, -2) @ (voxel_mean.float() - center).unsqueeze(-1)).squeeze(-1)
    trace_term = (torch.diagonal(local_cov, dim1=-2, dim2=-1) * inv_var).sum(-1)
    mahalanobis = (local_offset.pow(2) * inv_var).sum(-1)
    log_det = 2.0 * torch.log(radii).sum(-1)
    nll = 0.5 * (trace_term + mahalanobis + log_det + 3.0 * _LOG_2PI)
    return _masked_mean(nll, valid)


def kl_divergence(mean: torch.Tensor, log_variance: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """KL(N(μ, σ²) ‖ N(0, I)) summed over latent dimensions, averaged over valid parts.

    Args:
        mean, log_variance: (B, P, Z)
        valid: (B, P) bool
    """
    mean = mean.float()
    log_variance = log_variance.float()
    kl = 0.5 * (mean.pow(2) + log_variance.exp() - log_variance - 1.0).sum(-1)
    return _masked_mean(kl, valid)


def attention_guiding_loss(
    attention: torch.Tensor, point_part: torch.Tensor, inside: torch.Tensor, eps: float = 1e-6
) -> torch.Tensor:
    """Soft cross-entropy pulling each inside point's attention towards its true part.

    ``L = -Σ_i w_x^(i) log α_x^(i)`` with ``w_x`` one-hot on the true part, averaged over
    the selected points.

    Args:
        attention: (B, N, P) attention weights over parts (rows sum to 1).
        point_part: (B, N) int64 index of the true part, -1 where none.
        inside: (B, N) bool, which points count (occupied, with a part, not padding).
    """
    selected = inside & (point_part >= 0)
    index = point_part.clamp_min(0).unsqueeze(-1)
    true_weight = torch.gather(attention.float(), -1, index).squeeze(-1)
    return _masked_mean(-torch.log(true_weight + eps), selected)
