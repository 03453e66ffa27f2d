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


class CellIndex:
    """Set operations on fine cells and samples of one C-ordered sample grid, by flat index.

    Args:
        shape: the sample grid's shape.
    """

    def __init__(self, shape: tuple[int, int, int]) -> None:
        self.offsets = corner_offsets(shape)
        lowest = np.zeros(shape, dtype=bool)
        lowest[:-1, :-1, :-1] = True
        #: (S,) bool: the sample is a cell's lowest corner.
        self.is_cell = lowest.reshape(-1)
        self._scratch = np.zeros(self.is_cell.size, dtype=bool)

    def unique(self, flat: np.ndarray) -> np.ndarray:
        """``flat`` indices each once, sorted (a bool scratch instead of a sort)."""
        self._scratch[flat] = True
        out = np.flatnonzero(self._scratch)
        self._scratch[out] = False
        return out

    def corners(self, cells: np.ndarray) -> np.ndarray:
        """(8, C) flat samples: the corners of (C,) cells."""
        return self.offsets[:, None] + cells[None, :]

    def touching(self, samples: np.ndarray) -> np.ndarray:
        """Cells having any of (S,) ``samples`` as a corner, each once, sorted.

        A step back that leaves the grid on some axis borrows from the next axis in
        the flat index, which leaves that axis at its last sample, so no cell's lowest
        corner: :attr:`is_cell` drops exactly those, after the negative candidates (steps
        back from the first samples) are dropped.
        """
        candidates = (samples[None, :] - self.offsets[:, None]).reshape(-1)
        candidates = candidates[candidates >= 0]
        return self.unique(candidates[self.is_cell[candidates]])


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
    if not (volume.flags.c_contiguous and evaluated.flags.c_contiguous):
        raise ValueError("volume and evaluated must be C-contiguous: they are updated in place")
    flat_volume, flat_evaluated = volume.reshape(-1), evaluated.reshape(-1)
    index = CellIndex(shape)
    # Corner arrays are (8, C): reductions over the first axis run along C.
    cells = fine_cells_of(coarse_cells, shape)
    values = flat_volume[index.corners(cells)]
    cells = cells[(values.min(axis=0) <= level + band) & (values.max(axis=0) >= level - band)]
    queries = 0
    while cells.size:
        corners = index.corners(cells).reshape(-1)
        todo = index.unique(corners[~flat_evaluated[corners]])
        if todo.size == 0:
            break
        flat_volume[todo] = evaluate_on_grid(field_fn, spec, todo, batch_size=batch_size)
        flat_evaluated[todo] = True
        queries += int(todo.size)
        if not follow:
            break
        near = index.touching(todo)
        corners = index.corners(near)
        values = flat_volume[corners]
        straddling = (values.min(axis=0) <= level) & (values.max(axis=0) >= level)
        cells = near[straddling & ~flat_evaluated[corners].all(axis=0)]
    return queries
