"""Tiny point-cloud renderer (Pillow only) for looking at shapes and parts.

Orthographic splats, painter's order, part colours shaded by |n . light|. Used for the
contact sheet of the real set and for checking orientations; not for anything that
needs to be pretty.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splice_core.errors import InvalidValueError

#: 12 well-separated RGB colours; parts cycle through them.
PALETTE = np.array(
    [
        [230, 25, 75],
        [60, 180, 75],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 200, 200],
        [240, 50, 230],
        [170, 110, 40],
        [128, 128, 0],
        [0, 0, 128],
        [250, 190, 190],
        [128, 128, 128],
    ],
    dtype=np.float64,
)


def view_matrix(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """(3, 3) rows = screen right, screen up, towards-camera, for a camera on the unit
    sphere at (azimuth about +y measured from +z towards +x, elevation above the xz-plane)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    forward = np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    up = np.array([0.0, 1.0, 0.0]) if abs(np.sin(el)) < 0.999 else np.array([0.0, 0.0, -1.0])
    right = np.cross(up, forward)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(forward, right), forward])


#: Named views: front looks at the +z face, side at the +x face, top down from +y.
VIEWS = {
    "front": view_matrix(0, 0),
    "side": view_matrix(90, 0),
    "top": view_matrix(0, 90),
    "three_quarter": view_matrix(35, 25),
}


def render_points(
    points: np.ndarray,
    part: np.ndarray,
    normals: np.ndarray | None = None,
    view: np.ndarray | str = "three_quarter",
    size: int = 160,
    extent: float = 0.55,
    title: str = "",
):
    """Render labelled points to a ``PIL.Image`` (RGB, ``size`` x ``size``).

    Args:
        points: (N, 3) float in the frame to show; (0,0,0) maps to the image centre and
            ``extent`` to the border.
        part: (N,) int part id (colour index).
        normals: optional (N, 3) for shading.
        view: a (3, 3) view matrix or a key of :data:`VIEWS`.
    """
    from PIL import Image, ImageDraw

    matrix = VIEWS[view] if isinstance(view, str) else np.asarray(view)
    cam = np.asarray(points, np.float64) @ matrix.T
    colour = PALETTE[np.asarray(part) % len(PALETTE)]
    if normals is not None:
        n = np.asarray(normals, np.float64)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        light = matrix.T @ np.array([0.3, 0.5, 0.81])
        colour = colour * (0.45 + 0.55 * np.abs(n @ light))[:, None]
    order = np.argsort(cam[:, 2])  # far first
    scale = (size / 2 - 2) / extent
    px = size / 2 + cam[order, 0] * scale
    py = size / 2 - cam[order, 1] * scale
    image = Image.new("RGB", (size, size), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    r = max(size / 160, 1.0)
    for x, y, c in zip(px, py, colour[order].astype(int), strict=True):
        draw.rectangle([x - r, y - r, x + r, y + r], fill=tuple(int(v) for v in c))
    if title:
        draw.text((3, 2), title, fill=(0, 0, 0))
    return image


def contact_sheet(images: Sequence, columns: int, background: int = 255):
    """Tile equally sized PIL images row-major into one image."""
    from PIL import Image

    if not images:
        raise InvalidValueError("no images to tile")
    w, h = images[0].size
    rows = (len(images) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * w, rows * h), (background,) * 3)
    for k, image in enumerate(images):
        sheet.paste(image, ((k % columns) * w, (k // columns) * h))
    return sheet
