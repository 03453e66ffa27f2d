"""Export round trips through trimesh; unknown suffixes fail before writing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from splice_neural.meshing.analytic import Sphere, union_of
from splice_neural.meshing.export import export_mesh
from splice_neural.meshing.mesh import mesh_field


@pytest.fixture(scope="module")
def coloured_mesh() -> trimesh.Trimesh:
    field = union_of(
        [Sphere(center=(-0.2, 0, 0), radius=0.2), Sphere(center=(0.2, 0, 0), radius=0.2)],
        width=1.1 / 32,
    )
    return mesh_field(field, 32).mesh


@pytest.mark.parametrize("suffix", [".glb", ".obj", ".ply", ".PLY"])
def test_round_trip(tmp_path: Path, coloured_mesh: trimesh.Trimesh, suffix: str) -> None:
    path = export_mesh(coloured_mesh, tmp_path / "sub" / f"shape{suffix}")
    assert path.exists() and [p.name for p in path.parent.iterdir()] == [path.name]  # no temp left
    loaded = trimesh.load(path, force="mesh")
    assert len(loaded.faces) == len(coloured_mesh.faces)
    np.testing.assert_allclose(loaded.area, coloured_mesh.area, rtol=1e-4)
    if suffix.lower() in (".glb", ".ply"):
        np.testing.assert_array_equal(loaded.visual.face_colors, coloured_mesh.visual.face_colors)


def test_overwrites_existing_file(tmp_path: Path, coloured_mesh: trimesh.Trimesh) -> None:
    path = tmp_path / "shape.ply"
    path.write_bytes(b"old")
    export_mesh(coloured_mesh, path)
    assert len(trimesh.load(path, force="mesh").faces) == len(coloured_mesh.faces)


@pytest.mark.parametrize("name", ["shape.stl", "shape", "shape.glb.tmp"])
def test_unknown_suffix_raises(tmp_path: Path, coloured_mesh: trimesh.Trimesh, name: str) -> None:
    with pytest.raises(ValueError, match="unknown suffix"):
        export_mesh(coloured_mesh, tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_empty_mesh_raises(tmp_path: Path) -> None:
    empty = trimesh.Trimesh(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), dtype=np.int64))
    with pytest.raises(ValueError, match="no faces"):
        export_mesh(empty, tmp_path / "empty.ply")
    assert list(tmp_path.iterdir()) == []
