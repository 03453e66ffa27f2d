"""``eager``: the model's own PyTorch modules, run as they are. The reference backend."""

from __future__ import annotations

import torch

from splice_backends.torch_backend import TorchBackend


class EagerBackend(TorchBackend):
    name = "eager"

    def _embed_tensors(self, z: torch.Tensor, g: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return self.model.embed(z, g, valid)

    def _decode_tensors(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.model.decode(h, valid, points, self.attention_parts)
