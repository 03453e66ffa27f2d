"""The paper's token rescaling: one place that maps part arrays to denoiser tokens and back.

A token is ``validity flag (1) | packed Gaussian (15) | z (latent_dim)``; :func:`token_layout`
names the slices. Rescaled (supplementary, "Diffusion model"):

* validity flag: ``+validity_scale`` for a valid part, ``-validity_scale`` otherwise;
* Gaussian centre and radii: ``× position_scale`` and ``× radii_scale`` (5 and 5);
* rotation entries: ``× rotation_scale`` (1, unchanged);
* ``z``: ``/ z_std × z_scale`` (0.1).

:func:`random_shape_scale` is the training-time augmentation (a random similarity scale
of each whole shape, 0.8–1.2). Conversions run in float64 so a float32 input survives the
round trip bit-exactly.
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np
import torch

from splice_core.errors import InvalidValueError
from splice_core.geometry import PACKED_LAYOUT, PACKED_SIZE
from splice_neural.diffusion.config import TOKEN_GROUPS, DiffusionConfig

FLAG = "valid"


def token_layout(latent_dim: int) -> dict[str, slice]:
    """Named slices of a token: ``valid`` (flag), ``gaussian`` (all 15) and its ``center``,
    ``radii``, ``rotation`` parts, and ``z``."""
    offset = 1
    layout = {FLAG: slice(0, 1), "gaussian": slice(offset, offset + PACKED_SIZE)}
    for name, part in PACKED_LAYOUT.items():
        layout[name] = slice(part.start + offset, part.stop + offset)
    layout["z"] = slice(offset + PACKED_SIZE, offset + PACKED_SIZE + latent_dim)
    return layout


@attrs.frozen
class TokenScaling:
    """Maps ``(z, g, valid)`` arrays to rescaled tokens and back (see module docstring).

    Build with :meth:`from_config`.

    Attributes:
        latent_dim: size of ``z``.
        validity_scale: magnitude of the flag.
        column_scale: (D,) float64 multiplier of each token column (1 for the flag).
    """

    latent_dim: int
    validity_scale: float
    column_scale: np.ndarray = attrs.field(eq=attrs.cmp_using(eq=np.array_equal))
    column_offset: np.ndarray | None = attrs.field(default=None, eq=attrs.cmp_using(eq=np.array_equal))
    """(D,) subtracted before scaling (the mean log radius in ``log`` mode), or None."""
    log_radii: bool = False

    @classmethod
    def from_config(cls, config: DiffusionConfig) -> TokenScaling:
        layout = token_layout(config.latent_dim)
        scale = np.ones(config.token_dim, dtype=np.float64)
        scale[layout["center"]] = config.position_scale
        scale[layout["radii"]] = config.radii_scale
        scale[layout["rotation"]] = config.rotation_scale
        scale[layout["z"]] = config.z_scale / (config.z_std if config.z_std is not None else 1.0)
        offset = None
        log_radii = config.radii_encoding == "log"
        if log_radii:
            offset = np.zeros(config.token_dim, dtype=np.float64)
            offset[layout["radii"]] = config.log_radius_mean or 0.0
            offset.setflags(write=False)
            scale[layout["radii"]] = config.radii_scale / (config.log_radius_std or 1.0)
        scale.setflags(write=False)
        return cls(
            latent_dim=config.latent_dim,
            validity_scale=config.validity_scale,
            column_scale=scale,
            column_offset=offset,
            log_radii=log_radii,
        )

    def scale_shapes(self, tokens: torch.Tensor, factors: torch.Tensor) -> torch.Tensor:
        """Scale whole shapes about the origin in token space (the training augmentation).

        Args:
            tokens: (B, P, D) tokens (not modified).
            factors: (B, P) scale per token (1 for padding, so it keeps its canonical value).
        Returns:
            (B, P, D): centres and radii of each token scaled by its factor (in ``log``
            mode the radius columns shift by the scaled ``log factor`` instead).
        """
        if not self.log_radii:
            return random_shape_scale(tokens, factors, self.latent_dim)
        layout = self.layout
        out = tokens.clone()
        out[..., layout["center"]] = out[..., layout["center"]] * factors[..., None]
        radii_scale = torch.tensor(self.column_scale[layout["radii"]], dtype=tokens.dtype)
        out[..., layout["radii"]] = out[..., layout["radii"]] + factors.log()[..., None] * radii_scale
        return out

    @property
    def layout(self) -> dict[str, slice]:
        return token_layout(self.latent_dim)

    def column_values(self, groups: dict[str, float] | None) -> torch.Tensor:
        """(D,) float32 tensor holding ``groups[name]`` on every column of group ``name``
        (ones when ``groups`` is None)."""
        values = torch.ones(len(self.column_scale), dtype=torch.float32)
        for name, value in (groups or {}).items():
            values[self.layout[name]] = float(value)
        return values

    def group_rms(self, tokens: np.ndarray) -> dict[str, float]:
        """Root mean square of ``tokens`` (..., D) over each column group of :data:`TOKEN_GROUPS`."""
        tokens = np.asarray(tokens, dtype=np.float64)
        layout = self.layout
        return {name: float(np.sqrt(np.mean(tokens[..., layout[name]] ** 2))) for name in TOKEN_GROUPS}

    def to_tokens(self, z: np.ndarray, g: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Rescale part arrays into tokens.

        Args:
            z: (..., P, latent_dim) shape codes.
            g: (..., P, 15) packed Gaussians.
            valid: (..., P) bool.
        Returns:
            (..., P, D) float64 tokens, ``D = 1 + 15 + latent_dim``.
        """
        z = np.asarray(z, dtype=np.float64)
        g = np.asarray(g, dtype=np.float64)
        valid = np.asarray(valid, dtype=bool)
        if z.shape[-1] != self.latent_dim or g.shape[-1] != PACKED_SIZE or z.shape[:-1] != valid.shape:
            raise InvalidValueError(
                f"to_tokens: expected z (..., P, {self.latent_dim}), g (..., P, {PACKED_SIZE}), valid (..., P); "
                f"got {z.shape}, {g.shape}, {valid.shape}"
            )
        flag = np.where(valid, self.validity_scale, -self.validity_scale)[..., None]
        raw = np.concatenate([flag, g, z], axis=-1)
        if self.log_radii:
            radii = self.layout["radii"]
            raw[..., radii] = np.log(np.maximum(raw[..., radii], 1e-12))
        if self.column_offset is not None:
            raw = raw - self.column_offset
        return raw * self.column_scale

    def from_tokens(self, tokens: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Revert :meth:`to_tokens`.

        Args:
            tokens: (..., P, D) float (numpy, or anything ``np.asarray`` accepts).
        Returns:
            z (..., P, latent_dim) float32, g (..., P, 15) float64 (not yet re-orthonormalised),
            valid (..., P) bool (flag > 0).
        """
        tokens = np.asarray(tokens, dtype=np.float64)
        if tokens.shape[-1] != len(self.column_scale):
            raise InvalidValueError(f"from_tokens: expected tokens (..., {len(self.column_scale)}), got {tokens.shape}")
        raw = tokens / self.column_scale
        layout = self.layout
        if self.column_offset is not None:
            raw = raw + self.column_offset
        if self.log_radii:
            raw[..., layout["radii"]] = np.exp(np.minimum(raw[..., layout["radii"]], 50.0))
        valid = raw[..., layout[FLAG]][..., 0] > 0
        return raw[..., layout["z"]].astype(np.float32), raw[..., layout["gaussian"]], valid


def random_shape_scale(tokens: Any, factors: Any, latent_dim: int) -> Any:
    """Scale whole shapes about the origin (centres and radii), in token space.

    Because rescaling is per column, scaling the rescaled centre and radii columns by
    ``s`` is the same as scaling the shape by ``s`` before rescaling.

    Args:
        tokens: (B, P, D) numpy array or torch tensor (not modified).
        factors: (B,) scale per shape, or (B, P) per token (e.g. 1 for padding tokens so
            they keep their canonical value); same library as ``tokens``.
        latent_dim: size of ``z`` (for the layout).
    Returns:
        (B, P, D) scaled copy.
    """
    layout = token_layout(latent_dim)
    out = tokens.clone() if hasattr(tokens, "clone") else np.array(tokens, copy=True)
    column = factors[:, None, None] if factors.ndim == 1 else factors[:, :, None]
    for name in ("center", "radii"):
        out[..., layout[name]] = out[..., layout[name]] * column
    return out
