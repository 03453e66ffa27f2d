"""Parts that pierce a flat part: a bar standing up through a seat or a table top.

Generated chairs and tables sometimes hold a bar that starts below the seat and ends
well above it, crossing the seat's interior. The mesh stays in one piece (the bar and
the seat meet), so the well-formedness check passes it, but no chair looks like that.

The test is on the Gaussians alone, no decoding. A part is **flat** when its smallest
radius is at most :data:`FLAT_RATIO` times its middle one; its normal is the smallest
axis and its half thickness that radius times the endpoint radius (1.75 σ, where a
part's surface lies, :data:`~splice_core.geometry.ENDPOINT_RADIUS`). Another part
**pierces** it when the segment along its longest axis (``c ± 1.75 r a``):

1. has both ends beyond the flat part's faces, one on each side, each by at least the
   half thickness plus :data:`STICK_OUT` of the segment's length (a leg that meets a
   seat from below, or a back spindle standing on it, has one end at the seat), and
2. crosses the flat part's plane within :data:`INNER` of its extent along its two
   in-plane axes (a frame bar passing beside a seat's edge does not count).

Measured with the shipped autoencoder and diffusion model: none of the 105 real shapes
(84 train, 21 test) nor the 16 procedural test shapes, encoded, has a piercing part; of
96 generated shapes (16 chairs, tables and airplanes on seeds 0 and 1), 5 of 32 chairs
and 4 of 32 tables had one, no airplane.
"""

from __future__ import annotations

import numpy as np

from splice_core.geometry import ENDPOINT_RADIUS
from splice_core.shape import PartShape

#: A part is flat when its smallest radius is at most this share of its middle one.
FLAT_RATIO = 0.4
#: Each end of a piercing part lies beyond the flat part's face by this share of its length.
STICK_OUT = 0.2
#: ... and it crosses the flat part's plane inside this share of its in-plane extent.
INNER = 0.85


def _axes(shape: PartShape, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre (3,), radii sorted ascending (3,) and the matching axes as columns (3, 3)."""
    g = shape.parts[index].g
    radii = np.asarray(g.radii, np.float64)
    order = np.argsort(radii, kind="stable")
    return np.asarray(g.center, np.float64), radii[order], np.asarray(g.rotation, np.float64)[:, order]


def pierces(shape: PartShape, flat: int, other: int) -> bool:
    """Whether part ``other`` pierces part ``flat`` (False when ``flat`` is not flat)."""
    center, radii, axes = _axes(shape, flat)
    if radii[0] > FLAT_RATIO * radii[1]:
        return False
    normal = axes[:, 0]
    half_thickness = ENDPOINT_RADIUS * radii[0]
    bar_center, bar_radii, bar_axes = _axes(shape, other)
    reach = ENDPOINT_RADIUS * bar_radii[2] * bar_axes[:, 2]
    ends = (bar_center - center) + np.stack([-reach, reach])  # (2, 3), relative to the flat part
    heights = ends @ normal
    margin = half_thickness + STICK_OUT * 2.0 * np.linalg.norm(reach)
    if not (heights.min() <= -margin and heights.max() >= margin):
        return False
    crossing = ends[0] + (ends[1] - ends[0]) * (heights[0] / (heights[0] - heights[1]))
    in_plane = (crossing @ axes[:, 1:]) / (ENDPOINT_RADIUS * radii[1:])
    return bool(in_plane @ in_plane <= INNER * INNER)


def piercing_pairs(shape: PartShape) -> list[tuple[int, int]]:
    """Every ``(flat, piercing)`` pair of valid part indices of ``shape``, in index order."""
    valid = list(shape.valid_indices)
    return [(f, o) for f in valid for o in valid if o != f and pierces(shape, f, o)]
