"""Rotation and ellipsoid maths shared by the data model, the ops and the networks.

Conventions (used everywhere in SPLICE):

* A rotation matrix ``R`` is (3, 3), orthonormal and right-handed (det = +1). Its
  *columns* are the principal axes of a part's ellipsoid in world coordinates.
* Quaternions are ``(w, x, y, z)`` with ``w >= 0`` after normalisation.
* The packed Gaussian layout is 15 numbers: ``center (3) | radii (3) | rotation (9,
  row-major)``. :data:`PACKED_LAYOUT` names the slices; nothing else should index a
  packed vector by number.

Functions here take NumPy arrays (the core imports no torch); :func:`unpack_gaussian_arrays`
only slices and reshapes, so it also serves torch tensors. The networks' scriptable
versions live in :mod:`splice_neural.model.pose` and are tested against these.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError

#: Width of a packed Gaussian vector.
PACKED_SIZE = 15
#: Named slices of the packed layout.
PACKED_LAYOUT: dict[str, slice] = {
    "center": slice(0, 3),
    "radii": slice(3, 6),
    "rotation": slice(6, 15),
}
#: Radius (in standard deviations) at which the paper places the six endpoints.
ENDPOINT_RADIUS = 1.75

ORTHONORMAL_ATOL = 1e-4


def pack_gaussian_arrays(center: Any, radii: Any, rotation: Any) -> Any:
    """Pack Gaussian fields into the 15-number layout.

    Args:
        center: (..., 3)
        radii: (..., 3)
        rotation: (..., 3, 3)
    Returns:
        (..., 15) array or tensor, same library as the inputs.
    """
    flat_rotation = np.asarray(rotation).reshape(*np.shape(rotation)[:-2], 9)
    return np.concatenate([center, radii, flat_rotation], axis=-1)


def unpack_gaussian_arrays(packed: Any) -> tuple[Any, Any, Any]:
    """Inverse of :func:`pack_gaussian_arrays`.

    Args:
        packed: (..., 15) array or tensor.
    Returns:
        center (..., 3), radii (..., 3), rotation (..., 3, 3).
    """
    if packed.shape[-1] != PACKED_SIZE:
        raise InvalidValueError(f"packed Gaussian must have last dimension {PACKED_SIZE}, got {packed.shape}")
    center = packed[..., PACKED_LAYOUT["center"]]
    radii = packed[..., PACKED_LAYOUT["radii"]]
    rotation = packed[..., PACKED_LAYOUT["rotation"]].reshape(*packed.shape[:-1], 3, 3)
    return center, radii, rotation


def ellipsoid_endpoints(center: Any, radii: Any, rotation: Any, radius: float = ENDPOINT_RADIUS) -> Any:
    """The six endpoints of the ellipsoid's principal axes, ``c ± radius·r_k·R[:, k]``.

    Args:
        center: (..., 3)
        radii: (..., 3) standard deviations along each principal axis.
        rotation: (..., 3, 3) columns are the principal axes.
        radius: how many standard deviations out to go.
    Returns:
        (..., 6, 3) ordered ``+a0, -a0, +a1, -a1, +a2, -a2``.
    """
    # axes[..., k, :] = radius * radii[k] * R[:, k]
    axes = (rotation * radii[..., None, :]).swapaxes(-1, -2) * radius
    plus = center[..., None, :] + axes
    minus = center[..., None, :] - axes
    return np.stack([plus, minus], axis=-2).reshape(*center.shape[:-1], 6, 3)


def is_rotation_matrix(matrix: np.ndarray, atol: float = ORTHONORMAL_ATOL) -> bool:
    """True when ``matrix`` (3, 3) is orthonormal with determinant +1."""
    matrix = np.asarray(matrix, dtype=np.float64)
    if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
        return False
    return bool(np.allclose(matrix.T @ matrix, np.eye(3), atol=atol) and abs(np.linalg.det(matrix) - 1.0) < atol * 10)


def orthonormalize(matrix: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition through SVD), (3, 3) -> (3, 3)."""
    u, _, vt = np.linalg.svd(np.asarray(matrix, dtype=np.float64))
    rot = u @ vt
    if np.linalg.det(rot) < 0:
        u[:, -1] *= -1
        rot = u @ vt
    return rot


def quaternion_to_matrix(quaternion: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` (any non-zero norm) -> rotation matrix (3, 3)."""
    q = np.asarray(quaternion, dtype=np.float64)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InvalidValueError(f"quaternion must be 4 finite numbers (w, x, y, z), got {quaternion!r}")
    norm = np.linalg.norm(q)
    if norm < 1e-12:
        raise InvalidValueError("quaternion has zero norm")
    w, x, y, z = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion ``(w, x, y, z)`` with ``w >= 0``.

    Uses the branch on the largest diagonal term for numerical stability.
    """
    m = np.asarray(matrix, dtype=np.float64)
    trace = np.trace(m)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def slerp_quaternion(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions ``(w, x, y, z)`` along the shorter arc.

    Args:
        q0, q1: (4,) quaternions (any non-zero norm; normalised here).
        t: fraction of the way from ``q0`` (0) to ``q1`` (1).
    Returns:
        (4,) unit quaternion with ``w >= 0``. ``q`` and ``-q`` are one rotation, so the
        arc is taken to whichever of ``q1``, ``-q1`` is nearer ``q0``: the rotation
        turns at constant speed about one axis through the smaller angle.
    """
    a = np.asarray(q0, dtype=np.float64)
    b = np.asarray(q1, dtype=np.float64)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    dot = float(a @ b)
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 1.0 - 1e-12:  # (nearly) the same rotation: sin(angle) vanishes, lerp is exact enough
        q = a + t * (b - a)
    else:
        angle = np.arccos(dot)
        q = (np.sin((1.0 - t) * angle) * a + np.sin(t * angle) * b) / np.sin(angle)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def axis_angle_to_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation of ``angle`` radians about ``axis`` (3,) (any non-zero length) -> (3, 3)."""
    axis = np.asarray(axis, dtype=np.float64)
    norm = np.linalg.norm(axis)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)) or norm < 1e-12:
        raise InvalidValueError(f"rotation axis must be 3 finite numbers, not all zero, got {axis.tolist()!r}")
    half = 0.5 * float(angle)
    return quaternion_to_matrix(np.concatenate([[np.cos(half)], np.sin(half) * axis / norm]))


def similarity_matrix(
    scale: float, rotation: np.ndarray, translation: np.ndarray, pivot: np.ndarray | None = None
) -> np.ndarray:
    """(4, 4) matrix of ``x -> s·R·(x - pivot) + pivot + translation``."""
    pivot = np.zeros(3) if pivot is None else np.asarray(pivot, dtype=np.float64)
    matrix = np.eye(4)
    matrix[:3, :3] = scale * np.asarray(rotation, dtype=np.float64)
    matrix[:3, 3] = pivot - matrix[:3, :3] @ pivot + np.asarray(translation, dtype=np.float64)
    return matrix
