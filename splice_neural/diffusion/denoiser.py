"""The denoiser: a transformer over the set of part tokens, predicting the added noise.

No positional encoding is used across the set, so the network is permutation-equivariant:
permuting the input tokens permutes the output the same way. The timestep enters every
block through adaptive layer norm (shift, scale and a zero-initialised gate, as in DiT),
so an untrained network is the identity on its residual stream and predicts zero noise.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from splice_neural.diffusion.config import DiffusionConfig


def timestep_features(t: torch.Tensor, frequencies: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal features of (B,) timesteps -> (B, 2 * frequencies) float32."""
    exponent = -math.log(max_period) * torch.arange(frequencies, dtype=torch.float32, device=t.device) / frequencies
    angles = t.to(torch.float32)[:, None] * exponent.exp()[None, :]
    return torch.cat([angles.cos(), angles.sin()], dim=-1)


class TimestepEmbedding(nn.Module):
    """(B,) int timesteps -> (B, width) conditioning vector."""

    def __init__(self, frequencies: int, width: int) -> None:
        super().__init__()
        self.frequencies = frequencies
        self.mlp = nn.Sequential(nn.Linear(2 * frequencies, width), nn.SiLU(), nn.Linear(width, width))

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        return self.mlp(timestep_features(t, self.frequencies))


def _modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """x (B, P, W), shift/scale (B, W) -> (B, P, W)."""
    return x * (1.0 + scale[:, None, :]) + shift[:, None, :]


class SetAttention(nn.Module):
    """Multi-head self-attention across the P tokens of each set: (B, P, W) -> (B, P, W)."""

    def __init__(self, width: int, heads: int, dropout: float) -> None:
        super().__init__()
        self.heads = heads
        self.dropout = dropout
        self.qkv = nn.Linear(width, 3 * width)
        self.out = nn.Linear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, parts, width = x.shape
        q, k, v = self.qkv(x).reshape(batch, parts, 3, self.heads, width // self.heads).permute(2, 0, 3, 1, 4)
        y = F.scaled_dot_product_attention(q, k, v, dropout_p=self.dropout if self.training else 0.0)
        return self.out(y.transpose(1, 2).reshape(batch, parts, width))


class DenoiserBlock(nn.Module):
    """Pre-norm transformer block with adaLN-Zero time conditioning.

    ``forward(x (B, P, W), c (B, W)) -> (B, P, W)``.
    """

    def __init__(self, width: int, heads: int, ffn_multiplier: int, dropout: float) -> None:
        super().__init__()
        self.norm_attention = nn.LayerNorm(width, elementwise_affine=False)
        self.attention = SetAttention(width, heads, dropout)
        self.norm_ffn = nn.LayerNorm(width, elementwise_affine=False)
        self.ffn = nn.Sequential(
            nn.Linear(width, ffn_multiplier * width),
            nn.GELU(),
            nn.Dropout(dropout),
            nn.Linear(ffn_multiplier * width, width),
        )
        self.modulation = nn.Sequential(nn.SiLU(), nn.Linear(width, 6 * width))
        nn.init.zeros_(self.modulation[1].weight)
        nn.init.zeros_(self.modulation[1].bias)

    def forward(self, x: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        shift_a, scale_a, gate_a, shift_f, scale_f, gate_f = self.modulation(c).chunk(6, dim=-1)
        x = x + gate_a[:, None, :] * self.attention(_modulate(self.norm_attention(x), shift_a, scale_a))
        return x + gate_f[:, None, :] * self.ffn(_modulate(self.norm_ffn(x), shift_f, scale_f))


class PartSetDenoiser(nn.Module):
    """The denoising network: ``forward(x_t (B, P, D), t (B,) int64, category) -> (B, P, D)``,
    the noise, the clean tokens or v (``DiffusionConfig.prediction``).

    ``D = config.token_dim`` (validity flag + packed Gaussian + ``z``, rescaled).
    """

    def __init__(self, config: DiffusionConfig) -> None:
        super().__init__()
        width, dim = config.width, config.token_dim
        self.token_in = nn.Sequential(nn.Linear(dim, width), nn.SiLU(), nn.Linear(width, width))
        self.time = TimestepEmbedding(config.time_frequencies, width)
        # One row per category plus a last "any category" row, zero-initialised so that
        # conditioning starts as a no-op; unconditional models have none (and load
        # checkpoints written before conditioning existed).
        self.category = nn.Embedding(len(config.categories) + 1, width) if config.categories else None
        if self.category is not None:
            nn.init.zeros_(self.category.weight)
        self.blocks = nn.ModuleList(
            DenoiserBlock(width, config.heads, config.ffn_multiplier, config.dropout) for _ in range(config.layers)
        )
        self.norm_out = nn.LayerNorm(width, elementwise_affine=False)
        self.modulation_out = nn.Sequential(nn.SiLU(), nn.Linear(width, 2 * width))
        self.token_out = nn.Linear(width, dim)
        for layer in (self.modulation_out[1], self.token_out):
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)

    def forward(self, x: torch.Tensor, t: torch.Tensor, category: torch.Tensor | None = None) -> torch.Tensor:
        """x (B, P, D), t (B,) int64, category (B,) int64 rows of the category embedding
        (None: "any category") -> (B, P, D)."""
        c = self.time(t)
        if self.category is not None:
            if category is None:
                category = torch.full_like(t, self.category.num_embeddings - 1)
            c = c + self.category(category)
        h = self.token_in(x)
        for block in self.blocks:
            h = block(h, c)
        shift, scale = self.modulation_out(c).chunk(2, dim=-1)
        return self.token_out(_modulate(self.norm_out(h), shift, scale))
