"""A field wrapper that knows the final grid: it records part labels per sample and can
answer from a previous grid instead of querying the field.

Every grid the samplers visit (dense, or each coarse-to-fine level) nests in the final
``resolution`` grid, so each query point is a final-grid sample with a flat index. That
gives two things cheaply:

* **labels**: the argmax of the part weights at every queried sample, so faces can be
  coloured from the grid (``color_at="grid"``) instead of by a second round of queries;
* **reuse**: where a previous grid of the same spec evaluated a sample and the caller
  says the field cannot have changed there (``stale`` is False), its logit and label are
  returned without a query. This is how a mesh is updated after an edit
  (:mod:`.incremental`);
* **skip**: where the caller says the field is not to be asked (``skip`` is True), the
  sample is ``EMPTY_LOGIT`` with no label and no query (beyond the decoding box away from
  the parts that left it, :mod:`.shape_grid`).
"""

from __future__ import annotations

import numpy as np

from splice_core.backend import EMPTY_LOGIT
from splice_core.errors import InvalidValueError
from splice_neural.meshing.corner_grid import GridLogits, GridSpec
from splice_neural.meshing.field import FieldFn

#: Label of samples whose part is unknown (not queried, or a field without weights).
NO_LABEL = -1


class GridField:
    """Wrap ``field_fn`` for sampling on ``spec`` (the final grid).

    Args:
        field_fn: the field.
        spec: the final grid; every point asked for must be one of its samples.
        record_labels: keep the argmax of the part weights per sample in :attr:`labels`.
        previous: an earlier sampling of a field on the same grid, with labels when
            ``record_labels``.
        stale: ``spec.shape`` bool, True where the field may differ from ``previous``;
            required with ``previous``.
        skip: ``spec.shape`` bool, True where the field is not asked (``EMPTY_LOGIT``).

    Attributes:
        labels: ``spec.shape`` int16 part index per sample, :data:`NO_LABEL` where unknown;
            None unless ``record_labels``.
        queried: points actually sent to ``field_fn``.
    """

    def __init__(
        self,
        field_fn: FieldFn,
        spec: GridSpec,
        *,
        record_labels: bool = False,
        previous: GridLogits | None = None,
        stale: np.ndarray | None = None,
        skip: np.ndarray | None = None,
    ) -> None:
        if skip is not None and skip.shape != spec.shape:
            raise InvalidValueError(f"skip must be a bool volume of shape {spec.shape}")
        self.field_fn = field_fn
        self._skip = None if skip is None else skip.reshape(-1)
        self.spec = spec
        self.labels = np.full(spec.shape, NO_LABEL, dtype=np.int16) if record_labels else None
        self.queried = 0
        self._reusable: np.ndarray | None = None
        if previous is not None:
            if stale is None or stale.shape != spec.shape:
                raise InvalidValueError(f"stale must be a bool volume of shape {spec.shape}")
            if previous.spec.shape != spec.shape or not np.array_equal(previous.spec.bounds, spec.bounds):
                raise InvalidValueError("the previous grid lies on a different grid than the one asked for")
            if record_labels and previous.labels is None:
                raise InvalidValueError("the previous grid has no part labels to reuse")
            self._reusable = (previous.evaluated & ~stale).reshape(-1)
            self._old_logits = previous.volume.reshape(-1)
            self._old_labels = None if previous.labels is None else previous.labels.reshape(-1)

    def flat_index(self, points: np.ndarray) -> np.ndarray:
        """(N,) flat final-grid indices of (N, 3) sample points."""
        ijk = self.spec.nearest(points)
        if ijk.size and (ijk.min() < 0 or ijk.max() > self.spec.shape[0] - 1):
            raise InvalidValueError("a query point lies outside the grid")
        return np.ravel_multi_index(ijk.T, self.spec.shape)

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, None]:
        """Logits (N,) at grid samples ``points`` (N, 3); part weights are kept, not returned."""
        index = self.flat_index(points)
        logits = np.empty(len(index), dtype=np.float32)
        fresh = np.ones(len(index), dtype=bool)
        if self._skip is not None:
            skipped = self._skip[index]
            logits[skipped] = EMPTY_LOGIT
            fresh &= ~skipped
        if self._reusable is not None:
            reused = fresh & self._reusable[index]
            old = index[reused]
            logits[reused] = self._old_logits[old]
            if self.labels is not None:
                self.labels.reshape(-1)[old] = self._old_labels[old]
            fresh &= ~reused
        if fresh.any():
            values, weights = self.field_fn(np.ascontiguousarray(points[fresh], dtype=np.float32))
            logits[fresh] = np.asarray(values, dtype=np.float32).reshape(-1)
            if self.labels is not None and weights is not None:
                self.labels.reshape(-1)[index[fresh]] = np.argmax(np.asarray(weights), axis=1)
            self.queried += int(fresh.sum())
        return logits, None


def labels_at_vertices(labels: np.ndarray, spec: GridSpec, vertices: np.ndarray) -> np.ndarray:
    """Part label of each mesh vertex: the label of the nearest grid sample.

    Marching-cubes vertices lie on edges of cells that straddle the surface, and the
    samplers evaluate every corner of such cells, so the nearest sample was queried.

    Args:
        labels: ``spec.shape`` int16 per-sample labels.
        vertices: (V, 3) world coordinates.
    Returns:
        (V,) int64 labels (:data:`NO_LABEL` where the sample has none).
    """
    ijk = np.clip(spec.nearest(vertices), 0, spec.shape[0] - 1)
    return labels[ijk[:, 0], ijk[:, 1], ijk[:, 2]].astype(np.int64)


def face_labels_from_grid(labels: np.ndarray, spec: GridSpec, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) int64 part per face: the label two of its vertices agree on, else its first vertex's."""
    if len(faces) == 0:
        return np.zeros(0, dtype=np.int64)
    at = labels_at_vertices(labels, spec, vertices)[faces]
    out = at[:, 0].copy()
    second = at[:, 1] == at[:, 2]
    out[second] = at[second, 1]
    return out
