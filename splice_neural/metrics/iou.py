"""Volumetric metrics on boolean occupancy grids: IoU, leakage, ghost fraction.

Grids are boolean arrays of identical shape, normally (R, R, R) with axis order
(x, y, z) as produced by :func:`occupancy_grid`. Every metric here is a ratio of voxel
counts, so it does not depend on the voxel size.

Notation below: ``|X|`` is the number of True voxels in X, ``∩ ∪ \\ ⊕`` are voxelwise
and / or / and-not / xor.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import ndimage

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import as_bool_grid

#: Grid resolution used by the protocol for IoU.
IOU_RESOLUTION = 64
#: Default number of query points per call of an occupancy function.
CHUNK_SIZE = 65536

#: An occupancy function: (K, 3) float64 query points -> (K,) bool or float values
#: (numpy array or anything ``np.asarray`` accepts, e.g. a CPU torch tensor).
OccupancyFn = Callable[[np.ndarray], Any]


def _check_same_shape(**grids: np.ndarray) -> list[np.ndarray]:
    arrs = [as_bool_grid(g, name) for name, g in grids.items()]
    shapes = {a.shape for a in arrs}
    if len(shapes) != 1:
        raise InvalidValueError(f"grids must have the same shape, got {sorted(shapes)}")
    return arrs


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union ``|A ∩ B| / |A ∪ B|`` of two boolean grids.

    Args:
        a, b: boolean arrays of the same shape.
    Returns:
        float in [0, 1]; 1.0 when both grids are empty (identical empty shapes).
    """
    ga, gb = _check_same_shape(a=a, b=b)
    union = int(np.count_nonzero(ga | gb))
    if union == 0:
        return 1.0
    return int(np.count_nonzero(ga & gb)) / union


def grid_points(bounds: Any, resolution: int = IOU_RESOLUTION) -> np.ndarray:
    """Cell centres of a ``resolution``³ grid over an axis-aligned box.

    Cell ``(i, j, k)`` has centre ``lo + (idx + 0.5) · (hi - lo) / resolution``.

    Args:
        bounds: (2, 3) float, ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``.
        resolution: cells per axis, >= 1.
    Returns:
        (resolution³, 3) float64 in C order, so ``values.reshape(R, R, R)[i, j, k]``
        belongs to x-index i, y-index j, z-index k.
    """
    b = np.asarray(bounds, dtype=np.float64)
    if b.shape != (2, 3) or not np.all(b[1] > b[0]):
        raise InvalidValueError(f"bounds must be (2, 3) with max > min on every axis, got {b}")
    if resolution < 1:
        raise InvalidValueError("resolution must be >= 1")
    axes = [b[0, d] + (np.arange(resolution) + 0.5) * (b[1, d] - b[0, d]) / resolution for d in range(3)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def occupancy_grid(
    fn: OccupancyFn,
    bounds: Any,
    resolution: int = IOU_RESOLUTION,
    threshold: float = 0.5,
    chunk_size: int = CHUNK_SIZE,
) -> np.ndarray:
    """Evaluate an occupancy function at the cell centres of a grid (see :func:`grid_points`).

    Args:
        fn: (K, 3) float64 points -> (K,) values. Boolean values are used as they are;
            numeric values count as occupied where ``value >= threshold`` (for an SDF,
            pass e.g. ``lambda p: sdf(p) <= 0``).
        bounds: (2, 3) float box. resolution: cells per axis.
        threshold: occupancy level for numeric outputs.
        chunk_size: points per call of ``fn``.
    Returns:
        (resolution, resolution, resolution) bool.
    """
    pts = grid_points(bounds, resolution)
    out = np.empty(pts.shape[0], dtype=bool)
    for start in range(0, pts.shape[0], chunk_size):
        chunk = pts[start : start + chunk_size]
        values = np.asarray(fn(chunk)).reshape(-1)
        if values.shape[0] != chunk.shape[0]:
            raise InvalidValueError(f"occupancy function returned {values.shape[0]} values for {chunk.shape[0]} points")
        out[start : start + chunk.shape[0]] = values if values.dtype == np.bool_ else values >= threshold
    return out.reshape(resolution, resolution, resolution)


def iou_of_functions(
    fn_a: OccupancyFn,
    fn_b: OccupancyFn,
    bounds: Any,
    resolution: int = IOU_RESOLUTION,
    threshold: float = 0.5,
) -> float:
    """IoU of two occupancy functions sampled on the same ``resolution``³ grid over ``bounds``.

    See :func:`occupancy_grid` for how ``fn_a``/``fn_b`` are evaluated and :func:`iou`
    for the ratio. Returns a float in [0, 1].
    """
    ga = occupancy_grid(fn_a, bounds, resolution, threshold)
    gb = occupancy_grid(fn_b, bounds, resolution, threshold)
    return iou(ga, gb)


def untouched_region(
    untouched_gt: np.ndarray,
    edited_gt_before: np.ndarray,
    edited_gt_after: np.ndarray,
    margin: int = 1,
) -> np.ndarray:
    """Region mask ``M`` for :func:`leakage`: where only untouched parts should be.

    ``M = dilate(U, margin) \\ dilate(E0 ∪ E1, margin)``

    with ``U`` the ground-truth occupancy of the parts that were *not* edited (the same
    before and after the edit), ``E0``/``E1`` that of the edited parts before / after
    the edit, and ``dilate(·, k)`` a k-voxel binary dilation (6-connected, ``k = 0``:
    none). Dilating ``U`` lets ``M`` see occupancy that grows *out* of an untouched
    part's surface; removing the dilated edited volumes excludes the voxels where
    occupancy is supposed to change.

    Args:
        untouched_gt, edited_gt_before, edited_gt_after: boolean grids, same shape.
        margin: dilation in voxels, >= 0.
    Returns:
        boolean grid, same shape.
    """
    u, e0, e1 = _check_same_shape(
        untouched_gt=untouched_gt,
        edited_gt_before=edited_gt_before,
        edited_gt_after=edited_gt_after,
    )
    if margin < 0:
        raise InvalidValueError("margin must be >= 0")
    edited = e0 | e1
    if margin > 0:
        u = ndimage.binary_dilation(u, iterations=margin)
        edited = ndimage.binary_dilation(edited, iterations=margin)
    return u & ~edited


def leakage(decoded_before: np.ndarray, decoded_after: np.ndarray, region: np.ndarray) -> float:
    """How much the decoded occupancy of the untouched parts changed after an edit.

    ``leakage = |(A ⊕ B) ∩ M| / |A ∩ M|``

    with ``A`` the decoded occupancy before the edit, ``B`` after it, and ``M`` the
    region of the untouched parts (usually :func:`untouched_region`). The numerator
    counts voxels in the region that flipped either way (appeared or vanished); the
    denominator is the volume the untouched parts occupied before the edit, so the
    value is the changed volume as a fraction of that volume: 0 means nothing in the
    region changed, 0.05 means a change of 5 % of the untouched volume. It is not
    bounded by 1 (occupancy can appear in M in excess of what was there).

    Args:
        decoded_before, decoded_after, region: boolean grids, same shape.
    Returns:
        float >= 0, or ``nan`` when ``|A ∩ M| = 0`` (undefined: nothing to leak from).
    """
    a, b, m = _check_same_shape(decoded_before=decoded_before, decoded_after=decoded_after, region=region)
    denom = int(np.count_nonzero(a & m))
    if denom == 0:
        return float("nan")
    return int(np.count_nonzero((a ^ b) & m)) / denom


def ghost_fraction(decoded_after: np.ndarray, edited_gt_before: np.ndarray, final_gt: np.ndarray) -> float:
    """Fraction of an edited part's vacated volume that is still decoded as occupied.

    ``ghost = |B ∩ R| / |R|``,  with  ``R = E0 \\ F``

    where ``B`` is the decoded occupancy after the edit, ``E0`` the ground-truth
    occupancy of the edited part(s) *before* the edit, and ``F`` the ground-truth
    occupancy of the whole shape *after* the edit (the untouched parts plus the edited
    part(s) at their new pose). ``R`` is the volume the edit vacated and nothing
    should fill; occupancy decoded there is a "ghost" of the old part. 0 is perfect,
    1 means the old part is fully still there.

    Args:
        decoded_after, edited_gt_before, final_gt: boolean grids, same shape.
    Returns:
        float in [0, 1], or ``nan`` when ``|R| = 0`` (the edit vacated nothing).
    """
    b, e0, f = _check_same_shape(decoded_after=decoded_after, edited_gt_before=edited_gt_before, final_gt=final_gt)
    vacated = e0 & ~f
    denom = int(np.count_nonzero(vacated))
    if denom == 0:
        return float("nan")
    return int(np.count_nonzero(b & vacated)) / denom
