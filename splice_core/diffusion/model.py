"""``DiffusionModel``: the denoiser with its config, noise schedule and token rescaling.

This is the object ops and the generation API take (``ctx.services["diffusion"]``).
"""

from __future__ import annotations

import torch
from torch import nn

from splice_core.diffusion.config import DiffusionConfig
from splice_core.diffusion.denoiser import PartSetDenoiser
from splice_core.diffusion.rescale import TokenScaling
from splice_core.diffusion.schedule import NoiseSchedule


class DiffusionModel(nn.Module):
    """Latent diffusion over part sets.

    Attributes:
        config: the :class:`DiffusionConfig` it was built from.
        denoiser: :class:`PartSetDenoiser`.
        schedule: :class:`NoiseSchedule` (not a parameter; rebuilt from the config).
        scaling: :class:`TokenScaling` (from the config).
    """

    def __init__(self, config: DiffusionConfig) -> None:
        super().__init__()
        self.config = config
        self.denoiser = PartSetDenoiser(config)
        self.schedule = NoiseSchedule.from_config(config)
        self.scaling = TokenScaling.from_config(config)

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def forward(self, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Predicted noise: x_t (B, P, D) float32, t (B,) int64 -> (B, P, D)."""
        return self.denoiser(x_t, t)

    def parameter_bytes(self) -> int:
        """Size of the float32 weights in bytes (the safetensors payload, roughly)."""
        return sum(p.numel() for p in self.parameters()) * 4
