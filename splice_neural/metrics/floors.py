"""Metric floors: what the metrics read when the output *is* the ground truth.

The floors of the evaluation protocol (docs/architecture.md, "Evaluation protocol").

* :func:`self_sampling_floor` — the ground truth against a second, independent
  sampling of itself: the floor set by the finite number of samples.
* :func:`voxel_floor` — the ground truth voxelised at a resolution, re-meshed with
  marching cubes, and compared with the original: the floor set by decoding at that
  resolution. An output decoded at resolution R that scores below this is a bug.

Both run :func:`~splice_neural.metrics.protocol.compare_meshes`, so they see exactly the
same normalisation, ICP and sample counts as real outputs.
"""

from __future__ import annotations

import numpy as np
import trimesh
from skimage.measure import marching_cubes

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import MeshLike
from splice_neural.metrics.emd import EMD_POINTS
from splice_neural.metrics.normalize import normalize_mesh
from splice_neural.metrics.protocol import CD_POINTS, compare_meshes


def self_sampling_floor(
    gt: MeshLike,
    n_points: int = CD_POINTS,
    n_emd: int = EMD_POINTS,
    align: bool = True,
    seed: int = 0,
) -> dict[str, float]:
    """Floor (a): the ground truth compared with an independent resampling of itself.

    Args:
        gt: :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
        n_points, n_emd, align, seed: as in :func:`compare_meshes`.
    Returns:
        ``{"cd", "emd", "acc"}`` ×1000, as :func:`compare_meshes`.
    """
    return compare_meshes(gt, gt, n_points=n_points, n_emd=n_emd, align=align, seed=seed)


def voxel_remesh(gt: MeshLike, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """Voxelise a (possibly open, self-intersecting) mesh and re-mesh it with marching cubes.

    Method: normalise the mesh (largest bounding-box side 1), mark every voxel of pitch
    ``1 / resolution`` that the surface passes through (``trimesh`` ``voxelized``,
    method ``"subdivide"``: subdivide until edges are shorter than half a voxel and
    mark the voxels holding vertices), fill enclosed cavities (``VoxelGrid.fill``,
    method ``"holes"``, i.e. ``scipy.ndimage.binary_fill_holes``), pad by one empty
    voxel and extract the 0.5 level set with ``skimage.measure.marching_cubes``.
    Open parts and thin sheets therefore come back as closed shells about one voxel
    thick; that thickening is part of what the floor measures.

    Args:
        gt: :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
        resolution: voxels across the largest bounding-box side, >= 2.
    Returns:
        vertices (V', 3) float64 in the *normalised* frame of ``gt``, faces (F', 3) int64.
    """
    if resolution < 2:
        raise InvalidValueError("resolution must be >= 2")
    v, f, _, _ = normalize_mesh(gt)
    mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
    grid = mesh.voxelized(pitch=1.0 / resolution, method="subdivide").fill(method="holes")
    occ = np.pad(np.asarray(grid.matrix, dtype=np.float32), 1)
    verts, faces, _, _ = marching_cubes(occ, level=0.5)
    # marching_cubes returns index coordinates of the padded array; grid.transform maps
    # unpadded indices to voxel centres.
    verts = verts.astype(np.float64) - 1.0
    transform = np.asarray(grid.transform, dtype=np.float64)
    verts = verts @ transform[:3, :3].T + transform[:3, 3]
    return verts, faces.astype(np.int64)


def voxel_floor(
    gt: MeshLike,
    resolution: int = 128,
    n_points: int = CD_POINTS,
    n_emd: int = EMD_POINTS,
    align: bool = True,
    seed: int = 0,
) -> dict[str, float]:
    """Floor (b): the voxelised-and-re-meshed ground truth (:func:`voxel_remesh`) vs itself.

    Args:
        gt: :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
        resolution: decoding resolution (voxels across the largest box side).
        n_points, n_emd, align, seed: as in :func:`compare_meshes`.
    Returns:
        ``{"cd", "emd", "acc"}`` ×1000, as :func:`compare_meshes` (output = re-mesh).
    """
    remeshed = voxel_remesh(gt, resolution)
    return compare_meshes(remeshed, gt, n_points=n_points, n_emd=n_emd, align=align, seed=seed)
