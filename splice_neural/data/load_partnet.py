"""Loader for PartNet's own directory layout.

A PartNet shape folder holds::

    <anno_id>/result_after_merging.json   the part hierarchy (a list with one root node)
    <anno_id>/objs/<name>.obj             geometry pieces named by the nodes' "objs" lists
    <anno_id>/meta.json                   optional; "model_cat" gives the category

Each *leaf* node (no ``children``) is one part; its mesh is the union of the OBJ files in
its ``objs`` list, and its label is the node's ``name`` (e.g. ``"leg"``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.json_file import read_json
from splice_neural.data.obj_io import read_obj
from splice_neural.data.segmented_mesh import SegmentedMesh

HIERARCHY_FILE = "result_after_merging.json"


def is_partnet_dir(path: str | Path) -> bool:
    """True when ``path`` is a folder holding ``result_after_merging.json``."""
    return (Path(path) / HIERARCHY_FILE).is_file()


def load_partnet_dir(path: str | Path) -> SegmentedMesh:
    """Load a PartNet shape folder (or its ``result_after_merging.json``).

    Raises:
        ShapeDataError: missing folder/JSON/OBJ, unreadable JSON, no leaf parts, a leaf
            without OBJ files or faces (empty part), bad OBJ contents.
    """
    path = Path(path)
    root = path.parent if path.name == HIERARCHY_FILE else path
    hierarchy_path = root / HIERARCHY_FILE
    if not root.is_dir():
        raise ShapeDataError(f"{root}: PartNet folder not found")
    if not hierarchy_path.is_file():
        raise ShapeDataError(f"{hierarchy_path}: file not found (not a PartNet folder?)")
    nodes = read_json(hierarchy_path)
    if isinstance(nodes, dict):
        nodes = [nodes]
    if not isinstance(nodes, list) or not all(isinstance(n, dict) for n in nodes):
        raise ShapeDataError(f"{hierarchy_path}: expected a list of node objects")
    leaves = [leaf for node in nodes for leaf in _leaves(node, hierarchy_path)]
    if not leaves:
        raise ShapeDataError(f"{hierarchy_path}: no parts (no leaf nodes)")

    vertices: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    face_part: list[np.ndarray] = []
    labels: list[str] = []
    offset = 0
    for part, leaf in enumerate(leaves):
        names = leaf.get("objs") or []
        label = str(leaf.get("name", f"part_{part}"))
        if not names:
            raise ShapeDataError(
                f"{hierarchy_path}: leaf node id={leaf.get('id')} ({label}) lists no objs (empty part)"
            )
        n_part_faces = 0
        for name in names:
            v, f = read_obj(root / "objs" / f"{name}.obj")
            f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
            vertices.append(v)
            faces.append(f + offset)
            face_part.append(np.full(len(f), part, dtype=np.int64))
            offset += len(v)
            n_part_faces += len(f)
        if n_part_faces == 0:
            raise ShapeDataError(
                f"{hierarchy_path}: leaf node id={leaf.get('id')} ({label}) has no faces in {names} (empty part)"
            )
        labels.append(label)

    return SegmentedMesh(
        vertices=np.concatenate(vertices),
        faces=np.concatenate(faces),
        face_part=np.concatenate(face_part),
        part_labels=labels,
        category=_category(root, nodes),
        source=str(root),
    )


def _leaves(node: dict[str, Any], where: Path) -> list[dict[str, Any]]:
    """Leaf nodes below ``node`` in depth-first order (PartNet's own order)."""
    children = node.get("children") or []
    if not isinstance(children, list):
        raise ShapeDataError(f"{where}: node id={node.get('id')} has non-list children")
    if not children:
        return [node]
    return [leaf for child in children for leaf in _leaves(child, where)]


def _category(root: Path, nodes: list[dict[str, Any]]) -> str:
    meta_path = root / "meta.json"
    if meta_path.is_file():
        meta = read_json(meta_path)
        if isinstance(meta, dict) and meta.get("model_cat"):
            return str(meta["model_cat"]).lower()
    return str(nodes[0].get("name", "unknown")).lower()
