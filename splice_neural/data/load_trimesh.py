"""Generic segmented meshes: GLB/GLTF scenes (read through trimesh) and OBJ groups.

* GLB / GLTF: every scene node that instances a triangle mesh is one part, with the
  node's world transform applied; a mesh of several primitives (which trimesh loads as
  one child node per primitive) is still one part, its node's.
* OBJ: every ``o`` object / ``g`` group statement is one part, even when names repeat
  (:func:`~.obj_io.read_obj_groups`); faces before the first statement are a part
  named after the file.
* PLY: one mesh, so one part named after the file (``--segment components`` finds
  parts in it); PLY has no standard way to name parts.

Labels are normalised from the names (``Leg.001`` -> ``leg``,
:func:`~.part_names.normalize_label`); the raw names are kept in ``part_names``.
trimesh makes node names unique by appending ``_1``, ``_2``, ..., which the
normalisation removes again.

Also :func:`read_mesh`, the plain "one triangle mesh from any format" reader used by the
box-segmentation loader.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.obj_io import read_obj_groups
from splice_neural.data.part_names import normalize_label
from splice_neural.data.segmented_mesh import SegmentedMesh

SCENE_SUFFIXES = (".glb", ".gltf", ".obj", ".ply")


def load_trimesh_parts(path: str | Path, category: str = "unknown") -> SegmentedMesh:
    """Load a GLB/GLTF scene or an OBJ with groups/objects, one part per node/group; or a
    PLY mesh as one part.

    Raises:
        ShapeDataError: missing or unreadable file, no mesh parts, a part without faces,
            non-finite vertices or face index out of range.
    """
    path = Path(path)
    _check_file(path)
    suffix = path.suffix.lower()
    if suffix == ".obj":
        return _load_obj_parts(path, category)
    if suffix == ".ply":
        return _load_single_part(path, category)
    return _load_scene_parts(path, category)


def _load_single_part(path: Path, category: str) -> SegmentedMesh:
    vertices, faces = read_mesh(path)
    return SegmentedMesh(
        vertices=vertices,
        faces=faces,
        face_part=np.zeros(len(faces), dtype=np.int64),
        part_labels=[normalize_label(path.stem)],
        category=category,
        source=str(path),
        part_names=[path.stem],
    )


def _load_obj_parts(path: Path, category: str) -> SegmentedMesh:
    groups = read_obj_groups(path)
    if len(groups.faces) == 0:
        raise ShapeDataError(f"{path}: no parts (no faces in any object or group)")
    names = [path.stem if name is None else name for name in groups.names]
    return SegmentedMesh(
        vertices=groups.vertices,
        faces=groups.faces,
        face_part=groups.face_group,
        part_labels=[normalize_label(name) for name in names],
        category=category,
        source=str(path),
        part_names=names,
    )


def _load_scene_parts(path: Path, category: str) -> SegmentedMesh:
    import trimesh

    try:
        scene = trimesh.load_scene(str(path), process=False)
    except Exception as exc:  # trimesh raises many types for bad files
        raise _unreadable(path, exc) from exc

    # owner node -> [(vertices in world coordinates, faces)], in scene-graph order
    pieces: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh):
            continue  # points / paths are not parts
        v = np.asarray(geom.vertices, dtype=np.float64)
        f = np.asarray(geom.faces, dtype=np.int64).reshape(-1, 3)
        _check_arrays(path, str(node), v, f)
        matrix = np.asarray(transform, dtype=np.float64)
        pieces.setdefault(_owner_node(scene, node, geom), []).append((v @ matrix[:3, :3].T + matrix[:3, 3], f))
    if not pieces:
        raise ShapeDataError(f"{path}: no parts (no triangle-mesh nodes or groups)")

    vertices: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    face_part: list[np.ndarray] = []
    offset = 0
    for part, owned in enumerate(pieces.values()):
        for v, f in owned:
            vertices.append(v)
            faces.append(f + offset)
            face_part.append(np.full(len(f), part, dtype=np.int64))
            offset += len(v)
    names = list(pieces)
    return SegmentedMesh(
        vertices=np.concatenate(vertices),
        faces=np.concatenate(faces),
        face_part=np.concatenate(face_part),
        part_labels=[normalize_label(name) for name in names],
        category=category,
        source=str(path),
        part_names=names,
    )


def _owner_node(scene: Any, node: str, geom: Any) -> str:
    """The node a geometry's part belongs to: its own, or for one primitive of a
    multi-primitive glTF mesh (trimesh gives each its own child node) the mesh's node."""
    if geom.metadata.get("from_gltf_primitive"):
        parent = scene.graph.transforms.parents.get(node)
        if parent is not None and parent != scene.graph.base_frame:
            return str(parent)
    return str(node)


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
        raise ShapeDataError(f"{path}: part {label!r} face index {int(f.max())} out of range ({len(v)} vertices)")
