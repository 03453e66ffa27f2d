"""Split a decoder call by the parts each point can see, for a decoder with an attention window.

A decoder with ``attention_window`` R (:class:`~splice_neural.model.config.ModelConfig`)
gives a part no attention weight at points R σ or more from its Gaussian: its score is
masked there, so its weight is at most e⁻⁸⁰ of the largest (the CPU softmax's floor), and
its value and local features are multiplied by that weight. Decoding such points without
that part is therefore the same computation to float precision, and part of a decoder's
cost per point grows with the parts it attends to (the distance bias, the softmax and the
local features are per point and part).

:func:`window_groups` tiles the points' bounding box, keeps for each tile the parts whose
R σ ellipsoid's bounding box meets it, and groups the points of tiles that keep the same
parts. Every decoder call has a fixed cost (a few milliseconds on a CPU), so groups of
fewer than ``min_points`` points are decoded together with the parts any of them keeps.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splice_core.part import Part

__all__ = ["MIN_GROUP_POINTS", "REACH_MARGIN", "WINDOW_TILES", "reach_boxes", "window_groups"]

#: Tiles per axis over a call's points.
WINDOW_TILES = 4
#: Groups smaller than this are decoded together (see the module notes).
MIN_GROUP_POINTS = 1024
#: Relative growth of a reach box: the decoder computes the distance in float32, the box
#: is float64, so a point exactly on the window's edge must not fall outside the box.
REACH_MARGIN = 1.0e-3


def reach_boxes(parts: Sequence[Part], window: float) -> np.ndarray:
    """(K, 2, 3) float64: the low and high corners of the axis-aligned box around each
    part's ellipsoid of radii ``window · r`` (grown by :data:`REACH_MARGIN`); beyond it
    the part has no attention weight."""
    boxes = np.empty((len(parts), 2, 3))
    for k, part in enumerate(parts):
        # Half extent along world axis i of an ellipsoid with axes R[:, j] · s_j: Σ_j |R_ij| s_j.
        extent = np.abs(part.g.rotation) @ (part.g.radii * window) * (1.0 + REACH_MARGIN)
        boxes[k, 0], boxes[k, 1] = part.g.center - extent, part.g.center + extent
    return boxes


def window_groups(
    points: np.ndarray,
    reach: np.ndarray,
    tiles: int = WINDOW_TILES,
    min_points: int = MIN_GROUP_POINTS,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Groups of ``points`` and the parts each group must be decoded with.

    Args:
        points: (N, 3) query points.
        reach: (K, 2, 3) boxes of :func:`reach_boxes`, one per part the call would attend to.
        tiles: tiles per axis over the points' bounding box.
        min_points: groups with fewer points are merged (see the module notes).
    Returns:
        ``(rows, parts)`` pairs: (M,) int64 indices into ``points`` (every point in exactly
        one group, ascending within a group) and the (L,) int64 indices into ``reach``
        (ascending, never empty: a point no part reaches keeps part 0, whose weight there
        is masked like every other's) of the parts to decode them with.
    """
    points = np.asarray(points, np.float64)
    n, count = len(points), len(reach)
    every = np.arange(count, dtype=np.int64)
    if n == 0 or count <= 1:
        return [(np.arange(n, dtype=np.int64), every)]
    low, high = points.min(axis=0), points.max(axis=0)
    size = np.maximum(high - low, 1e-9) / tiles
    cell = np.minimum(((points - low) / size).astype(np.int64), tiles - 1)
    key = (cell[:, 0] * tiles + cell[:, 1]) * tiles + cell[:, 2]
    used, tile_of_point = np.unique(key, return_inverse=True)
    corner = low + np.stack(np.unravel_index(used, (tiles,) * 3), axis=1) * size  # (T, 3)
    meets = np.all(reach[None, :, 0] <= (corner + size)[:, None], axis=-1) & np.all(
        reach[None, :, 1] >= corner[:, None], axis=-1
    )  # (T, K)
    masks, group_of_tile = np.unique(meets, axis=0, return_inverse=True)
    group_of_point = group_of_tile.reshape(-1)[tile_of_point.reshape(-1)]
    sizes = np.bincount(group_of_point, minlength=len(masks))
    small = sizes < min_points
    if small.sum() > 1:  # merge the small groups into one
        merged = masks[small].any(axis=0)
        big = np.flatnonzero(~small)
        masks = np.concatenate([masks[big], merged[None]])
        remap = np.full(len(small), len(big), dtype=np.int64)
        remap[big] = np.arange(len(big))
        group_of_point = remap[group_of_point]
    order = np.argsort(group_of_point, kind="stable")
    bounds = np.searchsorted(group_of_point[order], np.arange(len(masks) + 1))
    groups = []
    for g, mask in enumerate(masks):
        rows = order[bounds[g] : bounds[g + 1]]
        if rows.size:
            parts = np.flatnonzero(mask) if mask.any() else every[:1]
            groups.append((rows.astype(np.int64), parts.astype(np.int64)))
    return groups
