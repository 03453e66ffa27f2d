"""One training forward pass: encode, apply the edit to the Gaussians, decode, losses.

:class:`TrainingObjective` is the module that data-parallel training wraps (DDP needs
one ``forward`` that touches every parameter).
"""

from __future__ import annotations

import torch
from torch import nn

from splice_core.geometry import unpack_gaussian_arrays
from splice_neural.model.network import SpliceModel
from splice_neural.model.pose import transform_gaussians
from splice_neural.train.batch import TrainingBatch
from splice_neural.train.config import TrainConfig
from splice_neural.train.losses import (
    attention_guiding_loss,
    gaussian_nll,
    kl_divergence,
    occupancy_loss,
)

#: Order of the numbers in the ``components`` tensor the objective returns.
LOSS_NAMES = ("total", "occupancy", "nll", "kl", "attention", "accuracy")


def ellipsoid_union_target(
    gaussian: torch.Tensor, valid: torch.Tensor, points: torch.Tensor, radius: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Occupancy of the union of the parts' ellipsoids at ``radius`` standard deviations.

    Args:
        gaussian: (B, P, 15) packed Gaussians (already edited).
        valid: (B, P) bool.
        points: (B, N, 3).
    Returns:
        occupancy (B, N) float32, part (B, N) int64 (nearest ellipsoid in Mahalanobis
        distance among those containing the point, -1 if none).
    """
    center, radii, rotation = unpack_gaussian_arrays(gaussian.float())
    offset = points.float().unsqueeze(2) - center.unsqueeze(1)  # (B, N, P, 3)
    local = torch.einsum("bnpi,bpik->bnpk", offset, rotation)  # coordinates along axes
    distance = (local / radii.unsqueeze(1)).pow(2).sum(-1)  # (B, N, P)
    distance = distance.masked_fill(~valid.unsqueeze(1), float("inf"))
    nearest, part = distance.min(dim=-1)
    inside = nearest <= radius**2
    return inside.float(), torch.where(inside, part, torch.full_like(part, -1))


class TrainingObjective(nn.Module):
    """Wraps a :class:`SpliceModel`; ``forward`` returns the total loss and its parts."""

    def __init__(self, model: SpliceModel, config: TrainConfig) -> None:
        super().__init__()
        self.model = model
        self.config = config

    def forward(
        self,
        part_voxels: torch.Tensor,
        centroids: torch.Tensor,
        valid: torch.Tensor,
        voxel_mean: torch.Tensor,
        voxel_cov: torch.Tensor,
        part_transforms: torch.Tensor,
        points: torch.Tensor,
        occupancy: torch.Tensor,
        point_part: torch.Tensor,
        point_weight: torch.Tensor,
        ellipsoid_target: torch.Tensor,
        noise: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Tensors as in :class:`~splice_neural.train.batch.TrainingBatch`; ``noise``
        (B, P, Z) standard normal draws for the latent sample (None: use the mean).

        Returns:
            total loss (scalar), components (len(LOSS_NAMES),) detached float32.
        """
        cfg = self.config
        encoding = self.model.encode_distribution(part_voxels, centroids, valid)
        z = encoding.mean
        if cfg.sample_latent and noise is not None:
            z = z + torch.exp(0.5 * encoding.log_variance) * noise.to(z.dtype)
        with torch.autocast(device_type=points.device.type, enabled=False):
            gaussian = encoding.gaussian.float()
            nll = gaussian_nll(gaussian, voxel_mean, voxel_cov, valid)
            kl = kl_divergence(encoding.mean, encoding.log_variance, valid)
            edited = transform_gaussians(gaussian, part_transforms.float())
            if bool(ellipsoid_target.any()):
                occ_e, part_e = ellipsoid_union_target(edited.detach(), valid, points, cfg.model.endpoint_radius)
                flag = ellipsoid_target.unsqueeze(-1)
                occupancy = torch.where(flag, occ_e, occupancy)
                point_part = torch.where(flag, part_e, point_part)
        h = self.model.embed(z, edited, valid)
        logits, attention = self.model.decode(h, valid, points)
        with torch.autocast(device_type=points.device.type, enabled=False):
            occ_loss = occupancy_loss(logits, occupancy, point_weight, cfg.occupancy_pos_weight)
            inside = (occupancy > 0.5) & (point_weight > 0)
            attn = attention_guiding_loss(attention, point_part, inside)
            total = cfg.occupancy_weight * occ_loss + cfg.nll_weight * nll + cfg.kl_weight * kl
            if cfg.attention_guidance:
                total = total + cfg.attention_weight * attn
            correct = ((logits > 0).float() == (occupancy > 0.5).float()).float()
            accuracy = (correct * point_weight).sum() / point_weight.sum().clamp_min(1.0)
        components = torch.stack([total, occ_loss, nll, kl, attn, accuracy]).detach().float()
        return total, components

    def forward_batch(self, batch: TrainingBatch, noise: torch.Tensor | None = None):
        """Convenience: ``forward`` on a :class:`TrainingBatch`."""
        return self(**batch_arguments(batch), noise=noise)


def batch_arguments(batch: TrainingBatch) -> dict[str, torch.Tensor]:
    """The batch's tensors as keyword arguments of :meth:`TrainingObjective.forward`."""
    import attrs

    return {f.name: getattr(batch, f.name) for f in attrs.fields(TrainingBatch)}
