"""Evaluation metrics for SPLICE (docs/architecture.md, "Evaluation protocol").

Distances are reported ×1000 on shapes normalised to a unit largest bounding-box side;
every distance metric has a raw version and an ``_x1000`` reported version.
:func:`compare_meshes` runs the whole reconstruction protocol.
"""

from splice_neural.metrics._common import REPORT_SCALE, MeshLike
from splice_neural.metrics.accuracy import ACCURACY_PERCENTILE, accuracy, accuracy_x1000
from splice_neural.metrics.chamfer import chamfer_distance, chamfer_distance_x1000, nearest_distances
from splice_neural.metrics.emd import EMD_POINTS, emd, emd_x1000, subsample
from splice_neural.metrics.floors import self_sampling_floor, voxel_floor, voxel_remesh
from splice_neural.metrics.iou import (
    IOU_RESOLUTION,
    OccupancyFn,
    ghost_fraction,
    grid_points,
    iou,
    iou_of_functions,
    leakage,
    occupancy_grid,
    untouched_region,
)
from splice_neural.metrics.normalize import (
    apply_transform,
    icp,
    kabsch,
    mesh_centroid,
    normalize_mesh,
    normalize_points,
)
from splice_neural.metrics.protocol import CD_POINTS, compare_meshes
from splice_neural.metrics.sampling import face_areas, sample_surface, sample_surface_with_faces

__all__ = [
    "ACCURACY_PERCENTILE",
    "CD_POINTS",
    "EMD_POINTS",
    "IOU_RESOLUTION",
    "REPORT_SCALE",
    "MeshLike",
    "OccupancyFn",
    "accuracy",
    "accuracy_x1000",
    "apply_transform",
    "chamfer_distance",
    "chamfer_distance_x1000",
    "compare_meshes",
    "emd",
    "emd_x1000",
    "face_areas",
    "ghost_fraction",
    "grid_points",
    "icp",
    "iou",
    "iou_of_functions",
    "kabsch",
    "leakage",
    "mesh_centroid",
    "nearest_distances",
    "normalize_mesh",
    "normalize_points",
    "occupancy_grid",
    "sample_surface",
    "sample_surface_with_faces",
    "self_sampling_floor",
    "subsample",
    "untouched_region",
    "voxel_floor",
    "voxel_remesh",
]
