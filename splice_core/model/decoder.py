"""Attention-based occupancy decoder ``f_dec`` (TorchScript-compatible).

A query point is encoded by ``φ``, passes through cross-attention blocks over the part
embeddings ``{h_i}`` (no self-attention among points, so points stay independent and
can be decoded in any chunking), and an MLP on ``[φ(x); h_x]`` gives the logit.
"""

from __future__ import annotations

import torch
from torch import nn

from splice_core.model.attention import CrossAttentionBlock
from splice_core.model.config import ModelConfig
from splice_core.model.encoding import CoordinateEncoding


class OccupancyDecoder(nn.Module):
    """``decode``: h (B, P, H), valid (B, P), points (B, N, 3) -> logits (B, N), attention (B, N, P).

    ``attention`` is float32, sums to 1 over valid parts, and is the mean over heads of
    all layers (``attention_readout="mean"``) or of the last layer (``"last"``).
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.mean_readout = config.attention_readout == "mean"
        self.point_encoding = CoordinateEncoding(
            3,
            config.width,
            kind=config.encoding,
            num_frequencies=config.point_frequencies,
            siren_omega=config.siren_omega,
        )
        self.blocks = nn.ModuleList(
            [
                CrossAttentionBlock(config.width, config.embed_dim, config.heads, config.ffn_multiplier)
                for _ in range(config.cross_attention_layers)
            ]
        )
        self.norm_out = nn.LayerNorm(config.width)
        layers: list[nn.Module] = [nn.Linear(2 * config.width, config.width), nn.ReLU()]
        for _ in range(config.occupancy_mlp_layers - 2):
            layers += [nn.Linear(config.width, config.width), nn.ReLU()]
        layers.append(nn.Linear(config.width, 1))
        self.occupancy_mlp = nn.Sequential(*layers)

    def forward(self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """See class docstring."""
        phi = self.point_encoding(points)
        x = phi
        total = torch.zeros(points.shape[0], points.shape[1], h.shape[1], device=points.device)
        weights = total
        for block in self.blocks:
            x, weights = block(x, h, valid)
            if self.mean_readout:
                total = total + weights
        attention = total / float(len(self.blocks)) if self.mean_readout else weights
        logits = self.occupancy_mlp(torch.cat([phi, self.norm_out(x).to(phi.dtype)], dim=-1))
        return logits.squeeze(-1).float(), attention
