"""What a decoder backend is: the contract between the editing core and any decoder.

The core knows a backend only through this module; it never imports torch or a
network. A backend turns a :class:`~splice_core.shape.PartShape` into an occupancy
*field*: a function from query points to logits (and, for colouring and the attention
view, each point's weights over the shape's parts). Everything that meshes, renders or
serves a shape talks to :meth:`DecoderBackend.field` and reads the two attributes below.

Backends that cache per-part work (the torch ones) follow :class:`EmbeddingBackend`
as well: :meth:`~EmbeddingBackend.embed` computes the part embeddings once per shape
(re-embedding only the parts an edit touched) and :meth:`~EmbeddingBackend.occupancy`
evaluates logits against an embedding.

Backends register through the ``splice_register_backends`` hook
(:mod:`splice_core.hookspecs`) as ``(name, factory)`` pairs; a factory is called as
``factory(model, device=None, **options)`` where ``model`` is whatever the backend
decodes with (``None`` for network-free backends such as ``proxy``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import attrs
import numpy as np

from splice_core.shape import PartShape

#: Largest |logit difference| allowed between any backend and ``eager`` in fp32.
PARITY_ATOL = 1e-4

#: The box every decoder's field is defined on, per axis, in the canonical frame
#: (shapes fit [-0.5, 0.5]³; the margin leaves room for small moves and the surface
#: band). Meshing, training targets and evaluation all use this box.
DECODING_BOX: tuple[float, float] = (-0.55, 0.55)

#: The logit a backend returns where no part can be (an empty shape, skipped space):
#: sigmoid(-20) ≈ 2e-9, safely "outside" for every threshold in use.
EMPTY_LOGIT = -20.0

#: points (N, 3) float -> (logits (N,) float32, attention (N, n_parts) float32 or None).
#: Attention columns follow the shape's parts, valid or not (zeros for deleted parts).
FieldFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None]]


@runtime_checkable
class DecoderBackend(Protocol):
    """The protocol every backend follows (``eager``, ``torchscript``, ``onnx``, ``proxy``, third-party).

    Attributes:
        name: the name it is registered under.
        attention_is_local: True when an edit can change the field only where the parts
            it touched carry attention weight (decoders with the Gaussian distance bias and
            no mixing across parts), so a mesher may re-evaluate just there; False for
            decoders that mix every part into every other.
    """

    name: str
    attention_is_local: bool

    def field(self, shape: PartShape, with_attention: bool = True) -> FieldFn:
        """The occupancy field of ``shape`` (see :data:`FieldFn`)."""
        ...


@attrs.frozen(eq=False)
class ShapeEmbedding:
    """A shape ready to decode by an :class:`EmbeddingBackend`.

    Attributes:
        h: (1, K, H) embeddings of the shape's K valid parts, in the backend's own array
            type and device (a torch tensor for the torch backends).
        part_indices: (K,) int64: column k of the attention belongs to part ``part_indices[k]``.
        n_parts: number of parts in the shape (valid or not).
    """

    h: Any
    part_indices: np.ndarray
    n_parts: int

    @property
    def is_empty(self) -> bool:
        return len(self.part_indices) == 0


@runtime_checkable
class EmbeddingBackend(DecoderBackend, Protocol):
    """A backend that embeds parts once and evaluates many points against the embedding."""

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


def empty_field_values(n_points: int, n_parts: int, with_attention: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """What every backend returns for a shape with no valid part: all outside, no attention."""
    attention = np.zeros((n_points, n_parts), np.float32) if with_attention else None
    return np.full(n_points, EMPTY_LOGIT, np.float32), attention
