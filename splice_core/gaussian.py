"""The Gaussian pose of a part: centre, per-axis standard deviations and orientation."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.geometry import (
    ENDPOINT_RADIUS,
    ORTHONORMAL_ATOL,
    ellipsoid_endpoints,
    is_rotation_matrix,
    matrix_to_quaternion,
    pack_gaussian_arrays,
    quaternion_to_matrix,
    unpack_gaussian_arrays,
)


def frozen_array(value: Any, shape: tuple[int, ...], dtype: type, field: str) -> np.ndarray:
    """Convert ``value`` to a read-only array of ``shape``/``dtype``, rejecting non-finite values.

    Raises:
        InvalidValueError: naming ``field`` when the shape is wrong or a value is NaN/inf.
    """
    try:
        array = np.array(value, dtype=dtype)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"{field}: cannot convert {value!r} to {np.dtype(dtype).name}") from error
    if array.shape != shape:
        raise InvalidValueError(f"{field}: expected shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidValueError(f"{field}: contains NaN or infinite values: {array.tolist()}")
    array.setflags(write=False)
    return array


def _center(value: Any) -> np.ndarray:
    return frozen_array(value, (3,), np.float64, "Gaussian.center")


def _radii(value: Any) -> np.ndarray:
    radii = frozen_array(value, (3,), np.float64, "Gaussian.radii")
    if np.any(radii <= 0):
        raise InvalidValueError(f"Gaussian.radii: must be positive, got {radii.tolist()}")
    return radii


def _rotation(value: Any) -> np.ndarray:
    rotation = frozen_array(value, (3, 3), np.float64, "Gaussian.rotation")
    if not is_rotation_matrix(rotation, atol=ORTHONORMAL_ATOL):
        det = float(np.linalg.det(rotation))
        raise InvalidValueError(
            "Gaussian.rotation: must be orthonormal and right-handed (det +1); "
            f"got det {det:.4f}, |R^T R - I| max {np.abs(rotation.T @ rotation - np.eye(3)).max():.2e}"
        )
    return rotation


_array_eq = attrs.cmp_using(eq=np.array_equal)


@attrs.frozen
class Gaussian:
    """An anisotropic Gaussian in shape coordinates.

    Attributes:
        center: (3,) float64 mean.
        radii: (3,) float64 standard deviations along the principal axes (> 0). The
            six ellipsoid endpoints the networks see lie ``1.75 * radii`` out.
        rotation: (3, 3) float64 orthonormal, det +1; column ``k`` is principal axis ``k``.

    Equality is bit-exact on all arrays.
    """

    center: np.ndarray = attrs.field(converter=_center, eq=_array_eq)
    radii: np.ndarray = attrs.field(converter=_radii, eq=_array_eq)
    rotation: np.ndarray = attrs.field(converter=_rotation, eq=_array_eq)

    @classmethod
    def from_quaternion(cls, center: Any, radii: Any, quaternion: Any) -> Gaussian:
        """Build from a ``(w, x, y, z)`` quaternion (normalised here)."""
        try:
            rotation = quaternion_to_matrix(np.asarray(quaternion, dtype=np.float64))
        except ValueError as error:
            raise InvalidValueError(f"Gaussian quaternion: {error}") from error
        return cls(center=center, radii=radii, rotation=rotation)

    @classmethod
    def from_packed(cls, packed: Any) -> Gaussian:
        """Inverse of :meth:`pack`; ``packed`` is (15,)."""
        packed = frozen_array(packed, (15,), np.float64, "packed Gaussian")
        center, radii, rotation = unpack_gaussian_arrays(packed)
        return cls(center=center, radii=radii, rotation=rotation)

    def pack(self) -> np.ndarray:
        """(15,) float64 in the layout of :data:`splice_core.geometry.PACKED_LAYOUT`."""
        return pack_gaussian_arrays(self.center, self.radii, self.rotation)

    @property
    def quaternion(self) -> np.ndarray:
        """(4,) float64 ``(w, x, y, z)`` with ``w >= 0``."""
        return matrix_to_quaternion(self.rotation)

    @property
    def covariance(self) -> np.ndarray:
        """(3, 3) float64 ``R diag(radii²) Rᵀ``."""
        return self.rotation @ np.diag(self.radii**2) @ self.rotation.T

    def endpoints(self, radius: float = ENDPOINT_RADIUS) -> np.ndarray:
        """(6, 3) float64 principal-axis endpoints, ``+a0, -a0, +a1, -a1, +a2, -a2``."""
        return ellipsoid_endpoints(self.center, self.radii, self.rotation, radius)

    def translated(self, offset: Any) -> Gaussian:
        """A copy moved by ``offset`` (3,)."""
        return attrs.evolve(self, center=self.center + np.asarray(offset, dtype=np.float64))

    def rotated(self, rotation: np.ndarray, pivot: Any) -> Gaussian:
        """A copy rotated by ``rotation`` (3, 3) about ``pivot`` (3,)."""
        pivot = np.asarray(pivot, dtype=np.float64)
        return Gaussian(
            center=rotation @ (self.center - pivot) + pivot,
            radii=self.radii,
            # Re-orthonormalising would change bits on every edit; products of
            # rotations stay orthonormal to ~1e-15, far inside the tolerance.
            rotation=rotation @ self.rotation,
        )
