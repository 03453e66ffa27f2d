"""Part encoder ``f_enc``: a part's voxel grid -> shape-code distribution and pose.

3x3x3 convolutions with 2x max-pooling down to 1³ (channels start at
``encoder_base_channels`` and double at each pooling; the first, full-resolution stage
is either that or a stride-2 "patchify" convolution, see ``encoder_stem``), then two heads (1x1x1
convolutions on the 1³ feature, i.e. linear layers): the latent head gives the mean
and log-variance of ``z``; the pose head gives ``t (3), log s (3), q (4)``.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from splice_neural.model.config import ModelConfig

#: Sizes of the pose head's outputs, in order: translation offset, log scales, quaternion.
POSE_HEAD_SPLIT = (3, 3, 4)
POSE_HEAD_SIZE = sum(POSE_HEAD_SPLIT)
#: Initial bias of the latent log-variance head.
INITIAL_LOG_VARIANCE = -4.0


class PartEncoder(nn.Module):
    """(N, R, R, R) part voxels -> mean (N, Z), log-variance (N, Z), pose (N, 10)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.resolution = config.voxel_resolution
        self.latent_dim = config.latent_dim
        levels = int(round(math.log2(config.voxel_resolution)))
        layers: list[nn.Module] = []
        in_ch = 1
        first_level = 0
        if config.encoder_stem == "patchify":
            in_ch = config.encoder_base_channels
            layers += [nn.Conv3d(1, in_ch, 2, stride=2), nn.ReLU(inplace=True)]
            first_level = 1
        for level in range(first_level, levels):
            out_ch = min(config.encoder_base_channels * 2**level, config.encoder_max_channels)
            for _ in range(config.encoder_convs_per_level):
                layers += [nn.Conv3d(in_ch, out_ch, 3, padding=1), nn.ReLU(inplace=True)]
                in_ch = out_ch
            layers.append(nn.MaxPool3d(2))
        layers += [nn.Conv3d(in_ch, config.encoder_feature_dim, 1), nn.ReLU(inplace=True)]
        self.trunk = nn.Sequential(*layers)
        self.latent_head = nn.Linear(config.encoder_feature_dim, 2 * config.latent_dim)
        self.pose_head = nn.Linear(config.encoder_feature_dim, POSE_HEAD_SIZE)
        with torch.no_grad():
            # Start with little latent noise (σ = e^-2), so z carries information from the
            # first step instead of waiting for the occupancy loss to shrink σ from 1.
            _, log_variance_bias = self.latent_head.bias.chunk(2)
            log_variance_bias.fill_(INITIAL_LOG_VARIANCE)
            # Start at t = 0, s = 1 (radius λ), q = identity.
            self.pose_head.weight.mul_(0.01)
            self.pose_head.bias.zero_()
            _, _, quaternion_bias = self.pose_head.bias.split(POSE_HEAD_SPLIT)
            quaternion_bias[0] = 1.0  # w

    def forward(self, voxels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Encode parts.

        Args:
            voxels: (N, R, R, R) bool or float occupancy of N parts.
        Returns:
            mean (N, Z), log_variance (N, Z), pose (N, 10) — see :func:`split_pose`.
        """
        # Always float32: cheap next to the decoder, bf16 3-D convolution backward is
        # slow on CPU, and the pose head feeds the Gaussian maths.
        with torch.autocast(device_type=voxels.device.type, enabled=False):
            x = voxels.to(self.latent_head.weight.dtype).unsqueeze(1)
            x = x.contiguous(memory_format=torch.channels_last_3d)  # faster oneDNN kernels
            feature = self.trunk(x).flatten(1)
            latent = self.latent_head(feature)
            mean, log_variance = latent.chunk(2, dim=-1)
            return mean, log_variance, self.pose_head(feature)


def split_pose(pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(..., 10) pose head output -> offset t (..., 3), log scale (..., 3), quaternion (..., 4)."""
    offset, log_scale, quaternion = pose.split(list(POSE_HEAD_SPLIT), dim=-1)
    return offset, log_scale, quaternion
