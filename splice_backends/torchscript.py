"""``torchscript``: the embed + decode path compiled with ``torch.jit.script``.

Scripting removes Python overhead per call and lets the JIT fuse elementwise work;
it also gives a module a host application can save and run without SPLICE's Python
code (``torch.jit.save(backend.scripted, path)``).
"""

from __future__ import annotations

import warnings
from typing import Any

import torch

from splice_backends.torch_backend import TorchBackend


class TorchScriptBackend(TorchBackend):
    name = "torchscript"

    def __init__(
        self,
        model: Any,
        device: str | torch.device | None = None,
        batch_size: int | None = None,
        precision: str = "fp32",
        autocast_bf16: bool = False,
        call_bucket: int | str | None = "auto",
        attention_parts: int | str = "auto",
    ) -> None:
        super().__init__(
            model,
            device=device,
            batch_size=batch_size,
            precision=precision,
            autocast_bf16=autocast_bf16,
            call_bucket=call_bucket,
            attention_parts=attention_parts,
        )
        with warnings.catch_warnings():  # torch 2.13 marks jit.script deprecated; it is what we ship
            warnings.simplefilter("ignore", DeprecationWarning)
            self.scripted = torch.jit.script(self.model.embed_decode())

    def _embed_tensors(self, z: torch.Tensor, g: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return self.scripted.embed(z, g, valid)

    def _decode_tensors(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.scripted.decode(h, valid, points, self.attention_parts)
