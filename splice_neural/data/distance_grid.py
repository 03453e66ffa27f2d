"""Per-part signed distance grids: occupancy targets finer than the voxels.

A part's occupancy grid says, cell centre by cell centre, inside or outside; looked
up at the nearest cell it gives a staircase surface, which is what a network trained
on it learns (banding on tilted faces). Here every cell centre near the part also
gets its distance to the part's *surface* (from dense surface samples), signed by the
occupancy grid: negative inside. Interpolated trilinearly, the zero crossing lies on
the real surface between cell centres, and it still works under per-part similarity
transforms (the sign of a scaled distance does not change), so the edit-aware target
``OR_i occ_i(T_i⁻¹ x)`` keeps its exactness.

The sign comes from the occupancy grid, except within a cell of the surface, where
the grid's inside test is least reliable (a voxelised surface counts as inside) and a
consistently oriented mesh's normals decide. Distances are clamped to :data:`BAND_CELLS` cells (only the zero crossing
matters) and stored as float16.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splice_neural.data.cell_grid import voxel_size

#: Distances are computed within this many cells of a part's occupied box, and clamped to it.
BAND_CELLS = 3.0
#: Share of near-surface cells on which normals and occupancy grid must agree for the
#: normals to count as consistently oriented (see :func:`_near_surface_sign`).
ORIENTED_AGREEMENT = 0.8


def part_distance_grids(
    occupancy: np.ndarray,
    bounds: np.ndarray,
    surface_points: np.ndarray,
    surface_part: np.ndarray,
    surface_normals: np.ndarray | None = None,
    band_cells: float = BAND_CELLS,
) -> np.ndarray:
    """Signed distance (world units, negative inside) of every part at every cell centre.

    Args:
        occupancy: (P, G, G, G) bool per-part occupancy over ``bounds`` (cell centres).
        bounds: (2, 3) box of the grids.
        surface_points: (M, 3) dense samples of the parts' surfaces (spacing well under a cell).
        surface_part: (M,) part of each sample.
        surface_normals: (M, 3) unit normals of the samples' faces. With them, a cell
            close to the surface takes its distance to the tangent plane of the nearest
            sample, exact on flat faces however coarse the sampling; without, the
            distance to the nearest sample (overestimates by up to the spacing).
        band_cells: clamp (and compute) distances within this many cells.
    Returns:
        (P, G, G, G) float16; ``±band`` (world units) far from the part.
    """
    occupancy = np.asarray(occupancy, dtype=bool)
    n_parts, g = occupancy.shape[0], occupancy.shape[1]
    lo = np.asarray(bounds, dtype=np.float64)[0]
    cell = float(voxel_size(bounds, g).min())
    band = band_cells * cell
    out = np.where(occupancy, -band, band).astype(np.float32)
    surface_points = np.asarray(surface_points, dtype=np.float64)
    surface_part = np.asarray(surface_part)
    margin = int(np.ceil(band_cells)) + 1
    for p in range(n_parts):
        samples = surface_points[surface_part == p]
        if len(samples) == 0:
            continue
        # cells within the band of the part's surface samples (and of its occupied cells)
        occupied = np.argwhere(occupancy[p])
        sample_cells = np.floor((samples - lo) / cell).astype(np.int64)
        both = np.concatenate([occupied, sample_cells]) if len(occupied) else sample_cells
        start = np.clip(both.min(axis=0) - margin, 0, g)
        stop = np.clip(both.max(axis=0) + margin + 1, 0, g)
        axes = [np.arange(a, b) for a, b in zip(start, stop, strict=True)]
        index = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        centres = lo + (index + 0.5) * cell
        distance, nearest = cKDTree(samples).query(centres, distance_upper_bound=band)
        distance = np.minimum(distance, band)  # inf beyond the bound
        inside = occupancy[p][index[:, 0], index[:, 1], index[:, 2]]
        if surface_normals is not None:
            normals = np.asarray(surface_normals, dtype=np.float64)[surface_part == p]
            near = np.flatnonzero(distance < 2 * cell)  # where the tangent plane is a fair model
            offset = centres[near] - samples[nearest[near]]
            plane = np.einsum("ij,ij->i", offset, normals[nearest[near]])
            close = distance[near] < cell
            distance[near[close]] = np.abs(plane[close])
            inside[near] = _near_surface_sign(plane, inside[near], reliable=~close)
        out[p][index[:, 0], index[:, 1], index[:, 2]] = np.where(inside, -distance, distance)
    return out.astype(np.float16)


def _near_surface_sign(plane: np.ndarray, grid_inside: np.ndarray, reliable: np.ndarray) -> np.ndarray:
    """Inside/outside of the cells near the surface, from the tangent plane where it can be trusted.

    The occupancy grid errs within a cell of the surface (a voxelised surface counts as
    inside, so the grid is up to half a cell too fat), where the tangent plane of the
    nearest sample is exact on flat faces, if the part's normals agree on a direction.
    Real meshes are not always oriented, so the direction is checked on the cells one to
    two cells away (``reliable``), where the grid is right: when the plane's sign agrees
    with the grid on at least :data:`ORIENTED_AGREEMENT` of them, the normals point out
    and decide the closer cells; when it disagrees as often, they point in and decide
    flipped; otherwise the grid's answer stands.
    """
    decided = np.abs(plane) > 1e-9
    check = decided & reliable
    if not check.any():
        return grid_inside
    agreement = float(np.mean((plane[check] < 0) == grid_inside[check]))
    close = decided & ~reliable
    if agreement >= ORIENTED_AGREEMENT:
        return np.where(close, plane < 0, grid_inside)
    if agreement <= 1.0 - ORIENTED_AGREEMENT:
        return np.where(close, plane > 0, grid_inside)
    return grid_inside


def interpolate_distance(grid: np.ndarray, continuous_index: np.ndarray) -> np.ndarray:
    """Trilinear interpolation of a (G, G, G) grid at (N, 3) continuous cell indices.

    Index ``(i, j, k)`` is the centre of cell ``(i, j, k)``; points beyond the outermost
    centres take the edge value (the callers treat points outside the box as outside).
    Returns (N,) float32.
    """
    g = grid.shape[0]
    x = np.clip(continuous_index, 0.0, g - 1.0)
    base = np.minimum(np.floor(x).astype(np.intp), g - 2)
    frac = (x - base).astype(np.float32)
    i, j, k = base[:, 0], base[:, 1], base[:, 2]
    fx, fy, fz = frac[:, 0], frac[:, 1], frac[:, 2]
    out = np.zeros(len(x), dtype=np.float32)  # gather in the grid's dtype, sum in float32
    for di, wx in ((0, 1.0 - fx), (1, fx)):
        for dj, wy in ((0, 1.0 - fy), (1, fy)):
            for dk, wz in ((0, 1.0 - fz), (1, fz)):
                out += wx * wy * wz * grid[i + di, j + dj, k + dk].astype(np.float32)
    return out
