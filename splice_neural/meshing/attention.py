"""The decoder's attention over parts, read at a mesh's vertices: what the attention view shows.

The field's part weights (:data:`~.field.FieldFn`) are the decoder's cross-attention
over the parts at each query point: per point they sum to 1 over the valid parts.
The mesher takes only their argmax (face colours); here the weight itself is kept, so
a part's share of every surface point can be drawn as a heat map
(:mod:`.heat_scale`). A selection of several parts (a label such as ``leg``) shows
their summed weight.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh

from splice_core.errors import InvalidValueError
from splice_neural.meshing.field import DEFAULT_BATCH_SIZE, FieldFn, evaluate_field
from splice_neural.meshing.heat_scale import heat_colors


def vertex_attention(field_fn: FieldFn, vertices: np.ndarray, *, batch_size: int = DEFAULT_BATCH_SIZE) -> np.ndarray:
    """(V, P) float32 attention weights over the P parts at (V, 3) ``vertices``.

    Raises:
        InvalidValueError: the field gives no part weights.
    """
    weights = evaluate_field(field_fn, np.asarray(vertices), batch_size=batch_size, want_weights=True).part_weights
    if weights is None:
        if len(vertices) == 0:
            return np.zeros((0, 0), np.float32)
        raise InvalidValueError("this decoder gives no attention weights to show")
    return np.asarray(weights, dtype=np.float32)


def parts_attention(weights: np.ndarray, parts: Sequence[int]) -> np.ndarray:
    """(V,) float32 summed weight of ``parts`` (indices into the P columns of (V, P) ``weights``)."""
    columns = np.asarray(list(parts), dtype=np.int64)
    if columns.size == 0:
        raise InvalidValueError("attention: no part chosen")
    if weights.ndim != 2 or columns.min() < 0 or columns.max() >= weights.shape[1]:
        raise InvalidValueError(f"attention: parts {columns.tolist()} not among the {weights.shape[-1]} parts")
    return np.clip(weights[:, columns].sum(axis=1), 0.0, 1.0).astype(np.float32)


def attention_mesh(mesh: trimesh.Trimesh, values: np.ndarray) -> trimesh.Trimesh:
    """A copy of ``mesh`` with vertex colours from (V,) weights on the heat scale."""
    values = np.asarray(values).reshape(-1)
    if len(values) != len(mesh.vertices):
        raise InvalidValueError(f"attention: {len(values)} weights for {len(mesh.vertices)} vertices")
    coloured = trimesh.Trimesh(mesh.vertices.copy(), mesh.faces.copy(), process=False)
    coloured.visual = trimesh.visual.ColorVisuals(mesh=coloured, vertex_colors=heat_colors(values))
    return coloured
