"""Segment a plain mesh with one axis-aligned bounding box per part.

Each face goes to the box containing its centroid (the smallest such box when several
contain it), else to the nearest box (Euclidean distance from the centroid to the box).

JSON form (``*.boxes.json``; the mesh path is relative to the JSON file)::

    {"mesh": "chair.obj", "category": "chair",
     "parts": [{"min": [x, y, z], "max": [x, y, z], "label": "seat"}, ...]}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.json_file import read_json
from splice_neural.data.load_trimesh import read_mesh
from splice_neural.data.segmented_mesh import SegmentedMesh

BOXES_SUFFIX = ".boxes.json"
_CHUNK = 65536


def assign_faces_to_boxes(
    vertices: np.ndarray, faces: np.ndarray, box_min: np.ndarray, box_max: np.ndarray
) -> np.ndarray:
    """Part id per face.

    Args:
        vertices: (V, 3) float; faces: (F, 3) int.
        box_min, box_max: (P, 3) float box corners.
    Returns:
        (F,) int64 index of the box that contains the face centroid (smallest volume
        wins), else of the nearest box.
    """
    centroids = np.asarray(vertices, dtype=np.float64)[faces].mean(axis=1)  # (F, 3)
    lo, hi = np.asarray(box_min, np.float64), np.asarray(box_max, np.float64)
    volume = np.prod(hi - lo, axis=1)  # (P,)
    # inside boxes tie at distance 0; break ties by volume (smaller box = more specific)
    inside_key = volume - volume.max() - 1.0  # negative, so it beats any distance
    out = np.empty(len(centroids), dtype=np.int64)
    for start in range(0, len(centroids), _CHUNK):
        c = centroids[start : start + _CHUNK, None]  # (n, 1, 3)
        excess = np.maximum(lo[None] - c, 0) + np.maximum(c - hi[None], 0)  # (n, P, 3)
        dist = np.linalg.norm(excess, axis=2)
        key = np.where(dist == 0, inside_key[None], dist)
        out[start : start + _CHUNK] = np.argmin(key, axis=1)
    return out


def segment_by_boxes(
    vertices: np.ndarray,
    faces: np.ndarray,
    boxes: Sequence[Mapping[str, Any]] | Sequence[Sequence[Sequence[float]]],
    category: str = "unknown",
    source: str = "",
) -> SegmentedMesh:
    """Build a :class:`SegmentedMesh` from a mesh and per-part boxes.

    Args:
        vertices: (V, 3) float; faces: (F, 3) int.
        boxes: per part either ``{"min": (3,), "max": (3,), "label": str (optional)}``
            or a ``(min, max)`` pair.
    Raises:
        ShapeDataError: no boxes, malformed/non-finite box, min > max, or a box that
            receives no faces (empty part).
    """
    at = f"{source}: " if source else ""
    if len(boxes) == 0:
        raise ShapeDataError(f"{at}no parts (empty box list)")
    lo, hi, labels = [], [], []
    for k, box in enumerate(boxes):
        try:
            if isinstance(box, Mapping):
                b_min, b_max = box["min"], box["max"]
                label = str(box.get("label") or f"part_{k}")
            else:
                (b_min, b_max), label = box, f"part_{k}"
            b_min = np.asarray(b_min, dtype=np.float64).reshape(3)
            b_max = np.asarray(b_max, dtype=np.float64).reshape(3)
        except (KeyError, TypeError, ValueError) as exc:
            raise ShapeDataError(f"{at}box {k} is malformed ({exc!r})") from exc
        if not (np.all(np.isfinite(b_min)) and np.all(np.isfinite(b_max))):
            raise ShapeDataError(f"{at}box {k} has non-finite corners")
        if np.any(b_min > b_max):
            raise ShapeDataError(f"{at}box {k} has min > max ({b_min} vs {b_max})")
        lo.append(b_min)
        hi.append(b_max)
        labels.append(label)
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    # let SegmentedMesh report bad vertices / indices before we index with them
    probe = SegmentedMesh(vertices, faces, np.zeros(len(faces)), ["all"], category, source)
    face_part = assign_faces_to_boxes(probe.vertices, probe.faces, np.stack(lo), np.stack(hi))
    return SegmentedMesh(vertices, faces, face_part, labels, category, source)


def load_mesh_with_boxes(
    mesh_path: str | Path,
    boxes: Sequence[Mapping[str, Any]] | Sequence[Sequence[Sequence[float]]],
    category: str = "unknown",
) -> SegmentedMesh:
    """Read a mesh file (any trimesh format) and segment it with ``boxes``."""
    vertices, faces = read_mesh(mesh_path)
    return segment_by_boxes(vertices, faces, boxes, category=category, source=str(mesh_path))


def load_boxes_json(path: str | Path) -> SegmentedMesh:
    """Load a ``*.boxes.json`` description (see module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise ShapeDataError(f"{path}: file not found")
    spec = read_json(path)
    if not isinstance(spec, dict) or "mesh" not in spec or "parts" not in spec:
        raise ShapeDataError(f'{path}: expected an object with "mesh" and "parts" keys')
    if not isinstance(spec["parts"], list):
        raise ShapeDataError(f'{path}: "parts" must be a list')
    mesh_path = path.parent / str(spec["mesh"])
    vertices, faces = read_mesh(mesh_path)
    return segment_by_boxes(
        vertices,
        faces,
        spec["parts"],
        category=str(spec.get("category", "unknown")),
        source=str(path),
    )
