"""A network-free backend that draws each part as the box its Gaussian describes.

It needs no network and no torch, so the editor and its tests can draw real,
part-coloured geometry anywhere. Part
``i`` is the oriented box centred on ``g.center`` with axes ``g.rotation`` and
half-extents ``sqrt(3) * g.radii`` (a solid box of side ``s`` has standard deviation
``s / sqrt(12)``, so the bundled chair's box Gaussians give back its boxes exactly).

It follows :class:`splice_core.backend.DecoderBackend` with the same conventions as
:mod:`splice_neural.meshing.analytic`: per-part logits ``-sdf / width``, the union is
their maximum, and the part weights are a softmax over them.
"""

from __future__ import annotations

import numpy as np

from splice_core.backend import FieldFn, empty_field_values
from splice_core.errors import InvalidValueError
from splice_core.shape import PartShape

#: Half-extent of a part's box along each axis, in standard deviations.
BOX_HALF_EXTENT_SIGMAS = float(np.sqrt(3.0))
#: Distance (world units) over which the logit changes by one.
DEFAULT_WIDTH = 0.01


class GaussianBoxBackend:
    """Occupancy of the union of the parts' Gaussian boxes.

    Args:
        width: softness of the occupancy edge, in world units (> 0).
    """

    name = "proxy"
    #: Each part's box depends only on its own Gaussian.
    attention_is_local = True

    def __init__(self, width: float = DEFAULT_WIDTH) -> None:
        if not width > 0:
            raise InvalidValueError(f"width must be positive, got {width!r}")
        self.width = float(width)

    def field(self, shape: PartShape, with_attention: bool = True) -> FieldFn:
        """A :data:`~splice_core.backend.FieldFn`: points (N, 3) -> (logits (N,) float32,
        weights (N, len(shape)) float32 or None)."""
        indices = np.asarray(shape.valid_indices, dtype=np.int64)
        centers = np.stack([shape[i].g.center for i in indices]) if len(indices) else np.zeros((0, 3))
        axes = np.stack([shape[i].g.rotation for i in indices]) if len(indices) else np.zeros((0, 3, 3))
        halves = (
            np.stack([shape[i].g.radii for i in indices]) * BOX_HALF_EXTENT_SIGMAS if len(indices) else np.zeros((0, 3))
        )
        n_parts = len(shape)

        def evaluate(points: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
            pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
            if len(indices) == 0:
                return empty_field_values(len(pts), n_parts, with_attention)
            per_part = -_box_sdf(pts, centers, axes, halves) / self.width  # (N, K)
            logits = per_part.max(axis=1)
            if not with_attention:
                return logits.astype(np.float32), None
            shifted = np.exp(per_part - logits[:, None])
            weights = np.zeros((len(pts), n_parts), np.float32)
            weights[:, indices] = shifted / shifted.sum(axis=1, keepdims=True)
            return logits.astype(np.float32), weights

        return evaluate


def _box_sdf(points: np.ndarray, centers: np.ndarray, axes: np.ndarray, halves: np.ndarray) -> np.ndarray:
    """Signed distance of (N, 3) points to K oriented boxes -> (N, K), negative inside.

    Args:
        centers: (K, 3); axes: (K, 3, 3), column j is box axis j; halves: (K, 3) half-extents.
    """
    local = np.einsum("nkd,kdj->nkj", points[:, None, :] - centers[None], axes)  # coordinates along each axis
    excess = np.abs(local) - halves[None]
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=2)
    inside = np.minimum(excess.max(axis=2), 0.0)
    return outside + inside
