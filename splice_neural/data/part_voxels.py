"""Encoder input: one binary voxel grid per part, centred on the part's centroid.

The grid covers a cube of side ``extent`` (default 1.0, the canonical shape's size, so
part sizes stay comparable across parts) with ``R^3`` voxels of edge ``extent / R``.
Voxel ``(i, j, k)`` is centred at ``centroid + ((i, j, k) + 0.5) * extent / R -
extent / 2``. Geometry beyond the cube is clipped.

A voxel is set when (a) the part's occupancy grid, trilinearly interpolated at the voxel
centre, is >= 0.5, or (b) the part's surface passes through it (so parts thinner than a
voxel never vanish).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from splice_core.errors import InvalidValueError
from splice_neural.data.cell_grid import as_bounds, voxel_size

_SLAB_POINTS = 1 << 21  # voxel centres interpolated per block


def occupancy_centroid(occupancy: np.ndarray, bounds: object) -> np.ndarray:
    """(3,) float64 mean of the occupied voxel centres of a (G, G, G) bool grid."""
    idx = np.argwhere(occupancy)
    if len(idx) == 0:
        raise InvalidValueError("empty occupancy grid has no centroid")
    b = as_bounds(bounds)
    return b[0] + (idx.mean(axis=0) + 0.5) * voxel_size(b, occupancy.shape[0])


def part_voxel_grid(
    occupancy: np.ndarray,
    bounds: object,
    surface_points: np.ndarray,
    centroid: np.ndarray,
    resolution: int = 32,
    extent: float = 1.0,
) -> np.ndarray:
    """(R, R, R) bool voxel grid of one part, centred on ``centroid``.

    Args:
        occupancy: (G, G, G) bool occupancy of the part over ``bounds``.
        surface_points: (M, 3) dense points on the part's surface (spacing below
            ``extent / R`` keeps the surface voxels gap-free).
        centroid: (3,) grid centre; resolution: R; extent: cube side.
    """
    b = as_bounds(bounds)
    g = occupancy.shape[0]
    size = extent / resolution
    origin = np.asarray(centroid, np.float64) - extent / 2.0
    grid = np.zeros((resolution,) * 3, dtype=bool)

    # (b) surface voxels
    idx = np.floor((np.asarray(surface_points, np.float64) - origin) / size).astype(np.int64)
    idx = idx[np.all((idx >= 0) & (idx < resolution), axis=1)]
    grid[idx[:, 0], idx[:, 1], idx[:, 2]] = True

    # (a) interior, only inside the bbox of the part's occupied voxels
    occ_idx = np.argwhere(occupancy)
    if len(occ_idx) == 0:
        return grid
    pitch = voxel_size(b, g)
    lo_world = b[0] + occ_idx.min(0) * pitch
    hi_world = b[0] + (occ_idx.max(0) + 1) * pitch
    lo = np.clip(np.floor((lo_world - origin) / size).astype(np.int64), 0, resolution)
    hi = np.clip(np.ceil((hi_world - origin) / size).astype(np.int64), 0, resolution)
    if np.any(hi <= lo):
        return grid
    values = occupancy.astype(np.float32)
    ys = np.arange(lo[1], hi[1])
    zs = np.arange(lo[2], hi[2])
    per_x = max(1, _SLAB_POINTS // max(1, len(ys) * len(zs)))
    for x0 in range(lo[0], hi[0], per_x):
        xs = np.arange(x0, min(x0 + per_x, hi[0]))
        cx, cy, cz = np.meshgrid(xs, ys, zs, indexing="ij")
        world = [origin[k] + (c + 0.5) * size for k, c in enumerate((cx, cy, cz))]
        # continuous index into the occupancy grid (voxel centres at integer coordinates)
        coords = np.stack([(world[k] - b[0, k]) / pitch[k] - 0.5 for k in range(3)])
        inside = ndimage.map_coordinates(values, coords.reshape(3, -1), order=1, cval=0.0)
        grid[xs[0] : xs[-1] + 1, lo[1] : hi[1], lo[2] : hi[2]] |= inside.reshape(cx.shape) >= 0.5
    return grid
