"""The machinery ``eager`` and ``torchscript`` share: part-level embedding cache and batching."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np
import torch

from splice_backends.device import choose_device
from splice_backends.hardware import resolve_precision
from splice_core.backend import FieldFn, ShapeEmbedding, empty_field_values
from splice_core.errors import InvalidValueError
from splice_core.part import Part
from splice_core.precision import check_precision
from splice_core.shape import PartShape

#: How many part embeddings a backend keeps (about 1 KB each).
PART_CACHE_SIZE = 4096
#: Query points per decoder call on a CPU. Smaller chunks keep the attention's
#: (heads × parts, points) score tensors in cache: on 2 cores, bf16, 19 parts, 8192
#: points a call decode 1.4× faster than 65536 and 1.15× faster than 32768
#: (``benchmarks/batch_size.py``).
CPU_BATCH = 8192
#: Query points per decoder call on a GPU (big launches amortise their overhead).
GPU_BATCH = 32768
#: On a CPU every decoder call is padded to a few sizes (:func:`padded_size`). oneDNN
#: builds its matmul kernels per input shape and caches them, so a call with a point
#: count it has not seen costs 7-9 ms more (a 256-point call: 5 ms at a size seen
#: before, 12-15 ms at a new one), and the sampler and an edit's update make calls of
#: every size. Padding costs compute too, so small calls round to a power of two and
#: larger ones to a multiple of this (``benchmarks/call_sizes.py``).
CALL_BUCKET = 1024


def padded_size(count: int, bucket: int | None = CALL_BUCKET) -> int:
    """``count`` points rounded up to the next power of two up to ``bucket``, to a
    multiple of ``bucket`` above it (at most 2× and at most ``bucket - 1`` points
    more); ``count`` itself when ``bucket`` is None."""
    if not bucket or count <= 0:
        return count
    if count <= bucket:
        return 1 << (count - 1).bit_length()
    return -(-count // bucket) * bucket


def resolve_attention_parts(value: int | str, model: Any) -> int:
    """The ``attention_parts`` a backend decodes ``model`` with (see :class:`TorchBackend`):
    ``"auto"`` is the decoder's ``default_attention_parts`` (0 where it has none)."""
    biased = bool(getattr(model.config, "attention_gaussian_bias", False))
    if value == "auto":
        return int(getattr(getattr(model, "decoder", None), "default_attention_parts", 0))
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InvalidValueError(f"attention_parts must be 'auto' or an integer >= 0, got {value!r}")
    if value and not biased:
        raise InvalidValueError("attention_parts needs a model with the Gaussian distance bias (it picks the nearest)")
    return value


def default_batch(device: torch.device) -> int:
    """:data:`CPU_BATCH` on a CPU, else :data:`GPU_BATCH`."""
    return CPU_BATCH if device.type == "cpu" else GPU_BATCH


class TorchBackend:
    """Base class: subclasses provide :meth:`_embed_tensors` and :meth:`_decode_tensors`.

    Embeddings are cached per :class:`Part` object. Parts are immutable and an edit
    shares the parts it does not touch, so after moving one leg only that leg is
    re-embedded. When the model mixes parts before decoding (the self-attention
    ablation) each ``h_i`` depends on every part, so the cache works per shape instead.

    Args:
        model: a :class:`splice_neural.model.SpliceModel` (anything with ``config``,
            ``embed``, ``decode`` and, for ``torchscript``, ``embed_decode``).
        device: ``None``/``"auto"`` picks CUDA when present.
        batch_size: query points per decoder call (default :func:`default_batch`).
        call_bucket: pad decoder calls to :func:`padded_size` with this bucket
            (``"auto"``: :data:`CALL_BUCKET` on a CPU, none on a GPU; None: no padding).
            Padding points are decoded and dropped, so results are unchanged.
        precision: ``fp32``, ``bf16`` (the decoder under bf16 autocast: CPU AMX / GPU
            tensor cores; part embeddings stay fp32) or ``auto`` (bf16 only where the
            device has bf16 units and the model's measured sign-flip share allows it, see
            :mod:`splice_core.precision`). :attr:`precision` holds the one in use.
        autocast_bf16: older spelling of ``precision="bf16"`` (True wins over ``precision``).
        attention_parts: each query point attends to its K nearest parts only (by
            Mahalanobis distance, where the model has the distance bias; 0: all parts).
            Default ``"auto"``: :data:`~splice_neural.model.decoder.DEFAULT_ATTENTION_PARTS`
            with the bias, else 0. :attr:`attention_parts` holds the one in use.
    """

    name = "torch"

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
        self.device = choose_device(device)
        self.model = model.to(self.device).eval()
        self.batch_size = default_batch(self.device) if batch_size is None else int(batch_size)
        if call_bucket == "auto":
            call_bucket = CALL_BUCKET if self.device.type == "cpu" else None
        self.call_bucket = int(call_bucket) if call_bucket else None
        requested = "bf16" if autocast_bf16 else check_precision(precision)
        self.precision = resolve_precision(requested, self.device, model)
        self.autocast_bf16 = self.precision == "bf16"
        config = model.config
        self.per_part = getattr(config, "part_self_attention_layers", 0) == 0
        # Gaussian-biased attention without cross-part mixing: an edit changes the field
        # only near the parts it touched (the self-attention ablation mixes all parts).
        self.attention_is_local = bool(getattr(config, "attention_gaussian_bias", False)) and self.per_part
        self.attention_parts = resolve_attention_parts(attention_parts, model)
        self._cache: OrderedDict[tuple[int, ...], tuple[tuple[Part, ...], torch.Tensor]] = OrderedDict()
        self.embedded_parts = 0  # parts actually run through the mixer (for tests/benchmarks)

    # --- hooks for subclasses -------------------------------------------------------

    def _embed_tensors(self, z: torch.Tensor, g: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def _decode_tensors(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError

    # --- protocol -------------------------------------------------------------------

    def embed(self, shape: PartShape) -> ShapeEmbedding:
        indices = np.array(shape.valid_indices, dtype=np.int64)
        parts = [shape.parts[i] for i in indices]
        if not parts:
            return ShapeEmbedding(h=torch.zeros(1, 0, 0), part_indices=indices, n_parts=len(shape))
        if self.per_part:
            missing = [p for p in parts if self._cached((p,)) is None]
            if missing:
                fresh = self._run_embed(missing)
                for k, part in enumerate(missing):
                    self._store((part,), fresh[0, k])
            h = torch.stack([self._cached((p,)) for p in parts])[None]
        else:
            key = tuple(parts)
            cached = self._cached(key)
            if cached is None:
                cached = self._run_embed(parts)[0]
                self._store(key, cached)
            h = cached[None]
        return ShapeEmbedding(h=h, part_indices=indices, n_parts=len(shape))

    def occupancy(
        self, embedding: ShapeEmbedding, points: np.ndarray, with_attention: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        points = np.asarray(points, dtype=np.float32)
        if points.ndim != 2 or points.shape[1] != 3:
            raise InvalidValueError(f"points must be (N, 3), got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise InvalidValueError("points contain NaN or infinite values")
        n = len(points)
        if embedding.is_empty:  # nothing to decode: everything is outside
            return empty_field_values(n, embedding.n_parts, with_attention)
        valid = torch.ones(1, embedding.h.shape[1], dtype=torch.bool, device=self.device)
        logits = np.empty(n, np.float32)
        # With every part valid each column is written: no zero fill, and plain slices.
        every_part = len(embedding.part_indices) == embedding.n_parts
        attention = None
        if with_attention:
            attention = (np.empty if every_part else np.zeros)((n, embedding.n_parts), np.float32)
        with torch.inference_mode(), self._autocast():
            for start in range(0, n, self.batch_size):
                rows = points[start : start + self.batch_size]
                count = len(rows)
                padded = padded_size(count, self.call_bucket)
                if padded > count:  # decoded and dropped: points are independent
                    rows = np.concatenate([rows, np.zeros((padded - count, 3), np.float32)])
                chunk = torch.from_numpy(rows).to(self.device)[None]
                out, att = self._decode_tensors(embedding.h, valid, chunk)
                logits[start : start + count] = out[0, :count].float().cpu().numpy()
                if attention is not None:
                    weights = att[0, :count].float().cpu().numpy()
                    if every_part:
                        attention[start : start + count] = weights
                    else:
                        attention[start : start + count, embedding.part_indices] = weights
        return logits, attention

    def field(self, shape: PartShape, with_attention: bool = True) -> FieldFn:
        """A :data:`~splice_core.backend.FieldFn`: points (N, 3) -> (logits, attention)."""
        embedding = self.embed(shape)
        return lambda points: self.occupancy(embedding, points, with_attention=with_attention)

    # --- internals ------------------------------------------------------------------

    def _run_embed(self, parts: list[Part]) -> torch.Tensor:
        z = torch.from_numpy(np.stack([p.z for p in parts]))[None].to(self.device)
        g = torch.from_numpy(np.stack([p.g.pack() for p in parts]).astype(np.float32))[None].to(self.device)
        valid = torch.ones(1, len(parts), dtype=torch.bool, device=self.device)
        with torch.inference_mode():  # embeddings stay fp32: pose maths is precision-sensitive
            h = self._embed_tensors(z, g, valid).float()
        self.embedded_parts += len(parts)
        return h

    def _cached(self, parts: tuple[Part, ...]) -> torch.Tensor | None:
        key = tuple(id(p) for p in parts)
        entry = self._cache.get(key)
        if entry is None or not all(a is b for a, b in zip(entry[0], parts, strict=True)):
            return None
        self._cache.move_to_end(key)
        return entry[1]

    def _store(self, parts: tuple[Part, ...], h: torch.Tensor) -> None:
        # Holding the parts keeps their ids from being reused while cached.
        self._cache[tuple(id(p) for p in parts)] = (parts, h)
        while len(self._cache) > PART_CACHE_SIZE:
            self._cache.popitem(last=False)

    def _autocast(self):
        return torch.autocast(device_type=self.device.type, dtype=torch.bfloat16, enabled=self.autocast_bf16)
