"""Occupancy queries and training-point sampling on a :class:`~.record.TrainingRecord`.

The edit-aware target (docs/architecture.md, "Edit-aware targets"): for per-part transforms ``T_i`` applied to
the part geometry, ``occ(x) = OR_i occ_i(T_i^-1 x)``. Grids are looked up at the nearest
voxel; points outside the grid box (after the inverse transform) are outside.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from splice_core.errors import InvalidValueError, ShapeDataError
from splice_neural.data.distance_grid import interpolate_distance

if TYPE_CHECKING:
    from splice_neural.data.record import TrainingRecord

#: below this many (point, sample) pairs nearest samples are found by brute force
_BRUTE_FORCE_PAIRS = 1 << 16


def _check_transforms(record: TrainingRecord, part_transforms: np.ndarray | None) -> np.ndarray | None:
    if part_transforms is None:
        return None
    t = np.asarray(part_transforms, dtype=np.float64)
    if t.shape != (record.n_parts, 4, 4):
        raise InvalidValueError(f"part_transforms must be ({record.n_parts}, 4, 4), got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise InvalidValueError("part_transforms contain non-finite values")
    return t


def occupancy_under_transforms(
    grids: np.ndarray,
    bounds: np.ndarray,
    points: np.ndarray,
    part_transforms: np.ndarray | None = None,
    part_boxes: np.ndarray | None = None,
    distance_grids: np.ndarray | None = None,
) -> np.ndarray:
    """Occupancy of every part at every point after per-part transforms: ``occ_i(T_i⁻¹ x)``.

    The one implementation of the edit-aware target (training, validation, evaluation
    and the synthetic shapes all call it). Grids are looked up at the nearest cell
    (cells centred as in :func:`splice_neural.data.cell_grid.grid_centers`); points that
    map outside the grid box are outside.

    Args:
        grids: (P, G, G, G) bool per-part occupancy over ``bounds``.
        bounds: (2, 3) box of the grids.
        points: (N, 3) query points (after the edit).
        part_transforms: (P, 4, 4) affine transforms applied to each part, or None.
        part_boxes: optional (P, 2, 3) bounding boxes of each part's occupied cells in
            the untransformed frame; when given, each part is only tested on the points
            inside its transformed box (much faster for small parts).
        distance_grids: optional (P, G, G, G) signed distances at the same cell centres
            (:mod:`splice_neural.data.distance_grid`); when given, a point is inside where
            their trilinear interpolation is negative: a surface between cell centres,
            not a staircase. ``part_boxes`` must then cover the band around each part.
    Returns:
        (P, N) bool.
    """
    grids = np.asarray(grids)
    n_parts, g = grids.shape[0], grids.shape[1]
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lo, hi = np.asarray(bounds, dtype=np.float64)
    scale = g / (hi - lo)
    if part_transforms is None:
        inverse = np.broadcast_to(np.eye(4), (n_parts, 4, 4))
    else:
        inverse = np.linalg.inv(np.asarray(part_transforms, dtype=np.float64))
    if part_boxes is not None:
        boxes = np.asarray(part_boxes, dtype=np.float64)
        if part_transforms is None:
            world_lo, world_hi = boxes[:, 0], boxes[:, 1]
        else:
            corners = boxes[:, _CORNERS, [0, 1, 2]]  # (P, 8, 3)
            moved = np.matmul(corners, part_transforms[:, :3, :3].transpose(0, 2, 1))
            moved += part_transforms[:, None, :3, 3]
            world_lo, world_hi = moved.min(axis=1), moved.max(axis=1)
        x, y, z = (np.ascontiguousarray(points[:, k]) for k in range(3))
    inside = np.zeros((n_parts, len(points)), dtype=bool)
    flat_grids = grids.reshape(n_parts, -1)
    for p in range(n_parts):
        if part_boxes is None:
            rows = np.arange(len(points))
        else:
            (x0, y0, z0), (x1, y1, z1) = world_lo[p], world_hi[p]
            rows = np.flatnonzero((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1) & (z >= z0) & (z <= z1))
            if len(rows) == 0:
                continue
        # inverse transform and world -> continuous cell index, as one affine map
        scaled = (points[rows] @ inverse[p, :3, :3].T + inverse[p, :3, 3] - lo) * scale
        ix, iy, iz = scaled[:, 0], scaled[:, 1], scaled[:, 2]
        valid = (ix >= 0) & (ix < g) & (iy >= 0) & (iy < g) & (iz >= 0) & (iz < g)
        if distance_grids is not None:
            rows = rows[valid]
            inside[p, rows] = interpolate_distance(distance_grids[p], scaled[valid] - 0.5) < 0
            continue
        rows, ix, iy, iz = rows[valid], ix[valid], iy[valid], iz[valid]
        flat = (ix.astype(np.intp) * g + iy.astype(np.intp)) * g + iz.astype(np.intp)
        inside[p, rows] = flat_grids[p, flat]
    return inside


def part_occupancy(
    record: TrainingRecord, points: np.ndarray, transforms: np.ndarray | None, use_distance: bool = False
) -> np.ndarray:
    """(P, N) bool: is point n inside part p (after part p's inverse transform)?

    With ``use_distance`` the record's signed distance grids decide (sub-voxel surface).
    Any record with the grids and ``occupancy_bounds`` will do; its ``part_boxes``, when
    it has them (a :class:`TrainingRecord` does), only skip points far from a part.
    """
    if use_distance:
        return occupancy_under_transforms(
            record.occupancy_grids,
            record.occupancy_bounds,
            points,
            transforms,
            part_boxes=record.distance_boxes,
            distance_grids=record.distance_grids,
        )
    return occupancy_under_transforms(
        record.occupancy_grids,
        record.occupancy_bounds,
        points,
        transforms,
        part_boxes=getattr(record, "part_boxes", None),
    )


#: corner selectors into a (2, 3) [min, max] box: (8, 3) rows of 0/1
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def transformed_samples(record: TrainingRecord, transforms: np.ndarray | None) -> np.ndarray:
    """(M, 3) float64 surface samples moved by their part's transform."""
    samples = record.surface_points.astype(np.float64)
    if transforms is None:
        return samples
    out = np.empty_like(samples)
    starts = np.searchsorted(record.surface_part, np.arange(record.n_parts + 1))
    for p in range(record.n_parts):
        a, b = starts[p], starts[p + 1]
        out[a:b] = samples[a:b] @ transforms[p, :3, :3].T + transforms[p, :3, 3]
    return out


def occupancy_at(
    record: TrainingRecord,
    points: np.ndarray,
    part_transforms: np.ndarray | None = None,
    use_distance: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Occupancy of the (possibly edited) shape at ``points``.

    Args:
        record: the shape.
        points: (N, 3) float query points (canonical frame).
        part_transforms: optional (P, 4, 4) affine transforms applied to each part's
            geometry (None = identity); usually similarities.
        use_distance: decide by the record's signed distance grids (sub-voxel surface;
            the record must have them) instead of the nearest occupancy cell.
    Returns:
        occ: (N,) bool, ``OR_i occ_i(T_i^-1 x)``;
        part: (N,) int64 owning part, -1 outside. Where several parts contain a point,
        the owner is the one whose (transformed) surface samples are nearest.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    transforms = _check_transforms(record, part_transforms)
    _check_distance(record, use_distance)
    return _occupancy(record, points, transforms, None, use_distance)


def _check_distance(record: TrainingRecord, use_distance: bool) -> None:
    if use_distance and record.distance_grids is None:
        raise ShapeDataError(
            f"{record.source or 'record'}: no signed distance grids for sub-voxel targets; "
            "prepare the data cache with --distance-grids"
        )


def _occupancy(
    record: TrainingRecord,
    points: np.ndarray,
    transforms: np.ndarray | None,
    samples: np.ndarray | None,
    use_distance: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`occupancy_at` on validated input; ``samples`` = transformed samples or None."""
    if transforms is None and not use_distance:  # fast path: one lookup in the precomputed owner grid
        lo, hi = record.occupancy_bounds
        g = record.occupancy_resolution
        scaled = (points - lo) * (g / (hi - lo))
        ix, iy, iz = scaled[:, 0], scaled[:, 1], scaled[:, 2]
        valid = (ix >= 0) & (ix < g) & (iy >= 0) & (iy < g) & (iz >= 0) & (iz < g)
        flat = (ix.astype(np.intp) * g + iy.astype(np.intp)) * g + iz.astype(np.intp)
        part = np.full(len(points), -1, dtype=np.int64)
        part[valid] = record.label_grid.reshape(-1)[flat[valid]]
        conflict = np.flatnonzero(part == -2)
        if len(conflict):
            inside = part_occupancy(record, points[conflict], None)
            samples = transformed_samples(record, None)
            part[conflict] = _nearest_owner(record, points[conflict], inside, samples)
        return part >= 0, part
    inside = part_occupancy(record, points, transforms, use_distance)  # (P, N)
    count = inside.sum(axis=0)
    occ = count > 0
    part = np.where(occ, np.argmax(inside, axis=0), -1).astype(np.int64)
    conflict = np.flatnonzero(count > 1)
    if len(conflict):
        if samples is None:
            samples = transformed_samples(record, transforms)
        part[conflict] = _nearest_owner(record, points[conflict], inside[:, conflict], samples)
    return occ, part


def _nearest_owner(
    record: TrainingRecord,
    points: np.ndarray,
    candidates: np.ndarray,
    samples: np.ndarray,
) -> np.ndarray:
    """Among candidate parts ((P, K) bool), the one with the nearest of the (M, 3)
    (transformed) surface ``samples``."""
    best = np.full(len(points), np.inf)
    owner = np.full(len(points), -1, dtype=np.int64)
    for p in np.flatnonzero(candidates.any(axis=1)):
        rows = np.flatnonzero(candidates[p])
        own = samples[record.surface_part == p]
        if len(own) == 0:
            continue
        x = points[rows]
        if len(rows) * len(own) <= _BRUTE_FORCE_PAIRS:
            # squared distances to every sample of part p, via one matrix product
            d2 = (x * x).sum(1)[:, None] + (own * own).sum(1)[None] - 2.0 * x @ own.T
            dist = d2.min(axis=1)
        else:
            dist = cKDTree(own).query(x)[0] ** 2
        better = dist < best[rows]
        best[rows[better]] = dist[better]
        owner[rows[better]] = p
    missing = owner < 0  # candidate parts without samples: fall back to the first one
    if missing.any():
        owner[missing] = np.argmax(candidates[:, missing], axis=0)
    return owner


def sample_training_points(
    record: TrainingRecord,
    rng: np.random.Generator,
    part_transforms: np.ndarray | None = None,
    n_uniform: int = 3000,
    n_surface: int = 3000,
    sigma: float = 0.02,
    bounds: np.ndarray | None = None,
    use_distance: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Balanced occupancy supervision for one (possibly edited) shape.

    Candidates are ``n_uniform`` points uniform in ``bounds`` (default: the record's
    occupancy box) plus ``n_surface`` surface samples, moved by their part's transform
    and jittered by N(0, sigma^2 I). As in the paper, the set is then resampled to be
    balanced: half of the ``n_uniform + n_surface`` returned points are inside and
    half outside (extra inside points come from further jittered surface samples, and
    only if those run out are inside points repeated). With ``use_distance`` the labels
    come from the record's signed distance grids (sub-voxel surface, see
    :func:`occupancy_at`).

    Returns:
        points: (N, 3) float32; occ: (N,) float32 in {0, 1}; part: (N,) int64 (-1
        outside), N = n_uniform + n_surface, in random order.
    """
    lo, hi = np.asarray(record.occupancy_bounds if bounds is None else bounds, np.float64)
    transforms = _check_transforms(record, part_transforms)
    _check_distance(record, use_distance)
    n_total = n_uniform + n_surface
    n_in = n_total // 2
    n_out = n_total - n_in

    samples = transformed_samples(record, transforms)

    def near_surface(n: int) -> np.ndarray:
        base = samples[rng.integers(0, len(samples), n)]
        return base + rng.normal(0.0, sigma, base.shape)

    points = np.concatenate([lo + rng.random((n_uniform, 3)) * (hi - lo), near_surface(n_surface)])
    occ, part = _occupancy(record, points, transforms, samples, use_distance)
    inside_pts, inside_part = [points[occ]], [part[occ]]
    have = int(occ.sum())
    for _ in range(4):  # top up inside points from the surface band
        if have >= n_in:
            break
        extra = near_surface(2 * (n_in - have) + 64)
        e_occ, e_part = _occupancy(record, extra, transforms, samples, use_distance)
        inside_pts.append(extra[e_occ])
        inside_part.append(e_part[e_occ])
        have += int(e_occ.sum())
    in_pts, in_part = np.concatenate(inside_pts), np.concatenate(inside_part)
    out_pts = points[~occ]
    for _ in range(4):  # top up outside points uniformly (shapes that fill the box)
        if len(out_pts) >= n_out:
            break
        extra = lo + rng.random((2 * (n_out - len(out_pts)) + 64, 3)) * (hi - lo)
        extra_occ = _occupancy(record, extra, transforms, samples, use_distance)[0]
        out_pts = np.concatenate([out_pts, extra[~extra_occ]])

    take_in = _take(rng, len(in_pts), n_in)
    take_out = _take(rng, len(out_pts), n_out)
    if len(take_in) < n_in:  # no inside point at all: fill with outside ones
        take_out = _take(rng, len(out_pts), n_total - len(take_in))
    pts = np.concatenate([in_pts[take_in], out_pts[take_out]])
    occ_out = np.concatenate([np.ones(len(take_in)), np.zeros(len(take_out))])
    part_out = np.concatenate([in_part[take_in], np.full(len(take_out), -1)])
    order = rng.permutation(len(pts))
    return (
        pts[order].astype(np.float32),
        occ_out[order].astype(np.float32),
        part_out[order].astype(np.int64),
    )


def _take(rng: np.random.Generator, available: int, wanted: int) -> np.ndarray:
    """``wanted`` indices into ``range(available)``: without replacement when possible."""
    if available == 0:
        return np.zeros(0, dtype=np.int64)
    if available >= wanted:
        return rng.choice(available, wanted, replace=False)
    return np.concatenate([np.arange(available), rng.integers(0, available, wanted - available)])
