"""Regular voxel grids over an axis-aligned box.

A grid of resolution ``G`` over ``bounds = [[x0, y0, z0], [x1, y1, z1]]`` has voxel
``(i, j, k)`` centred at ``lo + (index + 0.5) * (hi - lo) / G``; arrays are indexed
``[i, j, k]`` = ``[x, y, z]``.
"""

from __future__ import annotations

import numpy as np

from splice_core.backend import DECODING_BOX
from splice_core.errors import InvalidValueError

#: The box every occupancy grid of a training record covers: the decoding box.
OCCUPANCY_BOUNDS = np.array([[DECODING_BOX[0]] * 3, [DECODING_BOX[1]] * 3])


def as_bounds(bounds: object) -> np.ndarray:
    """(2, 3) float64 ``[min, max]`` corners; raises ValueError if malformed."""
    b = np.asarray(bounds, dtype=np.float64)
    if b.shape != (2, 3) or not np.all(b[1] > b[0]):
        raise InvalidValueError(f"bounds must be [[min x,y,z], [max x,y,z]] with max > min, got {b}")
    return b


def voxel_size(bounds: object, resolution: int) -> np.ndarray:
    """(3,) float64 voxel edge lengths."""
    b = as_bounds(bounds)
    return (b[1] - b[0]) / resolution


def grid_centers(bounds: object, resolution: int) -> np.ndarray:
    """(G, G, G, 3) float64 voxel centres."""
    b = as_bounds(bounds)
    axes = [b[0, k] + (np.arange(resolution) + 0.5) * (b[1, k] - b[0, k]) / resolution for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def point_to_index(points: np.ndarray, bounds: object, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """Nearest voxel of each point.

    Returns:
        index: (N, 3) int64 voxel indices (clipped into the grid);
        inside: (N,) bool, True where the point lies inside the box.
    """
    b = as_bounds(bounds)
    scaled = (np.asarray(points, np.float64) - b[0]) / (b[1] - b[0]) * resolution
    inside = np.all((scaled >= 0) & (scaled < resolution), axis=1)
    index = np.clip(np.floor(scaled).astype(np.int64), 0, resolution - 1)
    return index, inside
