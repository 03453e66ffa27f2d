"""Headless pictures of face-coloured meshes: one view, a before/after pair, or a strip.

Pure NumPy rendering (see :mod:`.rasterize`) with flat Lambert shading, written to
PNG by Pillow (already required by scikit-image). Works with no display, no GPU and
no system GL libraries.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image, ImageDraw

from splice_core.atomic import write_atomic
from splice_core.errors import InvalidValueError
from splice_neural.meshing.palette import NEUTRAL_COLOR
from splice_neural.render.camera import Camera, three_quarter_camera
from splice_neural.render.rasterize import rasterize

#: Default picture background, RGB.
BACKGROUND = (255, 255, 255)
#: Lights in camera coordinates (right, up, back) with their strengths: a key light
#: from the viewer's upper left and a weaker fill from the right.
_LIGHTS = (
    (np.array([-0.45, 0.6, 1.0]) / np.linalg.norm([-0.45, 0.6, 1.0]), 0.55),
    (np.array([0.8, -0.1, 0.6]) / np.linalg.norm([0.8, -0.1, 0.6]), 0.25),
)
_AMBIENT = 0.35


def _face_rgb(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F, 3) float64 RGB in [0, 1] of each face (neutral grey if uncoloured)."""
    if mesh.visual.kind in ("face", "vertex"):
        return np.asarray(mesh.visual.face_colors, dtype=np.float64)[:, :3] / 255.0
    return np.tile(NEUTRAL_COLOR[:3] / 255.0, (len(mesh.faces), 1))


def _check_size(size: Sequence[int]) -> tuple[int, int]:
    width, height = (int(v) for v in size)
    if width < 1 or height < 1:
        raise InvalidValueError(f"image size must be positive, got {tuple(size)!r}")
    return width, height


def render_mesh(
    mesh: trimesh.Trimesh,
    *,
    size: Sequence[int] = (512, 512),
    camera: Camera | None = None,
    background: Sequence[int] = BACKGROUND,
    supersample: int = 2,
) -> np.ndarray:
    """Render a mesh with its face colours from the three-quarter view.

    Args:
        mesh: vertices (V, 3), faces (F, 3); face (or vertex) colours if any.
        size: (width, height) in pixels.
        camera: default :func:`~splice_neural.render.camera.three_quarter_camera`
            framing ``mesh.bounds``.
        background: RGB 0..255.
        supersample: render at this many times the size per axis and average
            (anti-aliasing); 1 turns it off.
    Returns:
        (height, width, 3) uint8 RGB image.
    """
    width, height = _check_size(size)
    ss = max(1, int(supersample))
    bg = np.asarray(background, dtype=np.float64)[:3] / 255.0
    image = np.empty((height * ss, width * ss, 3), dtype=np.float64)
    image[:] = bg
    if len(mesh.faces):
        cam = camera if camera is not None else three_quarter_camera(mesh.bounds)
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        xy, depth = cam.project(vertices, width * ss, height * ss)
        face_id = rasterize(xy, depth, faces, width * ss, height * ss)
        tri = vertices[faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)
        shade = np.full(len(faces), _AMBIENT)
        for direction, strength in _LIGHTS:  # two-sided Lambert, camera frame -> world
            shade += strength * np.abs(normal @ (direction @ cam.basis()))
        color = np.clip(_face_rgb(mesh) * shade[:, None], 0.0, 1.0)
        covered = face_id >= 0
        image[covered] = color[face_id[covered]]
    if ss > 1:
        image = image.reshape(height, ss, width, ss, 3).mean(axis=(1, 3))
    return np.round(image * 255.0).astype(np.uint8)


def render_strip(
    meshes: Sequence[trimesh.Trimesh],
    *,
    size: Sequence[int] = (512, 512),
    labels: Sequence[str] | None = None,
    gap: int = 8,
    background: Sequence[int] = BACKGROUND,
    supersample: int = 2,
) -> np.ndarray:
    """Render meshes side by side from one camera (same scale and framing), left to right.

    Args:
        meshes: N >= 1 meshes as for :func:`render_mesh`.
        size: (width, height) of each frame.
        labels: N captions drawn top-left of each frame, or None.
        gap: background pixels between frames.
        background: RGB 0..255.
        supersample: as for :func:`render_mesh`.
    Returns:
        (height, N * width + (N - 1) * gap, 3) uint8 RGB image.
    """
    width, height = _check_size(size)
    if not meshes:
        raise InvalidValueError("render_strip: no meshes given")
    if labels is not None and len(labels) != len(meshes):
        raise InvalidValueError(f"render_strip: {len(labels)} labels for {len(meshes)} meshes")
    boxes = [m.bounds for m in meshes if len(m.faces)]
    camera = None
    if boxes:
        stacked = np.concatenate(boxes, axis=0)
        camera = three_quarter_camera(np.stack([stacked.min(axis=0), stacked.max(axis=0)]))
    frames = [
        render_mesh(m, size=(width, height), camera=camera, background=background, supersample=supersample)
        for m in meshes
    ]
    spacer = np.empty((height, max(0, int(gap)), 3), dtype=np.uint8)
    spacer[:] = np.asarray(background, dtype=np.uint8)[:3]
    pieces = [frames[0]]
    for frame in frames[1:]:
        pieces += [spacer, frame]
    image = np.concatenate(pieces, axis=1)
    if labels is not None:
        canvas = Image.fromarray(image)
        draw = ImageDraw.Draw(canvas)
        for k, text in enumerate(labels):
            draw.text((k * (width + spacer.shape[1]) + 8, 6), text, fill=(60, 60, 60))
        image = np.asarray(canvas)
    return image


def render_pair(
    before: trimesh.Trimesh,
    after: trimesh.Trimesh,
    *,
    size: Sequence[int] = (512, 512),
    labels: tuple[str, str] | None = ("before", "after"),
    gap: int = 8,
    background: Sequence[int] = BACKGROUND,
    supersample: int = 2,
) -> np.ndarray:
    """Render two meshes side by side from the same camera (:func:`render_strip` of two).

    Args:
        before, after: meshes as for :func:`render_mesh`.
        size: (width, height) of each half.
        labels: captions drawn top-left of each half, or None.
        gap: background pixels between the halves.
        background: RGB 0..255.
        supersample: as for :func:`render_mesh`.
    Returns:
        (height, 2 * width + gap, 3) uint8 RGB image.
    """
    return render_strip(
        [before, after], size=size, labels=labels, gap=gap, background=background, supersample=supersample
    )


def save_png(image: np.ndarray, path: str | os.PathLike[str]) -> Path:
    """Write an (H, W, 3) or (H, W, 4) uint8 image to PNG atomically.

    Returns:
        The path written.
    """
    array = np.asarray(image)
    if array.dtype != np.uint8 or array.ndim != 3 or array.shape[2] not in (3, 4):
        raise InvalidValueError(f"image must be (H, W, 3|4) uint8, got {array.shape} {array.dtype}")
    buffer = io.BytesIO()
    Image.fromarray(array).save(buffer, format="PNG")
    data = buffer.getvalue()
    return write_atomic(path, lambda file: file.write(data))


def render_mesh_png(mesh: trimesh.Trimesh, path: str | os.PathLike[str], **options: object) -> Path:
    """:func:`render_mesh` then :func:`save_png`; ``options`` go to :func:`render_mesh`."""
    return save_png(render_mesh(mesh, **options), path)  # type: ignore[arg-type]


def render_pair_png(
    before: trimesh.Trimesh, after: trimesh.Trimesh, path: str | os.PathLike[str], **options: object
) -> Path:
    """:func:`render_pair` then :func:`save_png`; ``options`` go to :func:`render_pair`."""
    return save_png(render_pair(before, after, **options), path)  # type: ignore[arg-type]


def render_strip_png(meshes: Sequence[trimesh.Trimesh], path: str | os.PathLike[str], **options: object) -> Path:
    """:func:`render_strip` then :func:`save_png`; ``options`` go to :func:`render_strip`."""
    return save_png(render_strip(meshes, **options), path)  # type: ignore[arg-type]
