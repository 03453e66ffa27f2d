"""Torch helpers for packed Gaussians (15 numbers, layout in :mod:`splice_core.geometry`).

* :class:`PackedGaussian` — a TorchScript-compatible unpacker/endpoint module, so the
  scripted embed/decode path never indexes packed vectors by bare numbers.
* :func:`gaussian_from_pose_head` — the paper's ``g = (c + t, λ·s, R(q))``.
* :func:`transform_gaussians` — applies similarity transforms (edits, augmentation).

All maths here is meant to run in float32 (callers disable autocast around it).
"""

from __future__ import annotations

import torch
from torch import nn

from splice_core.geometry import (
    ENDPOINT_RADIUS,
    PACKED_LAYOUT,
    unpack_gaussian_arrays,
)
from splice_neural.model.rotation import quaternion_to_matrix


def pack_gaussian_tensors(center: torch.Tensor, radii: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Torch twin of :func:`splice_core.geometry.pack_gaussian_arrays` (keeps autograd).

    Args:
        center: (..., 3); radii: (..., 3); rotation: (..., 3, 3).
    Returns:
        (..., 15) in the core's packed layout.
    """
    return torch.cat([center, radii, rotation.reshape(*rotation.shape[:-2], 9)], dim=-1)


class PackedGaussian(nn.Module):
    """Unpack (..., 15) Gaussians and compute their six ellipsoid endpoints.

    Equivalent to :func:`splice_core.geometry.unpack_gaussian_arrays` and
    :func:`splice_core.geometry.ellipsoid_endpoints`, but scriptable. The slice bounds
    are read from :data:`splice_core.geometry.PACKED_LAYOUT` at construction.
    """

    def __init__(self, endpoint_radius: float = ENDPOINT_RADIUS) -> None:
        super().__init__()
        self.endpoint_radius = float(endpoint_radius)
        self.center_start = int(PACKED_LAYOUT["center"].start)
        self.center_stop = int(PACKED_LAYOUT["center"].stop)
        self.radii_start = int(PACKED_LAYOUT["radii"].start)
        self.radii_stop = int(PACKED_LAYOUT["radii"].stop)
        self.rotation_start = int(PACKED_LAYOUT["rotation"].start)
        self.rotation_stop = int(PACKED_LAYOUT["rotation"].stop)

    def unpack(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(..., 15) -> center (..., 3), radii (..., 3), rotation (..., 3, 3)."""
        center = packed[..., self.center_start : self.center_stop]
        radii = packed[..., self.radii_start : self.radii_stop]
        rotation = packed[..., self.rotation_start : self.rotation_stop]
        rotation = rotation.reshape(rotation.shape[:-1] + (3, 3))
        return center, radii, rotation

    def endpoints(self, packed: torch.Tensor) -> torch.Tensor:
        """(..., 15) -> (..., 6, 3) endpoints ``+a0, -a0, +a1, -a1, +a2, -a2``."""
        center, radii, rotation = self.unpack(packed)
        axes = (rotation * radii.unsqueeze(-2)).transpose(-1, -2) * self.endpoint_radius
        plus = center.unsqueeze(-2) + axes
        minus = center.unsqueeze(-2) - axes
        stacked = torch.stack([plus, minus], dim=-2)  # (..., 3, 2, 3)
        return stacked.reshape(center.shape[:-1] + (6, 3))

    def forward(self, packed: torch.Tensor) -> torch.Tensor:
        """Alias of :meth:`endpoints`."""
        return self.endpoints(packed)


def gaussian_from_pose_head(
    centroid: torch.Tensor,
    offset: torch.Tensor,
    log_scale: torch.Tensor,
    quaternion: torch.Tensor,
    global_scale: float,
    min_radius: float,
    max_log_scale: float = 3.0,
) -> torch.Tensor:
    """The paper's ``g = (c + t, λ·s, R(q))`` as a packed Gaussian.

    ``s = exp(clamp(log_scale))`` so radii are positive and span orders of magnitude;
    ``λ = global_scale``; radii are floored at ``min_radius`` (smoothly:
    ``sqrt(r² + min²)``) so the Gaussian NLL stays finite on one-voxel-thick parts.

    Args:
        centroid: (..., 3) voxel centroid ``c`` of each part (world coordinates).
        offset: (..., 3) predicted translation ``t``.
        log_scale: (..., 3) predicted log scales.
        quaternion: (..., 4) predicted quaternion (unnormalised, ``w`` first).
        global_scale: ``λ``.
        min_radius: radius floor.
        max_log_scale: clamp on ``log_scale`` in both directions.
    Returns:
        (..., 15) packed Gaussian (radii are standard deviations).
    """
    scale = torch.exp(log_scale.clamp(-max_log_scale * 3.0, max_log_scale))
    radii = torch.sqrt((global_scale * scale) ** 2 + min_radius**2)
    rotation = quaternion_to_matrix(quaternion)
    return pack_gaussian_tensors(centroid + offset, radii, rotation)


def transform_gaussians(packed: torch.Tensor, transforms: torch.Tensor) -> torch.Tensor:
    """Apply similarity transforms ``x -> s·R·x + t`` to packed Gaussians.

    ``center' = s·R·c + t``, ``radii' = s·radii``, ``rotation' = R·rotation``.

    Args:
        packed: (..., 15)
        transforms: (..., 4, 4) homogeneous similarity matrices (uniform scale ``s > 0``,
            rotation ``R``); broadcast against ``packed``'s leading dimensions.
    Returns:
        (..., 15)
    """
    center, radii, rotation = unpack_gaussian_arrays(packed)
    linear = transforms[..., :3, :3]
    translation = transforms[..., :3, 3]
    scale = torch.linalg.det(linear).clamp_min(1e-12) ** (1.0 / 3.0)
    new_center = (linear @ center.unsqueeze(-1)).squeeze(-1) + translation
    new_rotation = (linear / scale[..., None, None]) @ rotation
    return pack_gaussian_tensors(new_center, radii * scale[..., None], new_rotation)
