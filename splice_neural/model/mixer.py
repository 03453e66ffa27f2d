"""Pose feature mixing ``f_mix``: ``h_i = MLP([z_i; φ(v_i)])`` (no attention across parts).

``v_i`` are the six ellipsoid endpoints of ``g_i`` (18 numbers) or, in the ablation
``pose_input="raw"``, the 15 packed Gaussian numbers. Optional self-attention blocks
across parts exist only for the ablation ``part_self_attention_layers > 0``.
"""

from __future__ import annotations

import torch
from torch import nn

from splice_core.geometry import PACKED_SIZE
from splice_neural.model.attention import SelfAttentionBlock
from splice_neural.model.config import ModelConfig
from splice_neural.model.coordinate_encoding import CoordinateEncoding
from splice_neural.model.part_embedding import attach_gaussian
from splice_neural.model.pose import PackedGaussian


class SkipMLP(nn.Module):
    """Four linear layers with LayerNorm, the input re-injected before the third.

    (..., in_dim) -> (..., out_dim).
    """

    def __init__(self, in_dim: int, hidden_dim: int, out_dim: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(in_dim, hidden_dim)
        self.norm1 = nn.LayerNorm(hidden_dim)
        self.fc2 = nn.Linear(hidden_dim, hidden_dim)
        self.norm2 = nn.LayerNorm(hidden_dim)
        self.fc3 = nn.Linear(hidden_dim + in_dim, hidden_dim)
        self.norm3 = nn.LayerNorm(hidden_dim)
        self.fc4 = nn.Linear(hidden_dim, out_dim)
        self.act = nn.GELU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.act(self.norm1(self.fc1(x)))
        y = self.act(self.norm2(self.fc2(y)))
        y = self.act(self.norm3(self.fc3(torch.cat([y, x], dim=-1))))
        return self.fc4(y)


class PoseMixer(nn.Module):
    """``embed``: z (B, P, Z), g_packed (B, P, 15), valid (B, P) -> h (B, P, H).

    ``H = config.part_embedding_dim``: the mixed feature (``embed_dim``), followed by
    the packed Gaussian itself when ``attention_gaussian_bias`` is on (the decoder's
    attention bias reads it; to a backend ``h`` stays one opaque tensor). Invalid
    (padded) parts get a zero feature. TorchScript-compatible.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.use_endpoints = config.pose_input == "endpoints"
        self.append_gaussian = config.attention_gaussian_bias
        self.gaussian = PackedGaussian(config.endpoint_radius)
        pose_in = 18 if self.use_endpoints else PACKED_SIZE
        self.pose_encoding = CoordinateEncoding(
            pose_in,
            config.pose_feature_dim,
            kind=config.encoding,
            num_frequencies=config.pose_frequencies,
            siren_omega=config.siren_omega,
        )
        self.mlp = SkipMLP(config.latent_dim + config.pose_feature_dim, config.mixer_hidden_dim, config.embed_dim)
        self.self_attention = nn.ModuleList(
            [
                SelfAttentionBlock(config.embed_dim, config.heads, config.ffn_multiplier)
                for _ in range(config.part_self_attention_layers)
            ]
        )

    def pose_input(self, g_packed: torch.Tensor) -> torch.Tensor:
        """(B, P, 15) -> (B, P, 18) endpoints (or the raw 15 numbers), float32."""
        g_packed = g_packed.float()
        if self.use_endpoints:
            return self.gaussian.endpoints(g_packed).flatten(-2)
        return g_packed

    def forward(self, z: torch.Tensor, g_packed: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """See class docstring."""
        pose_feature = self.pose_encoding(self.pose_input(g_packed))
        h = self.mlp(torch.cat([z.to(pose_feature.dtype), pose_feature], dim=-1))
        for block in self.self_attention:
            h = block(h, valid)
        h = h * valid.unsqueeze(-1).to(h.dtype)
        if self.append_gaussian:
            h = attach_gaussian(h, g_packed)
        return h
