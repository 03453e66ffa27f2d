"""Iso-surface extraction from a sampled logit volume (marching cubes)."""

from __future__ import annotations

import numpy as np
import trimesh
from skimage import measure

from splice_neural.meshing.corner_grid import GridLogits, grown_box

#: How far below the level the padding shell lies: surfaces that reach the grid's
#: boundary are closed within ~1/1000 of a cell of it.
_PAD_DEPTH = 1000.0


def extract_surface(grid: GridLogits, level: float = 0.0) -> trimesh.Trimesh:
    """Triangle mesh of ``{x : logit(x) = level}``, inside = logits above ``level``.

    The volume is padded by one sample of "far outside", so a shape touching the
    bounds still yields a closed (watertight) surface, capped on the boundary.
    Uses scikit-image's Lewiner marching cubes without degenerate triangles.

    Args:
        grid: sampled logits.
        level: iso-level in logits.
    Returns:
        trimesh.Trimesh with vertices (V, 3) float64 in world units and faces (F, 3)
        int64 wound so normals point out of the inside region; empty when the volume
        never reaches ``level``.
    """
    volume = grid.volume
    if volume.size == 0 or float(volume.max()) < level:
        return trimesh.Trimesh(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), dtype=np.int64), process=False)
    start, stop = inside_box(volume, level)
    cropped = volume[tuple(slice(a, b) for a, b in zip(start, stop, strict=True))]
    padded = np.pad(cropped, 1, mode="constant", constant_values=np.float32(level - _PAD_DEPTH))
    spacing = grid.spec.spacing
    verts, faces, _normals, _values = measure.marching_cubes(
        padded,
        level=level,
        spacing=tuple(float(s) for s in spacing),
        gradient_direction="ascent",
        allow_degenerate=False,
    )
    vertices = verts.astype(np.float64) + (start - 1) * spacing + grid.spec.bounds[0]
    return trimesh.Trimesh(vertices=vertices, faces=faces.astype(np.int64), process=False)


def inside_box(volume: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Index box ``[start, stop)`` per axis, (3,) int64 each, of the samples at or above
    ``level``, grown by one sample (clipped to the volume; :func:`grown_box`).

    Marching cubes finds no triangle in a cell whose corners are all below the level, so
    the surface of the box equals the whole volume's: every edge it crosses has an
    inside end, and the grown box keeps that edge's other end. Meshing only the box
    saves the scan of the empty space around a shape (at 64³ about half the grid).
    """
    return grown_box(volume >= level)
