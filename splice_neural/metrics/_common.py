"""Input validation shared by the metric modules (private).

Everything in :mod:`splice_neural.metrics` works in float64 internally: the metrics are
reported to three or four significant digits after a ×1000 scale, and squared
distances of ~1e-5 lose too much in float32.
"""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
import trimesh

from splice_core.errors import InvalidValueError

#: A triangle mesh: a :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
MeshLike: TypeAlias = trimesh.Trimesh | tuple[Any, Any]

#: Scale applied to every reported distance metric (CD, EMD, ACC), as in the evaluation protocol (docs/architecture.md).
REPORT_SCALE = 1000.0


def as_points(points: Any, name: str = "points") -> np.ndarray:
    """Validate a point set and return it as a C-contiguous (N, 3) float64 array, N >= 1."""
    arr = np.ascontiguousarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise InvalidValueError(f"{name} is empty")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"{name} contains non-finite values")
    return arr


def as_vertices_faces(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(vertices (V, 3) float64, faces (F, 3) int64)`` from a mesh-like input.

    Accepts a :class:`trimesh.Trimesh` or a ``(vertices, faces)`` pair. Faces must be
    0-based indices into ``vertices``; at least one face is required.
    """
    if isinstance(mesh, trimesh.Trimesh):
        vertices, faces = mesh.vertices, mesh.faces
    else:
        try:
            vertices, faces = mesh
        except (TypeError, ValueError) as exc:
            raise TypeError("mesh must be a trimesh.Trimesh or a (vertices, faces) pair") from exc
    v = as_points(vertices, "vertices")
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise InvalidValueError(f"faces must have shape (F, 3), got {f.shape}")
    if f.shape[0] == 0:
        raise InvalidValueError("mesh has no faces")
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise InvalidValueError("faces index outside vertices")
    return v, f


def as_bool_grid(grid: Any, name: str) -> np.ndarray:
    """Validate a boolean occupancy array (any shape, usually (R, R, R))."""
    arr = np.asarray(grid)
    if arr.dtype != np.bool_:
        raise TypeError(f"{name} must be a boolean array, got dtype {arr.dtype}")
    return arr
