"""What a decoder backend is.

A backend turns a :class:`~splice_core.shape.PartShape` into occupancy. It works in two
steps so an editor can cache the expensive part: :meth:`DecoderBackend.embed` computes
the per-part embeddings ``h_i`` once per shape (and, since each ``h_i`` depends only on
its own part, re-embeds only the parts an edit touched), and
:meth:`DecoderBackend.occupancy` evaluates logits at query points.

Every backend must agree with ``eager`` to within :data:`PARITY_ATOL` on logits.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import attrs
import numpy as np
import torch

from splice_core.shape import PartShape

#: Largest |logit difference| allowed between any backend and ``eager`` in fp32.
PARITY_ATOL = 1e-4


@attrs.frozen(eq=False)
class ShapeEmbedding:
    """A shape ready to decode.

    Attributes:
        h: (1, K, H) float32 embeddings of the shape's K valid parts, on the backend's device.
        part_indices: (K,) int64: column k of the attention belongs to part ``part_indices[k]``.
        n_parts: number of parts in the shape (valid or not).
    """

    h: torch.Tensor
    part_indices: np.ndarray
    n_parts: int

    @property
    def is_empty(self) -> bool:
        return len(self.part_indices) == 0


@runtime_checkable
class DecoderBackend(Protocol):
    """The protocol every backend follows (``eager``, ``torchscript``, third-party)."""

    name: str
    device: torch.device

    def embed(self, shape: PartShape) -> ShapeEmbedding:
        """Per-part embeddings of the shape's valid parts (cached where possible)."""
        ...

    def occupancy(
        self, embedding: ShapeEmbedding, points: np.ndarray, with_attention: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Occupancy logits at ``points`` (N, 3) -> ``(N,)`` float32 and, if asked,
        attention ``(N, n_parts)`` float32 over *all* parts of the shape (zeros in the
        columns of deleted parts)."""
        ...
