"""Normalisation and rigid ICP alignment (first step of the evaluation protocol, docs/architecture.md).

Normalisation maps a shape to ``x' = (x - c) / s`` where ``c`` is the centroid and ``s``
the largest side of the axis-aligned bounding box, so the normalised shape has its
centroid at the origin and its largest bounding-box side equal to 1.

* For a point set, ``c`` is the mean of the points and the box is the points' box.
* For a mesh, ``c`` is the *area-weighted surface centroid* (the expectation of the
  mean of uniform surface samples, but exact and independent of any sampling) and the
  box is that of the vertices referenced by faces. Vertex means are not used: CAD
  meshes have very uneven vertex density.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import MeshLike, as_points, as_vertices_faces
from splice_neural.metrics.sampling import face_areas

#: Default ICP iteration cap and convergence tolerance (see :func:`icp`).
ICP_MAX_ITERATIONS = 50
ICP_TOLERANCE = 1e-7


def _largest_side(points: np.ndarray) -> float:
    side = float(np.max(points.max(axis=0) - points.min(axis=0)))
    if not side > 0:
        raise InvalidValueError("shape has a zero-size bounding box; cannot normalise")
    return side


def normalize_points(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre a point set on its mean and scale it by its largest bounding-box side.

    Args:
        points: (N, 3) float, N >= 1 and not all identical.
    Returns:
        normalized (N, 3) float64, centre (3,) float64, scale float; with
        ``normalized = (points - centre) / scale``.
    """
    p = as_points(points)
    centre = p.mean(axis=0)
    scale = _largest_side(p)
    return (p - centre) / scale, centre, scale


def mesh_centroid(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted surface centroid: Σ_f area_f · mean(triangle_f) / Σ_f area_f.

    Args:
        vertices: (V, 3) float. faces: (F, 3) int.
    Returns:
        (3,) float64.
    """
    v = np.asarray(vertices, dtype=np.float64)
    areas = face_areas(v, faces)
    total = areas.sum()
    if not total > 0:
        raise InvalidValueError("mesh has zero surface area")
    centres = v[np.asarray(faces)].mean(axis=1)
    return (areas[:, None] * centres).sum(axis=0) / total


def normalize_mesh(mesh: MeshLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Normalise a mesh: centre on the surface centroid, scale by the largest box side.

    Args:
        mesh: :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
    Returns:
        vertices (V, 3) float64 (normalised), faces (F, 3) int64 (unchanged),
        centre (3,) float64, scale float; ``vertices = (orig - centre) / scale``.
    """
    v, f = as_vertices_faces(mesh)
    centre = mesh_centroid(v, f)
    scale = _largest_side(v[np.unique(f)])
    return (v - centre) / scale, f, centre, scale


def kabsch(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rigid transform (rotation, no reflection) taking ``source`` to ``target``.

    Minimises ``Σ_i ||R s_i + t - t_i||²`` over rotations ``R`` (det +1) and ``t``
    (Kabsch / Umeyama without scale, by SVD of the cross-covariance).

    Args:
        source: (N, 3) float. target: (N, 3) float, row i corresponds to source row i.
    Returns:
        R (3, 3) float64, t (3,) float64.
    """
    s = np.asarray(source, dtype=np.float64)
    t = np.asarray(target, dtype=np.float64)
    cs, ct = s.mean(axis=0), t.mean(axis=0)
    h = (s - cs).T @ (t - ct)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    if d == 0:
        d = 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, ct - r @ cs


def apply_transform(points: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """Apply a 4x4 homogeneous transform to (N, 3) points; returns (N, 3) float64."""
    p = np.asarray(points, dtype=np.float64)
    m = np.asarray(transform, dtype=np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def icp(
    source: np.ndarray,
    target: np.ndarray,
    max_iterations: int = ICP_MAX_ITERATIONS,
    tolerance: float = ICP_TOLERANCE,
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid point-to-point ICP aligning ``source`` onto ``target``.

    Each iteration matches every (currently transformed) source point to its nearest
    target point (``scipy.spatial.cKDTree``), then solves for the best rigid transform
    of the *original* source onto those matches with :func:`kabsch`. It stops after
    ``max_iterations`` iterations, or as soon as the RMS nearest-neighbour distance
    (the quantity point-to-point ICP decreases monotonically) improves by less than
    ``tolerance`` (absolute, in the points' units). The transform with the lowest RMS
    distance seen is returned, so the result is never worse than the identity. No
    randomness: the same inputs give the same output.

    Args:
        source: (N, 3) float, the points to move (e.g. the prediction).
        target: (M, 3) float, the fixed points (e.g. the ground truth).
        max_iterations: >= 1.
        tolerance: >= 0.
    Returns:
        aligned (N, 3) float64 (``source`` after the transform) and transform (4, 4)
        float64, homogeneous, with ``aligned = source @ T[:3, :3].T + T[:3, 3]``.
    """
    if max_iterations < 1:
        raise InvalidValueError("max_iterations must be >= 1")
    src = as_points(source, "source")
    tgt = as_points(target, "target")
    tree = cKDTree(tgt)

    best = np.eye(4)
    current = src
    dist, idx = tree.query(current)
    best_err = prev_err = float(np.sqrt(np.mean(dist**2)))
    for _ in range(max_iterations):
        r, t = kabsch(src, tgt[idx])
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = r, t
        current = apply_transform(src, transform)
        dist, idx = tree.query(current)
        err = float(np.sqrt(np.mean(dist**2)))
        if err < best_err:
            best, best_err = transform, err
        if prev_err - err < tolerance:
            break
        prev_err = err
    return apply_transform(src, best), best
