"""The grid a shape is meshed on: the decoding box, grown where a part has left it.

A mesh used to be sampled on :data:`~splice_core.backend.DECODING_BOX` whatever the
shape, so a table top scaled ×1.25 came out cut flat at ±0.55. Now:

* parts whose **endpoint ellipsoid** (:func:`~splice_neural.meshing.reach.endpoint_box`)
  stays in the decoding box change nothing: a shape like those the network was trained
  on (everything inside [-0.5, 0.5]³) is meshed on exactly the old grid;
* every part whose endpoint ellipsoid leaves it (an *escaping* part) grows the grid to
  its **reach box** (:mod:`~splice_neural.meshing.reach`), and beyond the decoding box
  the field is only asked inside those reach boxes: :func:`unreachable` marks the other
  samples, which the sampler sets to ``EMPTY_LOGIT`` without a query
  (:class:`~splice_neural.meshing.grid_field.GridField` ``skip``).

Why not every part's reach box: the network's field beyond its training box is not
supervised. On the default checkpoint it is positive almost everywhere there (the
bundled chair, unedited, decoded on ±0.825 grows surface over the whole enlarged box);
the v2 checkpoint mostly stays empty there but leaves floaters. So a part that did not
leave the box keeps the box as its limit, and an escaping part is trusted only within
its reach box. Rotated parts whose box corners poke out while their endpoint ellipsoid
stays in are still cut at the box, as before.

The grown grid keeps the old grid's lattice: same voxel size at the same
``resolution``, the old box's samples among its samples, and it grows by whole coarse
cells so every coarse-to-fine level nests as before. Grids are cubes (one cell count
per axis): axes that need less get cells that lie outside every reach ellipsoid and
cost no queries. It never grows beyond :data:`MAX_EXTENT` nor past
:data:`~splice_neural.meshing.corner_grid.MAX_RESOLUTION` cells; a part beyond that is
clipped there as before.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from splice_core.backend import DECODING_BOX
from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.meshing.coarse_to_fine import DEFAULT_COARSE_RESOLUTION
from splice_neural.meshing.corner_grid import MAX_RESOLUTION, GridSpec, as_bounds
from splice_neural.meshing.reach import endpoint_box, in_box_mask, inside, reach_box, reach_mask

#: The grid never reaches beyond ±MAX_EXTENT (twice the decoding box): ops accept moves
#: of up to 100 units, and a grid that followed them would be mostly empty.
MAX_EXTENT = 1.1


@attrs.frozen(eq=False)
class GridPlan:
    """What to sample a shape on.

    Attributes:
        bounds: (2, 3) box of the grid; the decoding box when no part escapes it.
        resolution: cells per axis of the grid (the asked resolution, plus growth).
        coarse_resolution: cells per axis of its first coarse-to-fine level (equal to
            ``resolution`` where the grid is sampled densely).
        escaping: the valid parts whose endpoint ellipsoid leaves the decoding box.
    """

    bounds: np.ndarray
    resolution: int
    coarse_resolution: int
    escaping: tuple[Part, ...]

    @property
    def grown(self) -> bool:
        return bool(self.escaping)

    @property
    def spec(self) -> GridSpec:
        return GridSpec(bounds=self.bounds, resolution=self.resolution)


def escaping_parts(shape: PartShape, box: np.ndarray | None = None) -> tuple[Part, ...]:
    """Valid parts of ``shape`` whose endpoint ellipsoid leaves ``box`` (default: the decoding box)."""
    box = as_bounds(DECODING_BOX) if box is None else box
    return tuple(part for part in shape.parts if part.valid and not inside(endpoint_box(part), box).all())


def plan_grid(
    shape: PartShape,
    resolution: int,
    coarse_resolution: int = DEFAULT_COARSE_RESOLUTION,
    method: str = "coarse_to_fine",
) -> GridPlan:
    """The grid to mesh ``shape`` on at ``resolution`` (cells per axis of the decoding box).

    Args:
        shape: the shape.
        resolution: cells per axis over the decoding box (sets the voxel size).
        coarse_resolution: the coarse-to-fine start, over the decoding box.
        method: ``"coarse_to_fine"`` grows by whole coarse cells; ``"dense"`` (or a
            resolution at most ``coarse_resolution``) by whole cells.
    Returns:
        :class:`GridPlan`; ``resolution``/``coarse_resolution`` as given when nothing escapes.
    """
    box = as_bounds(DECODING_BOX)
    escaping = escaping_parts(shape, box)
    if not escaping:
        return GridPlan(bounds=box, resolution=int(resolution), coarse_resolution=int(coarse_resolution), escaping=())
    refine = method == "coarse_to_fine" and resolution > coarse_resolution
    # Growth steps: coarse cells (each `cells_per_step` fine cells) or single cells.
    cells_per_step = resolution // coarse_resolution if refine else 1
    steps = coarse_resolution if refine else int(resolution)
    step = (box[1, 0] - box[0, 0]) / steps

    need = np.stack([box[0], box[1]])
    for part in escaping:
        reach = reach_box(part)
        need = np.stack([np.minimum(need[0], reach[0]), np.maximum(need[1], reach[1])])
    need = np.clip(need, -MAX_EXTENT, MAX_EXTENT)
    # Whole steps beyond the box on each side (the 1e-9 keeps rounding from adding one).
    below = [math.ceil((box[0, a] - need[0, a]) / step - 1e-9) for a in range(3)]
    above = [math.ceil((need[1, a] - box[1, a]) / step - 1e-9) for a in range(3)]
    below, above = _capped(below, above, (MAX_RESOLUTION // cells_per_step) - steps)
    extra = max(b + a for b, a in zip(below, above, strict=True))
    total = steps + extra
    lo = np.empty(3)
    for a in range(3):
        spare = extra - below[a] - above[a]  # cells this axis does not need: split over both sides
        lo[a] = box[0, a] - (below[a] + spare // 2) * step
    bounds = np.stack([lo, lo + total * step])
    return GridPlan(
        bounds=bounds,
        resolution=total * cells_per_step,
        # Refined: `total` coarse cells; dense: the grid is its own coarse level.
        coarse_resolution=total,
        escaping=escaping,
    )


def _capped(below: list[int], above: list[int], allowed: int) -> tuple[list[int], list[int]]:
    """Growth steps per axis and side with at most ``allowed`` per axis in all, taken off
    the larger side of the widest axis one step at a time (the grid's cell cap)."""
    below, above, allowed = list(below), list(above), max(0, allowed)
    while max(b + a for b, a in zip(below, above, strict=True)) > allowed:
        axis = max(range(3), key=lambda k: below[k] + above[k])
        if below[axis] >= above[axis]:
            below[axis] -= 1
        else:
            above[axis] -= 1
    return below, above


def unreachable(spec: GridSpec, escaping: tuple[Part, ...]) -> np.ndarray | None:
    """``spec.shape`` bool: samples outside the decoding box and outside every escaping
    part's reach box (None when nothing escapes: then no sample is skipped)."""
    if not escaping:
        return None
    reachable = in_box_mask(spec, as_bounds(DECODING_BOX))
    for part in escaping:
        reachable |= reach_mask(spec, part)
    return ~reachable
