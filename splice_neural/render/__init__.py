"""Headless pictures of part-coloured meshes (pure NumPy z-buffer, PNG via Pillow)."""

from splice_neural.render.camera import Camera, three_quarter_camera
from splice_neural.render.picture import (
    render_mesh,
    render_mesh_png,
    render_pair,
    render_pair_png,
    render_strip,
    render_strip_png,
    save_png,
)
from splice_neural.render.rasterize import rasterize

__all__ = [
    "Camera",
    "rasterize",
    "render_mesh",
    "render_mesh_png",
    "render_pair",
    "render_pair_png",
    "render_strip",
    "render_strip_png",
    "save_png",
    "three_quarter_camera",
]
