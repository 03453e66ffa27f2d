"""The layout of a part embedding ``h``: the one place that packs and splits it.

With ``attention_gaussian_bias`` the decoder needs each part's Gaussian at decode time
(for the distance bias and part-frame query features), and backends cache exactly one
tensor per part. So ``h = [features (embed_dim) | packed Gaussian (15, float32)]``; the
mixer builds it with :func:`attach_gaussian` and the decoder takes it apart with
:func:`split_gaussian` (15 is :data:`splice_core.geometry.PACKED_SIZE`, written as a
literal because TorchScript cannot read module constants; a test checks they agree).
Without the bias, ``h`` is the features alone.
"""

from __future__ import annotations

import torch


def attach_gaussian(features: torch.Tensor, g_packed: torch.Tensor) -> torch.Tensor:
    """(B, P, E) features and (B, P, 15) packed Gaussians -> (B, P, E + 15) float32 ``h``."""
    return torch.cat([features.float(), g_packed.float()], dim=-1)


def split_gaussian(h: torch.Tensor, embed_dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Inverse of :func:`attach_gaussian`: (B, P, embed_dim + 15) -> features, packed Gaussians."""
    return h[..., :embed_dim], h[..., embed_dim : embed_dim + 15]  # 15 == PACKED_SIZE (scriptable literal)
