"""Differentiable rotation maths in torch (quaternions, axis-angle).

Same conventions as :mod:`splice_core.geometry`: quaternions are ``(w, x, y, z)``,
rotation matrices act on column vectors and their columns are principal axes. All
functions are TorchScript-compatible and work on any leading batch shape.
"""

from __future__ import annotations

import torch


def quaternion_to_matrix(quaternion: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """Quaternion ``(w, x, y, z)`` of any non-zero norm -> rotation matrix.

    The quaternion is normalised first, so the gradient is well defined for any
    non-zero input (this is how the encoder's pose head is turned into ``R(q)``).

    Args:
        quaternion: (..., 4)
        eps: floor on the norm, avoids a division by zero.
    Returns:
        (..., 3, 3) orthonormal, det +1.
    """
    q = quaternion / quaternion.norm(dim=-1, keepdim=True).clamp_min(eps)
    w, x, y, z = q.unbind(-1)
    two = 2.0
    row0 = torch.stack([1 - two * (y * y + z * z), two * (x * y - w * z), two * (x * z + w * y)], dim=-1)
    row1 = torch.stack([two * (x * y + w * z), 1 - two * (x * x + z * z), two * (y * z - w * x)], dim=-1)
    row2 = torch.stack([two * (x * z - w * y), two * (y * z + w * x), 1 - two * (x * x + y * y)], dim=-1)
    return torch.stack([row0, row1, row2], dim=-2)


def axis_angle_to_matrix(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rotation by ``angle`` radians about ``axis`` (any non-zero length).

    Args:
        axis: (..., 3)
        angle: (...) radians
    Returns:
        (..., 3, 3)
    """
    unit = axis / axis.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    half = 0.5 * angle
    quaternion = torch.cat([torch.cos(half)[..., None], torch.sin(half)[..., None] * unit], dim=-1)
    return quaternion_to_matrix(quaternion)
