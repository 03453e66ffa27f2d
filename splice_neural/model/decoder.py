"""Attention-based occupancy decoder ``f_dec`` (TorchScript-compatible).

A query point is encoded by ``φ``, passes through cross-attention blocks over the part
embeddings ``{h_i}`` (no self-attention among points, so points stay independent and
can be decoded in any chunking), and an MLP on ``[φ(x); h_x]`` gives the logit.
"""

from __future__ import annotations

import torch
from torch import nn

from splice_neural.model.attention import CrossAttentionBlock
from splice_neural.model.config import ModelConfig
from splice_neural.model.coordinate_encoding import CoordinateEncoding, FourierFeatures
from splice_neural.model.part_embedding import split_gaussian
from splice_neural.model.pose import PackedGaussian

#: Cap on the squared Mahalanobis distance fed to the attention bias.
MAX_DISTANCE = 1.0e4
#: Part-frame coordinates are clamped to ±this many standard deviations before encoding.
LOCAL_CLAMP = 8.0
#: Parts a query point attends to when decoding (the nearest by Mahalanobis distance;
#: 0: all), in shapes of at least RESTRICT_FACTOR times as many parts. The distance bias
#: already gives far parts almost no weight: on a dense 64³ grid of real chair
#: partnet_2320 (19 parts) the 8 nearest change 0 (default) and 1 (fast) of 274,625
#: signs, the largest logit change within 3 logits of the surface being 0.34 and 0.14;
#: on partnet_3223 (11) and 37107 (13) none (``benchmarks/attention_parts.py``). Per
#: point the work after the scores then stops growing with the part count.
#:
#: With ``attention_window`` R a part beyond R σ gets no weight, so a call whose points
#: have at most k parts within R σ each is decoded exactly by its k nearest: the decoder
#: then restricts to min(K, k) parts. That is what makes the window pay on a CPU: over
#: every query of a 128³ decode by the bundled ``fast`` (R = 3) a point has 1.3 parts in
#: reach on average and at most 4 (partnet_2320, 19 parts; partnet_3223, 11).
DEFAULT_ATTENTION_PARTS = 8
#: A shape is restricted only from this many times ``attention_parts`` parts on: below,
#: choosing the nearest (top-k, gathers, scattering the weights back) costs about what it
#: saves. Measured with K = 8 on 2 cores, fp32: 0.92-1.0× the decoder's speed at 11 and 13
#: parts, 1.06-1.23× at 16-19, 1.43× (default) and 2.14× (fast) at 48.
RESTRICT_FACTOR = 2


class OccupancyDecoder(nn.Module):
    """``decode``: h (B, P, H), valid (B, P), points (B, N, 3) -> logits (B, N), attention (B, N, P).

    With ``attention_gaussian_bias`` the last 15 numbers of ``h`` are the part's packed
    Gaussian (see :class:`~splice_neural.model.mixer.PoseMixer`), used for the distance
    bias of every attention head.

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
        self.distance_bias = config.attention_gaussian_bias
        # R² of the attention window, 0 without one (the config refuses a window without
        # the distance bias).
        self.window_sq = config.attention_window**2
        self.max_distance = MAX_DISTANCE
        self.embed_dim = config.embed_dim
        self.gaussian = PackedGaussian(config.endpoint_radius)
        self.use_local = config.attention_local_features
        self.local_clamp = LOCAL_CLAMP
        self.restrict_factor = RESTRICT_FACTOR
        #: The ``attention_parts`` backends decode with by default (``"auto"``): picking the
        #: nearest needs the distance bias.
        self.default_attention_parts = DEFAULT_ATTENTION_PARTS if self.distance_bias else 0
        self.local_features = FourierFeatures(3, config.local_frequencies)
        local_dim = self.local_features.out_dim if self.use_local else 0
        self.blocks = nn.ModuleList(
            [
                CrossAttentionBlock(
                    config.width,
                    config.embed_dim,
                    config.heads,
                    config.ffn_multiplier,
                    self.distance_bias,
                    local_dim if index == 0 else 0,
                    config.attention_window,
                )
                for index in range(config.cross_attention_layers)
            ]
        )
        self.norm_out = nn.LayerNorm(config.width)
        layers: list[nn.Module] = [nn.Linear(2 * config.width, config.width), nn.ReLU()]
        for _ in range(config.occupancy_mlp_layers - 2):
            layers += [nn.Linear(config.width, config.width), nn.ReLU()]
        layers.append(nn.Linear(config.width, 1))
        self.occupancy_mlp = nn.Sequential(*layers)

    def part_frame(self, g_packed: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """Coordinates of every point in every part's Gaussian frame, ``diag(1/r) Rᵀ (x - c)``.

        Element-wise float32 maths (no matmul, so bf16 autocast does not touch it).
        Point-major, like every per-point-and-part tensor in the decoder (see
        :class:`~splice_neural.model.attention.MultiHeadAttention`).

        Args:
            g_packed: (B, P, 15); points: (B, N, 3).
        Returns:
            (B, N, P, 3) float32, in standard deviations along each principal axis.
        """
        center, radii, rotation = self.gaussian.unpack(g_packed.float())
        # Row k of `to_local` is axis k over its radius: local_k = a_k·(x - c) / r_k.
        to_local = rotation.transpose(-1, -2) / radii.clamp_min(1e-4).unsqueeze(-1)  # (B, P, 3, 3)
        # As one GEMM, x·(a_k/r_k) - c·(a_k/r_k): a (B, N, P, 3) broadcast and three
        # reductions cost 8× more (3.6 against 0.44 ms for 8192 points and 11 parts).
        # The points are centred on the parts' mean first, which keeps the cancellation
        # error near a part at ~1e-6 σ.
        batch, parts = center.shape[0], center.shape[1]
        middle = center.mean(dim=1, keepdim=True)  # (B, 1, 3)
        rows = to_local.reshape(batch, parts * 3, 3)  # (B, 3P, 3)
        shift = (rows * (center - middle).repeat_interleave(3, dim=1)).sum(-1)  # (B, 3P)
        frame = torch.baddbmm(-shift.unsqueeze(1), points.float() - middle, rows.transpose(1, 2))  # (B, N, 3P)
        return frame.reshape(batch, points.shape[1], parts, 3)

    def mahalanobis(self, g_packed: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """Squared Mahalanobis distance of every point to every part's Gaussian.

        Args:
            g_packed: (B, P, 15); points: (B, N, 3).
        Returns:
            (B, N, P) float32, clamped to [0, MAX_DISTANCE].
        """
        return self.part_frame(g_packed, points).pow(2).sum(-1).clamp_max(self.max_distance)

    def forward(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor, attention_parts: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """See class docstring. ``attention_parts`` K > 0 (with the distance bias): each
        point attends only to its K nearest parts by Mahalanobis distance, in shapes of
        at least :data:`RESTRICT_FACTOR` × K parts (see :data:`DEFAULT_ATTENTION_PARTS`)."""
        distance: torch.Tensor | None = None
        local: torch.Tensor | None = None
        selected: torch.Tensor | None = None
        if self.distance_bias:
            h, g_packed = split_gaussian(h, self.embed_dim)
            frame = self.part_frame(g_packed, points)
            distance = frame.pow(2).sum(-1).clamp_max(self.max_distance)
            rank = distance  # masked parts last, so they never take a valid part's place
            if attention_parts > 0 and not bool(valid.all()):
                rank = distance.masked_fill(~valid[:, None, :], float("inf"))
            if attention_parts > 0 and self.window_sq > 0.0 and not torch.jit.is_tracing():
                # Parts beyond the window get no weight, so the nearest K = the most any
                # point of the call has inside it are exact (see DEFAULT_ATTENTION_PARTS).
                inside = int((rank < self.window_sq).sum(dim=-1).max())
                attention_parts = max(1, min(attention_parts, inside))
            if attention_parts > 0 and distance.shape[-1] >= self.restrict_factor * attention_parts:
                selected = rank.topk(attention_parts, dim=-1, largest=False, sorted=False).indices  # (B, N, K)
                distance = distance.gather(2, selected)
                frame = frame.gather(2, selected.unsqueeze(-1).expand(-1, -1, -1, 3))
            if self.use_local:
                # u = ℓ/4: octave k has a period of 8/2^k standard deviations.
                local = self.local_features(frame.clamp(-self.local_clamp, self.local_clamp) * 0.25)
        phi = self.point_encoding(points)
        x = phi
        total = torch.zeros(points.shape[0], points.shape[1], h.shape[1], device=points.device)
        weights = total
        # The window's term depends on the distance only: computed once for every layer.
        window_bias: torch.Tensor | None = None
        if distance is not None and self.window_sq > 0.0:
            window_bias = self.blocks[0].attention.window_bias(distance)
        for index, block in enumerate(self.blocks):
            x, weights = block(x, h, valid, distance, local if index == 0 else None, selected, window_bias)
            if self.mean_readout:
                total = total + weights
        attention = total / float(len(self.blocks)) if self.mean_readout else weights
        logits = self.occupancy_mlp(torch.cat([phi, self.norm_out(x).to(phi.dtype)], dim=-1))
        return logits.squeeze(-1).float(), attention
