"""Synthetic box-part records for smoke tests and benchmarks (no data cache needed).

:class:`SyntheticRecord` has the fields of ``splice_neural.data.record.TrainingRecord``
that training reads, and :func:`sample_box_points` follows the contract of
``splice_neural.data.record.sample_training_points`` (exact target under per-part
transforms), so the trainer runs on either.
"""

from __future__ import annotations

import attrs
import numpy as np

from splice_neural.data.record_query import occupancy_under_transforms
from splice_neural.train.targets import DEFAULT_OCCUPANCY_BOUNDS, PART_CUBE_SIDE


@attrs.frozen(eq=False)
class SyntheticRecord:
    """A shape made of axis-aligned boxes, in the layout of a training record.

    Attributes:
        part_voxels: (P, R, R, R) bool, each part in a cube of side 1 around its centroid.
        part_centroids: (P, 3) float32.
        occupancy_grids: (P, G, G, G) bool over ``occupancy_bounds``.
        surface_points: (M, 3) float32.
        surface_part: (M,) int64.
        part_labels: one label per part.
        category: ``"synthetic"``.
        source: e.g. ``"synthetic:boxes:3"``.
        boxes: (P, 2, 3) float64 min/max corners (synthetic only).
        occupancy_bounds: (2, 3) float64.
    """

    part_voxels: np.ndarray
    part_centroids: np.ndarray
    occupancy_grids: np.ndarray
    surface_points: np.ndarray
    surface_part: np.ndarray
    part_labels: tuple[str, ...]
    category: str = "synthetic"
    source: str = ""
    boxes: np.ndarray | None = None
    occupancy_bounds: np.ndarray = attrs.field(factory=DEFAULT_OCCUPANCY_BOUNDS.copy)


def _cell_centres(lo: np.ndarray, side: np.ndarray, res: int) -> list[np.ndarray]:
    return [lo[d] + (np.arange(res) + 0.5) * side[d] / res for d in range(3)]


def _box_grid(box: np.ndarray, lo: np.ndarray, side: np.ndarray, res: int, conservative: bool) -> np.ndarray:
    axes = _cell_centres(lo, side, res)
    half = side / res / 2 if conservative else np.zeros(3)
    masks = [(axes[d] + half[d] >= box[0, d]) & (axes[d] - half[d] <= box[1, d]) for d in range(3)]
    return masks[0][:, None, None] & masks[1][None, :, None] & masks[2][None, None, :]


def _surface_samples(box: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    size = box[1] - box[0]
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])
    face_axis = rng.choice(3, size=n, p=areas / areas.sum())
    pts = box[0] + rng.random((n, 3)) * size
    side = rng.integers(0, 2, size=n)
    pts[np.arange(n), face_axis] = box[side, face_axis]
    return pts


def record_from_boxes(
    boxes: np.ndarray,
    voxel_resolution: int = 16,
    grid_resolution: int = 32,
    points_per_part: int = 256,
    rng: np.random.Generator | None = None,
    labels: tuple[str, ...] | None = None,
) -> SyntheticRecord:
    """Build a record from (P, 2, 3) box corners (inside the occupancy box)."""
    rng = rng or np.random.default_rng(0)
    boxes = np.asarray(boxes, dtype=np.float64)
    bounds = DEFAULT_OCCUPANCY_BOUNDS
    centroids = boxes.mean(axis=1)
    voxels = np.stack(
        [
            _box_grid(b, c - PART_CUBE_SIDE / 2, np.full(3, PART_CUBE_SIDE), voxel_resolution, True)
            for b, c in zip(boxes, centroids, strict=True)
        ]
    )
    grids = np.stack([_box_grid(b, bounds[0], bounds[1] - bounds[0], grid_resolution, False) for b in boxes])
    surface = np.concatenate([_surface_samples(b, points_per_part, rng) for b in boxes])
    surface_part = np.repeat(np.arange(len(boxes)), points_per_part)
    return SyntheticRecord(
        part_voxels=voxels,
        part_centroids=centroids.astype(np.float32),
        occupancy_grids=grids,
        surface_points=surface.astype(np.float32),
        surface_part=surface_part.astype(np.int64),
        part_labels=labels or tuple(f"box_{i}" for i in range(len(boxes))),
        source=f"synthetic:boxes:{len(boxes)}",
        boxes=boxes,
    )


def make_box_chair(rng: np.random.Generator, voxel_resolution: int = 16, grid_resolution: int = 32) -> SyntheticRecord:
    """A random 6-box chair (seat, back, four legs) inside [-0.45, 0.45]³."""
    width = rng.uniform(0.4, 0.8)
    depth = rng.uniform(0.4, 0.8)
    seat_y = rng.uniform(-0.15, 0.1)
    seat_t = rng.uniform(0.04, 0.1)
    leg = rng.uniform(0.04, 0.08)
    back_t = rng.uniform(0.04, 0.08)
    top = rng.uniform(0.3, 0.45)
    x0, x1, z0, z1 = -width / 2, width / 2, -depth / 2, depth / 2
    bottom = -0.45
    boxes = [
        [[x0, seat_y, z0], [x1, seat_y + seat_t, z1]],
        [[x0, seat_y + seat_t, z0], [x1, top, z0 + back_t]],
    ]
    for lx in (x0, x1 - leg):
        for lz in (z0, z1 - leg):
            boxes.append([[lx, bottom, lz], [lx + leg, seat_y, lz + leg]])
    labels = ("seat", "back", "leg", "leg", "leg", "leg")
    return record_from_boxes(np.array(boxes), voxel_resolution, grid_resolution, rng=rng, labels=labels)


def make_random_boxes(
    rng: np.random.Generator, n_parts: int = 3, voxel_resolution: int = 16, grid_resolution: int = 32
) -> SyntheticRecord:
    """``n_parts`` random axis-aligned boxes (half-sizes 0.05-0.2) inside [-0.45, 0.45]³."""
    half = rng.uniform(0.05, 0.2, size=(n_parts, 3))
    centre = rng.uniform(-0.45 + half, 0.45 - half)
    boxes = np.stack([centre - half, centre + half], axis=1)
    return record_from_boxes(boxes, voxel_resolution, grid_resolution, rng=rng)


def sample_box_points(
    record: SyntheticRecord,
    rng: np.random.Generator,
    part_transforms: np.ndarray | None = None,
    n_uniform: int = 3000,
    n_surface: int = 3000,
    sigma: float = 0.02,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Training points with exact occupancy after per-part transforms.

    Same contract as ``splice_neural.data.record.sample_training_points``.

    Returns:
        points (N, 3) float32, occ (N,) float32, part (N,) int64 (-1 outside), with
        ``N = n_uniform + n_surface``.
    """
    bounds = record.occupancy_bounds
    uniform = bounds[0] + rng.random((n_uniform, 3)) * (bounds[1] - bounds[0])
    pick = rng.integers(0, len(record.surface_points), size=n_surface)
    surface = record.surface_points[pick].astype(np.float64)
    source = record.surface_part[pick]
    if part_transforms is not None:
        t = np.asarray(part_transforms, dtype=np.float64)[source]
        surface = np.einsum("nij,nj->ni", t[:, :3, :3], surface) + t[:, :3, 3]
    surface = surface + rng.normal(0.0, sigma, size=surface.shape)
    points = np.concatenate([uniform, surface])
    occ_parts = occupancy_under_transforms(record.occupancy_grids, bounds, points, part_transforms)
    occupied = occ_parts.any(axis=0)
    part = np.where(occupied, occ_parts.argmax(axis=0), -1)
    src = np.concatenate([np.full(n_uniform, -1), source])
    own = (src >= 0) & occ_parts[np.maximum(src, 0), np.arange(len(points))]
    part = np.where(own, src, part)
    return points.astype(np.float32), occupied.astype(np.float32), part.astype(np.int64)
