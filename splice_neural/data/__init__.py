"""SPLICE data layer: loaders, canonical frame, occupancy, training records, datasets.

Names are imported lazily (PEP 562) so ``import splice_neural.data`` stays cheap; torch is
only imported when :class:`RecordDataset` is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from splice_core.lazy_exports import lazy_exports

_EXPORTS = {
    "ShapeDataError": ".errors",
    "SegmentedMesh": ".segmented_mesh",
    # loaders
    "load_segmented": ".load_any",
    "load_npz": ".load_npz",
    "read_npz_meta": ".load_npz",
    "load_partnet_dir": ".load_partnet",
    "load_trimesh_parts": ".load_trimesh",
    "load_boxes_json": ".load_boxes",
    "load_mesh_with_boxes": ".load_boxes",
    "segment_by_boxes": ".load_boxes",
    "load_import_mesh": ".import_mesh",
    "normalize_label": ".part_names",
    "split_components": ".components",
    "segment_components": ".components",
    # canonical frame
    "canonicalize": ".canonical",
    "canonical_matrix": ".canonical",
    "load_canonical": ".canonical",
    "real_set_rotation": ".canonical",
    "psb_rotation": ".psb_orientation",
    # occupancy
    "OCCUPANCY_BOUNDS": ".cell_grid",
    "grid_centers": ".cell_grid",
    "winding_numbers": ".winding",
    "winding_numbers_exact": ".winding",
    "flood_fill_occupancy": ".voxelize",
    "shape_occupancy": ".occupancy",
    "part_occupancy": ".occupancy",
    "part_voxel_grid": ".part_voxels",
    "sample_surface": ".surface_sampling",
    # records and datasets
    "TrainingRecord": ".record",
    "build_record": ".record",
    "save_record": ".record",
    "load_record": ".record",
    "occupancy_at": ".record",
    "sample_training_points": ".record",
    "ShapeItem": ".sources",
    "real_items": ".sources",
    "procedural_items": ".sources",
    "prepare_dataset": ".prepare",
    "read_manifest": ".prepare",
    "RecordDataset": ".record_dataset",
}

__all__ = [
    "OCCUPANCY_BOUNDS",
    "RecordDataset",
    "SegmentedMesh",
    "ShapeDataError",
    "ShapeItem",
    "TrainingRecord",
    "build_record",
    "canonical_matrix",
    "canonicalize",
    "flood_fill_occupancy",
    "grid_centers",
    "load_boxes_json",
    "load_canonical",
    "load_import_mesh",
    "load_mesh_with_boxes",
    "load_npz",
    "load_partnet_dir",
    "load_record",
    "load_segmented",
    "load_trimesh_parts",
    "normalize_label",
    "occupancy_at",
    "part_occupancy",
    "part_voxel_grid",
    "prepare_dataset",
    "procedural_items",
    "psb_rotation",
    "read_manifest",
    "read_npz_meta",
    "real_items",
    "real_set_rotation",
    "sample_surface",
    "sample_training_points",
    "save_record",
    "segment_by_boxes",
    "segment_components",
    "shape_occupancy",
    "split_components",
    "winding_numbers",
    "winding_numbers_exact",
]

if TYPE_CHECKING:
    from splice_neural.data.canonical import canonical_matrix, canonicalize, load_canonical, real_set_rotation
    from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS, grid_centers
    from splice_neural.data.components import segment_components, split_components
    from splice_neural.data.errors import ShapeDataError
    from splice_neural.data.import_mesh import load_import_mesh
    from splice_neural.data.load_any import load_segmented
    from splice_neural.data.load_boxes import load_boxes_json, load_mesh_with_boxes, segment_by_boxes
    from splice_neural.data.load_npz import load_npz, read_npz_meta
    from splice_neural.data.load_partnet import load_partnet_dir
    from splice_neural.data.load_trimesh import load_trimesh_parts
    from splice_neural.data.occupancy import part_occupancy, shape_occupancy
    from splice_neural.data.part_names import normalize_label
    from splice_neural.data.part_voxels import part_voxel_grid
    from splice_neural.data.prepare import prepare_dataset, read_manifest
    from splice_neural.data.psb_orientation import psb_rotation
    from splice_neural.data.record import (
        TrainingRecord,
        build_record,
        load_record,
        occupancy_at,
        sample_training_points,
        save_record,
    )
    from splice_neural.data.record_dataset import RecordDataset
    from splice_neural.data.segmented_mesh import SegmentedMesh
    from splice_neural.data.sources import ShapeItem, procedural_items, real_items
    from splice_neural.data.surface_sampling import sample_surface
    from splice_neural.data.voxelize import flood_fill_occupancy
    from splice_neural.data.winding import winding_numbers, winding_numbers_exact


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
