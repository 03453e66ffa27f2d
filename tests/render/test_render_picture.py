"""Headless pictures: size, a visible object in the middle, its colour, PNG on disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from splice_neural.render.picture import render_mesh, render_mesh_png, render_pair, render_pair_png

ORANGE = np.array([242, 142, 43])
BLUE = np.array([78, 121, 167])


def box(color: np.ndarray, offset: tuple[float, float, float] = (0, 0, 0)) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=(0.6, 0.3, 0.4))
    mesh.apply_translation(offset)
    mesh.visual.face_colors = np.append(color, 255)
    return mesh


def has_shade_of(image: np.ndarray, color: np.ndarray, min_pixels: int = 50) -> bool:
    """Pixels whose RGB is a scaled copy of ``color`` (Lambert shading keeps the hue)."""
    rgb = image.reshape(-1, 3).astype(np.float64)
    scale = (rgb @ color) / (color @ color)
    close = np.linalg.norm(rgb - scale[:, None] * color, axis=1) < 6
    return int(np.count_nonzero(close & (scale > 0.2) & (scale < 1.2))) >= min_pixels


def test_box_png(tmp_path: Path) -> None:
    path = render_mesh_png(box(ORANGE), tmp_path / "box.png", size=(160, 120))
    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.shape == (120, 160, 3)
    middle = image[45:75, 60:100].reshape(-1, 3)
    assert np.all(np.any(middle != 255, axis=1))  # the box fills the middle
    assert (image[0, 0] == 255).all()  # corners are background
    assert has_shade_of(image, ORANGE, min_pixels=2000)
    assert not has_shade_of(image, BLUE)


def test_pair_uses_one_camera(tmp_path: Path) -> None:
    before, after = box(ORANGE), box(BLUE, offset=(0.0, 0.3, 0.0))
    image = render_pair(before, after, size=(96, 80), gap=4)
    assert image.shape == (80, 2 * 96 + 4, 3)
    left, right = image[:, :96], image[:, 100:]
    assert has_shade_of(left, ORANGE) and not has_shade_of(left, BLUE)
    assert has_shade_of(right, BLUE) and not has_shade_of(right, ORANGE)
    # Same camera: the moved-up box is drawn higher than the original.
    rows = [np.nonzero(np.any(half < 200, axis=(1, 2)))[0] for half in (left, right)]
    assert rows[1].mean() < rows[0].mean()
    path = render_pair_png(before, after, tmp_path / "pair.png", size=(96, 80), labels=None)
    assert Image.open(path).size == (2 * 96 + 8, 80)  # default gap


def test_empty_mesh_is_background() -> None:
    empty = trimesh.Trimesh(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), dtype=np.int64))
    assert (render_mesh(empty, size=(8, 6)) == 255).all()


def test_bad_size_raises() -> None:
    with pytest.raises(ValueError, match="size"):
        render_mesh(box(ORANGE), size=(0, 10))


def test_strip_frames_share_one_camera_and_take_captions() -> None:
    from splice_core.errors import InvalidValueError
    from splice_neural.render.picture import render_strip

    meshes = [box(ORANGE), box(BLUE, offset=(0.0, 0.15, 0.0)), box(ORANGE, offset=(0.0, 0.3, 0.0))]
    image = render_strip(meshes, size=(64, 56), gap=2, labels=None)
    assert image.shape == (56, 3 * 64 + 2 * 2, 3)
    frames = [image[:, k * 66 : k * 66 + 64] for k in range(3)]
    assert has_shade_of(frames[1], BLUE) and not has_shade_of(frames[0], BLUE)
    tops = [np.nonzero(np.any(frame < 200, axis=(1, 2)))[0].min() for frame in frames]
    assert tops[0] > tops[1] > tops[2]  # rising boxes, drawn rising: one camera
    captioned = render_strip(meshes, size=(64, 56), gap=2, labels=["a", "b", "c"])
    assert not np.array_equal(captioned, image)
    with pytest.raises(InvalidValueError, match="2 labels for 3 meshes"):
        render_strip(meshes, labels=["a", "b"])
    with pytest.raises(InvalidValueError, match="no meshes"):
        render_strip([])
