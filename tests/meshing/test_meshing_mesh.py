"""mesh_field: watertight surfaces in world units, faces coloured by part."""

from __future__ import annotations

import numpy as np
import pytest

from splice_neural.meshing.analytic import Box, Sphere, union_of
from splice_neural.meshing.mesh import mesh_field
from splice_neural.meshing.palette import NEUTRAL_COLOR, PART_PALETTE, part_colors

H64 = 1.1 / 64


def two_spheres():
    return union_of(
        [
            Sphere(center=(-0.22, 0.0, 0.0), radius=0.18),
            Sphere(center=(0.22, 0.05, 0.0), radius=0.2),
        ],
        width=H64,
    )


@pytest.mark.parametrize("method", ["coarse_to_fine", "dense"])
def test_sphere_is_watertight_in_world_units(method: str) -> None:
    field = union_of([Sphere(center=(0.1, 0.0, -0.05), radius=0.3)], width=H64)
    result = mesh_field(field, 64, method=method)
    mesh = result.mesh
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(4 / 3 * np.pi * 0.3**3, rel=0.02)  # outward normals
    np.testing.assert_allclose(mesh.bounds.mean(axis=0), [0.1, 0.0, -0.05], atol=H64 / 2)
    assert result.grid_queries > 0 and result.color_queries == len(mesh.faces)
    assert set(result.timings) == {"grid", "surface", "color", "split", "total"}


def test_coarse_to_fine_spends_fewer_queries() -> None:
    field = union_of([Sphere(center=(0, 0, 0), radius=0.35)], width=H64)
    fine = mesh_field(field, 64, color_by_part=False)
    dense = mesh_field(field, 64, method="dense", color_by_part=False)
    assert fine.grid_queries < dense.grid_queries == 65**3
    assert len(fine.mesh.faces) == len(dense.mesh.faces)


@pytest.mark.parametrize("color_at", ["faces", "vertices"])
def test_face_colours_follow_part_weights(color_at: str) -> None:
    result = mesh_field(two_spheres(), 64, color_at=color_at, split_parts=True)
    centroids = result.mesh.triangles_center
    expected = (centroids[:, 0] > 0).astype(np.int64)  # right sphere is part 1
    assert result.face_part is not None
    assert np.mean(result.face_part == expected) > 0.999
    colors = np.asarray(result.mesh.visual.face_colors)
    np.testing.assert_array_equal(colors, part_colors(result.face_part))
    assert {tuple(c) for c in colors} == {tuple(PART_PALETTE[0]), tuple(PART_PALETTE[1])}
    assert result.parts is not None and sorted(result.parts) == [0, 1]
    assert sum(len(m.faces) for m in result.parts.values()) == len(result.mesh.faces)
    assert all(m.is_watertight for m in result.parts.values())


def test_field_without_part_weights_is_neutral() -> None:
    inner = union_of([Box(center=(0, 0, 0), half_extents=(0.2, 0.1, 0.3))], width=H64)
    result = mesh_field(lambda p: (inner(p)[0], None), 32)
    assert result.face_part is None
    assert (np.asarray(result.mesh.visual.face_colors) == NEUTRAL_COLOR).all()


def test_empty_field_gives_empty_mesh() -> None:
    result = mesh_field(lambda p: (np.full(len(p), -5.0, dtype=np.float32), None), 64)
    assert len(result.mesh.faces) == 0 and result.face_part is None


def test_palette_is_fixed() -> None:
    np.testing.assert_array_equal(part_colors(np.array([0, 12, -1])), [PART_PALETTE[0], PART_PALETTE[0], NEUTRAL_COLOR])
    with pytest.raises(ValueError):
        PART_PALETTE[0, 0] = 1


def test_unknown_method_raises() -> None:
    with pytest.raises(ValueError, match="method"):
        mesh_field(two_spheres(), 64, method="octree")  # type: ignore[arg-type]
