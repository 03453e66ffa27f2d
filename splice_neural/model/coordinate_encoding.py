"""Coordinate encodings ``φ`` shared by the pose mixer and the decoder.

Two kinds (config field ``encoding``):

* ``"fourier"`` — NeRF-style: ``[x, sin(2^k π x), cos(2^k π x)]`` for ``k < F``, applied
  to every input number independently, then a linear map to ``out_dim``.
* ``"siren"`` — one sine layer ``sin(ω0 · (W x + b))`` with SIREN initialisation
  (Sitzmann et al. 2020), ``out_dim`` wide.

The same class encodes a 3-D query point (``in_dim = 3``) and the 18 endpoint
coordinates of a part's ellipsoid (``in_dim = 18``), so "the same mapping" holds in the
sense of the paper; the two instances have their own weights.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from splice_core.errors import InvalidValueError

ENCODINGS = ("fourier", "siren")


class FourierFeatures(nn.Module):
    """Fixed sin/cos features. (..., in_dim) -> (..., in_dim * (1 + 2F))."""

    def __init__(self, in_dim: int, num_frequencies: int) -> None:
        super().__init__()
        self.in_dim = in_dim
        self.num_frequencies = num_frequencies
        freqs = (2.0 ** torch.arange(num_frequencies, dtype=torch.float32)) * math.pi
        self.register_buffer("frequencies", freqs, persistent=False)

    @property
    def out_dim(self) -> int:
        return self.in_dim * (1 + 2 * self.num_frequencies)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``[x, sin, cos]`` along the last axis: (..., in_dim) -> (..., in_dim (1 + 2F))."""
        x = x.float()
        angles = (x.unsqueeze(-1) * self.frequencies).flatten(-2)  # (..., in_dim * F)
        return torch.cat([x, torch.sin(angles), torch.cos(angles)], dim=-1)


class CoordinateEncoding(nn.Module):
    """``φ``: (..., in_dim) float32 coordinates -> (..., out_dim) features.

    Args:
        in_dim: numbers per input (3 for a point, 18 for six endpoints, 15 for a raw
            packed Gaussian).
        out_dim: feature width.
        kind: ``"fourier"`` or ``"siren"``.
        num_frequencies: Fourier octaves ``F`` (``kind="fourier"``).
        siren_omega: ``ω0`` (``kind="siren"``).
    """

    def __init__(
        self,
        in_dim: int,
        out_dim: int,
        kind: str = "fourier",
        num_frequencies: int = 8,
        siren_omega: float = 10.0,
    ) -> None:
        super().__init__()
        if kind not in ENCODINGS:
            raise InvalidValueError(f"encoding must be one of {ENCODINGS}, got {kind!r}")
        self.is_siren = kind == "siren"
        self.siren_omega = float(siren_omega)
        if self.is_siren:
            self.features = nn.Identity()
            self.linear = nn.Linear(in_dim, out_dim)
            with torch.no_grad():
                self.linear.weight.uniform_(-1.0 / in_dim, 1.0 / in_dim)
                self.linear.bias.uniform_(-1.0 / in_dim, 1.0 / in_dim)
        else:
            fourier = FourierFeatures(in_dim, num_frequencies)
            self.features = fourier
            self.linear = nn.Linear(fourier.out_dim, out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(..., in_dim) -> (..., out_dim). Fourier features are computed in float32."""
        if self.is_siren:
            return torch.sin(self.siren_omega * self.linear(x.float()))
        return self.linear(self.features(x))
