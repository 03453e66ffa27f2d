"""Area-weighted random surface samples with part labels."""

from __future__ import annotations

import numpy as np

from splice_neural.data.segmented_mesh import SegmentedMesh


def sample_surface(
    mesh: SegmentedMesh,
    n_points: int,
    rng: np.random.Generator,
    min_per_part: int = 64,
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform-by-area points on the surface, every part getting at least ``min_per_part``.

    Part k receives ``max(min_per_part, round(n_points * area_k / area))`` points, so the
    total is about ``n_points`` (more when many parts are tiny); within a part, faces are
    drawn by area and points uniformly inside the triangle.

    Returns:
        points: (M, 3) float64, part-major order; part: (M,) int64.
    """
    areas = mesh.face_areas()
    part_area = np.bincount(mesh.face_part, areas, mesh.n_parts)
    total = part_area.sum()
    share = part_area / total if total > 0 else np.full(mesh.n_parts, 1.0 / mesh.n_parts)
    counts = np.maximum(min_per_part, np.round(n_points * share).astype(np.int64))
    points, labels = [], []
    for k in range(mesh.n_parts):
        faces = np.flatnonzero(mesh.face_part == k)
        weight = areas[faces]
        p = weight / weight.sum() if weight.sum() > 0 else None
        chosen = faces[rng.choice(len(faces), size=counts[k], p=p)]
        points.append(_in_triangles(mesh.vertices[mesh.faces[chosen]], rng))
        labels.append(np.full(counts[k], k, dtype=np.int64))
    return np.concatenate(points), np.concatenate(labels)


def _in_triangles(tri: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One uniform point in each of (M, 3, 3) triangles."""
    r1 = np.sqrt(rng.random(len(tri)))
    r2 = rng.random(len(tri))
    w = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
    return np.einsum("mk,mkc->mc", w, tri)
