"""Inside/outside on real meshes, whole-shape and per part.

Two independent whole-shape methods over a voxel grid:

* ``"winding"``: generalized winding number at voxel centres, ``w >= 0.5`` (robust to
  open, interpenetrating soups; the soup is first repaired: two-sided duplicates
  dropped, winding made consistent, patches turned outward);
* ``"flood"``: surface voxelization + flood fill from outside (exact for closed
  surfaces, leaks through holes wider than a voxel).

``"auto"`` uses flood fill when the (welded) mesh is closed, else the winding number.

Per-part occupancy follows the paper's rule: every inside voxel belongs to the part of
the nearest labelled surface point, so parts partition the shape's interior. Where parts
share a surface (a seat whose faces coincide with the back's), a voxel is as near to
one as to the other; such ties go to the lowest part index, so the partition depends on
the geometry alone and not on the last bits of the coordinates (float32 ``.npz`` versus
a decimal OBJ of the same chair, issue 18). With
``part_rule="independent"`` each part's own mesh is filled on its own instead (use it
only when every part is closed; parts may then overlap).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

from splice_core.errors import InvalidValueError
from splice_neural.data.cell_grid import as_bounds, grid_centers, point_to_index, voxel_size
from splice_neural.data.mesh_repair import drop_duplicate_faces, is_closed, orient_consistently
from splice_neural.data.segmented_mesh import SegmentedMesh
from splice_neural.data.voxelize import fill_from_outside, sample_triangles_dense, surface_voxels
from splice_neural.data.winding import build_winding_tree, winding_numbers
from splice_neural.data.winding_igl import (
    WindingEngine,
    igl_winding_numbers,
    igl_winding_numbers_exact,
    resolve_engine,
)

Method = Literal["auto", "winding", "flood"]
PartRule = Literal["auto", "nearest", "independent"]


def winding_occupancy(
    vertices: np.ndarray,
    faces: np.ndarray,
    bounds: object,
    resolution: int,
    refine_band: float = 0.05,
    orient: bool = True,
    shell: np.ndarray | None = None,
    skip_shell: bool = True,
    engine: WindingEngine = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Winding-number occupancy at voxel centres.

    With ``orient`` (default) the soup is repaired first: duplicate (two-sided) faces are
    dropped, winding is made consistent across shared edges and every patch is turned
    to positive signed volume (:func:`~.mesh_repair.orient_consistently`). Points
    whose fast (tree) estimate lies within ``refine_band`` of 0.5 are recomputed with a
    2.5x stricter far-field test, so threshold decisions are accurate to ~1e-3.

    Args:
        shell: optional (G, G, G) bool surface voxels. When given, evaluation is
            coarse-to-fine: w is computed at every other voxel, trilinearly interpolated,
            and recomputed only within 2 voxels of the shell or where the interpolated w
            is within 0.25 of 0.5. Without it every voxel centre is evaluated.
        skip_shell: with ``shell``, do not evaluate shell voxels and count them as inside
            (what training records use); False evaluates them too.
        engine: ``"numpy"`` (:func:`~.winding.winding_numbers`), ``"igl"`` (libigl's
            fast winding number, :mod:`.winding_igl`; points near 0.5 recomputed with
            its exact sum) or ``"auto"`` (libigl when importable).
    Returns:
        inside: (G, G, G) bool, ``w >= 0.5``; winding: (G, G, G) float64 (interpolated
        where not evaluated, NaN on skipped shell voxels).
    """
    faces = np.asarray(faces, dtype=np.int64)
    if orient:
        faces = orient_consistently(vertices, drop_duplicate_faces(vertices, faces))
    centers = grid_centers(bounds, resolution).reshape(-1, 3)
    if resolve_engine(engine) == "igl":
        fast = igl_winding_numbers
        strict = igl_winding_numbers_exact
    else:
        tree = build_winding_tree(vertices, faces)

        def fast(v: np.ndarray, f: np.ndarray, points: np.ndarray) -> np.ndarray:
            return winding_numbers(v, f, points, tree=tree)

        def strict(v: np.ndarray, f: np.ndarray, points: np.ndarray) -> np.ndarray:
            return winding_numbers(v, f, points, beta=5.0, tree=tree)

    def evaluate(index: np.ndarray) -> np.ndarray:
        w = fast(vertices, faces, centers[index])
        unsure = np.flatnonzero(np.abs(w - 0.5) < refine_band)
        if len(unsure):
            w[unsure] = strict(vertices, faces, centers[index[unsure]])
        return w

    shape = (resolution,) * 3
    if shell is None:
        w = evaluate(np.arange(len(centers))).reshape(shape)
        return w >= 0.5, w
    w = _coarse_to_fine(evaluate, shell, skip_shell)
    return (np.where(shell, True, w >= 0.5) if skip_shell else w >= 0.5), w


def _coarse_to_fine(evaluate: object, shell: np.ndarray, skip_shell: bool) -> np.ndarray:
    """Evaluate on even voxels, interpolate, and re-evaluate where it may matter."""
    from scipy import ndimage

    g = shell.shape[0]
    flat = np.arange(g**3).reshape(shell.shape)
    coarse_idx = flat[::2, ::2, ::2]
    coarse = evaluate(coarse_idx.reshape(-1)).reshape(coarse_idx.shape)  # type: ignore[operator]
    # trilinear interpolation: fine index i sits at coarse coordinate i / 2
    coords = np.indices(shell.shape, dtype=np.float64) / 2.0
    w = ndimage.map_coordinates(coarse, coords, order=1, mode="nearest")
    w[::2, ::2, ::2] = coarse
    near_surface = ndimage.binary_dilation(shell, np.ones((5, 5, 5), bool))
    needs = near_surface | (np.abs(w - 0.5) < 0.25)
    if skip_shell:
        needs &= ~shell
    needs[::2, ::2, ::2] = False
    index = flat[needs]
    if len(index):
        w.reshape(-1)[index] = evaluate(index)  # type: ignore[operator]
    if skip_shell:
        w[shell] = np.nan
    return w


def shape_occupancy(
    mesh: SegmentedMesh,
    bounds: object,
    resolution: int,
    method: Method = "auto",
    include_surface: bool = True,
    oversample: float = 3.0,
    engine: WindingEngine = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Whole-shape occupancy on a grid.

    Args:
        mesh: canonical-frame mesh; bounds: (2, 3) box; resolution: G.
        method: ``"winding"``, ``"flood"`` or ``"auto"`` (flood if the mesh is closed).
        include_surface: also mark every voxel the surface passes through, so parts
            thinner than a voxel still occupy voxels.
        engine: winding-number implementation (see :func:`winding_occupancy`).
    Returns:
        occupancy: (G, G, G) bool; shell: (G, G, G) bool surface voxels.
    """
    bounds = as_bounds(bounds)
    spacing = float(voxel_size(bounds, resolution).min()) / oversample
    points, _ = sample_triangles_dense(mesh.vertices, mesh.faces, spacing)
    shell = surface_voxels(points, bounds, resolution)
    if method == "auto":
        method = "flood" if is_closed(mesh.vertices, mesh.faces) else "winding"
    if method == "flood":
        occupancy = fill_from_outside(shell)
    elif method == "winding":
        occupancy, _ = winding_occupancy(mesh.vertices, mesh.faces, bounds, resolution, shell=shell, engine=engine)
    else:
        raise InvalidValueError(f"unknown occupancy method {method!r}")
    if include_surface:
        occupancy = occupancy | shell
    return occupancy, shell


def labelled_surface_points(mesh: SegmentedMesh, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Dense surface points with part ids, thinned to one point per (cell, part).

    Returns:
        points: (M, 3) float64; part: (M,) int64.
    """
    points, face = sample_triangles_dense(mesh.vertices, mesh.faces, spacing)
    part = mesh.face_part[face]
    cell = np.floor(points / spacing).astype(np.int64)
    key = np.concatenate([cell, part[:, None]], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    return points[first], part[first]


#: Labelled points within this distance of a voxel's nearest (world units; a shape is
#: 1 across, a 64³ voxel 1/64) tie with it: coincident surfaces of two parts, moved
#: apart only by rounding (float32 against 9 or 6 written digits).
TIE_DISTANCE = 1e-5
#: How many nearest labelled points are looked at for ties.
TIE_CANDIDATES = 8


def assign_nearest_part(
    occupancy: np.ndarray,
    bounds: object,
    points: np.ndarray,
    part: np.ndarray,
    n_parts: int,
) -> np.ndarray:
    """Split an occupancy grid among parts by the nearest labelled surface point.

    Points of different parts within :data:`TIE_DISTANCE` of the nearest distance tie
    (among the :data:`TIE_CANDIDATES` nearest), and the lowest part index wins: a
    nearest-neighbour search breaks exact ties by its tree's layout, which the last bits
    of every coordinate change.

    Args:
        occupancy: (G, G, G) bool; bounds: (2, 3); points: (M, 3); part: (M,) int.
    Returns:
        (P, G, G, G) bool, disjoint, union == occupancy.
    """
    resolution = occupancy.shape[0]
    idx = np.argwhere(occupancy)
    centers = as_bounds(bounds)[0] + (idx + 0.5) * voxel_size(bounds, resolution)
    part = np.asarray(part)
    k = min(TIE_CANDIDATES, len(points))
    distance, nearest = cKDTree(points).query(centers, k=k, workers=1)
    distance, nearest = distance.reshape(len(centers), k), nearest.reshape(len(centers), k)
    tied = distance <= distance[:, :1] + TIE_DISTANCE
    owner = np.where(tied, part[nearest], np.iinfo(np.int64).max).min(axis=1)
    grids = np.zeros((n_parts,) + occupancy.shape, dtype=bool)
    grids[owner, idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return grids


def part_occupancy(
    mesh: SegmentedMesh,
    bounds: object,
    resolution: int,
    method: Method = "auto",
    part_rule: PartRule = "auto",
    oversample: float = 3.0,
    engine: WindingEngine = "auto",
) -> np.ndarray:
    """(P, G, G, G) bool occupancy of every part (surface voxels included).

    ``part_rule="auto"`` picks ``"independent"`` when every part's own mesh is closed,
    else ``"nearest"``. A part left with no voxels by the nearest rule (e.g. a thin
    part buried in another) gets the voxels its own surface passes through. ``engine``
    picks the winding-number implementation (see :func:`winding_occupancy`).
    """
    bounds = as_bounds(bounds)
    spacing = float(voxel_size(bounds, resolution).min()) / oversample
    if part_rule == "auto":
        closed = all(is_closed(mesh.vertices, mesh.part_faces(k)) for k in range(mesh.n_parts))
        part_rule = "independent" if closed else "nearest"
    if part_rule == "independent":
        grids = np.zeros((mesh.n_parts,) + (resolution,) * 3, dtype=bool)
        for k in range(mesh.n_parts):
            sub = SegmentedMesh(
                mesh.vertices,
                mesh.part_faces(k),
                np.zeros(len(mesh.part_faces(k))),
                [mesh.part_labels[k]],
                mesh.category,
                mesh.source,
            )
            grids[k], _ = shape_occupancy(sub, bounds, resolution, method, True, oversample, engine)
        return grids
    if part_rule != "nearest":
        raise InvalidValueError(f"unknown part rule {part_rule!r}")
    occupancy, _ = shape_occupancy(mesh, bounds, resolution, method, True, oversample, engine)
    points, part = labelled_surface_points(mesh, spacing)
    grids = assign_nearest_part(occupancy, bounds, points, part, mesh.n_parts)
    for k in np.flatnonzero(~grids.reshape(mesh.n_parts, -1).any(axis=1)):
        index, inside = point_to_index(points[part == k], bounds, resolution)
        index = index[inside]
        grids[k, index[:, 0], index[:, 1], index[:, 2]] = True
    return grids
