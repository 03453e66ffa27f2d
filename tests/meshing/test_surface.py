"""Marching cubes over the box of inside samples gives the whole volume's surface."""

from __future__ import annotations

import numpy as np
import pytest
from skimage import measure

from splice_neural.meshing.corner_grid import GridLogits, GridSpec
from splice_neural.meshing.surface import _PAD_DEPTH, extract_surface, inside_box


def _grid(volume: np.ndarray) -> GridLogits:
    spec = GridSpec(bounds=np.array([[-0.5] * 3, [0.5] * 3]), resolution=volume.shape[0] - 1)
    return GridLogits(spec=spec, volume=volume, evaluated=np.ones(volume.shape, bool), queries=volume.size)


def _whole_volume_surface(grid: GridLogits) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes on the whole padded volume, as extract_surface did before cropping."""
    padded = np.pad(grid.volume, 1, mode="constant", constant_values=np.float32(-_PAD_DEPTH))
    spacing = grid.spec.spacing
    verts, faces, _, _ = measure.marching_cubes(
        padded, level=0.0, spacing=tuple(float(s) for s in spacing), gradient_direction="ascent", allow_degenerate=False
    )
    return verts.astype(np.float64) - spacing + grid.spec.bounds[0], faces


def _blobs(centres, radius: float, n: int = 41) -> np.ndarray:
    axis = np.linspace(-0.5, 0.5, n)
    points = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)
    distance = np.min([np.linalg.norm(points - np.asarray(c), axis=-1) for c in centres], axis=0)
    return ((radius - distance) * 40.0).astype(np.float32)


@pytest.mark.parametrize(
    "centres",
    [
        [(0.1, -0.2, 0.05)],  # well inside: the box crops on every side
        [(-0.45, 0.0, 0.0), (0.3, 0.3, -0.2)],  # one blob cut by the grid's face: capped there
        [(0.0, 0.0, 0.0)],
    ],
)
def test_the_cropped_surface_is_the_whole_volumes(centres) -> None:
    grid = _grid(_blobs(centres, radius=0.12))
    expected_vertices, expected_faces = _whole_volume_surface(grid)
    mesh = extract_surface(grid)
    np.testing.assert_array_equal(mesh.faces, expected_faces)
    np.testing.assert_allclose(mesh.vertices, expected_vertices, atol=1e-6)
    assert mesh.is_watertight


def test_the_inside_box_is_grown_by_one_sample_and_clipped() -> None:
    volume = np.full((10, 10, 10), -1.0, np.float32)
    volume[3:5, 0:2, 8:10] = 1.0
    start, stop = inside_box(volume, 0.0)
    np.testing.assert_array_equal(start, [2, 0, 7])
    np.testing.assert_array_equal(stop, [6, 3, 10])
