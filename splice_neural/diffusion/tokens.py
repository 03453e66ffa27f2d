"""Between parts and the fixed-size slot arrays the diffusion model works on.

A set has ``max_parts`` slots. Parts fill the first slots; the rest hold the canonical
*invalid* token (zero ``z``, the padding pose of :meth:`PartShape.to_padded`, flag off),
so padding is one fixed point the model learns to produce. Going back, each denoised
pose is made valid: rotation re-orthonormalised (nearest rotation), radii clamped positive.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.geometry import PACKED_SIZE, orthonormalize, pack_gaussian_arrays, unpack_gaussian_arrays
from splice_core.part import Part
from splice_core.shape import PartShape

#: Pose of the canonical invalid token (as ``PartShape.to_padded`` pads).
INVALID_POSE = pack_gaussian_arrays(np.zeros(3), np.full(3, 1e-2), np.eye(3))


def pack_slots(parts: Sequence[Part], max_parts: int, latent_dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Put ``parts`` into the first slots of a ``max_parts`` set, all marked valid.

    Returns:
        z (max_parts, latent_dim) float32, g (max_parts, 15) float64, valid (max_parts,) bool;
        unused slots hold the canonical invalid token.
    Raises:
        InvalidValueError: too many parts or a latent size other than ``latent_dim``.
    """
    if len(parts) > max_parts:
        raise InvalidValueError(
            f"the diffusion model takes at most {max_parts} parts (DiffusionConfig.max_parts), got {len(parts)}"
        )
    z = np.zeros((max_parts, latent_dim), dtype=np.float32)
    g = np.tile(INVALID_POSE, (max_parts, 1))
    valid = np.zeros(max_parts, dtype=bool)
    for slot, part in enumerate(parts):
        if part.z.shape != (latent_dim,):
            raise InvalidValueError(
                f"part latent size {part.z.shape[0]} does not match the diffusion model's latent_dim {latent_dim}"
            )
        z[slot] = part.z
        g[slot] = part.g.pack()
        valid[slot] = True
    return z, g, valid


def shape_slots(shape: PartShape, max_parts: int, latent_dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`pack_slots` of the shape's valid parts, in order (deleted parts are skipped)."""
    return pack_slots([part for part in shape.parts if part.valid], max_parts, latent_dim)


def gaussian_from_denoised(packed: np.ndarray, min_radius: float) -> Gaussian:
    """A valid Gaussian from a denoised packed vector (15,).

    The rotation block is replaced by its nearest rotation matrix (det +1) and radii are
    clamped to ``>= min_radius``.

    Raises:
        InvalidValueError: the vector holds NaN or infinite values.
    """
    packed = np.asarray(packed, dtype=np.float64)
    if packed.shape != (PACKED_SIZE,) or not np.all(np.isfinite(packed)):
        raise InvalidValueError(f"denoised Gaussian must be {PACKED_SIZE} finite numbers, got {packed.tolist()}")
    center, radii, rotation = unpack_gaussian_arrays(packed)
    return Gaussian(center=center, radii=np.maximum(radii, min_radius), rotation=orthonormalize(rotation))


def parts_from_slots(
    z: np.ndarray, g: np.ndarray, valid: np.ndarray, min_radius: float
) -> list[tuple[np.ndarray, Gaussian, bool]]:
    """Per slot: ``(z (latent_dim,) float32, Gaussian, valid)`` from denoised arrays.

    Args:
        z: (P, latent_dim). g: (P, 15) packed. valid: (P,) bool.
    """
    return [
        (np.asarray(z[i], np.float32), gaussian_from_denoised(g[i], min_radius), bool(valid[i])) for i in range(len(z))
    ]
