"""Exact targets from per-part data: a record's occupancy box and the parts' voxel moments.

Occupancy under per-part transforms, ``occ(x) = OR_i occ_i(T_i⁻¹ x)``, has one
implementation: :func:`splice_neural.data.record_query.occupancy_under_transforms`.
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
