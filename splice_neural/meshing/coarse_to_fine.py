"""Coarse-to-fine grid evaluation (after Occupancy Networks' MISE), safe for thin parts.

Start from a coarse grid evaluated everywhere. At each step, mark the coarse cells
whose corner logits come within ``band`` of the iso-level (a straddling cell always
counts), grow that set by ``dilation`` cells, subdivide it, and query the field only at
the new sample points inside marked cells. Every other fine sample takes the trilinear
interpolation of the level above.

Why the band: plain MISE subdivides only cells whose corners straddle the level, so a
part thinner than a coarse cell (a chair leg, a slat) that slips between coarse
samples is never seen. With a band, a cell is refined when any corner is within
``band`` logits of the level. If the field's logits change by at most ``L`` per unit
length, a surface inside a cell of size ``h`` puts some corner within
``L * h * sqrt(3) / 2`` of the level, so ``band >= L * h0 * sqrt(3) / 2`` at the coarse
spacing ``h0`` guarantees nothing is missed; the band then halves with each
subdivision (``band_decay``), as the cells do.

Inactive cells have all corners beyond the band on one side, so their interpolated
values cannot cross the level: the fine volume has the same surface as a dense
evaluation wherever the band assumption holds.

The band follows the field's own slope. A fixed band has to be set for the steepest
field it will meet: on the analytic thin legs of the tests (1 logit per 128³ voxel) a
16³ start needs 7 logits, and the networks' fields are soft (on the checkpoint shipped
before v2, 13-45 % of the decoding box lies within 4 logits of the surface), so such a
band marks most of the box. So a cell's band is the larger of ``band`` (halving per
level) and ``slope_band * g * sqrt(3) / 2``, with ``g`` the largest central-difference
gradient (logits per cell) at the cell's corners: the Lipschitz rule above with the
slope measured where it matters, at half weight (``slope_band = 1`` would be the rule
itself for a field whose slope is what the corners see). Where the field is flat (deep
inside or far outside) only straddling cells refine; where it slopes towards the
level, the band widens with it. The slope is measured between the field's own samples
(``skipped``): space skipped as empty (:mod:`.empty_space`) holds ``EMPTY_LOGIT``, and
the step from it to the field read as a steep slope, so at partnet_2320's 32³ level
(fast decoder, 128³) 4,894 of the 4,985 cells the slope band added beyond the floor lay
next to skipped samples; without those differences the slope band adds 1,122 there.

The defaults (16³ start, ``band`` 1 halving per level, ``slope_band`` 0.5 at every
level but the last (below), one cell of dilation at every level but the last and none
at the last, where a surface that no corner of a cell two fine voxels wide sees is a
sub-voxel feature) are measured
(``benchmarks/meshing.py``): on the sample chair and real test chairs partnet_2320,
3223 and 37107, on the checkpoint shipped before v2 and on v2, at 64³ and 128³, the
decoded grid disagrees in sign with a dense one at no more than 30 of the 2.1 M samples
of a 128³ grid (0.0014 %) besides the floaters :mod:`.empty_space` skips, and asks
0.38-0.55 times the queries of the previous 32³ start with a fixed band of 4 (which
also dilated its last level). An 8³ start lost a whole part of the v2 sample chair
(v2 at step 4802, 0.97 % of the 64³ grid); the analytic legs stay whole
(``tests/meshing``).

The last level follows the surface instead of the slope. There the band is the halving
one alone (0.5 logits at 64³, 0.25 at 128³, ``final_slope_band`` 0), and after the
marked cells are refined, any coarse cell the fine surface enters through a face of a
refined cell (:func:`surface_exits`: the face's 3 × 3 fine samples lie on both sides of
the level) is refined too, until the surface enters no new cell. A surface the coarse
corners saw is so traced to its end however thin it gets, which is what the slope band
had bought at the last level; features no coarse corner sees at all are found by the
earlier levels' slope band, as before. On plain MISE (no band) this closes every
surface of the analytic boxes and a 0.024-thick plate exactly (dense agreement in the
tests). On the v2 checkpoint (2 threads, bf16, no empty-space skip), the sample chair,
partnet_2320 and partnet_3223 asked 11-12 % fewer queries at 64³ and 12-21 % fewer at
128³ than with the slope band at the last level, with the same sign disagreement
against a dense grid (8 / 0 / 1 samples of 274,625 at 64³; 114 / 1 / 1 of 2.1 M at
128³, the sample's being floaters). Following added 2-4 rounds of 1-100 cells.

The last level then works on fine cells (:mod:`.fine_cells`, ``fine_band``). A marked
coarse cell's 27 fine samples are not all needed: marching cubes reads only the
corners of the fine cells the surface crosses, and elsewhere the interpolated sign is
right. So of the marked coarse cells' fine cells only those whose interpolated corners
come within ``fine_band`` (0.2) logits of the level are queried, then every fine cell
that straddles the level with a corner not yet queried, until none is left; every cell
the surface crosses then has its eight corners queried, as on a dense grid. On the
bundled ``fast`` decoder this asks 16-17 % fewer queries at 128³ and 21-27 % fewer at
64³ (the sample chair, partnet_2320, 3223 and 37107), with sign disagreement against a
dense grid of 0-3 samples at 64³ and 0-8 of 2.1 M at 128³ (0-8 before)
(``benchmarks/fine_cells.py``). The middle levels keep the slope band: following the
surface there instead saved another 16-23 % on the networks but lost the thin analytic
legs of the tests, and fine cells there saved nothing (the slope band marks a shell
that the soft fields fill).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from splice_core.errors import InvalidValueError
from splice_neural.meshing.corner_grid import (
    DEFAULT_BOUNDS,
    BoundsLike,
    GridLogits,
    GridSpec,
    dense_logits,
    evaluate_on_grid,
    grown_box,
)
from splice_neural.meshing.field import DEFAULT_BATCH_SIZE, FieldFn
from splice_neural.meshing.fine_cells import refine_fine_cells

#: Coarsest grid (cells per axis) unless the caller says otherwise.
DEFAULT_COARSE_RESOLUTION = 16
#: Least logit band at the coarsest level (probabilities 0.27 .. 0.73); halves per level.
DEFAULT_BAND = 1.0
#: Weight of the cell's own slope in its band (see module notes).
DEFAULT_SLOPE_BAND = 0.5
#: Cells by which the marked set grows at every level but the last, and at the last.
DEFAULT_DILATION = 1
DEFAULT_FINAL_DILATION = 0
#: Weight of the slope in the band at the last level, where the surface is followed
#: instead (see module notes).
DEFAULT_FINAL_SLOPE_BAND = 0.0
#: The last level refines fine cells whose interpolated corners come within this many
#: logits of the level (:mod:`.fine_cells`); None refines whole coarse cells.
DEFAULT_FINE_BAND = 0.2


def coarse_start(resolution: int) -> int:
    """The first, fully evaluated level for a ``resolution`` grid when the caller names
    none: ``resolution`` halved while it stays even and the half has at least
    :data:`DEFAULT_COARSE_RESOLUTION` cells. So 64 and 128 start at 16, 48 and 96 at 24,
    80 at 20, and a grid with no such factor (37, or any of up to 31 cells) is sampled
    densely. Coarse cells never get larger than the default's, which is what the band
    and the thin-part argument in the module notes rest on."""
    start = int(resolution)
    while start % 2 == 0 and start // 2 >= DEFAULT_COARSE_RESOLUTION:
        start //= 2
    return start


def upsample_trilinear(volume: np.ndarray) -> np.ndarray:
    """Trilinear upsampling of a corner-sampled grid to twice the resolution.

    Args:
        volume: (n, m, l) samples on cell corners.
    Returns:
        (2n - 1, 2m - 1, 2l - 1) array of the same dtype; even indices copy ``volume``,
        odd ones are means of their neighbours (exact trilinear interpolation).
    """
    out = volume
    for axis in range(3):
        moved = np.moveaxis(out, axis, 0)
        up = np.empty((2 * moved.shape[0] - 1, *moved.shape[1:]), dtype=volume.dtype)
        up[0::2] = moved
        up[1::2] = 0.5 * (moved[:-1] + moved[1:])
        out = np.moveaxis(up, 0, axis)
    return np.ascontiguousarray(out)


def active_cells(volume: np.ndarray, level: float, band: float) -> np.ndarray:
    """Cells whose corner values come within ``band`` of ``level``.

    Args:
        volume: (n+1, m+1, l+1) corner samples.
        level: iso-level.
        band: non-negative margin, a number or one per cell ((n, m, l)); 0 selects
            exactly the cells that straddle ``level``.
    Returns:
        (n, m, l) bool, True where ``min(corners) <= level + band`` and
        ``max(corners) >= level - band``.
    """
    corners = [
        volume[
            dx : volume.shape[0] - 1 + dx,
            dy : volume.shape[1] - 1 + dy,
            dz : volume.shape[2] - 1 + dz,
        ]
        for dx in (0, 1)
        for dy in (0, 1)
        for dz in (0, 1)
    ]
    low = np.minimum.reduce(corners)
    high = np.maximum.reduce(corners)
    return (low <= level + band) & (high >= level - band)


def cell_slope(volume: np.ndarray, measured: np.ndarray | None = None) -> np.ndarray:
    """Steepest corner gradient of each cell.

    Args:
        volume: (n+1, m+1, l+1) corner samples.
        measured: optional bool of ``volume``'s shape, False at samples that are not the
            field's values (space skipped as empty, set to ``EMPTY_LOGIT``): differences
            with them do not count, so the step from a skipped sample to the field is
            not taken for a slope.
    Returns:
        (n, m, l) float32: per cell, the largest central-difference gradient magnitude
        (logits per cell) at its eight corners (one-sided on the grid's faces and next
        to unmeasured samples; 0 where no neighbour along an axis is measured).
    """
    values = volume.astype(np.float32)
    squared = np.zeros(volume.shape, dtype=np.float32)
    if measured is None:
        for axis in range(3):
            squared += np.gradient(values, axis=axis) ** 2
    else:
        for axis in range(3):
            # The mean of the differences to the measured neighbours: the central
            # difference inside, one-sided at faces and next to skipped samples.
            low = [slice(None)] * 3
            high = [slice(None)] * 3
            low[axis], high[axis] = slice(0, -1), slice(1, None)
            low, high = tuple(low), tuple(high)
            both = measured[low] & measured[high]
            step = np.where(both, values[high] - values[low], np.float32(0.0))
            total = np.zeros(volume.shape, dtype=np.float32)
            count = np.zeros(volume.shape, dtype=np.float32)
            for side in (low, high):
                total[side] += step
                count[side] += both
            squared += (total / np.maximum(count, 1.0)) ** 2
    magnitude = np.sqrt(squared)
    n, m, l = (size - 1 for size in volume.shape)
    return np.maximum.reduce(
        [magnitude[dx : dx + n, dy : dy + m, dz : dz + l] for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)]
    )


def cell_samples(cells: np.ndarray) -> np.ndarray:
    """Samples of the subdivided grid that belong to the given coarse cells.

    Args:
        cells: (n, m, l) bool coarse cells.
    Returns:
        (2n + 1, 2m + 1, 2l + 1) bool: every fine corner of every selected cell
        (3 x 3 x 3 samples per cell, shared between neighbours).
    """
    n, m, l = cells.shape
    out = np.zeros((2 * n + 1, 2 * m + 1, 2 * l + 1), dtype=bool)
    for dx in range(3):
        for dy in range(3):
            for dz in range(3):
                out[dx : dx + 2 * n : 2, dy : dy + 2 * m : 2, dz : dz + 2 * l : 2] |= cells
    return out


def cell_boxes(cells: np.ndarray) -> tuple[tuple[slice, ...], tuple[slice, ...]]:
    """The box of the set cells grown by one cell (clipped), as slices of the (n, m, l)
    cell grid and of its subdivided (2n+1, 2m+1, 2l+1) sample grid.

    Args:
        cells: (n, m, l) bool with at least one True.
    """
    start, stop = grown_box(cells)
    coarse = tuple(slice(int(a), int(b)) for a, b in zip(start, stop, strict=True))
    fine = tuple(slice(2 * int(a), 2 * int(b) + 1) for a, b in zip(start, stop, strict=True))
    return coarse, fine


def surface_exits(inside: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Inactive coarse cells the surface enters through a face of an active one.

    Args:
        inside: (2n+1, 2m+1, 2l+1) bool, fine samples above the level (only the samples
            of active cells are read).
        active: (n, m, l) bool coarse cells whose fine samples were evaluated.
    Returns:
        (n, m, l) bool: inactive cells sharing a face with an active cell on which the
        face's 3 x 3 fine samples are not all on one side of the level.
    """
    grow = np.zeros_like(active)
    for axis in range(3):
        planes = np.moveaxis(inside, axis, 0)[2:-1:2]  # the faces between coarse cells i and i+1
        count = planes.shape[0]
        rows, cols = (size // 2 for size in planes.shape[1:])
        some = np.zeros((count, rows, cols), dtype=bool)
        every = np.ones((count, rows, cols), dtype=bool)
        for a in range(3):
            for b in range(3):
                block = planes[:, a : a + 2 * rows : 2, b : b + 2 * cols : 2]
                some |= block
                every &= block
        crossed = np.moveaxis(some & ~every, 0, axis)
        low = [slice(None)] * 3
        high = [slice(None)] * 3
        low[axis], high[axis] = slice(0, -1), slice(1, None)
        below, above = active[tuple(low)], active[tuple(high)]
        grow[tuple(high)] |= crossed & below & ~above
        grow[tuple(low)] |= crossed & above & ~below
    return grow


def _levels(resolution: int, coarse_resolution: int) -> int:
    if int(coarse_resolution) != coarse_resolution or coarse_resolution < 1:
        raise InvalidValueError(f"coarse_resolution must be a positive integer, got {coarse_resolution!r}")
    ratio, rest = divmod(int(resolution), int(coarse_resolution))
    if rest or ratio < 1 or ratio & (ratio - 1):
        raise InvalidValueError(
            f"resolution ({resolution}) must be coarse_resolution ({coarse_resolution}) times a power of two"
        )
    return ratio.bit_length() - 1


def coarse_to_fine_logits(
    field_fn: FieldFn,
    resolution: int,
    *,
    bounds: BoundsLike = DEFAULT_BOUNDS,
    level: float = 0.0,
    coarse_resolution: int | None = None,
    band: float = DEFAULT_BAND,
    band_decay: float = 0.5,
    dilation: int = DEFAULT_DILATION,
    batch_size: int = DEFAULT_BATCH_SIZE,
    final_dilation: int = DEFAULT_FINAL_DILATION,
    slope_band: float = DEFAULT_SLOPE_BAND,
    final_slope_band: float | None = DEFAULT_FINAL_SLOPE_BAND,
    follow_surface: bool = True,
    fine_band: float | None = DEFAULT_FINE_BAND,
    skipped: np.ndarray | None = None,
) -> GridLogits:
    """Evaluate a field on the ``resolution`` grid, querying only near the surface.

    Args:
        field_fn: see :data:`~splice_neural.meshing.field.FieldFn`.
        resolution: cells per axis of the result; ``coarse_resolution * 2**k``.
        bounds: box to sample, see :func:`~splice_neural.meshing.corner_grid.as_bounds`.
        level: iso-level in logits (0 = probability 0.5).
        coarse_resolution: cells per axis of the first, fully evaluated grid (default:
            :func:`coarse_start`). When it equals ``resolution`` this is a dense evaluation.
        band: least logit margin around ``level`` at the coarsest level (see module notes).
        band_decay: factor applied to the band at each subdivision (0.5 tracks the
            halving cell size; 1.0 keeps it fixed).
        dilation: cells by which the marked set grows (26-neighbourhood) at every
            subdivision but the last.
        batch_size: points per field call.
        final_dilation: the same for the last subdivision (the one that makes the
            ``resolution`` grid); 0 by default, see the module notes.
        slope_band: each cell's band is at least this times its steepest corner
            gradient times ``sqrt(3) / 2``; 0 keeps the band fixed (plain banded MISE).
        final_slope_band: the same for the last subdivision; None means ``slope_band``.
        follow_surface: at the last subdivision, keep refining the cells the surface
            enters through a face of a refined one (:func:`surface_exits`, or on fine
            cells :mod:`.fine_cells`) until it enters no more.
        fine_band: at the last subdivision, query only the fine cells of the marked
            coarse cells whose interpolated corners come within this many logits of the
            level, and follow the surface on fine cells
            (:func:`~splice_neural.meshing.fine_cells.refine_fine_cells`); None: every
            fine sample of a marked coarse cell (the rule before).
        skipped: optional ``(resolution + 1)³`` bool, samples the field answers without
            measuring (empty space, see :mod:`.empty_space`); their values do not count
            in the slope band (:func:`cell_slope`).
    Returns:
        :class:`~splice_neural.meshing.corner_grid.GridLogits` on the ``resolution`` grid, with
        ``queries`` the number of field queries over all levels.
    Raises:
        InvalidValueError: resolutions that do not nest, negative band or dilation.
    """
    if coarse_resolution is None:
        coarse_resolution = coarse_start(resolution)
    steps = _levels(resolution, coarse_resolution)
    if final_slope_band is None:
        final_slope_band = slope_band
    if not band >= 0 or not band_decay >= 0 or not slope_band >= 0 or not final_slope_band >= 0:
        raise InvalidValueError(
            "band, band_decay, slope_band and final_slope_band must be >= 0, got "
            f"{band!r}, {band_decay!r}, {slope_band!r}, {final_slope_band!r}"
        )
    for name, value in (("dilation", dilation), ("final_dilation", final_dilation)):
        if int(value) != value or value < 0:
            raise InvalidValueError(f"{name} must be a non-negative integer, got {value!r}")
    if fine_band is not None and not fine_band >= 0:
        raise InvalidValueError(f"fine_band must be >= 0 or None, got {fine_band!r}")

    coarse = dense_logits(field_fn, coarse_resolution, bounds=bounds, batch_size=batch_size)
    spec, volume, evaluated, queries = coarse.spec, coarse.volume, coarse.evaluated, coarse.queries
    structure = np.ones((3, 3, 3), dtype=bool)

    for step in range(steps):
        last = step == steps - 1
        margin = band * band_decay**step
        slope_weight = final_slope_band if last else slope_band
        if slope_weight:
            measured = None
            if skipped is not None:
                stride = int(resolution) // spec.resolution
                measured = ~skipped[::stride, ::stride, ::stride]
            margin = np.maximum(margin, slope_weight * (np.sqrt(3.0) / 2.0) * cell_slope(volume, measured))
        cells = active_cells(volume, level, margin)
        grow = int(final_dilation if last else dilation)
        if grow and cells.any():
            cells = ndimage.binary_dilation(cells, structure=structure, iterations=grow)
        spec = GridSpec(bounds=spec.bounds, resolution=2 * spec.resolution)
        volume = upsample_trilinear(volume)
        evaluated_fine = np.zeros(spec.shape, dtype=bool)
        evaluated_fine[0::2, 0::2, 0::2] = evaluated
        if last and fine_band is not None:
            queries += refine_fine_cells(
                field_fn,
                spec,
                volume,
                evaluated_fine,
                cells,
                level=level,
                band=fine_band,
                follow=follow_surface,
                batch_size=batch_size,
            )
            evaluated = evaluated_fine
            continue
        refined, new_cells = np.zeros_like(cells), cells
        while new_cells.any():
            # Only the box of the new cells (and one cell around it) can change: their
            # samples are what is queried, and a cell the surface leaves through is a
            # face neighbour of a new one (earlier cells' exits are refined already).
            coarse_box, fine_box = cell_boxes(new_cells)
            wanted = cell_samples(new_cells[coarse_box])
            todo_box = wanted & ~evaluated_fine[fine_box]
            todo = np.ravel_multi_index(
                tuple(index + box.start for index, box in zip(np.nonzero(todo_box), fine_box, strict=True)),
                spec.shape,
            )
            if todo.size:
                volume.reshape(-1)[todo] = evaluate_on_grid(field_fn, spec, todo, batch_size=batch_size)
            queries += int(todo.size)
            evaluated_fine[fine_box] |= wanted
            refined |= new_cells
            if not (last and follow_surface):
                break
            new_cells = np.zeros_like(refined)
            new_cells[coarse_box] = surface_exits(volume[fine_box] > level, refined[coarse_box])
        evaluated = evaluated_fine

    return GridLogits(spec=spec, volume=volume, evaluated=evaluated, queries=queries)
