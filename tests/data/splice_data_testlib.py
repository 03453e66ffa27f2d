"""Helpers for the data-layer tests: tiny synthetic meshes and real-set-style files.

(A uniquely named module rather than ``conftest`` so ``from ... import`` cannot pick up
another folder's conftest.)"""

from __future__ import annotations

import numpy as np

from splice_neural.data.segmented_mesh import SegmentedMesh

REAL_DATA = "/work/shared/data"

# 12 outward-facing triangles of the unit cube [0, 1]^3 (vertex k has bits x=k&1, y=k&2, z=k&4)
_CUBE_FACES = np.array(
    [
        [0, 2, 1],
        [1, 2, 3],  # z = 0 (normal -z)
        [4, 5, 6],
        [5, 7, 6],  # z = 1
        [0, 1, 4],
        [1, 5, 4],  # y = 0
        [2, 6, 3],
        [3, 6, 7],  # y = 1
        [0, 4, 2],
        [2, 4, 6],  # x = 0
        [1, 3, 5],
        [3, 7, 5],  # x = 1
    ]
)
_CUBE_VERTS = np.array([[k & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=float)


def box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(8, 3) vertices and (12, 3) outward-oriented faces of the box [lo, hi]."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return lo + _CUBE_VERTS * (hi - lo), _CUBE_FACES.copy()


def boxes_mesh(boxes, labels=None, category="chair", source="test:boxes") -> SegmentedMesh:
    """One closed box per part."""
    verts, faces, part = [], [], []
    for k, (lo, hi) in enumerate(boxes):
        v, f = box(lo, hi)
        faces.append(f + 8 * k)
        verts.append(v)
        part.append(np.full(12, k))
    labels = labels or [f"part_{k}" for k in range(len(boxes))]
    return SegmentedMesh(np.concatenate(verts), np.concatenate(faces), np.concatenate(part), labels, category, source)


def write_npz(path, mesh: SegmentedMesh, meta_dict: dict | None = None, **overrides) -> None:
    """Write a file in the real set's .npz layout (subset of keys the loader reads)."""
    import json

    rng = np.random.default_rng(0)
    arrays = {
        "vertices": mesh.vertices.astype(np.float32),
        "faces": mesh.faces.astype(np.int32),
        "face_part": mesh.face_part.astype(np.int16),
        "part_names": np.array([f"{mesh.category}/x/{label}" for label in mesh.part_labels]),
        "points": rng.uniform(-0.5, 0.5, (64, 3)).astype(np.float32),
        "normals": np.tile(np.float32([0, 1, 0]), (64, 1)),
        "part": (np.arange(64) % mesh.n_parts).astype(np.int16),
        "meta": np.array(
            json.dumps(
                meta_dict if meta_dict is not None else {"source": "partnet", "category": mesh.category, "orig_id": "1"}
            )
        ),
    }
    arrays.update(overrides)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez_compressed(path, **arrays)
