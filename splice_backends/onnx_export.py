"""Export a model's embed and decode steps to ONNX, in memory, dynamic in parts and points.

Two graphs rather than one, so the backend keeps the per-part embedding cache of the
torch backends (:class:`~splice_backends.torch_backend.TorchBackend`):

* ``embed``: ``z (1, P, Z) float32, g (1, P, 15) float32, valid (1, P) bool -> h (1, P, H)``;
* ``decode``: ``h (1, P, H), valid (1, P) bool, points (1, N, 3) float32 ->
  logits (1, N), attention (1, N, P)``.

``P`` and ``N`` are dynamic axes; the batch axis is fixed at 1 (the backend decodes one
shape at a time). The graphs are returned as bytes: nothing is written to disk.

We use torch's TorchScript-based exporter (``dynamo=False``): it exports this network
in about a second, where the ``torch.export`` one takes ~10 s, needs ``onnxscript`` as
well, and the export runs every time a backend is built. torch marks it deprecated;
torch is pinned, and this function is the one place to change if it goes.
"""

from __future__ import annotations

import io
import warnings
from typing import Any

import onnx  # noqa: F401  torch's exporter needs it; importing it here makes its absence a ModuleNotFoundError
import torch
from torch import nn

from splice_core.geometry import pack_gaussian_arrays

#: ONNX opset: 17 has LayerNormalization as one operator (ORT fuses it).
OPSET = 17
#: Sizes of the example inputs traced; any other size works (dynamic axes). Not 1, so
#: the tracer cannot mistake a dynamic axis for a broadcast one.
EXAMPLE_PARTS, EXAMPLE_POINTS = 3, 17


class _Embed(nn.Module):
    def __init__(self, model: Any) -> None:
        super().__init__()
        self.model = model

    def forward(self, z: torch.Tensor, g: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return self.model.embed(z, g, valid)


class _Decode(nn.Module):
    def __init__(self, model: Any) -> None:
        super().__init__()
        self.model = model

    def forward(self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.model.decode(h, valid, points)


def _export(module: nn.Module, args: tuple[torch.Tensor, ...], names: dict[str, dict[int, str]]) -> bytes:
    """ONNX bytes of ``module(*args)``; ``names`` maps every input then output name to its dynamic axes."""
    buffer = io.BytesIO()
    inputs = list(names)[: len(args)]
    outputs = list(names)[len(args) :]
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore", DeprecationWarning)  # the TorchScript exporter, see module notes
        torch.onnx.export(
            module.eval(),
            args,
            buffer,
            dynamo=False,
            input_names=inputs,
            output_names=outputs,
            dynamic_axes=names,
            opset_version=OPSET,
            do_constant_folding=True,
        )
    return buffer.getvalue()


def example_inputs(latent_dim: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Deterministic ``z (1, P, Z)``, packed ``g (1, P, 15)`` and ``valid (1, P)`` to trace with
    (valid Gaussians: centres in the box, radii 0.05-0.15, axis-aligned).

    A local generator, so exporting leaves torch's global random state alone.
    """
    generator = torch.Generator().manual_seed(0)
    z = torch.randn(1, EXAMPLE_PARTS, latent_dim, generator=generator)
    centers = torch.rand(EXAMPLE_PARTS, 3, generator=generator).numpy() - 0.5
    radii = 0.05 + 0.1 * torch.rand(EXAMPLE_PARTS, 3, generator=generator).numpy()
    rotations = torch.eye(3).expand(EXAMPLE_PARTS, 3, 3).numpy()
    g = torch.from_numpy(pack_gaussian_arrays(centers, radii, rotations).astype("float32"))[None]
    return z, g, torch.ones(1, EXAMPLE_PARTS, dtype=torch.bool)


def export_embed_decode(model: Any) -> tuple[bytes, bytes]:
    """The ``embed`` and ``decode`` ONNX graphs of ``model`` (a CPU, eval-mode SpliceModel).

    Returns:
        (embed graph, decode graph) as serialised ONNX models.
    """
    z, g, valid = example_inputs(model.config.latent_dim)
    embed = _export(
        _Embed(model),
        (z, g, valid),
        {"z": {1: "parts"}, "g": {1: "parts"}, "valid": {1: "parts"}, "h": {1: "parts"}},
    )
    with torch.no_grad():
        h = model.embed(z, g, valid)
    points = torch.rand(1, EXAMPLE_POINTS, 3, generator=torch.Generator().manual_seed(1)) - 0.5
    decode = _export(
        _Decode(model),
        (h, valid, points),
        {
            "h": {1: "parts"},
            "valid": {1: "parts"},
            "points": {1: "points"},
            "logits": {1: "points"},
            "attention": {1: "points", 2: "parts"},
        },
    )
    return embed, decode
