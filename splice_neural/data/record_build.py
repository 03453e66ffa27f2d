"""``build_record``: SegmentedMesh (canonical frame) -> TrainingRecord."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS, voxel_size
from splice_neural.data.distance_grid import part_distance_grids
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.occupancy import Method, PartRule, part_occupancy
from splice_neural.data.part_voxels import occupancy_centroid, part_voxel_grid
from splice_neural.data.segmented_mesh import SegmentedMesh
from splice_neural.data.surface_sampling import sample_surface
from splice_neural.data.voxelize import sample_triangles_dense
from splice_neural.data.winding_igl import WindingEngine

if TYPE_CHECKING:
    from splice_neural.data.record import TrainingRecord

#: canonical meshes must lie in [-0.5, 0.5]^3 up to this slack
_CANONICAL_SLACK = 1e-6


def build_record(
    mesh: SegmentedMesh,
    voxel_resolution: int = 32,
    occupancy_resolution: int = 64,
    n_surface: int = 8192,
    rng: np.random.Generator | None = None,
    method: Method = "auto",
    part_rule: PartRule = "auto",
    min_points_per_part: int = 64,
    distance_grids: bool = False,
    winding_engine: WindingEngine = "auto",
) -> TrainingRecord:
    """Preprocess one canonical-frame mesh into a :class:`~.record.TrainingRecord`.

    Steps: per-part occupancy over :data:`OCCUPANCY_BOUNDS` at ``occupancy_resolution``
    (:func:`~.occupancy.part_occupancy`; ``method``/``part_rule`` as there), centroid of
    each part's occupied volume, encoder voxels at ``voxel_resolution``
    (:func:`~.part_voxels.part_voxel_grid`), ``n_surface`` area-weighted surface
    samples (at least ``min_points_per_part`` per part).

    Args:
        mesh: a mesh inside [-0.5, 0.5]^3 (see :func:`~.canonical.canonicalize`).
        rng: randomness for the surface samples (default: ``default_rng(0)``).
        distance_grids: also store each part's signed distance at the occupancy cell
            centres (:mod:`~.distance_grid`), for sub-voxel training targets.
    Raises:
        ShapeDataError: the mesh is not in the canonical box.
    """
    from splice_neural.data.record import TrainingRecord

    if rng is None:
        rng = np.random.default_rng(0)
    lo, hi = mesh.bounds()
    if np.any(lo < -0.5 - _CANONICAL_SLACK) or np.any(hi > 0.5 + _CANONICAL_SLACK):
        raise ShapeDataError(
            f"{mesh.source}: mesh is not in the canonical box [-0.5, 0.5]^3 (bounds {lo}, "
            f"{hi}); call canonicalize() first"
        )
    bounds = OCCUPANCY_BOUNDS
    grids = part_occupancy(mesh, bounds, occupancy_resolution, method, part_rule, engine=winding_engine)
    centroids = np.stack([occupancy_centroid(g, bounds) for g in grids])

    spacing = 0.5 * min(1.0 / voxel_resolution, float(voxel_size(bounds, occupancy_resolution)[0]))
    dense, face = sample_triangles_dense(mesh.vertices, mesh.faces, spacing)
    dense_part = mesh.face_part[face]
    order = np.argsort(dense_part, kind="stable")
    starts = np.searchsorted(dense_part[order], np.arange(mesh.n_parts + 1))
    voxels = np.stack(
        [
            part_voxel_grid(grids[k], bounds, dense[order[starts[k] : starts[k + 1]]], centroids[k], voxel_resolution)
            for k in range(mesh.n_parts)
        ]
    )
    distances = None
    if distance_grids:
        normals = _face_normals(mesh)[face[order]]
        distances = part_distance_grids(grids, bounds, dense[order], dense_part[order], normals)
    points, part = sample_surface(mesh, n_surface, rng, min_points_per_part)
    return TrainingRecord(
        part_voxels=voxels,
        part_centroids=centroids,
        occupancy_grids=grids,
        surface_points=points,
        surface_part=part,
        part_labels=mesh.part_labels,
        category=mesh.category,
        source=mesh.source,
        occupancy_bounds=bounds,
        distance_grids=distances,
    )


def _face_normals(mesh: SegmentedMesh) -> np.ndarray:
    """(F, 3) unit normals of the mesh's triangles (zero for degenerate ones)."""
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
