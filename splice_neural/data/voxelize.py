"""Surface voxelization and flood-fill occupancy.

:func:`sample_triangles_dense` puts points on every triangle no further apart than a
given spacing (barycentric grids; every triangle gets its corners and centroid), so the
set of voxels holding a sample approximates the set of voxels the surface passes
through. :func:`flood_fill_occupancy` marks those voxels, floods the empty space from the
grid border (6-connected) and calls everything not reached "inside".
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from splice_core.errors import InvalidValueError
from splice_neural.data.cell_grid import as_bounds, point_to_index, voxel_size


def sample_triangles_dense(vertices: np.ndarray, faces: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points covering every triangle with gaps of at most ~``spacing``.

    Args:
        vertices: (V, 3) float; faces: (F, 3) int; spacing: > 0.
    Returns:
        points: (M, 3) float64; face: (M,) int64 index of the triangle of each point.
    """
    if spacing <= 0:
        raise InvalidValueError(f"spacing must be > 0, got {spacing}")
    tri = np.asarray(vertices, np.float64)[np.asarray(faces)]
    edges = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2]], 1)
    longest = np.linalg.norm(edges, axis=2).max(axis=1)
    n_sub = np.maximum(np.ceil(longest / spacing).astype(np.int64), 1)
    points = [tri.mean(axis=1)]
    owner = [np.arange(len(tri))]
    for n in np.unique(n_sub):
        sel = np.flatnonzero(n_sub == n)
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        u, v = i[keep] / n, j[keep] / n  # (B,) barycentric weights of corners 1 and 2
        w = np.stack([1 - u - v, u, v], axis=1)  # (B, 3)
        pts = np.einsum("bk,tkc->tbc", w, tri[sel])  # (T, B, 3)
        points.append(pts.reshape(-1, 3))
        owner.append(np.repeat(sel, len(w)))
    return np.concatenate(points), np.concatenate(owner)


def surface_voxels(points: np.ndarray, bounds: object, resolution: int) -> np.ndarray:
    """(G, G, G) bool: voxels holding at least one of the (M, 3) ``points``."""
    index, inside = point_to_index(points, bounds, resolution)
    grid = np.zeros((resolution,) * 3, dtype=bool)
    index = index[inside]
    grid[index[:, 0], index[:, 1], index[:, 2]] = True
    return grid


def fill_from_outside(shell: np.ndarray) -> np.ndarray:
    """(G, G, G) bool: ``shell`` plus every voxel the outside cannot reach.

    The grid is padded by one empty voxel so the whole border counts as outside;
    empty space floods 6-connected.
    """
    padded = np.pad(shell, 1)
    filled = ndimage.binary_fill_holes(padded)
    return filled[1:-1, 1:-1, 1:-1]


def flood_fill_occupancy(
    vertices: np.ndarray,
    faces: np.ndarray,
    bounds: object,
    resolution: int,
    oversample: float = 3.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Occupancy by surface voxelization + flood fill.

    Args:
        vertices: (V, 3); faces: (F, 3); bounds: (2, 3) box; resolution: G.
        oversample: surface samples per voxel edge (spacing = voxel / oversample).
    Returns:
        occupancy: (G, G, G) bool, surface voxels plus enclosed voxels;
        shell: (G, G, G) bool, the surface voxels alone.
    """
    spacing = float(voxel_size(as_bounds(bounds), resolution).min()) / oversample
    points, _ = sample_triangles_dense(vertices, faces, spacing)
    shell = surface_voxels(points, bounds, resolution)
    return fill_from_outside(shell), shell
