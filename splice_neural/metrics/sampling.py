"""Deterministic, area-weighted surface sampling of triangle meshes."""

from __future__ import annotations

import numpy as np

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import MeshLike, as_vertices_faces


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas.

    Args:
        vertices: (V, 3) float.
        faces: (F, 3) int, 0-based.
    Returns:
        (F,) float64 areas (degenerate triangles give 0).
    """
    v = np.asarray(vertices, dtype=np.float64)
    tri = v[np.asarray(faces)]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def sample_surface_with_faces(
    mesh: MeshLike, n_points: int, seed: int | np.random.Generator = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Sample points uniformly (area-weighted) on a mesh surface, with their faces.

    A face is drawn with probability proportional to its area, then a point uniformly
    inside it via the square-root barycentric trick
    (``p = (1 - √u) a + √u (1 - w) b + √u w c`` with ``u, w ~ U[0, 1)``).
    The result depends only on the mesh and ``seed`` (a fresh
    ``numpy.random.default_rng(seed)``; nothing global is touched).

    Args:
        mesh: :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
        n_points: number of samples, >= 1.
        seed: integer seed, or a ``numpy.random.Generator`` to draw from (it is advanced).
    Returns:
        points (n_points, 3) float64 and face_index (n_points,) int64 (row of ``faces``
        each point lies on).
    Raises:
        ValueError: if the mesh has zero total area or ``n_points < 1``.
    """
    if n_points < 1:
        raise InvalidValueError(f"n_points must be >= 1, got {n_points}")
    vertices, faces = as_vertices_faces(mesh)
    areas = face_areas(vertices, faces)
    total = areas.sum()
    if not total > 0:
        raise InvalidValueError("mesh has zero surface area")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    cdf = np.cumsum(areas)
    # searchsorted on the CDF picks face i with probability area_i / total; the clip
    # guards against u * total rounding onto the last edge.
    face_index = np.searchsorted(cdf, rng.random(n_points) * cdf[-1], side="right")
    face_index = np.minimum(face_index, len(faces) - 1).astype(np.int64)
    uw = rng.random((n_points, 2))
    su = np.sqrt(uw[:, :1])
    w = uw[:, 1:]
    tri = vertices[faces[face_index]]
    points = (1.0 - su) * tri[:, 0] + su * (1.0 - w) * tri[:, 1] + su * w * tri[:, 2]
    return points, face_index


def sample_surface(mesh: MeshLike, n_points: int, seed: int | np.random.Generator = 0) -> np.ndarray:
    """Area-weighted uniform surface samples; see :func:`sample_surface_with_faces`.

    Returns:
        (n_points, 3) float64.
    """
    return sample_surface_with_faces(mesh, n_points, seed)[0]
