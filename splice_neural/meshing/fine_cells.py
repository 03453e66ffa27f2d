"""Coarse-to-fine's last level on fine cells: query only the samples the surface needs.

Refining a whole coarse cell asks for all 27 fine samples in it (19 new ones), but
marching cubes reads only the corners of the fine cells the surface passes through, and
elsewhere only the sign of a sample matters, which the trilinear interpolation of the
level above already gets right wherever the surface is not. So the last level works on
the 8 fine cells of each marked coarse cell:

1. seeds: those fine cells whose interpolated corners come within ``band`` logits of
   the level (a cell the interpolated surface crosses always counts);
2. their corners are queried;
3. following: every fine cell that now straddles the level and still has a corner
   that was never queried (its straddling rests on interpolated values, or the surface
   has just moved into it) has its corners queried too, until no such cell is left.

At the end every fine cell that straddles the level has all eight corners queried, so
marching cubes places every vertex as on a dense grid; what can differ from a dense
grid is a surface no seed reaches (one that lies entirely in cells whose interpolated
corners stay beyond the band), the case the earlier levels' bands are for. Measured in
``benchmarks/meshing.py`` and ``tests/meshing/test_meshing_coarse_to_fine.py``.

Fine cells are named by the flat index of their lowest corner in the C-ordered sample
grid, so a cell's corners, and the cells around a sample, are fixed offsets away.
"""

from __future__ import annotations

import numpy as np

from splice_neural.meshing.corner_grid import GridSpec, evaluate_on_grid
from splice_neural.meshing.field import FieldFn

#: (8, 3): the steps from a cell's lowest corner to its corners, and from a coarse
#: cell's lowest fine cell to its 8 fine cells.
UNIT_STEPS = np.array([(a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1)], dtype=np.int64)


def corner_offsets(shape: tuple[int, int, int]) -> np.ndarray:
    """(8,) int64: flat offsets of a cell's corners from its lowest corner in a
    C-ordered sample grid of ``shape``."""
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    return UNIT_STEPS @ strides


def fine_cells_of(coarse_cells: np.ndarray, fine_shape: tuple[int, int, int]) -> np.ndarray:
    """The fine cells of the set coarse cells.

    Args:
        coarse_cells: (n, m, l) bool.
        fine_shape: (2n+1, 2m+1, 2l+1), the subdivided sample grid.
    Returns:
        (8 K,) int64 fine cells (flat lowest corners), K the set coarse cells.
    """
    i, j, k = np.nonzero(coarse_cells)
    lowest = (2 * i * fine_shape[1] + 2 * j) * fine_shape[2] + 2 * k
    return (lowest[:, None] + corner_offsets(fine_shape)[None, :]).reshape(-1)


def cells_touching(samples: np.ndarray, shape: tuple[int, int, int], scratch: np.ndarray) -> np.ndarray:
    """Fine cells having any of ``samples`` as a corner, each once, sorted.

    Args:
        samples: (S,) int64 flat sample indices.
        shape: the sample grid's shape.
        scratch: (prod(shape),) bool, all False; left all False.
    """
    coords = np.unravel_index(samples, shape)
    offsets = corner_offsets(shape)
    for step, offset in zip(UNIT_STEPS, offsets, strict=True):
        # A cell's lowest corner lies at least one sample below every face of the grid.
        keep = np.ones(samples.shape, dtype=bool)
        for axis in range(3):
            low = coords[axis] - step[axis]
            keep &= (low >= 0) & (low < shape[axis] - 1)
        scratch[samples[keep] - offset] = True
    cells = np.flatnonzero(scratch)
    scratch[cells] = False
    return cells


def refine_fine_cells(
    field_fn: FieldFn,
    spec: GridSpec,
    volume: np.ndarray,
    evaluated: np.ndarray,
    coarse_cells: np.ndarray,
    *,
    level: float,
    band: float,
    follow: bool = True,
    batch_size: int,
) -> int:
    """Query the fine samples of the last level (see module notes), in place.

    Args:
        field_fn: the field.
        spec: the fine grid.
        volume: ``spec.shape`` float32, the level above interpolated; queried samples
            are overwritten with the field's values.
        evaluated: ``spec.shape`` bool, samples already queried; updated.
        coarse_cells: (n, m, l) bool, the coarse cells marked for refinement.
        level: iso-level.
        band: seed fine cells whose interpolated corners come within this of ``level``.
        follow: keep querying the corners of straddling fine cells until none has an
            unqueried corner (off: the seeds' corners only).
        batch_size: points per field call.
    Returns:
        Number of samples queried.
    """
    shape = spec.shape
    flat_volume, flat_evaluated = volume.reshape(-1), evaluated.reshape(-1)
    offsets = corner_offsets(shape)
    scratch = np.zeros(flat_volume.size, dtype=bool)
    cells = fine_cells_of(coarse_cells, shape)
    values = flat_volume[cells[:, None] + offsets[None, :]]
    cells = cells[(values.min(axis=1) <= level + band) & (values.max(axis=1) >= level - band)]
    queries = 0
    while cells.size:
        corners = (cells[:, None] + offsets[None, :]).reshape(-1)
        scratch[corners[~flat_evaluated[corners]]] = True
        todo = np.flatnonzero(scratch)
        scratch[todo] = False
        if todo.size == 0:
            break
        flat_volume[todo] = evaluate_on_grid(field_fn, spec, todo, batch_size=batch_size)
        flat_evaluated[todo] = True
        queries += int(todo.size)
        if not follow:
            break
        near = cells_touching(todo, shape, scratch)
        corners = near[:, None] + offsets[None, :]
        values = flat_volume[corners]
        straddling = (values.min(axis=1) <= level) & (values.max(axis=1) >= level)
        cells = near[straddling & ~flat_evaluated[corners].all(axis=1)]
    return queries
