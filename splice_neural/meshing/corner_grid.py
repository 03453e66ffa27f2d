"""A regular grid of sample points over a box, and dense evaluation of a field on it.

Convention: ``resolution`` counts *cells* per axis; the grid has ``resolution + 1``
sample points (cell corners) per axis, the first on ``lo`` and the last on ``hi``.
That makes grids nest: every point of the ``R`` grid is a point of the ``2R`` grid,
which is what :mod:`.coarse_to_fine` relies on. Volumes are indexed ``[i, j, k]`` with
axis order (x, y, z).
"""

from __future__ import annotations

from collections.abc import Sequence

import attrs
import numpy as np

from splice_core.backend import DECODING_BOX
from splice_core.errors import InvalidValueError
from splice_neural.meshing.field import DEFAULT_BATCH_SIZE, FieldFn, evaluate_field
from splice_neural.meshing.sample_weights import SampleWeights

#: Default box: the decoding box, a little larger than the [-0.5, 0.5]³ that normalised
#: shapes live in, so surfaces close inside the grid.
DEFAULT_BOUNDS: tuple[float, float] = DECODING_BOX

BoundsLike = tuple[float, float] | Sequence[Sequence[float]] | np.ndarray

#: Most cells per axis a mesh may be decoded at. A grid of R cells holds (R + 1)³ float32
#: logits plus int16 part labels: 512 → 0.8 GB (and, dense, 135 M decoder queries), so
#: anything larger is a typo rather than a request.
MAX_RESOLUTION = 512


def _grid_megabytes(resolution: int) -> float:
    """Memory of a corner grid's logits (float32) and labels (int16), in MB."""
    return (resolution + 1) ** 3 * 6 / 1e6


def as_bounds(bounds: BoundsLike) -> np.ndarray:
    """Normalise bounds to a (2, 3) float64 array ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``.

    Args:
        bounds: ``(lo, hi)`` for a cube, or a (2, 3) array-like.
    Raises:
        InvalidValueError: wrong shape, non-finite, or ``lo >= hi`` on some axis.
    """
    arr = np.asarray(bounds, dtype=np.float64)
    if arr.shape == (2,):
        arr = np.repeat(arr[:, None], 3, axis=1)
    if arr.shape != (2, 3):
        raise InvalidValueError(f"bounds must be (lo, hi) or shape (2, 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr[1] <= arr[0]):
        raise InvalidValueError(f"bounds must be finite with lo < hi on every axis, got {arr.tolist()}")
    return arr


@attrs.frozen(eq=False)
class GridSpec:
    """Where the samples of a grid lie.

    Attributes:
        bounds: (2, 3) float64 box ``[lo, hi]``.
        resolution: cells per axis; the grid has ``resolution + 1`` points per axis.
    """

    bounds: np.ndarray = attrs.field(converter=as_bounds)
    resolution: int = attrs.field()

    @resolution.validator
    def _check_resolution(self, _attribute: attrs.Attribute, value: int) -> None:
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise InvalidValueError(f"resolution must be a positive integer, got {value!r}")
        if value > MAX_RESOLUTION:
            raise InvalidValueError(
                f"resolution {value} is above the cap of {MAX_RESOLUTION} cells per axis "
                f"(a dense {MAX_RESOLUTION}³ grid already takes ~{_grid_megabytes(MAX_RESOLUTION):.0f} MB of logits)"
            )

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape of the sample volume, ``(resolution + 1,) * 3``."""
        n = int(self.resolution) + 1
        return (n, n, n)

    @property
    def spacing(self) -> np.ndarray:
        """(3,) float64 distance between neighbouring samples along x, y, z."""
        return (self.bounds[1] - self.bounds[0]) / int(self.resolution)

    def points(self, flat_index: np.ndarray) -> np.ndarray:
        """World coordinates of samples given by flat (C-order) indices into :attr:`shape`.

        Args:
            flat_index: (K,) integer indices.
        Returns:
            (K, 3) float64 points.
        """
        ijk = np.stack(np.unravel_index(np.asarray(flat_index), self.shape), axis=-1)
        return self.bounds[0] + ijk * self.spacing

    def nearest(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) int64 ``[i, j, k]`` of the sample nearest to each of (N, 3) ``points``
        (the inverse of :meth:`points`; not clipped to the grid)."""
        return np.rint((np.asarray(points, dtype=np.float64) - self.bounds[0]) / self.spacing).astype(np.int64)

    @property
    def size(self) -> int:
        """Number of samples, ``(resolution + 1) ** 3``."""
        return int(np.prod(self.shape))


@attrs.frozen(eq=False)
class GridLogits:
    """A field sampled on a grid.

    Attributes:
        spec: where the samples lie.
        volume: ``spec.shape`` float32 logits. Where ``evaluated`` is False the value is
            an interpolated estimate (coarse-to-fine), not a field query.
        evaluated: ``spec.shape`` bool, True where ``volume`` holds a field query.
        queries: number of points the field was asked for.
        labels: ``spec.shape`` int16 part index per evaluated sample (argmax of the
            field's part weights; -1 where unknown), when recorded; else None.
        skipped: ``spec.shape`` bool, samples set to ``EMPTY_LOGIT`` without asking the
            field (no part reaches them), when the sampler skipped any; else None.
        weights: the part weights at the queried samples
            (:class:`~splice_neural.meshing.sample_weights.SampleWeights`), when recorded.
    """

    spec: GridSpec
    volume: np.ndarray
    evaluated: np.ndarray
    queries: int
    labels: np.ndarray | None = None
    skipped: np.ndarray | None = None
    weights: SampleWeights | None = None


def grown_box(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index box ``[start, stop)`` per axis, (3,) int64 each, of the True entries of a 3-D
    bool array, grown by one entry on every side (clipped to the array).

    Args:
        mask: (n, m, l) bool with at least one True.
    """
    start, stop = [], []
    for axis in range(3):
        others = tuple(a for a in range(3) if a != axis)
        hit = np.flatnonzero(mask.any(axis=others))
        start.append(max(int(hit[0]) - 1, 0))
        stop.append(min(int(hit[-1]) + 2, mask.shape[axis]))
    return np.array(start, np.int64), np.array(stop, np.int64)


def evaluate_on_grid(
    field_fn: FieldFn,
    spec: GridSpec,
    flat_index: np.ndarray,
    *,
    batch_size: int = DEFAULT_BATCH_SIZE,
) -> np.ndarray:
    """Logits at the grid samples ``flat_index``, generating points one batch at a time.

    Args:
        field_fn: see :data:`~splice_neural.meshing.field.FieldFn`.
        spec: the grid.
        flat_index: (K,) int flat (C-order) sample indices into ``spec.shape``.
        batch_size: points per field call.
    Returns:
        (K,) float32 logits.
    """
    index = np.asarray(flat_index).reshape(-1)
    out = np.empty(index.size, dtype=np.float32)
    step = max(1, int(batch_size))
    for start in range(0, index.size, step):
        part = index[start : start + step]
        out[start : start + part.size] = evaluate_field(field_fn, spec.points(part), batch_size=batch_size).logits
    return out


def dense_logits(
    field_fn: FieldFn,
    resolution: int,
    *,
    bounds: BoundsLike = DEFAULT_BOUNDS,
    batch_size: int = DEFAULT_BATCH_SIZE,
) -> GridLogits:
    """Evaluate ``field_fn`` at every sample of the grid.

    Points are generated batch by batch, so memory stays at one batch of points plus
    the (R+1)³ float32 volume.

    Args:
        field_fn: see :data:`~splice_neural.meshing.field.FieldFn`.
        resolution: cells per axis (e.g. 64, 128, 256).
        bounds: box to sample, see :func:`as_bounds`.
        batch_size: points per field call.
    Returns:
        :class:`GridLogits` with ``queries == (resolution + 1) ** 3``.
    """
    spec = GridSpec(bounds=bounds, resolution=resolution)
    flat = evaluate_on_grid(field_fn, spec, np.arange(spec.size), batch_size=batch_size)
    return GridLogits(
        spec=spec,
        volume=flat.reshape(spec.shape),
        evaluated=np.ones(spec.shape, dtype=bool),
        queries=spec.size,
    )
