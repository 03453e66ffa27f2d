"""Loader for the curated real set's ``.npz`` files (``/work/shared/data``).

Keys used: ``vertices`` (V,3), ``faces`` (F,3), ``face_part`` (F,), ``part_names`` (P,)
and ``meta`` (JSON string). See ``/work/shared/data/README.md``.

Part labels: PartNet part names are hierarchy paths; the label is the last component
(``chair/chair_base/regular_leg_base/leg`` -> ``leg``). PSB names are ``segment_k``.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.segmented_mesh import SegmentedMesh

REQUIRED_KEYS = ("vertices", "faces", "face_part", "part_names")


def read_npz_meta(path: str | Path) -> dict[str, Any]:
    """The ``meta`` JSON of a real-set file as a dict (``{}`` when absent)."""
    path = Path(path)
    with _open(path) as data:
        return _meta(path, data)


def load_npz(path: str | Path) -> SegmentedMesh:
    """Load one real-set ``.npz`` file into a :class:`SegmentedMesh` (original coordinates).

    The category comes from ``meta["category"]``, else from the folder
    (``<category>/<split>/file.npz`` or ``<category>/file.npz``).

    Raises:
        ShapeDataError: missing file, not an npz, missing keys, no/empty parts, non-finite
            vertices, face index out of range, or unreadable meta JSON.
    """
    path = Path(path)
    with _open(path) as data:
        missing = [k for k in REQUIRED_KEYS if k not in data.files]
        if missing:
            raise ShapeDataError(f"{path}: missing keys {missing} (have {sorted(data.files)})")
        meta = _meta(path, data)
        vertices = data["vertices"]
        faces = data["faces"]
        face_part = data["face_part"]
        names = [str(n) for n in data["part_names"].reshape(-1)]
    if len(names) == 0:
        raise ShapeDataError(f"{path}: no parts (part_names is empty)")
    labels = [n.rsplit("/", 1)[-1] for n in names]
    category = str(meta.get("category") or _category_from_folder(path))
    return SegmentedMesh(
        vertices=vertices,
        faces=faces,
        face_part=face_part,
        part_labels=labels,
        category=category,
        source=str(path),
    )


def _open(path: Path) -> Any:
    if not path.is_file():
        raise ShapeDataError(f"{path}: file not found")
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ShapeDataError(f"{path}: not a readable .npz file ({exc})") from exc


def _meta(path: Path, data: Any) -> dict[str, Any]:
    if "meta" not in data.files:
        return {}
    try:
        meta = json.loads(str(data["meta"]))
    except (json.JSONDecodeError, ValueError) as exc:
        raise ShapeDataError(f"{path}: unreadable meta JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise ShapeDataError(f"{path}: meta JSON must be an object, got {type(meta).__name__}")
    return meta


def _category_from_folder(path: Path) -> str:
    parent = path.parent
    if parent.name in ("train", "test", "val"):
        parent = parent.parent
    return parent.name or "unknown"
