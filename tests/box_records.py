"""Small training records made of boxes, for tests (one place that builds them)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh

from splice_neural.data.record import build_record
from splice_neural.data.segmented_mesh import SegmentedMesh


def box_mesh(boxes: Sequence[tuple[str, Sequence[float], np.ndarray]], key: str = "test:boxes") -> SegmentedMesh:
    """A segmented mesh of one part per ``(label, extents, 4x4 transform)``."""
    parts = [trimesh.creation.box(extents=extents, transform=transform) for _, extents, transform in boxes]
    starts = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    vertices = np.concatenate([p.vertices for p in parts])
    faces = np.concatenate([p.faces + start for p, start in zip(parts, starts, strict=True)])
    face_part = np.concatenate([np.full(len(p.faces), k) for k, p in enumerate(parts)])
    return SegmentedMesh(vertices, faces, face_part, [label for label, _, _ in boxes], "test", key)


def translation(offset: Sequence[float]) -> np.ndarray:
    """(4, 4) translation by ``offset``."""
    matrix = np.eye(4)
    matrix[:3, 3] = offset
    return matrix


def box_record(
    boxes: Sequence[tuple[str, Sequence[float], np.ndarray]],
    occupancy_resolution: int = 24,
    n_surface: int = 2048,
    distance_grids: bool = False,
):
    """:func:`build_record` of :func:`box_mesh` (8³ part voxels)."""
    return build_record(
        box_mesh(boxes),
        voxel_resolution=8,
        occupancy_resolution=occupancy_resolution,
        n_surface=n_surface,
        distance_grids=distance_grids,
    )
