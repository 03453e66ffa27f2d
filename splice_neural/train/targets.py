"""Exact targets from per-part data: occupancy under per-part transforms, voxel moments.

``occ(x) = OR_i occ_i(T_i⁻¹ x)`` — each part's occupancy grid is looked up at the point
mapped back into the part's original frame (nearest cell; cells are centred as in
:func:`splice_neural.metrics.iou.grid_points`).
"""

from __future__ import annotations

import numpy as np

from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS

#: Occupancy-grid box of a training record when it does not say otherwise.
DEFAULT_OCCUPANCY_BOUNDS = OCCUPANCY_BOUNDS
#: Side of the cube (shape units) each part's encoder grid covers, centred on its centroid.
PART_CUBE_SIDE = 1.0


def record_bounds(record: object) -> np.ndarray:
    """(2, 3) occupancy box of ``record`` (its ``occupancy_bounds`` or the default)."""
    bounds = getattr(record, "occupancy_bounds", None)
    return DEFAULT_OCCUPANCY_BOUNDS if bounds is None else np.asarray(bounds, dtype=np.float64)


def invert_similarity(transforms: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) affine transforms (general inverse of the 3x3 block)."""
    linear = transforms[..., :3, :3]
    inv_linear = np.linalg.inv(linear)
    out = np.zeros_like(transforms)
    out[..., :3, :3] = inv_linear
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", inv_linear, transforms[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def part_occupancy(
    grids: np.ndarray,
    bounds: np.ndarray,
    points: np.ndarray,
    part_transforms: np.ndarray | None = None,
) -> np.ndarray:
    """Occupancy of every part at every point.

    Args:
        grids: (P, G, G, G) bool per-part occupancy over ``bounds``.
        bounds: (2, 3) box of the grids.
        points: (N, 3) query points (after the edit).
        part_transforms: (P, 4, 4) transforms applied to each part, or None (identity).
    Returns:
        (P, N) bool.
    """
    n_parts, res = grids.shape[0], grids.shape[1]
    pts = np.asarray(points, dtype=np.float64)
    lo, hi = bounds[0], bounds[1]
    out = np.zeros((n_parts, len(pts)), dtype=bool)
    inverse = None if part_transforms is None else invert_similarity(np.asarray(part_transforms, np.float64))
    for i in range(n_parts):
        local = pts if inverse is None else pts @ inverse[i, :3, :3].T + inverse[i, :3, 3]
        cell = np.floor((local - lo) / (hi - lo) * res).astype(np.int64)
        inside = np.all((cell >= 0) & (cell < res), axis=1)
        c = cell[inside]
        out[i, inside] = grids[i, c[:, 0], c[:, 1], c[:, 2]]
    return out


def voxel_moments(
    part_voxels: np.ndarray, centroids: np.ndarray, side: float = PART_CUBE_SIDE
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance of each part's voxel coordinates in shape coordinates.

    Voxel ``(i, j, k)`` of part ``p`` has centre ``c_p - side/2 + (idx + 0.5)·side/R``;
    each voxel counts as a uniform box, adding ``h²/12`` (``h = side/R``) to the
    variance along each axis.

    Args:
        part_voxels: (P, R, R, R) bool.
        centroids: (P, 3) cube centres.
    Returns:
        mean (P, 3) float32, covariance (P, 3, 3) float32. An empty part gets its
        centroid and the one-voxel covariance.
    """
    n_parts, res = part_voxels.shape[0], part_voxels.shape[1]
    h = side / res
    mean = np.zeros((n_parts, 3))
    cov = np.zeros((n_parts, 3, 3))
    for p in range(n_parts):
        idx = np.argwhere(part_voxels[p])
        if len(idx) == 0:
            mean[p] = centroids[p]
            cov[p] = np.eye(3) * h * h / 12.0
            continue
        coords = centroids[p] - 0.5 * side + (idx + 0.5) * h
        mean[p] = coords.mean(axis=0)
        centred = coords - mean[p]
        cov[p] = centred.T @ centred / len(coords) + np.eye(3) * h * h / 12.0
    return mean.astype(np.float32), cov.astype(np.float32)
