"""A field wrapper that knows the final grid: it records what the field says per sample
and can answer from a previous grid instead of querying the field.

Every grid the samplers visit (dense, or each coarse-to-fine level) nests in the final
``resolution`` grid, so each query point is a final-grid sample with a flat index. That
gives, cheaply:

* **labels**: the argmax of the part weights at every queried sample, so faces can be
  coloured from the grid (``color_at="grid"``) instead of by a second round of queries;
* **weights**: the part weights themselves at the queried samples
  (:class:`~splice_neural.meshing.sample_weights.SampleWeights`), what the next edit's
  update reads to see where the edited parts carried attention (:mod:`.incremental`);
* **reuse**: where a previous grid of the same spec queried a sample and the caller
  says the field cannot have changed there (``stale`` is False), its logit, label and
  weights are returned without a query; :meth:`GridField.refresh` re-queries samples the
  caller later finds stale. This is how a mesh is updated after an edit;
* **skip**: where the caller says the field is not to be asked (``skip`` is True), the
  sample is ``EMPTY_LOGIT`` with no label and no query (space no part reaches,
  :mod:`.empty_space`, and beyond the decoding box away from the parts that left it,
  :mod:`.shape_grid`).
"""

from __future__ import annotations

import numpy as np

from splice_core.backend import EMPTY_LOGIT
from splice_core.errors import InvalidValueError
from splice_neural.meshing.corner_grid import GridLogits, GridSpec
from splice_neural.meshing.field import FieldFn
from splice_neural.meshing.sample_weights import SampleWeights, to_float16

#: Label of samples whose part is unknown (not queried, or a field without weights).
NO_LABEL = -1


class GridField:
    """Wrap ``field_fn`` for sampling on ``spec`` (the final grid).

    Args:
        field_fn: the field.
        spec: the final grid; every point asked for must be one of its samples.
        record_labels: keep the argmax of the part weights per sample in :attr:`labels`.
        record_weights: keep the part weights of queried samples (:meth:`sample_weights`).
        previous: an earlier sampling of a field on the same grid, with labels when
            ``record_labels``.
        stale: ``spec.shape`` bool, True where the field may differ from ``previous``;
            required with ``previous``.
        skip: ``spec.shape`` bool, True where the field is not asked (``EMPTY_LOGIT``).
        track: part columns whose summed weight is kept per queried sample in
            :attr:`tracked` (the edited parts, for :mod:`.incremental`).

    Attributes:
        labels: ``spec.shape`` int16 part index per sample, :data:`NO_LABEL` where unknown;
            None unless ``record_labels``.
        queried: points actually sent to ``field_fn``.
        fresh: ``spec.shape`` bool, the samples sent to ``field_fn``.
        from_previous: ``spec.shape`` bool, samples whose answer still comes from
            ``previous`` (reusable, not refreshed nor invalidated); all False without
            ``previous``.
        answered_from_previous: ``spec.shape`` bool, samples answered from ``previous``
            since the caller last cleared it (which answers a sampler run relied on).
        tracked: (spec.size,) float32 summed weight of the ``track`` columns at fresh
            samples (0 elsewhere); None without ``track``.
    """

    def __init__(
        self,
        field_fn: FieldFn,
        spec: GridSpec,
        *,
        record_labels: bool = False,
        record_weights: bool = False,
        previous: GridLogits | None = None,
        stale: np.ndarray | None = None,
        skip: np.ndarray | None = None,
        track: list[int] | None = None,
    ) -> None:
        if skip is not None and skip.shape != spec.shape:
            raise InvalidValueError(f"skip must be a bool volume of shape {spec.shape}")
        self.field_fn = field_fn
        self.spec = spec
        self._skip = None if skip is None else skip.reshape(-1)
        self.labels = np.full(spec.shape, NO_LABEL, dtype=np.int16) if record_labels else None
        self.queried = 0
        self.fresh = np.zeros(spec.shape, dtype=bool)
        self.from_previous = np.zeros(spec.shape, dtype=bool)
        self.answered_from_previous = np.zeros(spec.shape, dtype=bool)
        self._track = None if track is None else list(track)
        self.tracked = None if track is None else np.zeros(spec.size, np.float32)
        self._chunks: list[tuple[np.ndarray, np.ndarray]] | None = [] if record_weights else None
        self._n_parts = 0
        self._values: np.ndarray | None = None
        self._previous = previous
        if previous is not None:
            if stale is None or stale.shape != spec.shape:
                raise InvalidValueError(f"stale must be a bool volume of shape {spec.shape}")
            if previous.spec.shape != spec.shape or not np.array_equal(previous.spec.bounds, spec.bounds):
                raise InvalidValueError("the previous grid lies on a different grid than the one asked for")
            if record_labels and previous.labels is None:
                raise InvalidValueError("the previous grid has no part labels to reuse")
            reusable = previous.evaluated & ~stale
            if previous.skipped is not None:  # EMPTY_LOGIT there was a decision, not a field value
                reusable &= ~previous.skipped
            if skip is not None:  # skipped now: answered EMPTY_LOGIT, keeps no weights
                reusable &= ~skip
            self.from_previous = reusable.copy()
            # Answers known without a query: the previous values, then every fresh query.
            self._values = previous.volume.reshape(-1).astype(np.float32, copy=True)
            self._old_labels = None if previous.labels is None else previous.labels.reshape(-1)
            if previous.weights is not None:
                self._n_parts = previous.weights.n_parts

    @property
    def skipped(self) -> np.ndarray | None:
        """``spec.shape`` bool: the samples never asked of the field (``EMPTY_LOGIT``)."""
        return None if self._skip is None else self._skip.reshape(self.spec.shape)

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
        todo = np.ones(len(index), dtype=bool)
        if self._skip is not None:
            skipped = self._skip[index]
            logits[skipped] = EMPTY_LOGIT
            todo &= ~skipped
        if self._values is not None:
            reused = todo & self.from_previous.reshape(-1)[index]
            known = reused | (todo & self.fresh.reshape(-1)[index])
            logits[known] = self._values[index[known]]
            if self.labels is not None:
                self.labels.reshape(-1)[index[reused]] = self._old_labels[index[reused]]
            self.answered_from_previous.reshape(-1)[index[reused]] = True
            todo &= ~known
        if todo.any():
            logits[todo] = self._query(index[todo], np.ascontiguousarray(points[todo], dtype=np.float32))
        return logits, None

    def invalidate(self, flat_index: np.ndarray) -> None:
        """Stop answering samples ``flat_index`` from ``previous``: each is queried when
        next asked for (so one the sampler never needs costs nothing)."""
        self.from_previous.reshape(-1)[np.asarray(flat_index, dtype=np.int64)] = False

    def refresh(self, flat_index: np.ndarray) -> None:
        """Query the field now at samples ``flat_index`` that still answer from ``previous``
        (skipped and already fresh samples are left alone), so later calls see the new
        values; used when the caller finds more of the grid stale."""
        flat = np.asarray(flat_index, dtype=np.int64).reshape(-1)
        flat = flat[self.from_previous.reshape(-1)[flat]]
        if self._skip is not None:
            flat = flat[~self._skip[flat]]
        if flat.size:
            self._query(flat, self.spec.points(flat).astype(np.float32))

    def _query(self, flat: np.ndarray, points: np.ndarray) -> np.ndarray:
        values, weights = self.field_fn(points)
        values = np.asarray(values, dtype=np.float32).reshape(-1)
        self.queried += len(flat)
        self.fresh.reshape(-1)[flat] = True
        self.from_previous.reshape(-1)[flat] = False
        if self._values is not None:
            self._values[flat] = values
        if weights is not None:
            weights = np.asarray(weights)
            if self.labels is not None:
                self.labels.reshape(-1)[flat] = np.argmax(weights, axis=1)
            if self._chunks is not None:
                self._chunks.append((flat.copy(), to_float16(weights)))
                self._n_parts = max(self._n_parts, weights.shape[1])
            if self.tracked is not None:
                cols = [c for c in self._track if c < weights.shape[1]]
                self.tracked[flat] = weights[:, cols].sum(axis=1) if cols else 0.0
        return values

    def sample_weights(self, evaluated: np.ndarray) -> SampleWeights | None:
        """The part weights of the finished grid at the samples ``evaluated`` (the
        sampler's final set) holds: fresh rows, and the previous rows of reused samples.
        None unless ``record_weights``."""
        if self._chunks is None:
            return None
        chunks = []
        previous = None if self._previous is None else self._previous.weights
        if previous is not None:
            kept = np.flatnonzero(self.from_previous & evaluated)
            found, rows = previous.rows(kept)
            chunks.append((kept[found], rows[found]))
        chunks.extend(self._chunks)
        weights = SampleWeights.from_chunks(chunks, self._n_parts)
        # Samples queried for the update's fill but not kept by the sampler are dropped.
        kept = evaluated.reshape(-1)[weights.index]
        return SampleWeights(index=weights.index[kept], weights=weights.weights[kept])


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
