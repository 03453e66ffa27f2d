"""``load_segmented``: pick the right loader from a path's suffix or layout."""

from __future__ import annotations

from pathlib import Path

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.segmented_mesh import SegmentedMesh


def load_segmented(path: str | Path) -> SegmentedMesh:
    """Load any supported segmented shape, in its file's own coordinates.

    ============================================  =====================================
    path                                          loader
    ============================================  =====================================
    folder with ``result_after_merging.json``     :func:`load_partnet_dir` (PartNet)
    ``result_after_merging.json``                 :func:`load_partnet_dir`
    ``*.npz``                                     :func:`load_npz` (curated real set)
    ``*.boxes.json``                              :func:`load_boxes_json`
    ``*.glb``, ``*.gltf``, ``*.obj``, ``*.ply``   :func:`load_trimesh_parts` (a PLY is one part)
    ============================================  =====================================

    Raises:
        ShapeDataError: missing path, unsupported suffix, or whatever the loader rejects.
    """
    path = Path(path)
    name = path.name.lower()
    if not path.exists():
        raise ShapeDataError(f"{path}: file not found")
    if path.is_dir() or name == "result_after_merging.json":
        from splice_neural.data.load_partnet import load_partnet_dir

        return load_partnet_dir(path)
    if name.endswith(".npz"):
        from splice_neural.data.load_npz import load_npz

        return load_npz(path)
    if name.endswith(".boxes.json"):
        from splice_neural.data.load_boxes import load_boxes_json

        return load_boxes_json(path)
    from splice_neural.data.load_trimesh import SCENE_SUFFIXES, load_trimesh_parts

    if path.suffix.lower() in SCENE_SUFFIXES:
        return load_trimesh_parts(path)
    raise ShapeDataError(
        f"{path}: unsupported file type (expected a PartNet folder, .npz, .boxes.json, .glb, .gltf, .obj or .ply)"
    )
