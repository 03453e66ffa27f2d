"""Coarse-to-fine grid evaluation (after Occupancy Networks' MISE), safe for thin parts.

Start from a coarse grid evaluated everywhere. At each step, mark the coarse cells
whose corner logits come within ``band`` of the iso-level (a straddling cell always
counts), grow that set by ``dilation`` cells, subdivide it, and query the field only at
the new sample points inside marked cells. Every other fine sample takes the trilinear
interpolation of the level above.

Why the band: plain MISE subdivides only cells whose corners straddle the level, so a
part thinner than a coarse cell (a chair leg, a slat) that slips between coarse
samples is never seen. With a band, a cell is refined when any corner is within
``band`` logits of the level. If the field's logits change by at most ``L`` per unit
length, a surface inside a cell of size ``h`` puts some corner within
``L * h * sqrt(3) / 2`` of the level, so ``band >= L * h0 * sqrt(3) / 2`` at the coarse
spacing ``h0`` guarantees nothing is missed; the band then halves with each
subdivision (``band_decay``), as the cells do.

Inactive cells have all corners beyond the band on one side, so their interpolated
values cannot cross the level: the fine volume has the same surface as a dense
evaluation wherever the band assumption holds.

The band follows the field's own slope. A fixed band has to be set for the steepest
field it will meet: on the analytic thin legs of the tests (1 logit per 128³ voxel) a
16³ start needs 7 logits, and the networks' fields are soft (on the checkpoint shipped
before v2, 13-45 % of the decoding box lies within 4 logits of the surface), so such a
band marks most of the box. So a cell's band is the larger of ``band`` (halving per
level) and ``slope_band * g * sqrt(3) / 2``, with ``g`` the largest central-difference
gradient (logits per cell) at the cell's corners: the Lipschitz rule above with the
slope measured where it matters, at half weight (``slope_band = 1`` would be the rule
itself for a field whose slope is what the corners see). Where the field is flat (deep
inside or far outside) only straddling cells refine; where it slopes towards the
level, the band widens with it.

The defaults (16³ start, ``band`` 1 halving per level, ``slope_band`` 0.5, one cell of
dilation at every level but the last and none at the last, where a surface that no
corner of a cell two fine voxels wide sees is a sub-voxel feature) are measured
(``benchmarks/meshing.py``): on the sample chair and real test chairs partnet_2320,
3223 and 37107, on the checkpoint shipped before v2 and on v2, at 64³ and 128³, the
decoded grid disagrees in sign with a dense one at no more than 30 of the 2.1 M samples
of a 128³ grid (0.0014 %) besides the floaters :mod:`.empty_space` skips, and asks
0.38-0.55 times the queries of the previous 32³ start with a fixed band of 4 (which
also dilated its last level). An 8³ start lost a whole part of the v2 sample chair
(v2 at step 4802, 0.97 % of the 64³ grid); the analytic legs stay whole
(``tests/meshing``).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from splice_core.errors import InvalidValueError
from splice_neural.meshing.corner_grid import (
    DEFAULT_BOUNDS,
    BoundsLike,
    GridLogits,
    GridSpec,
    dense_logits,
    evaluate_on_grid,
)
from splice_neural.meshing.field import DEFAULT_BATCH_SIZE, FieldFn

#: Coarsest grid (cells per axis) unless the caller says otherwise.
DEFAULT_COARSE_RESOLUTION = 16
#: Least logit band at the coarsest level (probabilities 0.27 .. 0.73); halves per level.
DEFAULT_BAND = 1.0
#: Weight of the cell's own slope in its band (see module notes).
DEFAULT_SLOPE_BAND = 0.5
#: Cells by which the marked set grows at every level but the last, and at the last.
DEFAULT_DILATION = 1
DEFAULT_FINAL_DILATION = 0


def coarse_start(resolution: int) -> int:
    """The first, fully evaluated level for a ``resolution`` grid when the caller names
    none: ``resolution`` halved while it stays even and the half has at least
    :data:`DEFAULT_COARSE_RESOLUTION` cells. So 64 and 128 start at 16, 48 and 96 at 24,
    80 at 20, and a grid with no such factor (37, or any of up to 31 cells) is sampled
    densely. Coarse cells never get larger than the default's, which is what the band
    and the thin-part argument in the module notes rest on."""
    start = int(resolution)
    while start % 2 == 0 and start // 2 >= DEFAULT_COARSE_RESOLUTION:
        start //= 2
    return start


def upsample_trilinear(volume: np.ndarray) -> np.ndarray:
    """Trilinear upsampling of a corner-sampled grid to twice the resolution.

    Args:
        volume: (n, m, l) samples on cell corners.
    Returns:
        (2n - 1, 2m - 1, 2l - 1) array of the same dtype; even indices copy ``volume``,
        odd ones are means of their neighbours (exact trilinear interpolation).
    """
    out = volume
    for axis in range(3):
        moved = np.moveaxis(out, axis, 0)
        up = np.empty((2 * moved.shape[0] - 1, *moved.shape[1:]), dtype=volume.dtype)
        up[0::2] = moved
        up[1::2] = 0.5 * (moved[:-1] + moved[1:])
        out = np.moveaxis(up, 0, axis)
    return np.ascontiguousarray(out)


def active_cells(volume: np.ndarray, level: float, band: float) -> np.ndarray:
    """Cells whose corner values come within ``band`` of ``level``.

    Args:
        volume: (n+1, m+1, l+1) corner samples.
        level: iso-level.
        band: non-negative margin, a number or one per cell ((n, m, l)); 0 selects
            exactly the cells that straddle ``level``.
    Returns:
        (n, m, l) bool, True where ``min(corners) <= level + band`` and
        ``max(corners) >= level - band``.
    """
    corners = [
        volume[
            dx : volume.shape[0] - 1 + dx,
            dy : volume.shape[1] - 1 + dy,
            dz : volume.shape[2] - 1 + dz,
        ]
        for dx in (0, 1)
        for dy in (0, 1)
        for dz in (0, 1)
    ]
    low = np.minimum.reduce(corners)
    high = np.maximum.reduce(corners)
    return (low <= level + band) & (high >= level - band)


def cell_slope(volume: np.ndarray) -> np.ndarray:
    """Steepest corner gradient of each cell.

    Args:
        volume: (n+1, m+1, l+1) corner samples.
    Returns:
        (n, m, l) float32: per cell, the largest central-difference gradient magnitude
        (logits per cell) at its eight corners (one-sided on the grid's faces).
    """
    squared = np.zeros(volume.shape, dtype=np.float32)
    for axis in range(3):
        squared += np.gradient(volume.astype(np.float32), axis=axis) ** 2
    magnitude = np.sqrt(squared)
    n, m, l = (size - 1 for size in volume.shape)
    return np.maximum.reduce(
        [magnitude[dx : dx + n, dy : dy + m, dz : dz + l] for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)]
    )


def cell_samples(cells: np.ndarray) -> np.ndarray:
    """Samples of the subdivided grid that belong to the given coarse cells.

    Args:
        cells: (n, m, l) bool coarse cells.
    Returns:
        (2n + 1, 2m + 1, 2l + 1) bool: every fine corner of every selected cell
        (3 x 3 x 3 samples per cell, shared between neighbours).
    """
    n, m, l = cells.shape
    out = np.zeros((2 * n + 1, 2 * m + 1, 2 * l + 1), dtype=bool)
    for dx in range(3):
        for dy in range(3):
            for dz in range(3):
                out[dx : dx + 2 * n : 2, dy : dy + 2 * m : 2, dz : dz + 2 * l : 2] |= cells
    return out


def _levels(resolution: int, coarse_resolution: int) -> int:
    if int(coarse_resolution) != coarse_resolution or coarse_resolution < 1:
        raise InvalidValueError(f"coarse_resolution must be a positive integer, got {coarse_resolution!r}")
    ratio, rest = divmod(int(resolution), int(coarse_resolution))
    if rest or ratio < 1 or ratio & (ratio - 1):
        raise InvalidValueError(
            f"resolution ({resolution}) must be coarse_resolution ({coarse_resolution}) times a power of two"
        )
    return ratio.bit_length() - 1


def coarse_to_fine_logits(
    field_fn: FieldFn,
    resolution: int,
    *,
    bounds: BoundsLike = DEFAULT_BOUNDS,
    level: float = 0.0,
    coarse_resolution: int | None = None,
    band: float = DEFAULT_BAND,
    band_decay: float = 0.5,
    dilation: int = DEFAULT_DILATION,
    batch_size: int = DEFAULT_BATCH_SIZE,
    final_dilation: int = DEFAULT_FINAL_DILATION,
    slope_band: float = DEFAULT_SLOPE_BAND,
) -> GridLogits:
    """Evaluate a field on the ``resolution`` grid, querying only near the surface.

    Args:
        field_fn: see :data:`~splice_neural.meshing.field.FieldFn`.
        resolution: cells per axis of the result; ``coarse_resolution * 2**k``.
        bounds: box to sample, see :func:`~splice_neural.meshing.corner_grid.as_bounds`.
        level: iso-level in logits (0 = probability 0.5).
        coarse_resolution: cells per axis of the first, fully evaluated grid (default:
            :func:`coarse_start`). When it equals ``resolution`` this is a dense evaluation.
        band: least logit margin around ``level`` at the coarsest level (see module notes).
        band_decay: factor applied to the band at each subdivision (0.5 tracks the
            halving cell size; 1.0 keeps it fixed).
        dilation: cells by which the marked set grows (26-neighbourhood) at every
            subdivision but the last.
        batch_size: points per field call.
        final_dilation: the same for the last subdivision (the one that makes the
            ``resolution`` grid); 0 by default, see the module notes.
        slope_band: each cell's band is at least this times its steepest corner
            gradient times ``sqrt(3) / 2``; 0 keeps the band fixed (plain banded MISE).
    Returns:
        :class:`~splice_neural.meshing.corner_grid.GridLogits` on the ``resolution`` grid, with
        ``queries`` the number of field queries over all levels.
    Raises:
        InvalidValueError: resolutions that do not nest, negative band or dilation.
    """
    if coarse_resolution is None:
        coarse_resolution = coarse_start(resolution)
    steps = _levels(resolution, coarse_resolution)
    if not band >= 0 or not band_decay >= 0 or not slope_band >= 0:
        raise InvalidValueError(
            f"band, band_decay and slope_band must be >= 0, got {band!r}, {band_decay!r}, {slope_band!r}"
        )
    for name, value in (("dilation", dilation), ("final_dilation", final_dilation)):
        if int(value) != value or value < 0:
            raise InvalidValueError(f"{name} must be a non-negative integer, got {value!r}")

    coarse = dense_logits(field_fn, coarse_resolution, bounds=bounds, batch_size=batch_size)
    spec, volume, evaluated, queries = coarse.spec, coarse.volume, coarse.evaluated, coarse.queries
    structure = np.ones((3, 3, 3), dtype=bool)

    for step in range(steps):
        margin = band * band_decay**step
        if slope_band:
            margin = np.maximum(margin, slope_band * (np.sqrt(3.0) / 2.0) * cell_slope(volume))
        cells = active_cells(volume, level, margin)
        grow = int(final_dilation if step == steps - 1 else dilation)
        if grow and cells.any():
            cells = ndimage.binary_dilation(cells, structure=structure, iterations=grow)
        spec = GridSpec(bounds=spec.bounds, resolution=2 * spec.resolution)
        volume = upsample_trilinear(volume)
        known = np.zeros(spec.shape, dtype=bool)
        known[0::2, 0::2, 0::2] = evaluated
        wanted = cell_samples(cells)
        todo = np.flatnonzero(wanted & ~known)
        if todo.size:
            volume.reshape(-1)[todo] = evaluate_on_grid(field_fn, spec, todo, batch_size=batch_size)
        queries += int(todo.size)
        evaluated = known | wanted

    return GridLogits(spec=spec, volume=volume, evaluated=evaluated, queries=queries)
