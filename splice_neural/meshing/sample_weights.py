"""The decoder's part weights at the grid samples it was asked about, kept compactly.

An edit can change the field only where the edited parts carry attention
(:mod:`.incremental`), so after an edit the mesher needs, at every sample it could
reuse, the weight the *old* field gave the edited parts. The field returns those
weights with every query anyway; this keeps them, for the queried samples only (a
sparse set: near the surface, plus the coarse level), as float16 rows. Memory is
``2 · P`` bytes per queried sample: about 2.4 MB for 20 parts at 64³ and 10 MB at 128³.
"""

from __future__ import annotations

import attrs
import numpy as np
import torch


def to_float16(weights: np.ndarray) -> np.ndarray:
    """``weights.astype(np.float16)``, bit for bit (round to nearest even), for float32 arrays.

    NumPy's cast takes a slow path for every value below float16's normal range, and
    most attention weights are that small or 0 (a point attends to few of 20 parts):
    26k × 19 weights took 8-14 ms with NumPy (8 ms with the subnormals written out by
    hand, as this did before) against 0.1 ms through torch's vectorised cast (F16C),
    which rounds the same way. Other dtypes are cast by NumPy.
    """
    weights = np.asarray(weights)
    if weights.dtype != np.float32 or weights.size == 0:
        return weights.astype(np.float16)
    if not weights.flags.c_contiguous or not weights.flags.writeable:  # torch.from_numpy warns on read-only arrays
        weights = weights.copy()
    return torch.from_numpy(weights).half().numpy()


@attrs.frozen(eq=False)
class SampleWeights:
    """Part weights at a sorted set of grid samples.

    Attributes:
        index: (K,) int64 sorted, unique flat indices into the grid's sample volume.
        weights: (K, P) float16 weights over the shape's P parts (columns follow the
            shape's part indices, valid or not).
    """

    index: np.ndarray
    weights: np.ndarray

    @classmethod
    def empty(cls, n_parts: int) -> SampleWeights:
        return cls(index=np.zeros(0, np.int64), weights=np.zeros((0, n_parts), np.float16))

    @classmethod
    def from_chunks(cls, chunks: list[tuple[np.ndarray, np.ndarray]], n_parts: int) -> SampleWeights:
        """Rows given as ``(flat index (k,), weights (k, p))`` chunks; a later chunk wins
        for an index given twice, and missing columns (fewer parts) are zero."""
        if not chunks:
            return cls.empty(n_parts)
        index = np.concatenate([c[0] for c in chunks]).astype(np.int64)
        rows = np.zeros((len(index), n_parts), np.float16)
        start = 0
        for flat, w in chunks:
            cols = min(n_parts, w.shape[1])
            rows[start : start + len(flat), :cols] = w[:, :cols]
            start += len(flat)
        # np.unique keeps the first of equal keys: reverse so the latest row is first.
        unique, first = np.unique(index[::-1], return_index=True)
        return cls(index=unique, weights=rows[::-1][first])

    @property
    def n_parts(self) -> int:
        return int(self.weights.shape[1])

    def rows(self, flat_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (N,) flat indices: ``(found (N,) bool, rows (N, P) float16)``; rows of
        samples without weights are zero."""
        flat = np.asarray(flat_index, dtype=np.int64)
        pos = np.searchsorted(self.index, flat)
        pos = np.minimum(pos, max(len(self.index) - 1, 0))
        found = (self.index[pos] == flat) if len(self.index) else np.zeros(len(flat), bool)
        out = np.zeros((len(flat), self.n_parts), np.float16)
        out[found] = self.weights[pos[found]]
        return found, out

    def columns_sum(self, columns: list[int], size: int) -> np.ndarray:
        """(size,) float32 over the whole sample volume: the summed weight of ``columns``
        at each sample that has weights, 0 elsewhere (columns beyond P count as 0)."""
        out = np.zeros(size, np.float32)
        cols = [c for c in columns if 0 <= c < self.n_parts]
        if cols and len(self.index):
            out[self.index] = self.weights[:, cols].astype(np.float32).sum(axis=1)
        return out

    def known(self, size: int) -> np.ndarray:
        """(size,) bool: samples that have weights."""
        out = np.zeros(size, bool)
        out[self.index] = True
        return out
