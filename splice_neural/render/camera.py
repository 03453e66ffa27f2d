"""A pinhole camera and the fixed three-quarter view pictures are taken from.

World convention: y is up (as in ShapeNet / PartNet), shapes face +z.
"""

from __future__ import annotations

import attrs
import numpy as np

from splice_core.errors import InvalidValueError


def _vec3(value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"expected a finite 3-vector, got {value!r}")
    return arr


@attrs.frozen(eq=False)
class Camera:
    """Perspective camera looking from ``eye`` at ``target``.

    Attributes:
        eye: (3,) float64 position.
        target: (3,) float64 point at the image centre.
        up: (3,) float64 approximate up direction (not parallel to the view).
        fov_y_deg: vertical field of view in degrees, in (0, 180).
    """

    eye: np.ndarray = attrs.field(converter=_vec3)
    target: np.ndarray = attrs.field(converter=_vec3)
    up: np.ndarray = attrs.field(converter=_vec3, default=(0.0, 1.0, 0.0))
    fov_y_deg: float = attrs.field(converter=float, default=30.0)

    def basis(self) -> np.ndarray:
        """(3, 3) float64 rows ``right, up, back`` (camera looks along ``-back``)."""
        back = self.eye - self.target
        back = back / np.linalg.norm(back)
        right = np.cross(self.up, back)
        norm = np.linalg.norm(right)
        if norm < 1e-9:
            raise InvalidValueError("camera up is parallel to the view direction")
        right = right / norm
        return np.stack([right, np.cross(back, right), back])

    def project(self, points: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Project world points to pixel coordinates.

        Args:
            points: (N, 3) world coordinates.
            width, height: image size in pixels.
        Returns:
            xy: (N, 2) float64 pixel coordinates (x right, y down; pixel ``(i, j)``
            covers ``[i, i+1) x [j, j+1)``); depth: (N,) float64 distance in front of
            the camera along the view axis (> 0 is visible).
        """
        view = (np.asarray(points, dtype=np.float64) - self.eye) @ self.basis().T
        depth = -view[:, 2]
        focal = 0.5 * height / np.tan(np.radians(self.fov_y_deg) / 2)
        safe = np.where(depth > 1e-9, depth, 1e-9)
        x = 0.5 * width + focal * view[:, 0] / safe
        y = 0.5 * height - focal * view[:, 1] / safe
        return np.stack([x, y], axis=1), depth


def three_quarter_camera(
    bounds: np.ndarray,
    *,
    azimuth_deg: float = 35.0,
    elevation_deg: float = 22.0,
    fov_y_deg: float = 30.0,
    margin: float = 1.08,
) -> Camera:
    """The fixed front-right-above view, framed so a box fits the picture.

    Args:
        bounds: (2, 3) float box to frame (e.g. ``mesh.bounds``).
        azimuth_deg: rotation from +z towards +x around the up (y) axis.
        elevation_deg: angle above the horizontal.
        fov_y_deg: vertical field of view.
        margin: > 1 leaves room around the box's bounding sphere.
    Returns:
        :class:`Camera` looking at the box centre.
    """
    box = np.asarray(bounds, dtype=np.float64).reshape(2, 3)
    center = box.mean(axis=0)
    radius = max(float(np.linalg.norm(box[1] - box[0])) / 2, 1e-6)
    distance = margin * radius / np.sin(np.radians(fov_y_deg) / 2)
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    direction = np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    return Camera(eye=center + distance * direction, target=center, fov_y_deg=fov_y_deg)
