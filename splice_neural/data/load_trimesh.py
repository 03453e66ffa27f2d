"""Generic segmented meshes read through trimesh.

* GLB / GLTF: every scene node that instances a triangle mesh is one part (the node's
  world transform is applied); the label is the node name.
* OBJ: every ``o`` object / ``g`` group is one part; the label is its name.

Also :func:`read_mesh`, the plain "one triangle mesh from any format" reader used by the
box-segmentation loader.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.segmented_mesh import SegmentedMesh

SCENE_SUFFIXES = (".glb", ".gltf", ".obj")


def load_trimesh_parts(path: str | Path, category: str = "unknown") -> SegmentedMesh:
    """Load a GLB/GLTF scene or an OBJ with groups/objects; one part per node/group.

    Raises:
        ShapeDataError: missing or unreadable file, no mesh parts, a part without faces,
            non-finite vertices or face index out of range.
    """
    import trimesh

    path = Path(path)
    _check_file(path)
    kwargs: dict[str, object] = {"process": False}
    if path.suffix.lower() == ".obj":
        kwargs.update(
            split_objects=True, split_groups=True, group_material=False, skip_materials=True
        )
    try:
        scene = trimesh.load_scene(str(path), **kwargs)
    except Exception as exc:  # trimesh raises many types for bad files
        raise _unreadable(path, exc) from exc

    vertices: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    face_part: list[np.ndarray] = []
    labels: list[str] = []
    offset = 0
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh):
            continue  # points / paths are not parts
        v = np.asarray(geom.vertices, dtype=np.float64)
        f = np.asarray(geom.faces, dtype=np.int64).reshape(-1, 3)
        label = str(node)
        _check_arrays(path, label, v, f)
        v = v @ np.asarray(transform)[:3, :3].T + np.asarray(transform)[:3, 3]
        vertices.append(v)
        faces.append(f + offset)
        face_part.append(np.full(len(f), len(labels), dtype=np.int64))
        labels.append(label)
        offset += len(v)
    if not labels:
        raise ShapeDataError(f"{path}: no parts (no triangle-mesh nodes or groups)")
    return SegmentedMesh(
        vertices=np.concatenate(vertices),
        faces=np.concatenate(faces),
        face_part=np.concatenate(face_part),
        part_labels=labels,
        category=category,
        source=str(path),
    )


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read any trimesh-supported file as one triangle mesh (scenes are concatenated).

    Returns:
        vertices (V, 3) float64 and faces (F, 3) int64.
    """
    import trimesh

    path = Path(path)
    _check_file(path)
    try:
        mesh = trimesh.load_mesh(str(path), process=False)
    except Exception as exc:
        raise _unreadable(path, exc) from exc
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    _check_arrays(path, "mesh", v, f)
    return v, f


def _unreadable(path: Path, exc: Exception) -> ShapeDataError:
    what = "face index out of range" if isinstance(exc, IndexError) else "unreadable mesh file"
    return ShapeDataError(f"{path}: {what} ({type(exc).__name__}: {exc})")


def _check_file(path: Path) -> None:
    if not path.is_file():
        raise ShapeDataError(f"{path}: file not found")


def _check_arrays(path: Path, label: str, v: np.ndarray, f: np.ndarray) -> None:
    if len(f) == 0:
        raise ShapeDataError(f"{path}: part {label!r} has no faces (empty part)")
    if not np.all(np.isfinite(v)):
        raise ShapeDataError(f"{path}: part {label!r} has non-finite vertices (nan/inf)")
    if f.min() < 0 or f.max() >= len(v):
        raise ShapeDataError(
            f"{path}: part {label!r} face index {int(f.max())} out of range ({len(v)} vertices)"
        )
